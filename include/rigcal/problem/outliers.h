// Outlier rejection of 2-D measurements (target corners), as mrcal does it: after a solve, a robust scale of the
// residuals, every measurement beyond k robust sigmas rejected, the problem solved again without them, until the
// set no longer changes. Every measurement is classified again each round, so one rejected while the fit was still
// pulled by gross outliers comes back once it fits (a set that only grows rejected 8 % of the clean corners of
// OpenCV's left*.jpg with 3 % of them moved).
//
// The robust scale is that of the residual norms |e| = |u_pred - u_meas| (px). For a 2-D Gaussian error of
// per-coordinate sigma, |e| is Rayleigh distributed with median sigma * sqrt(2 ln 2), so
//   sigma_robust = median(|e|) / sqrt(2 ln 2)          (px per coordinate),
// which the outliers themselves hardly move (the median breaks down only at 50 % of outliers). A measurement is
// rejected when |e| > k sigma_robust; for Gaussian errors the fraction of clean corners beyond is exp(-k^2 / 2)
// (k = 4: 3.4e-4).
//
// Scale per image (scale: image, the default). Corner noise is not the same in every image: a recording's frames
// taken while the camera moves fast are blurred, and their corners scatter twice as widely as those of a still
// frame (EuRoC imu_april: per-image sigma_robust 0.23 px below 1 rad/s, 0.44 px at 1.5-2.5 rad/s). One scale for
// all images then truncates the blurred images' residual distribution (16 % of their corners rejected, 0.6 % of
// the still ones'), which is not outlier rejection and moves the estimate. With scale: image, each image with at
// least kMinCornersForImageScale corners is judged against its own spread:
//   sigma_i = min(max(sigma_robust, sigma_robust of image i), kMaxImageScale * sigma_robust),
// so an image is never judged more strictly than with one scale, a gross outlier (tens of sigmas) is still caught,
// and an image whose corners are all far off still is (its scale is capped). scale: all is the single scale.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace rigcal {

class YamlMap;

struct OutlierOptions {
  bool enabled = true;
  double threshold_sigmas = 4.0;  // k
  int max_rounds = 10;            // solves after the first; the last round's new outliers are still listed
  bool per_image = true;          // scale: image (true) | all (false)
};

constexpr int kMinCornersForImageScale = 8;  // fewer: the image is judged against the scale of all images
constexpr double kMaxImageScale = 4.0;       // an image's own scale at most this many times that of all images

// The scale an image's corners are judged against (px per coordinate): sigma_all, or with per_image its own
// (RobustSigma2d of its norms) within [sigma_all, kMaxImageScale sigma_all] when it has enough corners.
double ImageOutlierScale(const OutlierOptions& o, double sigma_all, const std::vector<double>& image_norms);

// `outliers:` of a configuration ({reject: true|false, threshold_sigmas: > 1, max_rounds: >= 1, scale: image|all});
// `def` when absent.
OutlierOptions ReadOutlierOptions(const YamlMap& root, OutlierOptions def);

// sigma_robust of the residual norms (px per coordinate); 0 for an empty list.
double RobustSigma2d(const std::vector<double>& norms);

// One rejected measurement, for result.yaml.
struct RejectedCorner {
  int64_t stamp_ns = 0;  // the image's stamp (PC clock)
  int id = -1;           // corner id in the target
  double du = 0, dv = 0;  // residual u_pred - u_meas (px) when it was rejected
  int round = 0;          // 1: rejected after the first solve
};

// What the rounds did, for result.yaml `outliers:`.
struct OutlierLog {
  OutlierOptions options;
  std::vector<RejectedCorner> rejected;          // the current outliers of the images in use
  std::vector<int64_t> images_dropped;           // images left with fewer than 4 inliers (pose not determined)
  std::vector<RejectedCorner> dropped_rejected;  // the outliers of the dropped images, as they were then
  std::vector<double> sigma_robust;     // per round, px
  std::vector<long> images_own_scale;   // per round: images judged against a scale above sigma_robust
  long measurements = 0;                // corners before the rejection
  int rounds = 0;                       // solves done
};

YAML::Node OutlierNode(const OutlierLog& log);

}  // namespace rigcal
