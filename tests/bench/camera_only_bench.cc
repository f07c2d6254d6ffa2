// camera_only against cv::calibrateCamera on the same corners and the same model, timed in one run (issue 14's
// "camera-only at OpenCV's pace"): a dataset folder's corners (rigcal import bouguet / images ...), the model of
// configs/camera_only_bouguet.yaml (k3 held, every corner used: OpenCV's default model and estimator) and, beside
// it, the shipped configs/camera_only.yaml (lens selection, warp and target-point selections, outlier rounds; solved as
// `rigcal solve` solves it, SolveStaticCameras). Prints the median of N runs of
// each and the ratio rigcal / OpenCV; asserts nothing (scripts/bench --camera-only DATASET...).
//   bench_camera_only PROBLEM_YAML [RUNS]
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/camera_rig.h"
#include "rigcal/solver/static_problems.h"

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double Seconds(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_camera_only PROBLEM_YAML [RUNS]\n");
    return 2;
  }
  const int runs = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
  try {
    const rigcal::Dataset d = rigcal::LoadDataset(argv[1]);
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> pix;
    long corners = 0;
    for (const auto& im : d.images) {
      if (im.ids.size() < 4) continue;
      obj.emplace_back();
      pix.emplace_back();
      for (size_t j = 0; j < im.ids.size(); ++j) {
        const Eigen::Vector3d& X = d.target.points[im.ids[j]];
        obj.back().emplace_back(X.x(), X.y(), X.z());
        pix.back().emplace_back(im.uv[j].x(), im.uv[j].y());
      }
      corners += static_cast<long>(im.ids.size());
    }
    const std::string src = RIGCAL_SOURCE_DIR;
    rigcal::StaticConfig same = rigcal::LoadStaticConfig(src + "/configs/camera_only_bouguet.yaml");
    rigcal::StaticConfig shipped = rigcal::LoadStaticConfig(src + "/configs/camera_only.yaml");
    same.quiet = shipped.quiet = true;
    same.projection_uncertainty.reset();  // OpenCV computes none; the shipped run keeps it
    std::vector<double> t_cv, t_same, t_shipped;
    double fx_cv = 0, fx_rc = 0;
    for (int k = 0; k < runs; ++k) {
      t_cv.push_back(Seconds([&] {
        cv::Mat K, D;
        std::vector<cv::Mat> rv, tv;
        cv::calibrateCamera(obj, pix, cv::Size(d.camera.width, d.camera.height), K, D, rv, tv, cv::CALIB_FIX_K3);
        fx_cv = K.at<double>(0, 0);
      }));
      t_same.push_back(Seconds([&] { fx_rc = rigcal::SolveStatic(d, same).Find("camera.fx")->value; }));
      t_shipped.push_back(Seconds([&] { rigcal::SolveStaticCameras(d, shipped); }));
    }
    const double mc = Median(t_cv), ms = Median(t_same), mh = Median(t_shipped);
    std::printf("camera_only bench: %s, %zu images, %ld corners, median of %d runs (s)\n", argv[1], obj.size(),
                corners, runs);
    std::printf("  cv::calibrateCamera (k3 fixed, OpenCV's defaults)          %8.4f s  fx %.6f\n", mc, fx_cv);
    std::printf("  rigcal camera_only_bouguet.yaml (same model, no grid)      %8.4f s  fx %.6f  ratio %.2f\n", ms,
                fx_rc, ms / mc);
    std::printf("  rigcal camera_only.yaml (lens selection, outliers, grid)   %8.4f s            ratio %.2f\n", mh,
                mh / mc);
  } catch (const rigcal::InputError& e) {
    std::fprintf(stderr, "bench_camera_only: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_camera_only: failed: %s\n", e.what());
    return 1;
  }
  return 0;
}
