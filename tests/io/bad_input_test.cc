// The bad-input suite: every case writes a small valid dataset into a fresh
// folder, corrupts one thing, runs the real `rigcal validate` and asserts exit
// status 2, a message naming the file and the line (CSV) or the dotted key
// (YAML), and that the folder's files are exactly as before (nothing written).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <regex>
#include <sstream>

#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal_run.h"
#include "test_dataset.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using testing_io::ReadText;
using testing_io::WriteText;

using testing_run::RunOutput;
using testing_run::SetField;
using testing_run::Snapshot;
using testing_run::TextFile;

RunOutput RunValidate(const std::string& yaml) { return testing_run::RunRigcal({"validate", yaml}); }

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing_io::MakeTempDir();
    ASSERT_FALSE(dir_.empty());
    Dataset d = testing_io::MakeSmallDataset();
    d.ground_truth_file = "ground_truth.yaml";
    WriteText(dir_ + "/ground_truth.yaml", TruthToYaml({{"camera.fx", 600.0, "px"}}));
    WriteDataset(d, dir_);
    // The dataset as written is valid.
    const RunOutput ok = RunValidate(Yaml());
    ASSERT_EQ(ok.status, 0) << ok.err;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Yaml() const { return dir_ + "/problem.yaml"; }
  std::string File(const std::string& name) const { return dir_ + "/" + name; }

  // Runs validate on the corrupted folder; `file` and every entry of `where` must be in the message.
  void ExpectRejected(const std::string& file, const std::vector<std::string>& where) {
    const auto before = Snapshot(dir_);
    const RunOutput r = RunValidate(Yaml());
    EXPECT_EQ(r.status, 2) << r.err;
    std::printf("    %s", r.err.c_str());  // the message a user would see
    EXPECT_NE(r.err.find(file), std::string::npos) << "message does not name " << file << ": " << r.err;
    for (const auto& w : where) EXPECT_NE(r.err.find(w), std::string::npos) << "message lacks '" << w << "': " << r.err;
    EXPECT_EQ(Snapshot(dir_), before) << "the folder changed";
  }

  // Replaces the problem.yaml line that starts with `prefix`.
  void SetYamlLine(const std::string& prefix, const std::string& line) {
    testing_run::ReplaceLineStartingWith(Yaml(), prefix, line);
  }

  std::string dir_;
};

// ---- files ----

TEST_F(BadInput, MissingCsvFileIsNamedWithItsKey) {
  fs::remove(File("imu0.csv"));
  ExpectRejected("imu0.csv", {"imu.file", "cannot open"});
}

TEST_F(BadInput, UnreadableCsvFileIsRejected) {
  // A folder in place of the file: opening succeeds on Linux, reading fails (root can read any mode bits).
  fs::remove(File("robot_poses.csv"));
  fs::create_directory(File("robot_poses.csv"));
  ExpectRejected("robot_poses.csv", {"robot.file"});
}

TEST_F(BadInput, MissingProblemYamlIsRejected) {
  fs::remove(Yaml());
  ExpectRejected("problem.yaml", {"cannot open"});
}

// ---- problem.yaml ----

TEST_F(BadInput, MalformedYamlNamesTheLine) {
  TextFile y(Yaml());
  const int i = y.Find("  square:");
  y.Line(i) = "  square: [0.05";
  y.Save();
  ExpectRejected("problem.yaml", {"line ", "malformed YAML"});
}

TEST_F(BadInput, UnknownKeyIsNamed) {
  SetYamlLine("  cols:", "  cols: 5\n  colour: red");
  ExpectRejected("problem.yaml", {"key target.colour", "unknown key"});
}

TEST_F(BadInput, MissingKeyIsNamed) {
  SetYamlLine("  width:", "");
  ExpectRejected("problem.yaml", {"key camera.width", "missing"});
}

TEST_F(BadInput, WrongTypeIsNamed) {
  SetYamlLine("  rows:", "  rows: six");
  ExpectRejected("problem.yaml", {"key target.rows", "integer"});
}

TEST_F(BadInput, NanInYamlIsRejected) {
  SetYamlLine("  accel_noise_density:", "  accel_noise_density: .nan");
  ExpectRejected("problem.yaml", {"key noise.accel_noise_density", "not finite"});
}

TEST_F(BadInput, InfInYamlIsRejected) {
  SetYamlLine("gravity:", "gravity: .inf");
  ExpectRejected("problem.yaml", {"key gravity", "not finite"});
}

TEST_F(BadInput, NonPositiveTargetRowsAreRejected) {
  SetYamlLine("  rows:", "  rows: 0");
  ExpectRejected("problem.yaml", {"key target.rows", "> 0"});
}

TEST_F(BadInput, NonPositiveTargetColsAreRejected) {
  SetYamlLine("  cols:", "  cols: -3");
  ExpectRejected("problem.yaml", {"key target.cols", "> 0"});
}

TEST_F(BadInput, NonPositiveSquareIsRejected) {
  SetYamlLine("  square:", "  square: 0");
  ExpectRejected("problem.yaml", {"key target.square", "> 0"});
}

TEST_F(BadInput, NegativeNoiseFigureIsRejected) {
  SetYamlLine("  corner_px:", "  corner_px: -0.3");
  ExpectRejected("problem.yaml", {"key noise.corner_px", ">= 0"});
}

TEST_F(BadInput, NonPositiveGravityIsRejected) {
  SetYamlLine("gravity:", "gravity: -9.81");
  ExpectRejected("problem.yaml", {"key gravity", "> 0"});
}

TEST_F(BadInput, NonPositiveImageSizeIsRejected) {
  SetYamlLine("  height:", "  height: 0");
  ExpectRejected("problem.yaml", {"key camera.height", "> 0"});
}

TEST_F(BadInput, WrongFormatTagIsRejected) {
  SetYamlLine("format:", "format: rigcal-problem-0");
  ExpectRejected("problem.yaml", {"key format"});
}

TEST_F(BadInput, UnknownEnumValueIsRejected) {
  SetYamlLine("  model:", "  model: fisheye-magic");
  ExpectRejected("problem.yaml", {"key camera.model", "not one of"});
}

TEST_F(BadInput, BadGroundTruthFileIsRejected) {
  WriteText(File("ground_truth.yaml"), "format: rigcal-truth-1\ntruth:\n  - {name: camera.fx, value: x, unit: px}\n");
  ExpectRejected("ground_truth.yaml", {"key truth[0].value"});
}

// A ground_truth name too long for the file system: fs::exists threw std::filesystem::filesystem_error (exit 1)
// instead of the InputError naming the key (found reading the loader after the importers' fuzz findings).
TEST_F(BadInput, GroundTruthNameTooLongIsRejected) {
  SetYamlLine("ground_truth:", "ground_truth: " + std::string(300, 'g') + ".yaml");
  ExpectRejected("problem.yaml", {"ground_truth", "does not exist"});
}

// ---- CSV files ----

TEST_F(BadInput, WrongHeaderIsRejectedAtLineOne) {
  TextFile t(File("robot_poses.csv"));
  t.Line(1) = "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z []";
  t.Save();
  ExpectRejected("robot_poses.csv", {"line 1:", "header"});
}

TEST_F(BadInput, TruncatedLineIsRejected) {
  TextFile t(File("imu0.csv"));
  t.Line(6) = t.Line(6).substr(0, t.Line(6).rfind(','));
  t.Save();
  ExpectRejected("imu0.csv", {"line 6:", "truncated"});
}

TEST_F(BadInput, TruncatedLastLineWithoutNewlineIsRejected) {
  std::string s = ReadText(File("imu0.csv"));
  s.pop_back();  // the final newline
  s.erase(s.rfind(','));
  WriteText(File("imu0.csv"), s);
  const int last = static_cast<int>(std::count(s.begin(), s.end(), '\n')) + 1;
  ExpectRejected("imu0.csv", {"line " + std::to_string(last) + ":", "truncated"});
}

TEST_F(BadInput, BlankLineInsideCsvIsRejected) {
  TextFile t(File("imu0.csv"));
  t.Line(10) = "";
  t.Save();
  ExpectRejected("imu0.csv", {"line 10:", "blank"});
}

TEST_F(BadInput, NonNumericFieldIsRejected) {
  TextFile t(File("imu0.csv"));
  SetField(&t, 7, 3, "0.1x");
  t.Save();
  ExpectRejected("imu0.csv", {"line 7:", "not a number"});
}

TEST_F(BadInput, NonIntegerStampIsRejected) {
  TextFile t(File("robot_poses.csv"));
  SetField(&t, 4, 0, "1.5e9");
  t.Save();
  ExpectRejected("robot_poses.csv", {"line 4:", "not an integer"});
}

TEST_F(BadInput, NanInCsvIsRejected) {
  TextFile t(File("imu0.csv"));
  SetField(&t, 12, 5, "nan");
  t.Save();
  ExpectRejected("imu0.csv", {"line 12:", "not finite"});
}

TEST_F(BadInput, InfInCsvIsRejected) {
  TextFile t(File("cam0_corners.csv"));
  SetField(&t, 3, 2, "inf");
  t.Save();
  ExpectRejected("cam0_corners.csv", {"line 3:", "not finite"});
}

TEST_F(BadInput, NonMonotonicStampIsRejected) {
  TextFile t(File("imu0.csv"));
  std::swap(t.Line(20), t.Line(21));
  t.Save();
  ExpectRejected("imu0.csv", {"line 21:", "strictly increasing"});
}

TEST_F(BadInput, DuplicateStampIsRejected) {
  TextFile t(File("robot_poses.csv"));
  SetField(&t, 31, 0, t.Line(30).substr(0, t.Line(30).find(',')));
  t.Save();
  ExpectRejected("robot_poses.csv", {"line 31:", "duplicate stamp"});
}

TEST_F(BadInput, NonUnitQuaternionIsRejected) {
  TextFile t(File("robot_poses.csv"));
  SetField(&t, 15, 7, "0.9");
  t.Save();
  ExpectRejected("robot_poses.csv", {"line 15:", "quaternion norm"});
}

TEST_F(BadInput, EmptyStreamIsRejected) {
  TextFile t(File("imu0.csv"));
  t.lines.resize(1);
  t.Save();
  ExpectRejected("imu0.csv", {"line 2:", "empty stream"});
}

TEST_F(BadInput, CornerOutsideTheImageIsRejected) {
  TextFile t(File("cam0_corners.csv"));
  SetField(&t, 9, 2, "639.5");  // width 640: u must be <= 639
  t.Save();
  ExpectRejected("cam0_corners.csv", {"line 9:", "outside"});
}

TEST_F(BadInput, NegativeCornerCoordinateIsRejected) {
  TextFile t(File("cam0_corners.csv"));
  SetField(&t, 5, 3, "-0.25");
  t.Save();
  ExpectRejected("cam0_corners.csv", {"line 5:", "outside"});
}

TEST_F(BadInput, DuplicateCornerIdInAnImageIsRejected) {
  TextFile t(File("cam0_corners.csv"));
  SetField(&t, 4, 1, t.Line(3).substr(t.Line(3).find(',') + 1, t.Line(3).find(',', t.Line(3).find(',') + 1) -
                                                                    t.Line(3).find(',') - 1));
  t.Save();
  ExpectRejected("cam0_corners.csv", {"line 4:", "duplicate corner id"});
}

TEST_F(BadInput, CornerIdOutOfRangeIsRejected) {
  TextFile t(File("cam0_corners.csv"));
  SetField(&t, 6, 1, "20");  // 4 x 5 target: ids 0..19
  t.Save();
  ExpectRejected("cam0_corners.csv", {"line 6:", "out of range"});
}

TEST_F(BadInput, ImageLinesThatAreNotContiguousAreRejected) {
  TextFile t(File("cam0_corners.csv"));
  const int last = static_cast<int>(t.lines.size());
  std::swap(t.Line(2), t.Line(last));  // the last image's corner now opens the file; line 3 goes back in time
  t.Save();
  ExpectRejected("cam0_corners.csv", {"line 3:", "contiguous"});
}

}  // namespace
}  // namespace rigcal

namespace rigcal {
namespace {

// Runs validate with stdout captured.
std::string ValidateStdout(const std::string& yaml, int* status) {
  const std::string cmd = std::string("'") + RIGCAL_BINARY + "' validate '" + yaml + "' 2>/dev/null";
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  size_t n;
  while (p && (n = fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  const int st = p ? pclose(p) : -1;
  *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

// A roll-free motion with known excitation: yaw(t) = A sin(2 pi f t) about tool z and
// p_x(t) = B sin(2 pi f t), sampled at 100 Hz for 20 s (5 periods). RMS rate about z = A 2 pi f / sqrt(2),
// RMS acceleration along base x = B (2 pi f)^2 / sqrt(2), nothing on the other axes.
TEST(ValidateSummary, ReportsStreamRatesGapsAndTheKnownExcitation) {
  const std::string dir = testing_io::MakeTempDir();
  Dataset d = testing_io::MakeSmallDataset();
  const double A = 0.2, B = 0.2, f = 0.25, w = 2 * M_PI * f;
  d.robot.clear();
  for (int i = 0; i <= 2000; ++i) {
    if (i == 1000) continue;  // one gap of 0.02 s
    RobotPose r;
    r.stamp_ns = i * 10'000'000LL;
    const double t = i * 0.01;
    r.T_base_tool = Pose::FromRotVec(Eigen::Vector3d(0, 0, A * std::sin(w * t)), Eigen::Vector3d(B * std::sin(w * t), 0, 0));
    d.robot.push_back(r);
  }
  d.protocol.clear();
  WriteDataset(d, dir);
  int status = -1;
  const std::string out = ValidateStdout(dir + "/problem.yaml", &status);
  fs::remove_all(dir);
  ASSERT_EQ(status, 0) << out;
  std::printf("%s", out.c_str());
  // robot: 2000 poses, 1 gap, largest interval 0.02 s, 100 Hz mean rate ((2000 - 1) / 20 s).
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex(R"(robot\s+(\d+)\s+\S+\s+\S+\s+(\S+)\s+(\S+)\s+(\d+)\s+(\S+))"))) << out;
  EXPECT_EQ(std::stol(m[1]), 2000);
  EXPECT_NEAR(std::stod(m[2]), 20.0, 1e-9);
  EXPECT_NEAR(std::stod(m[3]), 1999.0 / 20.0, 1e-3);
  EXPECT_EQ(std::stol(m[4]), 1);
  EXPECT_NEAR(std::stod(m[5]), 0.02, 1e-9);
  ASSERT_TRUE(std::regex_search(
      out, m, std::regex(R"(whole recording\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+))")))
      << out;
  // Central differences over +-0.1 s attenuate a 0.25 Hz sine by sinc-like factors of ~0.3 %; the ends lose
  // 0.1 s of samples: 2 % is ample and still fails on a wrong axis, frame or factor of 2.
  EXPECT_NEAR(std::stod(m[3]), A * w / std::sqrt(2.0), 0.02 * A * w);
  EXPECT_NEAR(std::stod(m[4]), B * w * w / std::sqrt(2.0), 0.02 * B * w * w);
  EXPECT_LT(std::stod(m[1]), 1e-6);
  EXPECT_LT(std::stod(m[2]), 1e-6);
  EXPECT_LT(std::stod(m[5]), 1e-6);
  EXPECT_LT(std::stod(m[6]), 1e-6);
  EXPECT_NE(out.find("little rotation about the tool x axis"), std::string::npos);
  EXPECT_NE(out.find("little rotation about the tool y axis"), std::string::npos);
  EXPECT_EQ(out.find("little rotation about the tool z axis"), std::string::npos);
  EXPECT_NE(out.find("corners: "), std::string::npos);
}

}  // namespace
}  // namespace rigcal
