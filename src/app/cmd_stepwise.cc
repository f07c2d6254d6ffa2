// rigcal stepwise problem.yaml [--config configs/stepwise.yaml] --out DIR
// Runs the seed's stepwise protocol (rigcal/stepwise/stepwise.h) and writes DIR/result.yaml
// (method stepwise, the joint result's schema, plus a `stepwise:` section of diagnostics).
// Exit 2 on bad input, 1 when a step fails; nothing is written then (OutputDir).
#include <cstdio>
#include <string>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/core/progress.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/stepwise/stepwise.h"

namespace rigcal {

int RunStepwise(const Args& args) {
  ArgParser p("stepwise", "problem.yaml",
              "Calibrates step by step as the seed's protocol does: target from two marks, Zhang's method,\n"
              "clock offset from the time-sync sine, camera in the tool frame, IMU axes, lever arm.");
  AddConfigOutQuiet(&p, "", "stepwise configuration (default: built-in defaults = configs/stepwise.yaml)",
                    "output folder (created or replaced as a whole)");
  if (!p.Parse(args)) return p.exit_code();
  const std::string problem = p.positional().at(0);
  std::vector<std::string> inputs = {problem};
  stepwise::StepwiseOptions options;
  if (p.Given("--config")) {
    options = stepwise::LoadStepwiseOptions(p.Get("--config"));
    inputs.push_back(p.Get("--config"));
  }
  const Dataset dataset = LoadDataset(problem);
  OutputDir out(p.Get("--out"), inputs);
  const double t0 = WallSeconds();
  Result result = stepwise::RunStepwiseProtocol(dataset, options, p.Flag("--quiet"));
  result.solver["method"] = "stepwise protocol (seed section 3.6)";
  result.solver["wall_time_s"] = WallSeconds() - t0;
  WriteResult(result, out.Path("result.yaml"));
  out.Commit();
  if (!p.Flag("--quiet")) std::printf("wrote %s/result.yaml\n", out.final_dir().c_str());
  return kExitOk;
}

}  // namespace rigcal
