// The rigcal subcommands. Each takes the arguments after its name and returns
// the process exit status (0 ok, 1 failure to converge, 2 bad input).
#pragma once

#include <string>
#include <vector>

namespace rigcal {

using Args = std::vector<std::string>;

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
