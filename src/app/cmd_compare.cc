// rigcal compare A/result.yaml B/result.yaml [--truth ground_truth.yaml] [--problem problem.yaml] [--out DIR]
// Prints the side-by-side table (display units) and the per-group summary; with --out writes
// DIR/comparison.md (markdown, display units) and DIR/comparison.csv (SI units).
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "rigcal/core/args.h"
#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/io/result.h"
#include "rigcal/stepwise/compare.h"

namespace rigcal {

namespace {
// Label of a result: its method, or the file name when both methods are equal.
std::string Label(const Result& r, const Result& other, const std::string& path, const char* fallback) {
  if (!r.method.empty() && r.method != other.method) return r.method;
  return path.empty() ? fallback : path;
}
}  // namespace

int RunCompare(const Args& args) {
  ArgParser p("compare", "A/result.yaml B/result.yaml",
              "Compares two calibration results parameter by parameter, optionally against the truth.", 2, 2);
  p.AddOption("--truth", "FILE", "", "ground_truth.yaml (adds the truth and each method's error)");
  p.AddOption("--problem", "FILE", "", "problem.yaml of the data (for the re-fitted residual section)");
  p.AddOption("--out", "DIR", "", "also write DIR/comparison.md and DIR/comparison.csv");
  if (!p.Parse(args)) return p.exit_code();
  const std::string pa = p.positional().at(0), pb = p.positional().at(1);
  const Result a = ReadResult(pa);
  const Result b = ReadResult(pb);
  std::vector<TruthValue> truth;
  std::vector<std::string> inputs = {pa, pb};
  if (p.Given("--truth")) {
    truth = ReadTruth(p.Get("--truth"));
    inputs.push_back(p.Get("--truth"));
  }
  if (p.Given("--problem")) inputs.push_back(p.Get("--problem"));
  stepwise::Comparison c = stepwise::Compare(a, b, truth, Label(a, b, pa, "A"), Label(b, a, pb, "B"));
  c.residual_section = stepwise::ResidualSectionHook(a, b, p.Get("--problem"));
  if (p.Given("--out")) {
    OutputDir out(p.Get("--out"), inputs);
    WriteFileAtomic(out.Path("comparison.md"), stepwise::ComparisonToMarkdown(c));
    WriteFileAtomic(out.Path("comparison.csv"), stepwise::ComparisonToCsv(c));
    out.Commit();
  }
  std::printf("%s", stepwise::ComparisonToText(c).c_str());
  return kExitOk;
}

}  // namespace rigcal
