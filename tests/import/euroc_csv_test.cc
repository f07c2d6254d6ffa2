// euroc: a simulated dataset written as EuRoC/ASL CSV (rigcal export-dataset --format euroc) and imported back
// (rigcal import euroc) is the same dataset and gives the same joint solve.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "import_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::ReadText;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::WriteText;

namespace {

// |a - b| <= 1e-12 * max(|a|, |b|) (values written %.17g come back exact; the bound is the acceptance's).
void ExpectClose(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-12 * std::max(std::abs(a), std::abs(b))) << what << ": " << a << " vs " << b;
}

void ExpectSameDataset(const rigcal::Dataset& a, const rigcal::Dataset& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.target.type, b.target.type);
  EXPECT_EQ(a.target.cols, b.target.cols);
  EXPECT_EQ(a.target.rows, b.target.rows);
  ExpectClose(a.target.square, b.target.square, "square");
  EXPECT_EQ(a.camera.model, b.camera.model);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  ASSERT_EQ(a.images.size(), b.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) {
    ASSERT_EQ(a.images[i].stamp_ns, b.images[i].stamp_ns) << "image " << i;
    ASSERT_EQ(a.images[i].ids, b.images[i].ids) << "image " << i;
    for (size_t j = 0; j < a.images[i].uv.size(); ++j)
      for (int k = 0; k < 2; ++k) ExpectClose(a.images[i].uv[j][k], b.images[i].uv[j][k], "corner");
  }
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (size_t i = 0; i < a.imu.size(); ++i) {
    ASSERT_EQ(a.imu[i].stamp_ns, b.imu[i].stamp_ns) << "imu " << i;
    for (int k = 0; k < 3; ++k) ExpectClose(a.imu[i].gyro[k], b.imu[i].gyro[k], "gyro");
    for (int k = 0; k < 3; ++k) ExpectClose(a.imu[i].accel[k], b.imu[i].accel[k], "accel");
  }
  ASSERT_EQ(a.robot.size(), b.robot.size());
  for (size_t i = 0; i < a.robot.size(); ++i) {
    ASSERT_EQ(a.robot[i].stamp_ns, b.robot[i].stamp_ns) << "robot " << i;
    for (int k = 0; k < 3; ++k) ExpectClose(a.robot[i].T_base_tool.p[k], b.robot[i].T_base_tool.p[k], "position");
    for (int k = 0; k < 4; ++k)
      ExpectClose(a.robot[i].T_base_tool.q.coeffs()[k], b.robot[i].T_base_tool.q.coeffs()[k], "quaternion");
  }
  EXPECT_EQ(a.robot_discrete, b.robot_discrete);
  EXPECT_EQ(a.gravity_magnitude, b.gravity_magnitude);
  EXPECT_EQ(a.noise.corner_px, b.noise.corner_px);
  EXPECT_EQ(a.noise.gyro_noise_density, b.noise.gyro_noise_density);
  EXPECT_EQ(a.noise.accel_noise_density, b.noise.accel_noise_density);
  EXPECT_EQ(a.noise.gyro_bias_random_walk, b.noise.gyro_bias_random_walk);
  EXPECT_EQ(a.noise.accel_bias_random_walk, b.noise.accel_bias_random_walk);
  EXPECT_EQ(a.noise.robot_position_m, b.noise.robot_position_m);
  EXPECT_EQ(a.noise.robot_rotation_rad, b.noise.robot_rotation_rad);
  ASSERT_EQ(a.marks.size(), b.marks.size());
  for (size_t i = 0; i < a.marks.size(); ++i) {
    EXPECT_EQ(a.marks[i].name, b.marks[i].name);
    EXPECT_EQ(a.marks[i].point_in_target, b.marks[i].point_in_target);
    EXPECT_EQ(a.marks[i].measured_in_base, b.marks[i].measured_in_base);
  }
  ASSERT_EQ(a.protocol.size(), b.protocol.size());
  for (size_t i = 0; i < a.protocol.size(); ++i) {
    EXPECT_EQ(a.protocol[i].kind, b.protocol[i].kind);
    EXPECT_EQ(a.protocol[i].axis, b.protocol[i].axis);
    EXPECT_EQ(a.protocol[i].start, b.protocol[i].start);
    EXPECT_EQ(a.protocol[i].duration, b.protocol[i].duration);
  }
  EXPECT_EQ(a.ground_truth_file.empty(), b.ground_truth_file.empty());
}

TEST(EurocCsv, SimulatedDatasetWrittenAndImportedBackIsTheSameAndSolvesTheSame) {
  const std::string root = FreshDir("euroc_csv");
  fs::create_directories(root);
  const std::string sim = root + "/sim", eu = root + "/eu", back = root + "/back";
  std::string msg;
  ASSERT_EQ(RunRigcal("simulate " RIGCAL_SOURCE_DIR "/configs/sim/seed_protocol_tiny.yaml --quiet --out " + sim, &msg), 0)
      << msg;
  ASSERT_EQ(RunRigcal("export-dataset " + sim + "/problem.yaml --format euroc --out " + eu, &msg), 0) << msg;
  // The EuRoC/ASL headers.
  const std::string imu = ReadText(eu + "/mav0/imu0/data.csv");
  EXPECT_EQ(imu.substr(0, imu.find('\n')),
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],"
            "a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]");
  EXPECT_EQ(ReadText(eu + "/mav0/cam0/data.csv").substr(0, 25), "#timestamp [ns],filename\n");
  ASSERT_EQ(RunRigcal("import euroc " + eu + " --quiet --out " + back, &msg), 0) << msg;
  const rigcal::Dataset a = rigcal::LoadDataset(sim + "/problem.yaml");
  const rigcal::Dataset b = rigcal::LoadDataset(back + "/problem.yaml");
  ASSERT_TRUE(a.has_camera() && a.has_imu() && a.has_robot());
  ExpectSameDataset(a, b);
  EXPECT_EQ(ReadText(sim + "/ground_truth.yaml"), ReadText(back + "/ground_truth.yaml"));
  // The same joint solve (configs/joint.yaml) on both.
  const std::string cfg = std::string(RIGCAL_SOURCE_DIR) + "/configs/joint.yaml";
  ASSERT_EQ(RunRigcal("solve " + sim + "/problem.yaml --config " + cfg + " --quiet --out " + root + "/solve_a", &msg), 0)
      << msg;
  ASSERT_EQ(RunRigcal("solve " + back + "/problem.yaml --config " + cfg + " --quiet --out " + root + "/solve_b", &msg), 0)
      << msg;
  const rigcal::Result ra = rigcal::ReadResult(root + "/solve_a/result.yaml");
  const rigcal::Result rb = rigcal::ReadResult(root + "/solve_b/result.yaml");
  ASSERT_FALSE(ra.estimates.empty());
  ASSERT_EQ(ra.estimates.size(), rb.estimates.size());
  for (const auto& e : ra.estimates) {
    const rigcal::Estimate* f = rb.Find(e.name);
    ASSERT_NE(f, nullptr) << e.name;
    EXPECT_LE(std::abs(e.value - f->value), 1e-9 * std::max(1.0, std::abs(e.value))) << e.name;
  }
}

TEST(EurocCsv, CachedCornersAreUsedAndFramesWithoutCornersAreLogged) {
  const std::string src = FreshDir("euroc_small");
  WriteText(src + "/mav0/cam0/data.csv", "#timestamp [ns],filename\n100,100.png\n200,200.png\n300,300.png\n");
  WriteText(src + "/mav0/cam0/corners.csv",
            "#timestamp [ns],corner_id [],u [px],v [px]\n100,0,10.5,20\n100,3,30,40\n300,5,50.25,60\n");
  WriteText(src + "/mav0/cam0/sensor.yaml", "sensor_type: camera\nrate_hz: 20\nresolution: [640, 480]\n"
                                             "camera_model: pinhole\ndistortion_model: radial-tangential\n");
  WriteText(src + "/mav0/imu0/data.csv",
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],"
            "a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n50,0.1,0.2,0.3,0,0,9.8\n150,0.1,0.2,0.3,0,0,9.8\n");
  rigcal::ImportOptions o;
  o.board.cols = 3;
  o.board.rows = 2;
  o.board.square = 0.05;
  o.camera_shift_s = 1e-7;  // 100 ns
  o.quiet = true;
  const rigcal::ImportOutput imp = rigcal::ImportEuroc(src, o);
  ASSERT_EQ(imp.dataset.images.size(), 2u);
  EXPECT_EQ(imp.dataset.images[0].stamp_ns, 200);
  EXPECT_EQ(imp.dataset.images[1].stamp_ns, 400);
  EXPECT_EQ(imp.dataset.images[1].ids, std::vector<int>{5});
  EXPECT_EQ(imp.dataset.imu[1].stamp_ns, 150);  // IMU not shifted
  ASSERT_EQ(imp.log.size(), 3u);
  EXPECT_EQ(imp.log[1].status, "skipped");
  EXPECT_FALSE(imp.dataset.has_robot());
  // A corner id beyond the 3x2 board: file and line.
  WriteText(src + "/mav0/cam0/corners.csv", "#timestamp [ns],corner_id [],u [px],v [px]\n100,0,10.5,20\n100,6,30,40\n");
  try {
    rigcal::ImportEuroc(src, o);
    FAIL() << "accepted corner id 6 of a 3x2 board";
  } catch (const rigcal::InputError& e) {
    EXPECT_EQ(e.where(), "line 3") << e.what();
    EXPECT_NE(std::string(e.what()).find("corners.csv"), std::string::npos);
  }
}

}  // namespace
