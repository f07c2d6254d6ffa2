// result.yaml and ground_truth.yaml: round trips and strict reading.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/io/result.h"
#include "test_dataset.h"

namespace rigcal {
namespace {

bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

Result MakeResult() {
  Result r;
  r.method = "joint";
  r.dataset = "problems/seed_protocol/problem.yaml";
  r.estimates = {{"camera.fx", 520.13000000000011, 0.04, "px", "estimated"},
                 {"T_tool_cam.tx", 0.0121, 0.0002, "m", ""},
                 {"T_tool_cam.ty", -1.0 / 3.0, 1e-5, "m", ""},
                 {"T_tool_cam.tz", 0.1, std::nullopt, "m", "fixed"},
                 {"T_tool_cam.rx", 0.0104, 3e-5, "rad", ""},
                 {"T_tool_cam.ry", -0.2, 3e-5, "rad", ""},
                 {"T_tool_cam.rz", 3.0, 3e-5, "rad", ""},
                 {"imu.accel.bias.x", 0.01, 0.001, "m/s^2", ""},
                 {"clock.offset", 3.41702, 0.00002, "s", ""}};
  r.covariance_names = {"camera.fx", "T_tool_cam.tx", "clock.offset"};
  r.covariance.resize(3, 3);
  r.covariance << 0.0016, 1e-7, -2e-9, 1e-7, 4e-8, 1.0 / 7.0 * 1e-10, -2e-9, 1.0 / 7.0 * 1e-10, 4e-10;
  r.residuals["camera"] = {1234, 0.31, 1.9, 3, "px", 1.02};
  r.residuals["imu"] = {5000, 0.002, 0.01, 0, "mixed", 0.98};
  r.variance_factor = 1.0004;
  r.solver["iterations"] = 12;
  r.solver["termination"] = "converged";
  r.extra["observability"]["weakest"] = "imu.gyro.M22";
  r.extra["notes"] = "a note: with a colon";
  return r;
}

class ResultFiles : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing_io::MakeTempDir(); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string dir_;
};

TEST_F(ResultFiles, ResultRoundTripKeepsEstimatesCovarianceResidualsSolverAndExtra) {
  const Result r = MakeResult();
  WriteResult(r, dir_ + "/result.yaml");
  const Result l = ReadResult(dir_ + "/result.yaml");
  EXPECT_EQ(l.format, "rigcal-result-1");
  EXPECT_EQ(l.method, r.method);
  EXPECT_EQ(l.dataset, r.dataset);
  ASSERT_EQ(l.estimates.size(), r.estimates.size());
  for (size_t i = 0; i < r.estimates.size(); ++i) {
    EXPECT_EQ(l.estimates[i].name, r.estimates[i].name);
    EXPECT_TRUE(Same(l.estimates[i].value, r.estimates[i].value)) << r.estimates[i].name;
    ASSERT_EQ(l.estimates[i].sigma.has_value(), r.estimates[i].sigma.has_value());
    if (r.estimates[i].sigma) EXPECT_TRUE(Same(*l.estimates[i].sigma, *r.estimates[i].sigma));
    EXPECT_EQ(l.estimates[i].unit, r.estimates[i].unit);
    EXPECT_EQ(l.estimates[i].status, r.estimates[i].status);
  }
  EXPECT_EQ(l.covariance_names, r.covariance_names);
  ASSERT_EQ(l.covariance.rows(), 3);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(Same(l.covariance(i, j), r.covariance(i, j)));
  ASSERT_EQ(l.residuals.size(), 2u);
  EXPECT_EQ(l.residuals.at("camera").count, 1234);
  EXPECT_EQ(l.residuals.at("camera").outliers, 3);
  EXPECT_TRUE(Same(l.residuals.at("camera").rms, 0.31));
  EXPECT_EQ(l.residuals.at("imu").unit, "mixed");
  EXPECT_TRUE(Same(l.variance_factor, r.variance_factor));
  EXPECT_EQ(l.solver["iterations"].as<int>(), 12);
  EXPECT_EQ(l.solver["termination"].as<std::string>(), "converged");
  ASSERT_TRUE(l.extra.IsMap());
  EXPECT_EQ(l.extra.size(), 2u);  // derived blocks (camera, T_tool_cam, imu, clock, correlation) are not "extra"
  EXPECT_EQ(l.extra["observability"]["weakest"].as<std::string>(), "imu.gyro.M22");
  EXPECT_EQ(l.extra["notes"].as<std::string>(), "a note: with a colon");
  ASSERT_NE(l.Find("clock.offset"), nullptr);
  EXPECT_TRUE(Same(l.Find("clock.offset")->value, 3.41702));
  EXPECT_EQ(l.Find("camera.k9"), nullptr);
}

TEST_F(ResultFiles, DerivedBlocksHoldValuesQuaternionAndCorrelation) {
  const Result r = MakeResult();
  WriteResult(r, dir_ + "/result.yaml");
  const YAML::Node y = YAML::LoadFile(dir_ + "/result.yaml");
  EXPECT_EQ(y["camera"]["fx"].as<double>(), r.estimates[0].value);
  EXPECT_EQ(y["imu"]["accel"]["bias"]["x"].as<double>(), 0.01);
  EXPECT_EQ(y["T_tool_cam"]["rz"].as<double>(), 3.0);
  const Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(0.0104, -0.2, 3.0));
  ASSERT_TRUE(y["T_tool_cam"]["quaternion_xyzw"].IsSequence());
  EXPECT_NEAR(y["T_tool_cam"]["quaternion_xyzw"][0].as<double>(), q.x(), 1e-15);
  EXPECT_NEAR(y["T_tool_cam"]["quaternion_xyzw"][3].as<double>(), q.w(), 1e-15);
  EXPECT_TRUE(y["estimates"][3]["sigma"].IsNull());
  EXPECT_NEAR(y["correlation"]["matrix"][0][1].as<double>(), 1e-7 / std::sqrt(0.0016 * 4e-8), 1e-15);
  EXPECT_EQ(y["correlation"]["matrix"][2][2].as<double>(), 1.0);
  EXPECT_TRUE(y["conventions"]["T_a_b"].IsScalar());
}

TEST_F(ResultFiles, ResultWithoutCovarianceOmitsIt) {
  Result r = MakeResult();
  r.covariance_names.clear();
  r.covariance.resize(0, 0);
  const std::string text = ResultToYaml(r);
  EXPECT_EQ(text.find("covariance:"), std::string::npos);
  WriteResult(r, dir_ + "/result.yaml");
  EXPECT_TRUE(ReadResult(dir_ + "/result.yaml").covariance_names.empty());
}

// Writes `text` as result.yaml and expects InputError naming the file and `where`.
void ExpectBadResult(const std::string& dir, const std::string& text, const std::string& where) {
  const std::string path = dir + "/result.yaml";
  testing_io::WriteText(path, text);
  try {
    ReadResult(path);
    ADD_FAILURE() << "accepted: " << where;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(where), std::string::npos) << msg;
  }
}

TEST_F(ResultFiles, MalformedResultsAreRejectedWithFileAndKey) {
  const std::string good = ResultToYaml(MakeResult());
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  ExpectBadResult(dir_, replace("format: rigcal-result-1", "format: something-else"), "key format");
  ExpectBadResult(dir_, replace("method: joint\n", ""), "key method");
  ExpectBadResult(dir_, replace("value: 0.0121", "value: .nan"), "key estimates[1].value");
  ExpectBadResult(dir_, replace("value: 0.0121", "value: abc"), "key estimates[1].value");
  ExpectBadResult(dir_, replace("unit: px, status", "unit: px, colour: red, status"), "key estimates[0].colour");
  // covariance: 3 names, 2 rows
  std::string s = good;
  const size_t m = s.find("  matrix:\n");
  const size_t row3 = s.find("    - [", s.find("    - [", s.find("    - [", m) + 1) + 1);
  s.erase(row3, s.find('\n', row3) + 1 - row3);
  ExpectBadResult(dir_, s, "key covariance.matrix");
  ExpectBadResult(dir_, replace("[0.0016, ", "[.nan, "), "covariance.matrix[0][0]");
  ExpectBadResult(dir_, replace("names: [camera.fx, T_tool_cam.tx, clock.offset]", "names: [camera.fx, T_tool_cam.tx]"),
                  "key covariance.matrix");
}

// Found by tests/fuzz (harness result, crash-0c7de0ba): a covariance mapping whose key "names: [...],&matrix"
// is a mapping made ReadResult fail with a yaml-cpp exception (exit 1) instead of an InputError (exit 2).
TEST_F(ResultFiles, AMappingUsedAsAKeyIsBadInput) {
  const std::string path = dir_ + "/result.yaml";
  testing_io::WriteText(path,
                        "format: rigcal-result-1\nmethod: joint\nestimates:\n"
                        "  - {name: camera.fx, value: 600.5, sigma: 0.04, unit: px}\n"
                        "covariance: {names: [camera.fx, camera.fy],&matrix: [[0.0016, 0.0001], [0.0001, 0.001v]]}\n");
  try {
    ReadResult(path);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find("line 5"), std::string::npos) << e.what();
  }
}

TEST_F(ResultFiles, TruthRoundTripsAndRejectsDuplicates) {
  const std::vector<TruthValue> truth = {{"camera.fx", 600.0, "px"}, {"T_cam_imu.tz", 0.12, "m"},
                                         {"clock.offset", -2.5000000000000004, "s"}};
  const std::string path = dir_ + "/ground_truth.yaml";
  testing_io::WriteText(path, TruthToYaml(truth));
  const auto l = ReadTruth(path);
  ASSERT_EQ(l.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_EQ(l[i].name, truth[i].name);
    EXPECT_TRUE(Same(l[i].value, truth[i].value));
    EXPECT_EQ(l[i].unit, truth[i].unit);
  }
  testing_io::WriteText(path, TruthToYaml({{"camera.fx", 600.0, "px"}, {"camera.fx", 601.0, "px"}}));
  EXPECT_THROW(ReadTruth(path), InputError);
  testing_io::WriteText(path, "format: rigcal-result-1\ntruth: []\n");
  EXPECT_THROW(ReadTruth(path), InputError);
}

}  // namespace
}  // namespace rigcal
