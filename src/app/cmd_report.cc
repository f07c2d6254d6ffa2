// rigcal report DIR [--python FILE] [--script FILE]
// Runs scripts/report.py (matplotlib) on DIR: writes DIR/report.html and DIR/report/*.png (sections and the
// optional input files it draws from: the script's docstring).
//
// The script is found, in order: --script; $RIGCAL_REPORT_SCRIPT; report.py next to the rigcal executable (an
// installed copy); RIGCAL_SOURCE_DIR/scripts/report.py (the source tree the executable was built from, passed as a
// compile definition by src/app/CMakeLists.txt).
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"

extern char** environ;

namespace rigcal {

namespace {

namespace fs = std::filesystem;

std::string FindReportScript(const std::string& given) {
  if (!given.empty()) {
    if (!fs::is_regular_file(given)) throw InputError(given, "", "report script not found (option --script)");
    return given;
  }
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("RIGCAL_REPORT_SCRIPT")) candidates.push_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back((exe.parent_path() / "report.py").string());
#ifdef RIGCAL_SOURCE_DIR
  candidates.push_back(std::string(RIGCAL_SOURCE_DIR) + "/scripts/report.py");
#endif
  std::string tried;
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c, ec)) return c;
    tried += (tried.empty() ? "" : ", ") + c;
  }
  throw InputError("report.py", "", "report script not found (tried " + tried + "); pass --script");
}

}  // namespace

int RunReport(const Args& args) {
  ArgParser p("report", "DIR",
              "Writes DIR/report.html with its plots in DIR/report/ for a result folder (result.yaml from solve or\n"
              "stepwise) or a comparison folder (comparison.csv from compare --out): parameters with sigmas,\n"
              "residual statistics, correlation heat map, observability, projection uncertainty, joint vs stepwise\n"
              "errors; reprojection, IMU and clock-correlation plots when DIR has residuals_camera.csv,\n"
              "residuals_imu.csv, clock_correlation.csv (the report lists the missing ones).");
  p.AddOption("--python", "FILE", "/usr/bin/python3", "Python with numpy, matplotlib and yaml");
  p.AddOption("--script", "FILE", "", "report script (default: $RIGCAL_REPORT_SCRIPT, report.py beside the "
                                      "executable, or scripts/report.py of the source tree)");
  if (!p.Parse(args)) return p.exit_code();
  const std::string dir = p.positional()[0];
  if (!fs::is_directory(dir)) throw InputError(dir, "", "not a folder");
  const std::string script = FindReportScript(p.Get("--script"));
  const std::string python = p.Get("--python");
  if (access(python.c_str(), X_OK) != 0) throw InputError(python, "", "Python interpreter not found (option --python)");

  std::vector<std::string> argv_s = {python, script, dir};
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ) != 0)
    throw SolveError("cannot start " + python);
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) throw SolveError("waitpid failed for " + python);
  if (!WIFEXITED(status)) throw SolveError(script + " was killed by a signal");
  const int rc = WEXITSTATUS(status);
  if (rc == 0) return kExitOk;
  return rc == kExitBadInput ? kExitBadInput : kExitSolveFailure;  // the script printed its message
}

}  // namespace rigcal
