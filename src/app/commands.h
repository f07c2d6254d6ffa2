// The rigcal subcommands. Each takes the arguments after its name and returns
// the process exit status (0 ok, 1 failure to converge, 2 bad input).
#pragma once

#include <string>
#include <vector>

#include "rigcal/core/args.h"

namespace rigcal {

using Args = std::vector<std::string>;

// The options of the commands that solve into a folder (solve, stepwise, montecarlo): --config FILE with its
// default and help, --out DIR (required) with its help, and --quiet.
inline void AddConfigOutQuiet(ArgParser* p, const std::string& config_default, const std::string& config_help,
                              const std::string& out_help, const std::string& quiet_help = "no progress output") {
  p->AddOption("--config", "FILE", config_default, config_help);
  p->AddOption("--out", "DIR", "", out_help, true);
  p->AddFlag("--quiet", quiet_help);
}

int RunSimulate(const Args& args);
int RunValidate(const Args& args);
int RunSolve(const Args& args);
int RunStepwise(const Args& args);
int RunCompare(const Args& args);
int RunExport(const Args& args);
int RunReport(const Args& args);
int RunImport(const Args& args);
int RunMontecarlo(const Args& args);
int RunExportDataset(const Args& args);
int RunCrossval(const Args& args);

}  // namespace rigcal
