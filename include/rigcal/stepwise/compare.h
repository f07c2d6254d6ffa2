// Side-by-side comparison of two results (e.g. joint vs stepwise), optionally against the truth.
//
// Error convention, everywhere: error = truth - estimate, in the direction of the sigma's
// definition (DESIGN.md: truth = estimate + delta). For a rotation group T_x.{rx, ry, rz} the error
// is the left-perturbation vector phi = Log(R_true R_est^T) (R_true = Exp(phi) R_est), compared
// component-wise; rotation vectors are never subtracted. A group with a missing component falls
// back to the component difference (flagged in the row's note).
// "A's error in A-sigmas" = |error_A| / sigma_A (absent when A gives no sigma).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "rigcal/io/result.h"

namespace rigcal {
namespace stepwise {

struct ComparisonRow {
  std::string name;
  std::string unit;  // SI unit of the result (m, rad, s, px, 1, ...)
  std::optional<double> truth;
  std::optional<double> a, a_sigma, b, b_sigma;
  std::optional<double> a_error, b_error;  // truth - estimate (rotations: phi component)
  std::optional<double> a_nsigma;          // |a_error| / a_sigma
  std::string note;
};

// One line of the summary: which method is closer to the truth for a group of parameters.
struct GroupVerdict {
  std::string group;                        // "lever arm", "clock offset", ...
  std::string measure;                      // what is compared, with its display unit
  std::optional<double> a_error, b_error;   // in the display unit
  std::string verdict;                      // "A closer", "B closer", "tie", "no truth", ...
};

struct Comparison {
  std::string a_label = "A", b_label = "B";
  bool has_truth = false;
  std::vector<ComparisonRow> rows;
  std::vector<GroupVerdict> summary;
  std::string residual_section;  // filled by ResidualSectionHook (empty until implemented)
};

// Builds the rows (one per parameter present in either result, in the order A then B) and the
// per-group summary. truth may be empty.
Comparison Compare(const Result& a, const Result& b, const std::vector<TruthValue>& truth, const std::string& a_label,
                   const std::string& b_label);

// Display conversion: m -> mm, rad -> deg, s -> ms; other units unchanged.
double DisplayScale(const std::string& si_unit, std::string* display_unit);

// Aligned plain-text table + summary (display units), for the terminal.
std::string ComparisonToText(const Comparison& c);
// Markdown (display units) and CSV (SI units, empty fields where a value is absent).
std::string ComparisonToMarkdown(const Comparison& c);
std::string ComparisonToCsv(const Comparison& c);

// ======================================================================================
// HOOK for the solver engineer: "residual RMS per sensor with the trajectory re-fitted".
// For both parameter sets, re-fit the trajectory to the robot poses of the dataset with the
// calibration held fixed, then report the RMS of the reprojection (px), gyro (rad/s),
// accelerometer (m/s^2) and robot (m, rad) residuals each set achieves. Return the section as
// markdown (it is appended to the table output and to comparison.md); return "" while not
// implemented. problem_yaml is "" when the compare command was not given --problem.
// Implemented in src/stepwise/compare.cc (ResidualSectionHook); replace its body.
// ======================================================================================
std::string ResidualSectionHook(const Result& a, const Result& b, const std::string& problem_yaml);

}  // namespace stepwise
}  // namespace rigcal
