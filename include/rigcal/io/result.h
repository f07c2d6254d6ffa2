// result.yaml and ground_truth.yaml (DESIGN.md schema).
//
// Every scalar has a DESIGN.md name (camera.fx, T_tool_cam.tx, ...), a value,
// a sigma (absent = the method gives none) and a unit. Rotations are rotation
// vectors (full angle) of R_a_b, their sigma that of phi in R = Exp(phi) R_hat.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace rigcal {

struct Estimate {
  std::string name;
  double value = 0.0;
  std::optional<double> sigma;
  std::string unit;
  std::string status;  // "", "estimated", "fixed", "prior", "unobservable", ...
};

struct SensorResiduals {
  long count = 0;          // residual vectors (corners, samples, poses)
  double rms = 0.0;        // in the sensor's unit, per component
  double max = 0.0;        // largest norm of one residual vector
  long outliers = 0;       // beyond the robust loss's scale
  std::string unit;
  double normalized_rms = 0.0;  // RMS of whitened components
};

struct Result {
  std::string format = "rigcal-result-1";
  std::string method = "joint";
  std::string dataset;
  std::vector<Estimate> estimates;
  std::vector<std::string> covariance_names;
  Eigen::MatrixXd covariance;  // same order as covariance_names
  std::map<std::string, SensorResiduals> residuals;
  double variance_factor = 0.0;  // a-posteriori (weighted RMS^2 of whitened residuals)
  YAML::Node solver;             // iterations, times, summary
  YAML::Node extra;              // further top-level sections (observability, ...)
  // Files written beside result.yaml by `rigcal solve` (name -> content, e.g. residuals_target_pose.csv); not part
  // of result.yaml (neither written nor read by WriteResult / ReadResult).
  std::map<std::string, std::string> files;

  const Estimate* Find(const std::string& name) const;
};

// Writes result.yaml (structured blocks + the flat `estimates:` list + covariance).
std::string ResultToYaml(const Result& result);
void WriteResult(const Result& result, const std::string& path);
// Reads a result.yaml written by rigcal (InputError on anything else).
Result ReadResult(const std::string& path);

struct TruthValue {
  std::string name;
  double value = 0.0;
  std::string unit;
};

std::string TruthToYaml(const std::vector<TruthValue>& truth);
std::vector<TruthValue> ReadTruth(const std::string& path);

}  // namespace rigcal
