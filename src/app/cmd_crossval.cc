// rigcal crossval problem.yaml [--config C] --split halves|jackknife --out DIR: do the sigmas hold on this data?
// (rigcal/crossval/crossval.h for the splits and the statistics.)
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/crossval/crossval.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {

namespace {

// The plot script of the working directory's source tree, else of the tree this executable was built from.
std::string CrossvalPlotScript() {
  std::vector<std::string> where = {"scripts/crossval_plot.py"};
#ifdef RIGCAL_SOURCE_DIR
  where.push_back(std::string(RIGCAL_SOURCE_DIR) + "/scripts/crossval_plot.py");
#endif
  for (const std::string& s : where)
    if (std::filesystem::exists(s)) return s;
  return "";
}

// A shell word: single-quoted, embedded quotes closed and escaped.
std::string ShellWord(const std::string& s) {
  std::string w;
  for (char c : s) w += (c == '\'') ? "'\"'\"'" : std::string(1, c);
  return "'" + w + "'";
}

// DIR/crossval.png; a failed plot is a warning (the table files are complete without it).
void Plot(const std::string& python, const std::string& dir) {
  const std::string script = CrossvalPlotScript();
  if (script.empty()) {
    std::fprintf(stderr, "rigcal crossval: warning: scripts/crossval_plot.py not found; no plot\n");
    return;
  }
  const std::string cmd = ShellWord(python) + " " + ShellWord(script) + " " + ShellWord(dir) + " 1>&2";
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "rigcal crossval: warning: the plot failed (%s)\n", cmd.c_str());
}

void WriteRuns(const CrossvalOutput& cv, const OutputDir& out) {
  auto write = [&](const std::string& sub, const Result& r) {
    std::filesystem::create_directories(out.Path(sub));
    WriteResult(r, out.Path(sub + "/result.yaml"));
  };
  if (cv.full) write("full", *cv.full);
  if (cv.split == SplitKind::kHalves) {
    write("half1", cv.half1);
    write("half2", cv.half2);
  } else {
    WriteFileAtomic(out.Path("jackknife_runs.csv"), JackknifeRunsCsv(cv));
  }
}

}  // namespace

int RunCrossval(const Args& args) {
  ArgParser p("crossval", "problem.yaml",
              "Checks the reported sigmas by the data's own consistency. --split halves cuts the recording at one\n"
              "instant (every stream on its own clock; the robot-PC clock from a solve of the whole recording),\n"
              "leaves --margin on both sides of the cut out, solves each half with the same configuration and sets\n"
              "every difference against the combined sigma sqrt(s1^2 + s2^2). --split jackknife (robot stations,\n"
              "hand_eye; or images, camera_only) leaves one station out at a time and sets the jackknife sigma\n"
              "sqrt((n-1)/n sum (theta_k - mean)^2) beside the reported one. Writes DIR/crossval.csv (the table, SI\n"
              "units), DIR/crossval.yaml (the split, the summary, the table), DIR/crossval.png, the solves'\n"
              "DIR/{full,half1,half2}/result.yaml and, for the jackknife, DIR/jackknife_runs.csv.\n"
              "The configuration chooses the problem as `rigcal solve` does.");
  p.AddOption("--config", "FILE", "configs/joint.yaml", "solver configuration (as for rigcal solve)");
  p.AddOption("--split", "KIND", "halves", "halves (two halves in time) | jackknife (leave one station out)");
  p.AddOption("--out", "DIR", "", "output folder (created; replaced only when the command succeeds)", true);
  p.AddOption("--margin", "S", "0.5", "s of PC measurements left out on each side of the cut (halves)");
  p.AddOption("--cut", "S", "middle", "the cut, s after the first PC stamp (halves)");
  p.AddOption("--python", "FILE", "/usr/bin/python3", "Python with matplotlib for the plot");
  p.AddFlag("--quiet", "no progress output");
  if (!p.Parse(args)) return p.exit_code();
  CrossvalOptions o;
  const std::string split = p.Get("--split");
  if (split != "halves" && split != "jackknife")
    throw InputError("command line", "--split", "expected halves or jackknife, got '" + split + "'");
  o.split = split == "halves" ? SplitKind::kHalves : SplitKind::kJackknife;
  o.halves.margin_s = p.GetDouble("--margin");
  if (p.Given("--cut")) o.halves.cut_s = p.GetDouble("--cut");
  o.quiet = p.Flag("--quiet");

  const std::string problem = p.positional()[0];
  const std::string config = EffectiveConfigFile(p.Given("--config") ? p.Get("--config") : "");
  const Dataset d = LoadDataset(problem);
  if (o.split == SplitKind::kJackknife)
    Stations(d);  // bad input before anything is solved
  else
    CutInstant(d, o.halves);
  auto in_dir = [&](const std::string& f) { return f.empty() ? std::string() : d.dir + "/" + f; };
  OutputDir out(p.Get("--out"), {problem, config, in_dir(d.imu_file), in_dir(d.robot_file),
                                 in_dir(d.camera.detections_file), in_dir(d.target_poses_file)});
  const CrossvalOutput cv = RunCrossval(d, config, o);
  WriteFileAtomic(out.Path("crossval.csv"), CrossvalCsv(cv));
  WriteFileAtomic(out.Path("crossval.yaml"), CrossvalYaml(cv, problem, config));
  WriteRuns(cv, out);
  Plot(p.Get("--python"), out.Path(""));
  out.Commit();
  std::printf("%s\nwrote %s/crossval.csv, crossval.yaml, crossval.png\n", CrossvalText(cv).c_str(),
              out.final_dir().c_str());
  return kExitOk;
}

}  // namespace rigcal
