// rigcal import images as a user runs it on opencv-doc's examples/data (skipped when absent): an image without
// the target, one of another size or an unreadable one is skipped with its reason in import_log.yaml and the rest
// imported; camera_only (configs/camera_only.yaml) on the import agrees with cv::calibrateCamera on the same
// corners and the same lens model (and the same board warp); when no image shows the target the error says why.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <set>
#include <utility>

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "import_test_util.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::WriteText;

namespace {

const char* kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";

struct LogEntry {
  std::string file, status, reason;
  int corners = 0;
};

std::vector<LogEntry> ReadLog(const std::string& dir) {
  const rigcal::YamlMap log = rigcal::YamlMap::LoadFile(dir + "/import_log.yaml");
  std::vector<LogEntry> out;
  for (const rigcal::YamlMap& e : log.GetMapList("entries"))
    out.push_back({e.GetString("file"), e.GetString("status"), e.GetString("reason", ""), e.GetInt("corners")});
  return out;
}

// cv::calibrateCamera flags for the entries a rigcal result holds fixed (pinhole-radtan).
int FlagsOfFixed(const rigcal::Result& r) {
  auto fixed = [&](const char* n) {
    const rigcal::Estimate* e = r.Find(std::string("camera.") + n);
    return e != nullptr && e->status == "fixed";
  };
  int flags = 0;
  if (fixed("k1")) flags |= cv::CALIB_FIX_K1;
  if (fixed("k2")) flags |= cv::CALIB_FIX_K2;
  if (fixed("k3")) flags |= cv::CALIB_FIX_K3;
  if (fixed("p1") || fixed("p2")) {
    EXPECT_TRUE(fixed("p1") && fixed("p2")) << "OpenCV fixes p1 and p2 only together";
    flags |= cv::CALIB_ZERO_TANGENT_DIST;
  }
  return flags;
}

}  // namespace

TEST(ImportImages, LeftStarImportsTheThirteenViewsLogsLeftJpgAndCameraOnlyAgreesWithCalibrateCamera) {
  if (!fs::exists(std::string(kOpenCvData) + "/left.jpg")) GTEST_SKIP() << kOpenCvData << "/left.jpg absent (opencv-doc)";
  const std::string out = FreshDir("images_left_star");
  std::string msg;
  ASSERT_EQ(RunRigcal(std::string("import images ") + kOpenCvData +
                          " --glob 'left*.jpg' --chessboard 9x6 --square 0.025 --quiet --out " + out,
                      &msg),
            0)
      << msg;
  const std::vector<LogEntry> log = ReadLog(out);
  ASSERT_EQ(log.size(), 14u);  // left.jpg and left01..left14 without left10
  int used = 0;
  for (const auto& e : log) {
    if (e.file == "left.jpg") {
      EXPECT_EQ(e.status, "skipped");
      EXPECT_NE(e.reason.find("chessboard 9x6 not found"), std::string::npos) << e.reason;
      EXPECT_NE(e.reason.find("612x459 differs from the dataset's 640x480"), std::string::npos) << e.reason;
    } else {
      EXPECT_EQ(e.status, "used") << e.file << ": " << e.reason;
      EXPECT_EQ(e.corners, 54) << e.file;
      used += e.status == "used";
    }
  }
  EXPECT_EQ(used, 13);
  const rigcal::Dataset d = rigcal::LoadDataset(out + "/problem.yaml");
  ASSERT_EQ(d.images.size(), 13u);
  EXPECT_EQ(d.camera.width, 640);
  EXPECT_EQ(d.camera.height, 480);

  // camera_only with the shipped configuration, then cv::calibrateCamera on the same corners and model.
  const std::string res_dir = FreshDir("images_left_star_solve");
  ASSERT_EQ(RunRigcal("solve " + out + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/camera_only.yaml --quiet --out " + res_dir,
                      &msg),
            0)
      << msg;
  const rigcal::Result r = rigcal::ReadResult(res_dir + "/result.yaml");
  // The same corners: those rigcal kept (its outlier rounds list the rejected), and the model its lens selection
  // chose (FlagsOfFixed).
  const YAML::Node y = YAML::LoadFile(res_dir + "/result.yaml");
  std::set<std::pair<int64_t, int>> rejected;
  for (const auto& row : y["outliers"]["rejected"]) rejected.insert({row[0].as<int64_t>(), row[1].as<int>()});
  std::printf("lens selection: %s; %zu corner(s) rejected\n", y["lens_selection"]["chosen"].as<std::string>().c_str(),
              rejected.size());
  // The shipped target_warp: auto finds this board bent (by 0.06 / -0.16 mm; BIC in warp_selection). OpenCV takes
  // its object points as given: they are bent here by rigcal's warp (mrcal's paraboloid over the board's extent,
  // written out), which is the same model with the warp held at rigcal's value, so the intrinsics' optimum is the
  // same. Non-planar points need a start: rigcal's intrinsics moved by a few pixels, the distortion at 0.
  std::printf("target: %s\n", y["warp_selection"]["chosen"].as<std::string>().c_str());
  const rigcal::Estimate* wx = r.Find("target.warp_x");
  const rigcal::Estimate* wy = r.Find("target.warp_y");
  double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
  for (const Eigen::Vector3d& X : d.target.points)
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], X[a]);
      hi[a] = std::max(hi[a], X[a]);
    }
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> pix;
  for (const auto& im : d.images) {
    obj.emplace_back();
    pix.emplace_back();
    for (size_t j = 0; j < im.ids.size(); ++j) {
      if (rejected.count({im.stamp_ns, im.ids[j]})) continue;
      const Eigen::Vector3d& X = d.target.points[im.ids[j]];
      double z = X.z();
      if (wx) {
        const double xr = (2 * X.x() - lo[0] - hi[0]) / (hi[0] - lo[0]), yr = (2 * X.y() - lo[1] - hi[1]) / (hi[1] - lo[1]);
        z += wx->value * (1 - xr * xr) + wy->value * (1 - yr * yr);
      }
      obj.back().emplace_back(X.x(), X.y(), z);
      pix.back().emplace_back(im.uv[j].x(), im.uv[j].y());
    }
  }
  cv::Mat K, dist;
  int flags = FlagsOfFixed(r);
  if (wx) {
    K = (cv::Mat_<double>(3, 3) << r.Find("camera.fx")->value + 4, 0, r.Find("camera.cx")->value - 3, 0,
         r.Find("camera.fy")->value - 4, r.Find("camera.cy")->value + 3, 0, 0, 1);
    dist = cv::Mat::zeros(5, 1, CV_64F);
    flags |= cv::CALIB_USE_INTRINSIC_GUESS;
  }
  std::vector<cv::Mat> rv, tv;
  cv::calibrateCamera(obj, pix, cv::Size(d.camera.width, d.camera.height), K, dist, rv, tv, flags,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 500, DBL_EPSILON));
  const char* names[4] = {"fx", "fy", "cx", "cy"};
  const double cvv[4] = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2)};
  for (int k = 0; k < 4; ++k) {
    const rigcal::Estimate* e = r.Find(std::string("camera.") + names[k]);
    ASSERT_NE(e, nullptr) << names[k];
    std::printf("%s: rigcal %.6f, calibrateCamera %.6f, difference %+.2e px\n", names[k], e->value, cvv[k],
                e->value - cvv[k]);
    EXPECT_NEAR(e->value, cvv[k], 0.05) << names[k];
  }
}

TEST(ImportImages, ImagesOfAnotherSizeAndUnreadableOnesAreSkippedWithTheirReason) {
  if (!fs::exists(std::string(kOpenCvData) + "/left01.jpg")) GTEST_SKIP() << kOpenCvData << " absent (opencv-doc)";
  const std::string src = FreshDir("images_mixed_src");
  fs::create_directories(src);
  for (const char* f : {"left01.jpg", "left02.jpg", "left03.jpg"})
    fs::copy_file(std::string(kOpenCvData) + "/" + f, src + "/" + f);
  // left01 scaled to 800x600 (the board still in it) and a file that is no image.
  cv::Mat big;
  cv::resize(cv::imread(std::string(kOpenCvData) + "/left01.jpg"), big, cv::Size(800, 600));
  cv::imwrite(src + "/left04.jpg", big);
  WriteText(src + "/left05.jpg", "not a jpeg");
  const std::string out = FreshDir("images_mixed");
  std::string msg;
  ASSERT_EQ(RunRigcal("import images " + src + " --chessboard 9x6 --square 0.025 --quiet --out " + out, &msg), 0)
      << msg;
  for (const auto& e : ReadLog(out)) {
    if (e.file == "left04.jpg") {
      EXPECT_EQ(e.status, "skipped");
      EXPECT_NE(e.reason.find("image size 800x600 differs from the dataset's 640x480"), std::string::npos) << e.reason;
    } else if (e.file == "left05.jpg") {
      EXPECT_EQ(e.status, "skipped");
      EXPECT_NE(e.reason.find("unreadable"), std::string::npos) << e.reason;
    } else {
      EXPECT_EQ(e.status, "used") << e.file;
    }
  }
  EXPECT_EQ(rigcal::LoadDataset(out + "/problem.yaml").images.size(), 3u);
}

TEST(ImportImages, NoImageWithTheTargetIsExitTwoWithTheTruthAndNothingWritten) {
  if (!fs::exists(std::string(kOpenCvData) + "/left.jpg")) GTEST_SKIP() << kOpenCvData << " absent (opencv-doc)";
  const std::string src = FreshDir("images_none_src");
  fs::create_directories(src);
  fs::copy_file(std::string(kOpenCvData) + "/left.jpg", src + "/a.jpg");
  WriteText(src + "/b.jpg", "not a jpeg");
  const std::string out = FreshDir("images_none");
  std::string msg;
  EXPECT_EQ(RunRigcal("import images " + src + " --chessboard 9x6 --square 0.025 --quiet --out " + out, &msg), 2);
  EXPECT_NE(msg.find("the 9x6 chessboard (--chessboard COLSxROWS counts inner corners) was found in none of the 2 "
                     "images: 1 readable without the target (first: a.jpg: chessboard 9x6 not found"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("1 unreadable (first: b.jpg: unreadable image"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out));
}

TEST(ImportImages, EveryMissingRequiredOptionIsNamedInOneMessage) {
  std::string msg;
  EXPECT_EQ(RunRigcal(std::string("import images ") + testing::TempDir(), &msg), 2);
  for (const char* opt : {"--out DIR", "--chessboard COLSxROWS", "--square METERS"})
    EXPECT_NE(msg.find(opt), std::string::npos) << opt << " not named in: " << msg;
  EXPECT_EQ(RunRigcal(std::string("import images ") + testing::TempDir() + " --charuco 5x7 --out /tmp/x", &msg), 2);
  for (const char* opt : {"--square METERS", "--marker METERS"})
    EXPECT_NE(msg.find(opt), std::string::npos) << opt << " not named in: " << msg;
  EXPECT_EQ(RunRigcal(std::string("import vnl ") + testing::TempDir(), &msg), 2);
  for (const char* opt : {"--out DIR", "--board COLSxROWS", "--spacing METERS"})
    EXPECT_NE(msg.find(opt), std::string::npos) << opt << " not named in: " << msg;
  // The help says what --size is for, vnl included.
  EXPECT_EQ(RunRigcal("import --help", &msg), 0);
  EXPECT_NE(msg.find("bouguet, vnl: image size"), std::string::npos) << msg;
}
