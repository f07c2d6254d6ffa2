// rigcal: joint calibration of a robot-carried camera + IMU rig.
// main stays short: pick the subcommand, run it, map errors to exit codes.
#include <malloc.h>

#include <climits>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "commands.h"
#include "rigcal/core/error.h"
#include "rigcal/core/interrupt.h"

namespace {

struct Command {
  const char* name;
  int (*run)(const rigcal::Args&);
  const char* summary;
};

// Subcommands that work; each is added here when it does.
const std::vector<Command> kCommands = {
    // COMMANDS (one line each; keep this marker)
    {"crossval", rigcal::RunCrossval, "check the sigmas by the data's own consistency (halves, jackknife)"},
    {"montecarlo", rigcal::RunMontecarlo, "check the sigmas and covariance over N noise seeds (Monte Carlo)"},
    {"simulate", rigcal::RunSimulate, "simulate the seed's experiment: dataset + ground truth"},
    {"validate", rigcal::RunValidate, "check a dataset and summarise it"},
    {"solve", rigcal::RunSolve, "joint calibration of all blocks with covariance"},
    {"stepwise", rigcal::RunStepwise, "calibrate step by step as the seed's protocol does"},
    {"compare", rigcal::RunCompare, "compare two results side by side (and against the truth)"},
    {"import", rigcal::RunImport, "import other tools' data (bouguet, images, visp, euroc, ...) as a dataset"},
    {"export-dataset", rigcal::RunExportDataset, "write a dataset in another tool's layout (EuRoC/ASL)"},
    {"export", rigcal::RunExport, "write a result as OpenCV, Kalibr, ROS camera_info or mrcal file"},
    {"report", rigcal::RunReport, "HTML report with plots of a result or comparison folder"},
};

void PrintHelp() {
  std::printf(
      "usage: rigcal <command> [arguments] [--help]\n\n"
      "Joint calibration of a robot arm carrying a camera and an IMU.\n\ncommands:\n");
  for (const auto& c : kCommands) std::printf("  %-10s %s\n", c.name, c.summary);
  std::printf("\n  --help     this help; rigcal <command> --help for a command's options\n"
              "  --version  print the version\n\nexit status: 0 ok, 1 failure to converge, 2 bad input\n");
}

}  // namespace

int main(int argc, char** argv) {
  // Freed memory stays in the process for the next allocation instead of going back to the system: the solver's
  // passes, its re-solves and the covariance each allocate and free matrices of up to a few hundred MB (EuRoC's
  // H_cn: 447 x 43104 per thread), and fresh pages cost ~2 ms per MB on a virtual machine (0.7 s a re-solve there).
  // EuRoC camera_imu: 32.7 -> 24.6 s wall, peak memory 0.74 -> 0.87 GiB (README, Speed).
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
  if (argc < 2) {
    PrintHelp();
    return rigcal::kExitBadInput;
  }
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    PrintHelp();
    return rigcal::kExitOk;
  }
  if (cmd == "--version") {
    std::printf("rigcal %s\n", RIGCAL_VERSION);
    return rigcal::kExitOk;
  }
  rigcal::InstallInterruptHandlers();
  const rigcal::Args args(argv + 2, argv + argc);
  for (const auto& c : kCommands) {
    if (cmd != c.name) continue;
    try {
      return c.run(args);
    } catch (const rigcal::Interrupted& e) {
      std::fprintf(stderr, "rigcal %s: %s; nothing was written (the staging folder was removed, a previous output "
                   "is unchanged)\n", c.name, e.what());
      return e.exit_code();
    } catch (const rigcal::InputError& e) {
      std::fprintf(stderr, "rigcal %s: error: %s\n", c.name, e.what());
      return rigcal::kExitBadInput;
    } catch (const rigcal::SolveError& e) {
      std::fprintf(stderr, "rigcal %s: failed: %s\n", c.name, e.what());
      return rigcal::kExitSolveFailure;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "rigcal %s: internal error: %s\n", c.name, e.what());
      return rigcal::kExitSolveFailure;
    }
  }
  std::fprintf(stderr, "rigcal: unknown command '%s'\n\n", cmd.c_str());
  PrintHelp();
  return rigcal::kExitBadInput;
}
