// rigcal import images with AprilGrid and AprilTag-board targets, as a user runs it: boards rendered
// (aprilgrid_render.h) by a pinhole camera without distortion (K = aprilgrid_render::CameraMatrix()) from known
// poses, written as PNG into a folder with an image without the target, imported by the real command
// (--aprilgrid / --apriltags / --kalibr-target); every image with the board imported, every id found, every corner
// within 0.1 px of the camera's image of its target point, the dataset valid (rigcal validate), the image without
// the target skipped and logged; camera_only (configs/camera_only.yaml) on the AprilGrid import gives back K.
// Bad command lines exit 2 naming every missing or contradictory option and write nothing.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "aprilgrid_render.h"
#include "import_test_util.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/import/aprilgrid.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace fs = std::filesystem;
using rigcal::AprilGridOptions;
using rigcal_import_test::FreshDir;
using rigcal_import_test::ReadText;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::WriteText;

namespace {

struct View {
  double tilt, roll, distance;
  Eigen::Vector2d shift;  // m, the sheet's centre off the optical axis
};

// Renders every view as view<k>.png into `dir` with blank.png (no target) and returns the homography of each
// file name.
std::map<std::string, Eigen::Matrix3d> RenderFolder(const AprilGridOptions& o, const std::vector<View>& views,
                                                    const std::string& dir) {
  fs::create_directories(dir);
  const rigcal::aprilgrid_render::Sheet sheet(o);
  std::map<std::string, Eigen::Matrix3d> H;
  for (size_t k = 0; k < views.size(); ++k) {
    const View& v = views[k];
    const std::string name = "view" + std::to_string(k) + ".png";
    H[name] = rigcal::aprilgrid_render::Homography(o, v.tilt, v.roll, v.distance, v.shift);
    EXPECT_TRUE(cv::imwrite(dir + "/" + name, rigcal::aprilgrid_render::Render(sheet, H[name], 752, 480)));
  }
  EXPECT_TRUE(cv::imwrite(dir + "/blank.png", cv::Mat(480, 752, CV_8U, cv::Scalar(180))));
  return H;
}

struct Imported {
  size_t images = 0;
  int corners = 0;
  double max_err = 0;  // px, the worst corner against the camera's image of its target point
  std::map<std::string, double> file_err;  // the worst of each image
};

// px, the smallest code bit (a tag side / 8) of any tag seen through H.
double SmallestBit(const AprilGridOptions& o, const Eigen::Matrix3d& H) {
  const std::vector<rigcal::AprilGridPoint> pts = rigcal::AprilGridPoints(o);
  double bit = 1e9;
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d& a = pts[i].point;
    const Eigen::Vector3d& b = pts[i % 4 == 3 ? i - 3 : i + 1].point;
    const Eigen::Vector2d pa = (H * Eigen::Vector3d(a.x(), a.y(), 1)).hnormalized();
    const Eigen::Vector2d pb = (H * Eigen::Vector3d(b.x(), b.y(), 1)).hnormalized();
    bit = std::min(bit, (pa - pb).norm() / 8.0);
  }
  return bit;
}

void Print(const char* what, const AprilGridOptions& o, const std::map<std::string, Eigen::Matrix3d>& H,
           const Imported& r) {
  std::printf("%s, %zu views: %d corners, worst %.4f px\n", what, r.images, r.corners, r.max_err);
  for (const auto& [file, err] : r.file_err)
    std::printf("  %s: worst %.4f px (smallest code bit %.2f px)\n", file.c_str(), err, SmallestBit(o, H.at(file)));
}

// Checks the imported dataset in `out` against the views: import_log.yaml lists every file, the views used with
// every corner of the board, blank.png skipped with its reason; the target's points are AprilGridPoints;
// `rigcal validate` accepts it.
Imported CheckImport(const AprilGridOptions& o, const std::map<std::string, Eigen::Matrix3d>& H, const std::string& out) {
  const int n = 4 * o.tag_cols * o.tag_rows;
  std::map<int64_t, std::string> file_of;
  const rigcal::YamlMap log = rigcal::YamlMap::LoadFile(out + "/import_log.yaml");
  const std::vector<rigcal::YamlMap> entries = log.GetMapList("entries");
  EXPECT_EQ(entries.size(), H.size() + 1);
  for (const rigcal::YamlMap& e : entries) {
    const std::string file = e.GetString("file");
    if (file == "blank.png") {
      EXPECT_EQ(e.GetString("status"), "skipped");
      EXPECT_NE(e.GetString("reason", "").find("no AprilTag (tag36h11) found"), std::string::npos);
      continue;
    }
    EXPECT_EQ(e.GetString("status"), "used") << file << ": " << e.GetString("reason", "");
    EXPECT_EQ(e.GetInt("corners"), n) << file;
    file_of[e.GetInt64("stamp_ns")] = file;
  }
  const rigcal::Dataset d = rigcal::LoadDataset(out + "/problem.yaml");
  EXPECT_EQ(d.target.type, "points");
  EXPECT_EQ(d.camera.width, 752);
  EXPECT_EQ(d.camera.height, 480);
  const std::vector<rigcal::AprilGridPoint> pts = rigcal::AprilGridPoints(o);
  EXPECT_EQ(d.target.points.size(), pts.size());
  for (size_t i = 0; i < pts.size() && i < d.target.points.size(); ++i) {
    EXPECT_EQ(pts[i].id, static_cast<int>(i));
    EXPECT_LT((d.target.points[i] - pts[i].point).norm(), 1e-12) << "id " << i;
  }
  Imported r;
  r.images = d.images.size();
  for (const rigcal::ImageObs& im : d.images) {
    const Eigen::Matrix3d& Hk = H.at(file_of.at(im.stamp_ns));
    EXPECT_EQ(static_cast<int>(im.ids.size()), n) << file_of.at(im.stamp_ns);
    for (size_t j = 0; j < im.ids.size(); ++j) {
      const Eigen::Vector3d& X = pts.at(im.ids[j]).point;
      const double e = (im.uv[j] - (Hk * Eigen::Vector3d(X.x(), X.y(), 1.0)).hnormalized()).norm();
      EXPECT_LT(e, 0.1) << file_of.at(im.stamp_ns) << " id " << im.ids[j];
      r.max_err = std::max(r.max_err, e);
      r.file_err[file_of.at(im.stamp_ns)] = std::max(r.file_err[file_of.at(im.stamp_ns)], e);
      ++r.corners;
    }
  }
  std::string msg;
  EXPECT_EQ(RunRigcal("validate " + out + "/problem.yaml", &msg), 0) << msg;
  return r;
}

TEST(ImportImagesAprilGrid, EightPinholeViewsAllIdsWithinATenthOfAPixelAndCameraOnlyGivesBackK) {
  // EuRoC's AprilGrid (6 x 6 tags of 88 mm, spacing 0.3) about 1 m away, tilted 0.15-0.5 rad in eight directions:
  // every code bit >= 3.4 px (the detector's 0.1 px regime, rigcal/import/aprilgrid.h).
  const AprilGridOptions o;
  const std::vector<View> views = {
      {0.15, 0.05, 1.0, {0, 0}},      {0.45, 0.0, 1.0, {0.1, 0.05}},   {0.45, 1.6, 1.0, {-0.1, 0}},
      {0.45, 3.1, 1.1, {0, -0.05}},   {0.5, -1.6, 1.0, {0.05, 0.05}},  {0.35, 0.8, 1.05, {-0.05, 0}},
      {0.35, -2.4, 1.05, {0.08, 0}},  {0.3, 2.3, 1.2, {-0.1, -0.05}}};
  const std::string src = FreshDir("aprilgrid_src");
  const auto H = RenderFolder(o, views, src);
  const std::string out = FreshDir("aprilgrid_out");
  std::string msg;
  ASSERT_EQ(RunRigcal("import images " + src +
                          " --glob '*.png' --aprilgrid 6x6 --tag-size 0.088 --tag-spacing 0.3 --out " + out, &msg),
            0)
      << msg;
  EXPECT_NE(msg.find("skipped blank.png: no AprilTag (tag36h11) found"), std::string::npos) << msg;
  const Imported r = CheckImport(o, H, out);
  EXPECT_EQ(r.images, views.size());
  Print("AprilGrid 6x6", o, H, r);

  // camera_only with the shipped configuration: K back, distortion near 0.
  const std::string res = FreshDir("aprilgrid_solve");
  ASSERT_EQ(RunRigcal("solve " + out + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/camera_only.yaml --quiet --out " + res,
                      &msg),
            0)
      << msg;
  const rigcal::Result result = rigcal::ReadResult(res + "/result.yaml");
  const Eigen::Matrix3d K = rigcal::aprilgrid_render::CameraMatrix();
  const std::vector<std::pair<std::string, double>> truth = {
      {"fx", K(0, 0)}, {"fy", K(1, 1)}, {"cx", K(0, 2)}, {"cy", K(1, 2)}, {"k1", 0.0}, {"k2", 0.0}};
  for (const auto& [name, value] : truth) {
    const rigcal::Estimate* e = result.Find("camera." + name);
    ASSERT_NE(e, nullptr) << name;
    std::printf("camera.%s: %.5f (true %.1f, sigma %.2g, %s)\n", name.c_str(), e->value, value,
                e->sigma ? *e->sigma : 0.0, e->status.c_str());
    EXPECT_NEAR(e->value, value, name[0] == 'k' ? 0.01 : 0.5) << name;
  }
}

TEST(ImportImagesAprilGrid, PlainAprilTagBoardByOptionsAndByKalibrTargetYaml) {
  AprilGridOptions o;
  o.tag_cols = 5;
  o.tag_rows = 4;
  o.tag_size = 0.1;
  o.tag_spacing = 0.25;
  o.corner_squares = false;
  const std::vector<View> views = {{0.1, 0.0, 1.0, {0, 0}}, {0.45, 0.7, 1.0, {0.05, 0}}, {0.4, -2.0, 1.1, {-0.05, 0.03}}};
  const std::string src = FreshDir("apriltags_src");
  const auto H = RenderFolder(o, views, src);
  const std::string out = FreshDir("apriltags_out");
  std::string msg;
  ASSERT_EQ(RunRigcal("import images " + src + " --apriltags 5x4 --tag-size 0.1 --tag-spacing 0.25 --quiet --out " + out,
                      &msg),
            0)
      << msg;
  const Imported r = CheckImport(o, H, out);
  EXPECT_EQ(r.images, views.size());
  Print("AprilTag board 5x4", o, H, r);
  // The same board from Kalibr's target.yaml (an AprilGrid's) without the corner squares: the same detections.
  const std::string target = FreshDir("apriltags_target.yaml");
  WriteText(target, "target_type: 'aprilgrid'\ntagCols: 5\ntagRows: 4\ntagSize: 0.1\ntagSpacing: 0.25\n");
  const std::string out2 = FreshDir("apriltags_kalibr_out");
  ASSERT_EQ(RunRigcal("import images " + src + " --kalibr-target " + target + " --no-corner-squares --quiet --out " + out2,
                      &msg),
            0)
      << msg;
  EXPECT_EQ(ReadText(out2 + "/cam0_corners.csv"), ReadText(out + "/cam0_corners.csv"));
  EXPECT_EQ(ReadText(out2 + "/target_points.csv"), ReadText(out + "/target_points.csv"));
}

TEST(ImportImagesAprilGrid, MissingAndContradictoryOptionsAreNamedInOneMessageExitTwoNothingWritten) {
  const std::string src = FreshDir("aprilgrid_bad_src");
  fs::create_directories(src);
  const std::string target = src + "/target.yaml";
  WriteText(target, "target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n");
  const std::string out = FreshDir("aprilgrid_bad_out");
  // (arguments, what the message must name)
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"--aprilgrid 6x6 --out " + out, {"--tag-size METERS", "--tag-spacing RATIO"}},
      {"--apriltags 6x6 --tag-size 0.088", {"--out DIR", "--tag-spacing RATIO"}},
      {"--aprilgrid 6x6 --chessboard 9x6 --square 0.02 --tag-size 0.088 --out " + out,
       {"--tag-spacing RATIO", "--chessboard and --aprilgrid"}},
      {"--aprilgrid 6x6 --apriltags 6x6 --tag-size 0.088 --tag-spacing 0.3 --out " + out,
       {"--aprilgrid and --apriltags"}},
      {"--kalibr-target " + target + " --aprilgrid 5x6 --tag-size 0.09 --out " + out,
       {"--aprilgrid 5x6 and --kalibr-target " + target + " (tagCols 6, tagRows 6)",
        "--tag-size 0.09 and --kalibr-target " + target + " (tagSize 0.088)"}},
      {"--chessboard 9x6 --square 0.02 --tag-spacing 0.3 --no-corner-squares --out " + out,
       {"--tag-spacing without", "--no-corner-squares without"}},
  };
  for (const auto& [args, named] : cases) {
    std::string msg;
    EXPECT_EQ(RunRigcal("import images " + src + " " + args, &msg), 2) << args << ": " << msg;
    for (const std::string& n : named) EXPECT_NE(msg.find(n), std::string::npos) << n << " not named in: " << msg;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
  std::string help;
  EXPECT_EQ(RunRigcal("import --help", &help), 0);
  for (const char* opt : {"--aprilgrid COLSxROWS", "--apriltags COLSxROWS", "--tag-size METERS", "--tag-spacing RATIO",
                          "--no-corner-squares", "--kalibr-target FILE"})
    EXPECT_NE(help.find(opt), std::string::npos) << opt;
}

}  // namespace
