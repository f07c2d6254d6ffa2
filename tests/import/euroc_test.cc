// euroc-april: the real EuRoC imu_april detections (../shared/data/euroc_imu_april; skipped when absent).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "import_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::ReadText;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::SharedData;
using rigcal_import_test::WriteText;

namespace {

// The raw detections counted independently of the importer: lines, distinct stamps, (id -> x y z text) sets.
struct RawCounts {
  long lines = 0;
  std::set<long long> stamps;
  std::map<int, std::set<std::string>> xyz_of_id;
};

RawCounts CountRaw(const std::string& file) {
  RawCounts c;
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    ++c.lines;
    std::stringstream ss(line);
    std::string f[8];
    for (auto& x : f) std::getline(ss, x, ',');
    c.stamps.insert(std::stoll(f[0]));
    c.xyz_of_id[std::stoi(f[1]) * 4 + std::stoi(f[2])].insert(f[5] + "," + f[6] + "," + f[7]);
  }
  return c;
}

TEST(EurocApril, ImportGivesEveryCornerFrameAndConsistentTargetPoints) {
  const std::string src = SharedData("euroc_imu_april");
  if (!fs::exists(src + "/cam0_detections.csv")) GTEST_SKIP() << src << " absent";
  const RawCounts raw = CountRaw(src + "/cam0_detections.csv");
  // The README's figures: 179,524 corners in 1,416 frames with detections (1,439 frames, 23 without).
  EXPECT_EQ(raw.lines, 179524);
  EXPECT_EQ(raw.stamps.size(), 1416u);

  const std::string out = FreshDir("euroc_april");
  std::string msg;
  ASSERT_EQ(RunRigcal("import euroc-april " + src + " --out " + out, &msg), 0) << msg;
  EXPECT_NE(msg.find("camera.intrinsics: [458.654, 457.296, 367.215, 248.375"), std::string::npos) << msg;
  ASSERT_EQ(RunRigcal("validate " + out + "/problem.yaml", &msg), 0) << msg;
  const rigcal::Dataset d = rigcal::LoadDataset(out + "/problem.yaml");
  long corners = 0;
  for (const auto& im : d.images) corners += static_cast<long>(im.ids.size());
  EXPECT_EQ(corners, raw.lines);
  EXPECT_EQ(d.images.size(), raw.stamps.size());
  EXPECT_EQ(d.images.front().stamp_ns, *raw.stamps.begin());
  EXPECT_FALSE(d.has_robot());
  EXPECT_EQ(d.camera.width, 752);
  EXPECT_EQ(d.camera.height, 480);
  EXPECT_EQ(d.imu.size(), 14374u);
  EXPECT_DOUBLE_EQ(d.gravity_magnitude, 9.81007);
  EXPECT_DOUBLE_EQ(d.noise.gyro_noise_density, 1.6968e-4);
  EXPECT_DOUBLE_EQ(d.noise.accel_bias_random_walk, 0.003);
  // Every id has one position on the target, the one of the detections.
  ASSERT_EQ(d.target.points.size(), raw.xyz_of_id.size());
  for (const auto& [id, xyz] : raw.xyz_of_id) {
    ASSERT_EQ(xyz.size(), 1u) << "id " << id;
    std::stringstream ss(*xyz.begin());
    double x, y, z;
    char c;
    ss >> x >> c >> y >> c >> z;
    EXPECT_EQ(d.target.points[id], Eigen::Vector3d(x, y, z)) << "id " << id;
  }
  // Corner 1 of a tag lies 0.088 m (the tag size) along x from corner 0.
  EXPECT_NEAR(d.target.points[1].x() - d.target.points[0].x(), 0.088, 1e-9);
  // The 23 frames without detections are listed with the reason.
  const rigcal::YamlMap log = rigcal::YamlMap::LoadFile(out + "/import_log.yaml");
  EXPECT_EQ(log.GetInt("images"), 1439);
  EXPECT_EQ(log.GetInt("used"), 1416);
  const std::string text = ReadText(out + "/import_log.yaml");
  size_t skipped = 0;
  for (size_t p = 0; (p = text.find("no AprilGrid corners detected", p)) != std::string::npos; ++p) ++skipped;
  EXPECT_EQ(skipped, 23u);
  // The reference intrinsics, readable as a nominal section.
  const rigcal::YamlMap ref = rigcal::YamlMap::LoadFile(out + "/euroc_reference.yaml");
  const Eigen::VectorXd intr = ref.GetMap("nominal").GetVector("camera.intrinsics", 9);
  EXPECT_DOUBLE_EQ(intr[4], -0.28340811);
  EXPECT_DOUBLE_EQ(intr[8], 0.0);
}

TEST(EurocApril, CameraShiftIsAddedToEveryCameraStampOnly) {
  const std::string src = SharedData("euroc_imu_april");
  if (!fs::exists(src + "/cam0_detections.csv")) GTEST_SKIP() << src << " absent";
  rigcal::ImportOptions o;
  o.quiet = true;
  const rigcal::ImportOutput a = rigcal::ImportEurocApril(src, o);
  o.camera_shift_s = 0.007;
  const rigcal::ImportOutput b = rigcal::ImportEurocApril(src, o);
  ASSERT_EQ(a.dataset.images.size(), b.dataset.images.size());
  for (size_t i = 0; i < a.dataset.images.size(); ++i)
    ASSERT_EQ(b.dataset.images[i].stamp_ns - a.dataset.images[i].stamp_ns, 7000000);
  ASSERT_EQ(a.dataset.imu.size(), b.dataset.imu.size());
  EXPECT_EQ(a.dataset.imu.back().stamp_ns, b.dataset.imu.back().stamp_ns);
}

// A copy of the data set with one detection moved on the target must be refused, naming the line.
TEST(EurocApril, InconsistentTargetPointIsAnInputErrorWithItsLine) {
  const std::string src = SharedData("euroc_imu_april");
  if (!fs::exists(src + "/cam0_detections.csv")) GTEST_SKIP() << src << " absent";
  const std::string bad = FreshDir("euroc_april_bad");
  fs::create_directories(bad);
  for (const char* f : {"config.yaml", "cam0_frames.csv", "imu0.csv"}) fs::copy_file(src + "/" + f, bad + "/" + f);
  std::ifstream in(src + "/cam0_detections.csv");
  std::string text, line;
  int n = 0;
  while (std::getline(in, line) && n < 400) {
    ++n;
    if (n == 300) line = line.substr(0, line.rfind(',', line.rfind(',') - 1)) + ",0.5,0.000000";  // y_m moved
    text += line + "\n";
  }
  WriteText(bad + "/cam0_detections.csv", text);
  rigcal::ImportOptions o;
  o.quiet = true;
  try {
    rigcal::ImportEurocApril(bad, o);
    FAIL() << "accepted a target point that moves";
  } catch (const rigcal::InputError& e) {
    EXPECT_EQ(e.where(), "line 300") << e.what();
  }
  const std::string out = FreshDir("euroc_april_bad_out");
  EXPECT_EQ(RunRigcal("import euroc-april " + bad + " --out " + out), 2);
  EXPECT_FALSE(fs::exists(out));
}

// The 4x4 matrix of a "name: [[...], ..., [...]]" key of euroc_reference.yaml.
Eigen::Matrix4d RefMatrix(const rigcal::YamlMap& ref, const std::string& key) {
  const YAML::Node rows = ref.Raw(key);
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = rows[r][c].as<double>();
  return T;
}

// --camera cam1: cam1's detections, EuRoC's cam1 intrinsics and T_BS; the stereo T_cam0_cam1 of config.yaml agrees
// with inv(T_BS cam0) T_BS cam1 (the README says within 1e-6), which checks both published matrices written.
TEST(EurocApril, Cam1ImportsItsOwnDetectionsAndReference) {
  const std::string src = SharedData("euroc_imu_april");
  if (!fs::exists(src + "/cam1_detections.csv")) GTEST_SKIP() << src << "/cam1_detections.csv absent";
  const RawCounts raw = CountRaw(src + "/cam1_detections.csv");
  EXPECT_EQ(raw.lines, 178764);  // the README's figures: 1,416 frames with corners, 178,764 corners
  EXPECT_EQ(raw.stamps.size(), 1416u);
  const std::string out = FreshDir("euroc_april_cam1");
  std::string msg;
  ASSERT_EQ(RunRigcal("import euroc-april " + src + " --camera cam1 --quiet --out " + out, &msg), 0) << msg;
  const rigcal::Dataset d = rigcal::LoadDataset(out + "/problem.yaml");
  long corners = 0;
  for (const auto& im : d.images) corners += static_cast<long>(im.ids.size());
  EXPECT_EQ(corners, raw.lines);
  EXPECT_EQ(d.images.front().stamp_ns, *raw.stamps.begin());
  ASSERT_TRUE(d.camera.nominal_intrinsics.has_value());
  EXPECT_EQ(d.camera.nominal_intrinsics->values[0], 457.587);  // config.yaml cam1 proj_params
  EXPECT_EQ(d.camera.nominal_intrinsics->values[7], -3.555e-05);
  EXPECT_EQ(rigcal::YamlMap::LoadFile(out + "/import_log.yaml").GetInt("used"), 1416);
  const rigcal::YamlMap ref = rigcal::YamlMap::LoadFile(out + "/euroc_reference.yaml");
  EXPECT_EQ(ref.GetMap("nominal").GetVector("camera.intrinsics", 9)[2], 379.999);
  const Eigen::Matrix4d T_imu_cam1 = RefMatrix(ref, "reference_T_imu_cam1");
  const Eigen::Matrix4d T_cam0_cam1 = RefMatrix(ref, "reference_T_cam0_cam1");
  ref.Finish();
  const std::string out0 = FreshDir("euroc_april_cam0_ref");
  ASSERT_EQ(RunRigcal("import euroc-april " + src + " --camera cam0 --quiet --out " + out0, &msg), 0) << msg;
  const rigcal::YamlMap ref0 = rigcal::YamlMap::LoadFile(out0 + "/euroc_reference.yaml");
  const Eigen::Matrix4d T_imu_cam0 = RefMatrix(ref0, "reference_T_imu_cam0");
  EXPECT_LT((T_imu_cam0.inverse() * T_imu_cam1 - T_cam0_cam1).cwiseAbs().maxCoeff(), 2e-6);
  // The default camera is cam0, the same import as --camera cam0.
  const std::string def = FreshDir("euroc_april_default");
  ASSERT_EQ(RunRigcal("import euroc-april " + src + " --quiet --out " + def, &msg), 0) << msg;
  for (const char* f : {"problem.yaml", "cam0_corners.csv", "euroc_reference.yaml", "import_log.yaml"})
    EXPECT_EQ(ReadText(def + "/" + f), ReadText(out0 + "/" + f)) << f;
}

}  // namespace
