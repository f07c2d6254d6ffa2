// rigcal montecarlo configs/sim/<name>.yaml --runs N --out DIR [--config configs/joint.yaml] [--jobs J]
//                   [--first-seed S] [--keep-results]
// Re-simulates the experiment with seeds S .. S+N-1 (same truth), solves each jointly and checks the reported
// sigmas and covariance against the actual errors (rigcal/montecarlo/montecarlo.h for the statistics).
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <filesystem>
#include <string>
#include <thread>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/io/result.h"
#include "rigcal/sim/simulator.h"
#include "rigcal/solver/joint_config.h"
#include "rigcal/montecarlo/montecarlo.h"

namespace rigcal {

namespace {

// scripts/montecarlo_plot.py of the working directory, else of the source tree the executable was built from.
std::string FindPlotScript() {
  if (std::filesystem::exists("scripts/montecarlo_plot.py")) return "scripts/montecarlo_plot.py";
#ifdef RIGCAL_SOURCE_DIR
  const std::string s = std::string(RIGCAL_SOURCE_DIR) + "/scripts/montecarlo_plot.py";
  if (std::filesystem::exists(s)) return s;
#endif
  return "";
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

void PrintTable(const MonteCarloSummary& s) {
  std::printf("%-24s %5s %13s %13s %13s %7s %6s %6s %6s  %s\n", "name", "runs", "mean_error", "rms_error",
              "mean_sigma", "ratio", "cov1", "cov2", "cov3", "unit");
  for (const auto& p : s.parameters)
    std::printf("%-24s %5d %13.5g %13.5g %13.5g %7.3f %6.3f %6.3f %6.3f  %s\n", p.name.c_str(), p.runs, p.mean_error,
                p.rms_error, p.mean_sigma, p.ratio, p.cover[0], p.cover[1], p.cover[2], p.unit.c_str());
}

}  // namespace

int RunMontecarlo(const Args& args) {
  ArgParser p("montecarlo", "configs/sim/<name>.yaml",
              "Monte Carlo check of the joint solver's uncertainty: re-simulates the experiment with N noise seeds\n"
              "(same truth), solves each (one Ceres thread per solve, J solves at once) and writes\n"
              "DIR/montecarlo.csv (per scalar: mean and RMS error, mean sigma, ratio = rms_error / mean_sigma,\n"
              "coverK = fraction of runs with |error| <= K sigma; SI units), DIR/nees.csv (NEES per run),\n"
              "DIR/nees_summary.csv (mean NEES and its 95 % chi-square interval) and DIR/montecarlo.png.\n"
              "Errors are truth - estimate; rotations phi = Log(R_true R_est^T) per component.");
  p.AddOption("--runs", "N", "50", "number of runs (seeds S .. S+N-1)");
  AddConfigOutQuiet(&p, "configs/joint.yaml", "solver configuration",
                    "output folder (created; replaced only when the command succeeds)", "no progress output and no table");
  p.AddOption("--jobs", "J", "number of cores", "solves run at once");
  p.AddOption("--first-seed", "S", "1", "seed of the first run");
  p.AddOption("--python", "FILE", "/usr/bin/python3", "Python with numpy and matplotlib for the plot");
  p.AddFlag("--keep-results", "also write DIR/runs/<seed>/result.yaml of every run");
  if (!p.Parse(args)) return p.exit_code();

  MonteCarloOptions options;
  options.runs = p.GetInt("--runs");
  if (options.runs < 1) throw InputError("command line", "--runs", "needs at least 1 run, got " + p.Get("--runs"));
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  options.jobs = p.Given("--jobs") ? p.GetInt("--jobs") : static_cast<int>(cores);
  if (options.jobs < 1) throw InputError("command line", "--jobs", "needs at least 1 job, got " + p.Get("--jobs"));
  const int first_seed = p.GetInt("--first-seed");
  if (first_seed < 0) throw InputError("command line", "--first-seed", "needs a seed >= 0, got " + p.Get("--first-seed"));
  options.first_seed = static_cast<uint64_t>(first_seed);
  options.keep_results = p.Flag("--keep-results");
  options.quiet = p.Flag("--quiet");

  const std::string sim_file = p.positional()[0];
  const SimConfig sim = LoadSimConfig(sim_file);
  const std::string config_file =
      p.Given("--config") ? p.Get("--config") : std::filesystem::exists("configs/joint.yaml") ? "configs/joint.yaml" : "";
  const JointConfig joint = LoadJointConfig(config_file);
  OutputDir out(p.Get("--out"), {sim_file, config_file});

  const MonteCarloSummary summary = RunMonteCarlo(sim, joint, options);

  WriteFileAtomic(out.Path("montecarlo.csv"), MonteCarloCsv(summary));
  WriteFileAtomic(out.Path("nees.csv"), NeesCsv(summary));
  WriteFileAtomic(out.Path("nees_summary.csv"), NeesSummaryCsv(summary));
  if (options.keep_results) {
    for (const auto& r : summary.runs) {
      if (!r.ok) continue;
      const std::string dir = out.Path("runs/" + std::to_string(r.seed));
      std::filesystem::create_directories(dir);
      WriteResult(r.result, dir + "/result.yaml");
    }
  }
  const std::string script = FindPlotScript();
  if (script.empty()) {
    std::fprintf(stderr, "rigcal montecarlo: warning: scripts/montecarlo_plot.py not found; no plot\n");
  } else {
    const std::string cmd = Quote(p.Get("--python")) + " " + Quote(script) + " " + Quote(out.Path("")) + " >&2";
    if (std::system(cmd.c_str()) != 0)
      std::fprintf(stderr, "rigcal montecarlo: warning: the plot failed (%s); the CSV files are complete\n",
                   cmd.c_str());
  }
  out.Commit();

  if (!options.quiet) {
    PrintTable(summary);
    std::printf("\nverdicts (issue 5: ratio in [0.8, 1.25], cover3 >= 0.97, mean NEES inside its 95 %% interval):\n");
    for (const auto& v : Verdicts(summary))
      std::printf("  %-26s %s  %s\n", v.group.c_str(), v.pass ? "PASS" : "FAIL", v.detail.c_str());
    const bool inside = summary.mean_nees >= summary.nees_lower && summary.mean_nees <= summary.nees_upper;
    const int ok = options.runs - summary.failed;
    std::printf("  %-26s %s  mean %.3f over %d runs (dim %.1f per run), 95 %% interval [%.3f, %.3f]\n", "NEES",
                inside ? "PASS" : "FAIL", summary.mean_nees, ok, static_cast<double>(summary.total_dim) / ok,
                summary.nees_lower, summary.nees_upper);
  }
  if (summary.failed > 0) {
    std::fprintf(stderr, "rigcal montecarlo: %d of %d runs failed to solve:\n", summary.failed, options.runs);
    for (const auto& r : summary.runs)
      if (!r.ok) std::fprintf(stderr, "  seed %llu: %s\n", static_cast<unsigned long long>(r.seed), r.failure.c_str());
  }
  if (!options.quiet) std::printf("\noutput: %s/{montecarlo.csv,nees.csv,nees_summary.csv,montecarlo.png}\n",
                                  out.final_dir().c_str());
  return kExitOk;
}

}  // namespace rigcal
