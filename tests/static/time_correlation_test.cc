// camera_only's covariance.time_correlation (problem/time_correlation.h) on simulated views with known truth: with
// independent corner errors nothing moves; with an error shared by the corners of one image (each image's own
// radial distortion, k1 + dk_i, as a lens that breathes with focus or a board that flexes) the model's sigmas are
// far too small and the widened ones near the estimates' spread, judged over seeds by the RMS of
// (estimate - truth) / sigma. With correlation_lags (Bartlett weights over neighbouring blocks) the same holds
// for an error shared by runs of 5 consecutive images (a stretch of a recording), which blocks of one image alone
// under-widen.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "rigcal/models/camera.h"
#include "static_test_util.h"

namespace {

using rigcal_test::Get;
using rigcal_test::Sigma;

const double kTruth[9] = {800.0, 805.0, 640.0, 480.0, -0.2, 0.05, 1e-3, -5e-4, 0.0};

// 40 views at 0.3 px; with dk > 0 every image's corners are those of k1 + dk_i, dk_i ~ N(0, dk), one draw per run
// of `run` consecutive images (1 s apart).
rigcal::Dataset Views(unsigned seed, double dk, int run = 1) {
  rigcal_test::BoardViews o;
  o.n = 40;
  o.sigma_px = 0.3;
  o.seed = seed;
  std::vector<rigcal::Pose> T;
  rigcal::Dataset d = rigcal_test::SimulateBoardViews(kTruth, o, &T);
  if (dk == 0) return d;
  std::mt19937 rng(seed + 1000);
  std::normal_distribution<double> N(0.0, dk);
  double dki = 0;
  for (size_t i = 0; i < d.images.size(); ++i) {
    double intr[9];
    std::copy(kTruth, kTruth + 9, intr);
    if (i % static_cast<size_t>(run) == 0) dki = N(rng);
    intr[4] += dki;
    rigcal::ImageObs& im = d.images[i];
    for (size_t j = 0; j < im.ids.size(); ++j) {
      const Eigen::Vector3d X = T[i] * d.target.points[im.ids[j]];
      double a[2], b[2];
      rigcal::Project(rigcal::LensModel::kPinholeRadTan, kTruth, X, a);
      rigcal::Project(rigcal::LensModel::kPinholeRadTan, intr, X, b);
      im.uv[j] += Eigen::Vector2d(b[0] - a[0], b[1] - a[1]);
    }
  }
  return d;
}

rigcal::StaticConfig Config(int lags = 0) {
  rigcal::StaticConfig c;
  c.time_correlation.lags = lags;
  c.kind = rigcal::StaticKind::kCameraOnly;
  c.fixed_intrinsics = {"k3"};
  c.select_lens = false;
  c.projection_uncertainty.reset();
  c.quiet = true;
  return c;
}

struct Spread {
  double widened_rms = 0, model_rms = 0;  // RMS over seeds of (estimate - truth) / sigma, per parameter pooled
  int flagged = 0, estimates = 0;
};

// Over `seeds` solves: the z-scores of fx, cx, k1, k2 with the widened sigmas and with the model's (the widened
// sigma over its factor in time_correlation.sigma_factors_with_correlated).
Spread RunSeeds(double dk, int seeds, int run = 1, int lags = 0) {
  Spread s;
  const char* names[] = {"camera.fx", "camera.cx", "camera.k1", "camera.k2"};
  const int idx[] = {0, 2, 4, 5};
  double sw = 0, sm = 0;
  for (int k = 0; k < seeds; ++k) {
    const rigcal::Result r = rigcal::SolveStatic(Views(100 + k, dk, run), Config(lags));
    EXPECT_EQ(r.extra["time_correlation"]["lags"].as<int>(), lags);
    const YAML::Node tc = r.extra["time_correlation"];
    EXPECT_TRUE(tc && tc["blocks"]) << "no time_correlation node";
    s.flagged += tc["widened"].as<int>();
    for (int p = 0; p < 4; ++p) {
      const double e = Get(r, names[p]).value - kTruth[idx[p]];
      const double sigma = Sigma(r, names[p]);
      const YAML::Node f = tc["sigma_factors_with_correlated"][names[p]];
      const double model = f ? sigma / f.as<double>() : sigma;
      sw += (e / sigma) * (e / sigma);
      sm += (e / model) * (e / model);
      ++s.estimates;
    }
  }
  s.widened_rms = std::sqrt(sw / s.estimates);
  s.model_rms = std::sqrt(sm / s.estimates);
  return s;
}

TEST(TimeCorrelation, IndependentCornerErrorsLeaveTheSigmasAsTheyAre) {
  const Spread s = RunSeeds(0.0, 12);
  std::printf("white: %d of %d sigmas flagged; z rms %.2f (model %.2f)\n", s.flagged, 12 * 8, s.widened_rms,
              s.model_rms);
  EXPECT_LE(s.flagged, 2);  // 0.1 % of 96 expected; 2 allows for chance
  EXPECT_NEAR(s.widened_rms, s.model_rms, 0.1);
  EXPECT_GT(s.widened_rms, 0.6);
  EXPECT_LT(s.widened_rms, 1.5);
}

TEST(TimeCorrelation, AnErrorSharedByEachImagesCornersWidensTheSigmasToTheSpreadOfTheEstimates) {
  const Spread s = RunSeeds(0.02, 12);
  std::printf("per-image k1 error 0.02: %d sigmas flagged; z rms %.2f widened, %.2f model\n", s.flagged,
              s.widened_rms, s.model_rms);
  EXPECT_GT(s.model_rms, 2.5);  // the model's sigmas are far too small
  EXPECT_GT(s.flagged, 12);     // every seed widens
  // The widened sigmas follow the estimates' spread as far as a variance estimated from 40 images can: the
  // z-scores of a sandwich over few blocks are t-like, worst for k2, which a few images at the edges carry (1.43
  // here; over 40 seeds 1.45 pooled, fx 1.21, cx 1.19, k1 1.32, k2 1.94, against 2.63, 1.74, 3.99, 5.76).
  EXPECT_GT(s.widened_rms, 0.6);
  EXPECT_LT(s.widened_rms, 1.8);
}

TEST(TimeCorrelation, WithLagsIndependentErrorsStillLeaveTheSigmasAsTheyAre) {
  const Spread s = RunSeeds(0.0, 12, 1, 4);
  std::printf("white, 4 lags: %d of %d sigmas flagged; z rms %.2f (model %.2f)\n", s.flagged, 12 * 8, s.widened_rms,
              s.model_rms);
  EXPECT_LE(s.flagged, 2);
  EXPECT_NEAR(s.widened_rms, s.model_rms, 0.1);
  EXPECT_GT(s.widened_rms, 0.6);
  EXPECT_LT(s.widened_rms, 1.5);
}

TEST(TimeCorrelation, AnErrorSharedByRunsOfImagesNeedsTheLags) {
  const Spread none = RunSeeds(0.02, 12, 5, 0);
  const Spread lag = RunSeeds(0.02, 12, 5, 4);
  std::printf("k1 error 0.02 per run of 5 images: z rms model %.2f, widened without lags %.2f (%d flagged), with 4 "
              "lags %.2f (%d flagged)\n",
              none.model_rms, none.widened_rms, none.flagged, lag.widened_rms, lag.flagged);
  EXPECT_GT(none.model_rms, 2.5);
  EXPECT_LT(lag.widened_rms, none.widened_rms);  // the lags see what one-image blocks cannot
  EXPECT_GT(lag.widened_rms, 0.6);
  EXPECT_LT(lag.widened_rms, 1.8);
}

}  // namespace
