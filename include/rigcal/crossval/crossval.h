// Cross-validation: do the reported sigmas hold on real data? Judged by the data's own consistency
// (issue 13, point 4), without a ground truth.
//
// halves: the recording is cut at one physical instant t_cut (PC clock) and each half is solved with the same
//   configuration. Every stream is cut on its own clock at that instant:
//     PC streams (IMU, target poses)    t_pc                                  first: <= t_cut - margin
//     camera images                     t_pc = t_stamp - clock.camera_latency second: >= t_cut + margin
//     robot poses (continuous)          t_robot(t_cut) = t_cut + offset + drift (t_cut - t_pc_first)
//                                       first: <= t_robot(t_cut), second: >= t_robot(t_cut)
//   so every PC measurement lies at least `margin` inside its half's robot recording and no spline extrapolates.
//   The clock figures come from a solve of the whole recording (only when the dataset has a continuous robot
//   stream beside PC streams; otherwise the clocks need no conversion). Robot stations (robot.discrete) and
//   images without a robot are split by stamp with no margin (there is no spline).
//   For every estimate with a sigma in both halves: diff = value2 - value1 (rotations: the components of
//   Log(R2 R1^T), the left perturbation in which the sigmas are stated), combined sigma sqrt(s1^2 + s2^2),
//   diff / sigma; a consistent estimator with honest sigmas has |diff / sigma| <= 3 for 99.7 % of the entries.
// jackknife: for station problems (hand_eye: robot stations + images) one station (its robot pose and its
//   image) is left out at a time, for camera_only one image; each of the n sets is re-solved and
//     sigma_jk = sqrt((n - 1) / n sum_k (theta_k - mean theta)^2)
//   (theta_k: the estimate's tangent-space difference to the full solution, rotations as above) is set beside
//   the reported sigma of the full solve (ratio sigma_jk / sigma; honest sigmas give ratios near 1).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace rigcal {

// ---- The problem a configuration selects: the one place of the choice `rigcal solve` makes ----

enum class ProblemKind { kJoint, kStatic, kPoseOnly, kPosePairs };

// The configuration file a solve of `d` reads: `config_file`, or when empty the shipped configuration of the
// problem the dataset calls for (solver/problem_choice.h, as rigcal solve chooses it) from configs/ of the working
// directory; "" for the joint problem when that is absent (its built-in defaults); InputError for another problem.
std::string EffectiveConfigFile(const std::string& config_file, const Dataset& d);
// Static problem (format rigcal-camera-only-1 / rigcal-hand-eye-1), pose-only (rigcal-pose-only-1), pose pairs
// (rigcal-pose-pairs-1), else joint.
ProblemKind ProblemKindOf(const std::string& config_file);
// Solves `d` with the problem and configuration `config_file` selects (EffectiveConfigFile applied).
Result SolveWithConfig(const Dataset& d, const std::string& config_file, bool quiet);

// ---- Halves in time ----

struct SplitClock {
  double offset = 0.0;          // s, clock.offset: t_robot = t_pc + offset + drift (t_pc - t_pc_first)
  double drift = 0.0;           // 1, clock.drift
  double camera_latency = 0.0;  // s, clock.camera_latency
  // s, camK.clock.camera_latency of cameras 1, 2, ... (a camera the result has no latency for: camera 0's)
  std::vector<double> more_camera_latencies;
  double LatencyOf(int camera) const {
    return camera > 0 && camera <= static_cast<int>(more_camera_latencies.size()) ? more_camera_latencies[camera - 1]
                                                                                 : camera_latency;
  }
};
// The clock estimates of a result (0 where it has none).
SplitClock SplitClockOf(const Result& r);

struct HalvesOptions {
  double margin_s = 0.5;        // s, PC measurements this close to the cut are left out of both halves
  std::optional<double> cut_s;  // s after the first PC stamp; default the middle of the PC recording
};

struct HalvesSplit {
  Dataset first, second;
  int64_t cut_pc_ns = 0;     // t_cut on the PC clock
  int64_t cut_robot_ns = 0;  // the same instant on the robot clock (stations: = cut_pc_ns)
  double margin_s = 0.0;     // the margin applied (0 for stations and images without a robot)
};

// True when the dataset's robot stream is continuous and beside PC streams, so that the cut needs the clock.
bool SplitNeedsClock(const Dataset& d);
// The cut on the PC clock (ns); InputError ("command line", "--cut" / "--margin") when it lies outside the PC
// recording or the margin is negative.
int64_t CutInstant(const Dataset& d, const HalvesOptions& options);
// InputError ("command line", "--cut" / "--margin") as CutInstant, and when a half would be empty.
HalvesSplit SplitHalves(const Dataset& d, const SplitClock& clock, const HalvesOptions& options);

struct HalvesRow {
  std::string name, unit;
  double value1 = 0.0, sigma1 = 0.0, value2 = 0.0, sigma2 = 0.0;
  double diff = 0.0;   // value2 - value1 (rotations: Log(R2 R1^T) component)
  double sigma = 0.0;  // sqrt(sigma1^2 + sigma2^2)
  double ratio = 0.0;  // diff / sigma
};
// One row per estimate with a sigma in both results, in the order of `a`.
std::vector<HalvesRow> CompareHalves(const Result& a, const Result& b);

// ---- Leave one station out ----

struct StationSet {
  bool robot = false;           // stations are robot poses (with the images of the same stamp), else images
  std::vector<int64_t> stamps;  // the stamp of every station, in the dataset's order
};
// Robot stations (robot.discrete) with their images, or the images of a dataset without robot poses or IMU.
// InputError ("command line", "--split") for any other dataset or fewer than 3 stations.
StationSet Stations(const Dataset& d);
// The dataset without station k (its robot pose, and every image and target pose of its stamp).
Dataset WithoutStation(const Dataset& d, const StationSet& stations, int k);

struct JackknifeRow {
  std::string name, unit;
  double value = 0.0, sigma = 0.0;  // the full solve's
  double jackknife_sigma = 0.0;     // sqrt((n-1)/n sum (theta_k - mean)^2)
  double ratio = 0.0;               // jackknife_sigma / sigma
  int runs = 0;                     // n: leave-one-out solves that give the estimate
};
// One row per estimate of `full` with a sigma; `runs` are the leave-one-out results (failed ones left out).
std::vector<JackknifeRow> JackknifeTable(const Result& full, const std::vector<Result>& runs);
// theta_k: the tangent-space difference `other` - `ref` of every estimate of `ref` that `other` has
// (rotations as Log(R_other R_ref^T) components); NaN where `other` lacks it.
std::vector<double> TangentDifference(const Result& ref, const Result& other);

// ---- The whole command ----

enum class SplitKind { kHalves, kJackknife };

struct CrossvalOptions {
  SplitKind split = SplitKind::kHalves;
  HalvesOptions halves;
  bool quiet = false;
};

struct CrossvalOutput {
  SplitKind split = SplitKind::kHalves;
  std::optional<Result> full;  // the whole recording (jackknife always; halves when the cut needs the clock)
  SplitClock clock;            // used for the cut
  HalvesSplit halves_split;    // halves: the two datasets (for their sizes)
  Result half1, half2;
  std::vector<HalvesRow> halves;
  StationSet stations;                  // jackknife
  std::vector<Result> runs;             // jackknife: one per station (failed solves have an empty estimates list)
  std::vector<std::string> run_errors;  // "" where the run succeeded
  std::vector<JackknifeRow> jackknife;
};

// Solves and compares; SolveError from a failed solve of a half or of the whole recording.
CrossvalOutput RunCrossval(const Dataset& d, const std::string& config_file, const CrossvalOptions& options);

// Files: crossval.csv (the table, SI units), crossval.yaml (settings, split, summary, table) and, for the
// jackknife, jackknife_runs.csv (the estimates of every leave-one-out solve).
std::string CrossvalCsv(const CrossvalOutput& out);
std::string CrossvalYaml(const CrossvalOutput& out, const std::string& problem, const std::string& config_file);
std::string JackknifeRunsCsv(const CrossvalOutput& out);
// The table and the summary as printed on stdout.
std::string CrossvalText(const CrossvalOutput& out);

}  // namespace rigcal
