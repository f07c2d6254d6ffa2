// WriteDataset -> LoadDataset gives back the same dataset, to the bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <filesystem>

#include "rigcal/core/error.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "test_dataset.h"

namespace rigcal {
namespace {

using testing_io::MakeSmallDataset;
using testing_io::MakeTempDir;

// Bitwise equality of doubles (also tells 0.0 from -0.0).
bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
bool Same(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Same(a.x(), b.x()) && Same(a.y(), b.y()) && Same(a.z(), b.z());
}

class DatasetRoundTrip : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir();
    ASSERT_FALSE(dir_.empty());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string dir_;
};

TEST_F(DatasetRoundTrip, LoadGivesBackEveryValueBitForBit) {
  Dataset d = MakeSmallDataset();
  d.ground_truth_file = "ground_truth.yaml";
  testing_io::WriteText(dir_ + "/ground_truth.yaml", TruthToYaml({{"camera.fx", 600.0, "px"}}));
  WriteDataset(d, dir_);
  const Dataset l = LoadDataset(dir_ + "/problem.yaml");

  EXPECT_EQ(l.name, d.name);
  EXPECT_EQ(l.dir, dir_);
  EXPECT_EQ(l.problem_file, dir_ + "/problem.yaml");
  EXPECT_EQ(l.imu_file, "imu0.csv");
  EXPECT_EQ(l.robot_file, "robot_poses.csv");
  EXPECT_EQ(l.ground_truth_file, "ground_truth.yaml");
  EXPECT_EQ(l.target.type, d.target.type);
  EXPECT_EQ(l.target.rows, d.target.rows);
  EXPECT_EQ(l.target.cols, d.target.cols);
  EXPECT_TRUE(Same(l.target.square, d.target.square));
  ASSERT_EQ(l.target.points.size(), d.target.points.size());
  for (size_t i = 0; i < l.target.points.size(); ++i) EXPECT_TRUE(Same(l.target.points[i], d.target.points[i]));
  EXPECT_EQ(l.camera.model, d.camera.model);
  EXPECT_EQ(l.camera.width, d.camera.width);
  EXPECT_EQ(l.camera.height, d.camera.height);

  ASSERT_EQ(l.images.size(), d.images.size());
  for (size_t i = 0; i < d.images.size(); ++i) {
    EXPECT_EQ(l.images[i].stamp_ns, d.images[i].stamp_ns);
    ASSERT_EQ(l.images[i].ids, d.images[i].ids);
    for (size_t j = 0; j < d.images[i].uv.size(); ++j) {
      EXPECT_TRUE(Same(l.images[i].uv[j].x(), d.images[i].uv[j].x()));
      EXPECT_TRUE(Same(l.images[i].uv[j].y(), d.images[i].uv[j].y()));
    }
  }
  ASSERT_EQ(l.imu.size(), d.imu.size());
  for (size_t i = 0; i < d.imu.size(); ++i) {
    EXPECT_EQ(l.imu[i].stamp_ns, d.imu[i].stamp_ns);
    EXPECT_TRUE(Same(l.imu[i].gyro, d.imu[i].gyro)) << i;
    EXPECT_TRUE(Same(l.imu[i].accel, d.imu[i].accel)) << i;
  }
  ASSERT_EQ(l.robot.size(), d.robot.size());
  for (size_t i = 0; i < d.robot.size(); ++i) {
    EXPECT_EQ(l.robot[i].stamp_ns, d.robot[i].stamp_ns);
    EXPECT_TRUE(Same(l.robot[i].T_base_tool.p, d.robot[i].T_base_tool.p)) << i;
    for (int k = 0; k < 4; ++k)
      EXPECT_TRUE(Same(l.robot[i].T_base_tool.q.coeffs()[k], d.robot[i].T_base_tool.q.coeffs()[k])) << i;
  }
  EXPECT_EQ(l.robot_discrete, d.robot_discrete);
  EXPECT_TRUE(Same(l.gravity_magnitude, d.gravity_magnitude));
  EXPECT_TRUE(Same(l.noise.corner_px, d.noise.corner_px));
  EXPECT_TRUE(Same(l.noise.gyro_noise_density, d.noise.gyro_noise_density));
  EXPECT_TRUE(Same(l.noise.accel_noise_density, d.noise.accel_noise_density));
  EXPECT_TRUE(Same(l.noise.gyro_bias_random_walk, d.noise.gyro_bias_random_walk));
  EXPECT_TRUE(Same(l.noise.accel_bias_random_walk, d.noise.accel_bias_random_walk));
  EXPECT_TRUE(Same(l.noise.robot_position_m, d.noise.robot_position_m));
  EXPECT_TRUE(Same(l.noise.robot_rotation_rad, d.noise.robot_rotation_rad));
  EXPECT_TRUE(Same(l.marks_sigma, d.marks_sigma));
  ASSERT_EQ(l.marks.size(), d.marks.size());
  for (size_t i = 0; i < d.marks.size(); ++i) {
    EXPECT_EQ(l.marks[i].name, d.marks[i].name);
    EXPECT_TRUE(Same(l.marks[i].point_in_target, d.marks[i].point_in_target));
    EXPECT_TRUE(Same(l.marks[i].measured_in_base, d.marks[i].measured_in_base));
  }
  ASSERT_EQ(l.protocol.size(), d.protocol.size());
  for (size_t i = 0; i < d.protocol.size(); ++i) {
    EXPECT_EQ(l.protocol[i].kind, d.protocol[i].kind);
    EXPECT_EQ(l.protocol[i].axis, d.protocol[i].axis);
    EXPECT_TRUE(Same(l.protocol[i].start, d.protocol[i].start));
    EXPECT_TRUE(Same(l.protocol[i].duration, d.protocol[i].duration));
    EXPECT_TRUE(Same(l.protocol[i].frequency, d.protocol[i].frequency));
    EXPECT_TRUE(Same(l.protocol[i].amplitude, d.protocol[i].amplitude));
  }
}

TEST_F(DatasetRoundTrip, WriterSortsImagesByStampAndWritesOneLinePerCorner) {
  Dataset d = MakeSmallDataset();
  std::swap(d.images[0], d.images[3]);
  size_t corners = 0;
  for (const auto& im : d.images) corners += im.ids.size();
  WriteDataset(d, dir_);
  const std::string csv = testing_io::ReadText(dir_ + "/cam0_corners.csv");
  EXPECT_EQ(static_cast<size_t>(std::count(csv.begin(), csv.end(), '\n')), corners + 1);
  const Dataset l = LoadDataset(dir_ + "/problem.yaml");
  ASSERT_EQ(l.images.size(), d.images.size());
  for (size_t i = 1; i < l.images.size(); ++i) EXPECT_LT(l.images[i - 1].stamp_ns, l.images[i].stamp_ns);
}

TEST_F(DatasetRoundTrip, PointsTargetAndOptionalSectionsRoundTrip) {
  Dataset d = MakeSmallDataset();
  d.target.type = "points";
  d.target.points_file = "target_points.csv";
  d.target.points = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0.001}};
  for (auto& im : d.images) {
    im.ids = {0, 2};
    im.uv = {{10.5, 20.25}, {639.0, 479.0}};  // the last pixel centre is inside
  }
  d.imu.clear();
  d.marks.clear();
  d.protocol.clear();
  d.robot_discrete = true;
  WriteDataset(d, dir_);
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/imu0.csv"));
  const Dataset l = LoadDataset(dir_ + "/problem.yaml");
  EXPECT_EQ(l.target.type, "points");
  ASSERT_EQ(l.target.points.size(), 3u);
  EXPECT_TRUE(Same(l.target.points[2], d.target.points[2]));
  EXPECT_TRUE(l.imu.empty());
  EXPECT_TRUE(l.marks.empty());
  EXPECT_TRUE(l.protocol.empty());
  EXPECT_TRUE(l.robot_discrete);
  EXPECT_EQ(l.images.size(), d.images.size());
}

TEST(MakeCheckerboardPoints, IdIsRowTimesColsPlusColAtColAndRowTimesSquare) {
  TargetSpec t;
  t.rows = 3;
  t.cols = 4;
  t.square = 0.25;
  MakeCheckerboardPoints(&t);
  ASSERT_EQ(t.points.size(), 12u);
  EXPECT_EQ(t.points[2 * 4 + 3], Eigen::Vector3d(0.75, 0.5, 0.0));
  EXPECT_EQ(t.points[1], Eigen::Vector3d(0.25, 0.0, 0.0));
}

TEST_F(DatasetRoundTrip, QuaternionWithinToleranceIsNormalised) {
  Dataset d = MakeSmallDataset();
  WriteDataset(d, dir_);
  // Scale the first pose's quaternion by (1 + 5e-7): accepted and normalised.
  const std::string path = dir_ + "/robot_poses.csv";
  std::string csv = testing_io::ReadText(path);
  const size_t l2 = csv.find('\n') + 1, l3 = csv.find('\n', l2);
  std::vector<std::string> f;
  std::stringstream ss(csv.substr(l2, l3 - l2));
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  std::string line = f[0];
  for (int i = 1; i < 8; ++i) {
    char buf[40];
    std::snprintf(buf, sizeof(buf), "%.17g", std::stod(f[i]) * (i >= 4 ? 1.0 + 5e-7 : 1.0));
    line += std::string(",") + buf;
  }
  csv.replace(l2, l3 - l2, line);
  testing_io::WriteText(path, csv);
  const Dataset l = LoadDataset(dir_ + "/problem.yaml");
  EXPECT_NEAR(l.robot[0].T_base_tool.q.norm(), 1.0, 1e-15);
  EXPECT_NEAR(l.robot[0].T_base_tool.q.angularDistance(d.robot[0].T_base_tool.q), 0.0, 1e-12);
}

// 300k corner lines (a long recording) load completely and exactly. Their speed is measured by scripts/bench, not
// asserted here: a wall-clock bound fails on a busy machine and passes a slow reader on a fast one.
TEST_F(DatasetRoundTrip, ThreeHundredThousandCornerLinesLoadExactly) {
  Dataset d = MakeSmallDataset();
  d.target.rows = 10;
  d.target.cols = 10;
  MakeCheckerboardPoints(&d.target);
  d.images.clear();
  for (int i = 0; i < 3000; ++i) {
    ImageObs im;
    im.stamp_ns = i * 33'333'333LL;
    for (int id = 0; id < 100; ++id) {
      im.ids.push_back(id);
      im.uv.emplace_back(1.0 + 6.0 * id + 1e-3 * i / 3.0, 2.0 + 4.0 * id + 1.0 / 3.0);
    }
    d.images.push_back(im);
  }
  WriteDataset(d, dir_);
  const Dataset l = LoadDataset(dir_ + "/problem.yaml");
  ASSERT_EQ(l.images.size(), 3000u);
  long mismatches = 0, corners = 0;
  for (size_t i = 0; i < d.images.size(); ++i) {
    mismatches += l.images[i].stamp_ns != d.images[i].stamp_ns || l.images[i].ids != d.images[i].ids;
    ASSERT_EQ(l.images[i].uv.size(), d.images[i].uv.size()) << i;
    for (size_t k = 0; k < d.images[i].uv.size(); ++k, ++corners) mismatches += l.images[i].uv[k] != d.images[i].uv[k];
  }
  EXPECT_EQ(corners, 300000);
  EXPECT_EQ(mismatches, 0) << "values or ids changed in the round trip";
}

}  // namespace
}  // namespace rigcal
