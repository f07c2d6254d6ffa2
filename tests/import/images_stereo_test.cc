// rigcal import images with one folder per camera (--camera A,B) on opencv-doc's stereo pair (examples/data
// left01..14.jpg, right01..14.jpg; skipped when absent), as a user runs it: the two folders paired by file name, then
// camera_only with both cameras (configs/camera_only.yaml as shipped) against cv::stereoCalibrate on the same corners.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/calib3d.hpp>
#include <string>
#include <vector>

#include "../static/static_test_util.h"
#include "import_test_util.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::RunRigcal;

namespace {

const char* kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";

// SRC/left/NN.jpg and SRC/right/NN.jpg linked to opencv-doc's leftNN.jpg and rightNN.jpg (the pairs of one instant
// share a file name); right/15.jpg, right's alone, has no left image.
std::string StereoFolders() {
  const std::string src = FreshDir("images_stereo_src");
  fs::create_directories(src + "/left");
  fs::create_directories(src + "/right");
  for (int n = 1; n <= 14; ++n) {
    char nn[8];
    std::snprintf(nn, sizeof nn, "%02d", n);
    const std::string l = std::string(kOpenCvData) + "/left" + nn + ".jpg", r = std::string(kOpenCvData) + "/right" + nn + ".jpg";
    if (fs::exists(l)) fs::create_symlink(l, src + "/left/" + nn + ".jpg");
    if (fs::exists(r)) fs::create_symlink(r, src + "/right/" + nn + ".jpg");
  }
  fs::create_symlink(std::string(kOpenCvData) + "/right14.jpg", src + "/right/15.jpg");
  return src;
}

}  // namespace

TEST(ImportImagesStereo, TwoFoldersPairedByNameAndCameraOnlyAgreesWithStereoCalibrate) {
  if (!fs::exists(std::string(kOpenCvData) + "/right01.jpg")) GTEST_SKIP() << kOpenCvData << " absent (opencv-doc)";
  const std::string src = StereoFolders(), data = FreshDir("images_stereo_data"), out = FreshDir("images_stereo_out");
  std::string msg;
  ASSERT_EQ(RunRigcal("import images " + src + " --camera left,right --chessboard 9x6 --square 0.025 --quiet --out " +
                          data,
                      &msg),
            0)
      << msg;
  const rigcal::Dataset d = rigcal::LoadDataset(data + "/problem.yaml");
  ASSERT_EQ(d.camera_count(), 2);
  EXPECT_EQ(d.more_cameras[0].spec.detections_file, "cam1_corners.csv");
  EXPECT_EQ(d.images.size(), 13u);                  // left01..14 without left10
  EXPECT_EQ(d.images_of(1).size(), 14u);            // and right's 15.jpg
  std::map<int64_t, const rigcal::ImageObs*> at1;
  for (const auto& im : d.images_of(1)) at1[im.stamp_ns] = &im;
  for (const auto& im : d.images) EXPECT_TRUE(at1.count(im.stamp_ns)) << im.stamp_ns << ": no right image";
  EXPECT_EQ(d.images_of(1).back().stamp_ns, 13 * 1000000000LL);  // the 14th name of the union: 15.jpg
  const rigcal::YamlMap log = rigcal::YamlMap::LoadFile(data + "/import_log.yaml");
  int right_entries = 0;
  for (const rigcal::YamlMap& e : log.GetMapList("entries"))
    if (e.GetString("file").rfind("right/", 0) == 0) ++right_entries;
  EXPECT_EQ(right_entries, 14);

  ASSERT_EQ(RunRigcal("solve " + data + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/camera_only.yaml --out " + out,
                      &msg),
            0)
      << msg;
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  // cv::stereoCalibrate on the same corners of the 13 shared instants, from cv::calibrateCamera of each camera, with
  // the entries rigcal held (its lens selection) held too.
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> ip[2];
  for (const auto& im0 : d.images) {
    const rigcal::ImageObs& im1 = *at1.at(im0.stamp_ns);
    std::map<int, Eigen::Vector2d> uv1;
    for (size_t j = 0; j < im1.ids.size(); ++j) uv1[im1.ids[j]] = im1.uv[j];
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p0, p1;
    for (size_t j = 0; j < im0.ids.size(); ++j) {
      if (!uv1.count(im0.ids[j])) continue;
      const Eigen::Vector3d& X = d.target.points[im0.ids[j]];
      o.emplace_back(X.x(), X.y(), X.z());
      p0.emplace_back(im0.uv[j].x(), im0.uv[j].y());
      p1.emplace_back(uv1[im0.ids[j]].x(), uv1[im0.ids[j]].y());
    }
    obj.push_back(o);
    ip[0].push_back(p0);
    ip[1].push_back(p1);
  }
  int flags = 0;
  for (int c = 0; c < 2; ++c) {
    const rigcal::Estimate* k3 = r.Find(rigcal::CameraPrefix(c) + "camera.k3");
    if (k3 && k3->status == "fixed") flags |= cv::CALIB_FIX_K3;
  }
  const cv::Size size(d.camera.width, d.camera.height);
  cv::Mat K[2], D[2];
  for (int c = 0; c < 2; ++c) {
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(obj, ip[c], size, K[c], D[c], rv, tv, flags);
  }
  cv::Mat R, T, E, F;
  const double rms = cv::stereoCalibrate(obj, ip[0], ip[1], K[0], D[0], K[1], D[1], size, R, T, E, F,
                                         cv::CALIB_USE_INTRINSIC_GUESS | flags);
  const rigcal::Pose T10 = rigcal_test::PoseOf(r, "T_cam0_cam1").Inverse();  // OpenCV's R, T: p_cam1 = R p_cam0 + T
  Eigen::Matrix3d Rcv;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Rcv(i, j) = R.at<double>(i, j);
  const Eigen::Vector3d Tcv(T.at<double>(0), T.at<double>(1), T.at<double>(2));
  const double dt = (T10.p - Tcv).norm();
  const double dr = Eigen::AngleAxisd(Eigen::Matrix3d(T10.R() * Rcv.transpose())).angle() * 180 / M_PI;
  double st = 0, sr = 0;  // rigcal's sigmas of T_cam0_cam1, combined per part
  for (const char* a : {"tx", "ty", "tz"}) st += std::pow(rigcal_test::Sigma(r, std::string("T_cam0_cam1.") + a), 2);
  for (const char* a : {"rx", "ry", "rz"}) sr += std::pow(rigcal_test::Sigma(r, std::string("T_cam0_cam1.") + a), 2);
  st = std::sqrt(st);
  sr = std::sqrt(sr) * 180 / M_PI;
  std::printf("opencv-doc stereo pair: baseline rigcal %.2f mm, OpenCV %.2f mm (stereoCalibrate RMS %.3f px); "
              "difference %.3f mm / %.4f deg; rigcal's sigma %.3f mm / %.4f deg\n",
              T10.p.norm() * 1e3, Tcv.norm() * 1e3, rms, dt * 1e3, dr, st * 1e3, sr);
  EXPECT_LT(dt, 3 * st);
  EXPECT_LT(dr, 3 * sr);
  EXPECT_NEAR(rigcal_test::Value(r, "camera.fx"), K[0].at<double>(0, 0), 3 * rigcal_test::Sigma(r, "camera.fx"));
  EXPECT_NEAR(rigcal_test::Value(r, "cam1.camera.fx"), K[1].at<double>(0, 0),
              3 * rigcal_test::Sigma(r, "cam1.camera.fx"));
}
