// Sigmas under errors correlated between images, for the problems with a pose per image or instant (camera_only,
// one camera or several, and hand_eye at stations): covariance.time_correlation of their configurations (README,
// Sigmas under errors correlated in time).
//
// The model's covariance holds for corner errors independent between rows. On real recordings they are not: a lens
// model a little off along a slowly changing view, motion blur over a fast stretch, a target that is not quite flat
// make the errors of one image, and of neighbouring images, alike, and the estimates then vary by more than the
// model's sigmas say. The images are grouped in blocks of `block_s` seconds of their stamps (an image folder's
// images are 1 s apart: one image per block; a 20 Hz recording: 20 images), and the spread is measured by the
// cluster-robust (sandwich) covariance over the blocks with the CR2 leverage correction (Bell and McCaffrey 2002):
//   u_b = S^-1/2 (I - S^-1/2 S_b S^-1/2)^-1/2 S^-1/2 s_b,    V = sum_b u_b u_b^T
// (S_b, s_b: block b's information and score with its board poses eliminated; S = sum_b S_b). Under independent
// errors V is unbiased. With `lags` > 0 the products of blocks up to `lags` apart enter with Bartlett weights
// w_l = 1 - l / (lags + 1) (Newey-West, as the joint problem's check), for errors that persist over a stretch of a
// recording longer than one block. Per parameter q_i = V_ii / reported variance; where some q_i exceeds 1 + 3 of
// its standard errors (from the terms' kurtosis and the lags, at least the Gaussian sqrt(2 / (G - 1)), G blocks)
// the covariance becomes the larger of the reported one and V in every direction: no combination of parameters
// becomes more certain than the model says. With independent errors nothing moves but by chance. With fewer than
// max(10, parameters + 2) blocks (a hand-eye set of 8 stations) the check is skipped and says so.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "rigcal/problem/information.h"

namespace rigcal {

// What stamp_ns returns for a record that belongs to no image (left out of the blocks).
constexpr int64_t kNoStamp = std::numeric_limits<int64_t>::min();

struct TimeCorrelationOptions {
  bool enabled = true;
  double block_s = 1.0;  // s
  int lags = 0;          // blocks (Bartlett window); 0: each block on its own
};

// Widens *cov (the Marginal's covariance, H^-1 of the problem's whitened residuals, reported as reported_scale
// *cov) as above. `information` is the problem's covariance pass (its elimination: none, or block diagonal with one
// pose per block); stamp_ns(record) gives the stamp of a record's image (or kNoStamp: the record left out);
// `names` are cov's coordinates (BlockTable::CalibrationNames). Returns result.yaml's time_correlation node (with
// what moved, or why it was skipped); a null node when options.enabled is false. Prints a line when
// sigmas moved and !quiet. `profiled` (null: none; else one flag per coordinate of `names`): global unknowns that
// every block sees (a target's refined points), profiled out of each block's score and information; the check and
// the widening are then over the other coordinates, and the profiled ones keep the model's covariance.
// Adds to *out, per coordinate i whose variance grew beyond `before` (by more than 1e-6 of it), names[i]: its sigma
// factor sqrt(C_ii / before_i). result.yaml's sigma_factors_with_correlated of both time-correlation checks.
void AddSigmaFactorsThatMoved(const Eigen::MatrixXd& C, const Eigen::VectorXd& before,
                              const std::vector<std::string>& names, YAML::Node* out);

YAML::Node WidenForTimeCorrelation(const Problem& problem, const InformationOptions& information,
                                   const std::function<int64_t(const ResidualRecord&)>& stamp_ns,
                                   const std::vector<std::string>& names, double reported_scale,
                                   const TimeCorrelationOptions& options, bool quiet, Eigen::MatrixXd* cov,
                                   const std::vector<bool>* profiled = nullptr);

}  // namespace rigcal
