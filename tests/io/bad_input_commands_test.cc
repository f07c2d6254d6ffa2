// Bad input through the commands that write (solve, stepwise, import, export, export-dataset, compare, report,
// montecarlo, simulate), not through `validate`: every case builds a small valid input, spoils one thing, runs the
// real rigcal and asserts exit status 2, a message naming the file and the line or key, and that nothing was
// written or overwritten: the whole work folder (inputs and a previous output folder) hashes the same before and
// after, hidden entries included.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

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
using testing_run::RunRigcal;
using testing_run::SetField;
using testing_run::Snapshot;
using testing_run::TextFile;

const std::string kSource = RIGCAL_SOURCE_DIR;
const std::string kOpencvImages = "/usr/share/doc/opencv-doc/examples/data";

// A result.yaml that compare and export accept.
Result SmallResult() {
  Result r;
  r.method = "joint";
  for (auto [n, v, u] : {std::tuple<const char*, double, const char*>{"camera.fx", 600.0, "px"},
                         {"camera.fy", 601.0, "px"},
                         {"camera.cx", 320.0, "px"},
                         {"camera.cy", 240.0, "px"},
                         {"camera.k1", 0.01, ""},
                         {"camera.k2", -0.002, ""},
                         {"camera.p1", 0.0, ""},
                         {"camera.p2", 0.0, ""},
                         {"camera.k3", 0.0, ""},
                         {"clock.offset", -2.5, "s"}}) {
    Estimate e;
    e.name = n;
    e.value = v;
    e.sigma = 0.01;
    e.unit = u;
    r.estimates.push_back(e);
  }
  return r;
}

class BadCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing_io::MakeTempDir();
    ASSERT_FALSE(root_.empty());
    fs::create_directories(Data());
    Dataset d = testing_io::MakeSmallDataset();
    WriteDataset(d, Data());
    WriteResult(SmallResult(), Result1());
    // A previous output folder, which a failed command must leave as it is.
    fs::create_directories(Out() + "/old");
    WriteText(Out() + "/result.yaml", "format: rigcal-result-1\n# a previous output\n");
    WriteText(Out() + "/old/notes.txt", "kept\n");
  }
  void TearDown() override {
    for (const auto& e : fs::recursive_directory_iterator(root_))  // FIFOs and read-only bits do not stop removal
      if (e.is_fifo()) fs::remove(e.path());
    fs::remove_all(root_);
  }
  std::string Data() const { return root_ + "/data"; }
  std::string Yaml() const { return Data() + "/problem.yaml"; }
  std::string Out() const { return root_ + "/out"; }
  std::string Result1() const { return root_ + "/result.yaml"; }

  // Runs rigcal; exit status 2, every entry of `named` in the message, the work folder unchanged.
  void ExpectRejected(const std::vector<std::string>& args, const std::vector<std::string>& named) {
    const auto before = Snapshot(root_);
    const RunOutput r = RunRigcal(args, 120);
    std::string last = r.err;
    while (!last.empty() && last.back() == '\n') last.pop_back();
    last = last.substr(last.rfind('\n') == std::string::npos ? 0 : last.rfind('\n') + 1);
    std::printf("    %s\n", last.c_str());  // the message a user sees (the catalogue in the README)
    EXPECT_EQ(r.status, 2) << (r.status == -2 ? "timed out (hangs?)\n" : "") << r.err;
    for (const auto& n : named) EXPECT_NE(r.err.find(n), std::string::npos) << "the message lacks '" << n << "':\n" << r.err;
    EXPECT_EQ(Snapshot(root_), before) << "something was written or changed";
  }
  std::vector<std::string> Solve(const std::string& config = "joint.yaml") const {
    return {"solve", Yaml(), "--config", kSource + "/configs/" + config, "--out", Out(), "--quiet"};
  }
  void EditLine(const std::string& file, int line, int field, const std::string& value) {
    TextFile t(Data() + "/" + file);
    SetField(&t, line, field, value);
    t.Save();
  }
  void SetYaml(const std::string& prefix, const std::string& line) {
    testing_run::ReplaceLineStartingWith(Yaml(), prefix, line);
  }

  std::string root_;
};

// ---- files that are not what they should be ----

TEST_F(BadCommand, SolveWithAFolderWhereProblemYamlShouldBe) {
  const std::string dir = Data() + "/nested/problem.yaml";
  fs::create_directories(dir);
  ExpectRejected({"solve", dir, "--out", Out()}, {"nested/problem.yaml", "is a folder"});
}

// Root reads files whatever their mode bits, so "unreadable" is made with a FIFO: opening it for reading would
// block for ever; the reader must refuse it (a named pipe, a device) instead of hanging.
TEST_F(BadCommand, SolveWithAFifoForTheImuFileDoesNotHang) {
  fs::remove(Data() + "/imu0.csv");
  ASSERT_EQ(mkfifo((Data() + "/imu0.csv").c_str(), 0644), 0);
  ExpectRejected(Solve(), {"imu0.csv", "imu.file", "not a regular file"});
}

TEST_F(BadCommand, StepwiseWithAFolderForTheRobotFile) {
  fs::remove(Data() + "/robot_poses.csv");
  fs::create_directories(Data() + "/robot_poses.csv");
  ExpectRejected({"stepwise", Yaml(), "--out", Out(), "--quiet"}, {"robot_poses.csv", "robot.file"});
}

TEST_F(BadCommand, EmptyProblemYaml) {
  WriteText(Yaml(), "");
  ExpectRejected(Solve(), {"problem.yaml", "empty"});
}

TEST_F(BadCommand, BinaryFileAsProblemYaml) {
  const std::string png = std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
  WriteText(Yaml(), png + std::string(200, '\x07'));
  ExpectRejected(Solve(), {"problem.yaml"});
}

// ---- output folders ----

// /proc accepts no new folder, not even from root: an output folder that cannot be created.
TEST_F(BadCommand, OutputFolderUnderAReadOnlyPath) {
  ExpectRejected({"solve", Yaml(), "--config", kSource + "/configs/joint.yaml", "--out", "/proc/rigcal_test/out"},
                 {"/proc/rigcal_test/out", "cannot create"});
  EXPECT_FALSE(fs::exists("/proc/rigcal_test"));
}

TEST_F(BadCommand, OutputFolderThatIsAFile) {
  ExpectRejected({"export-dataset", Yaml(), "--format", "euroc", "--out", Out() + "/result.yaml"},
                 {"out/result.yaml", "not a folder"});
}

TEST_F(BadCommand, ExportOverItsOwnResult) {
  ExpectRejected({"export", Result1(), "--format", "opencv", "--width", "640", "--height", "480", "--out", Result1()},
                 {"result.yaml", "input"});
}

// ---- results and configurations of another kind ----

TEST_F(BadCommand, CompareAResultOfAnotherFormatVersion) {
  TextFile t(Result1());
  t.Line(t.Find("format:")) = "format: rigcal-result-9";
  t.Save();
  ExpectRejected({"compare", Result1(), Result1(), "--out", Out()}, {"result.yaml", "key format", "rigcal-result-9"});
}

TEST_F(BadCommand, ExportAResultOfAnotherFormatVersion) {
  TextFile t(Result1());
  t.Line(t.Find("format:")) = "format: rigcal-result-2";
  t.Save();
  ExpectRejected({"export", Result1(), "--format", "ros", "--width", "640", "--height", "480", "--out",
                  Out() + "/cam.yaml"},
                 {"result.yaml", "key format"});
}

TEST_F(BadCommand, CompareWithAResultAsTheTruth) {
  ExpectRejected({"compare", Result1(), Result1(), "--truth", Result1(), "--out", Out()}, {"result.yaml", "format"});
}

TEST_F(BadCommand, SolveWithTheStepwiseConfiguration) {
  ExpectRejected(Solve("stepwise.yaml"), {"stepwise.yaml", "key "});
}

TEST_F(BadCommand, StepwiseWithTheJointConfiguration) {
  ExpectRejected({"stepwise", Yaml(), "--config", kSource + "/configs/joint.yaml", "--out", Out(), "--quiet"},
                 {"joint.yaml", "key "});
}

TEST_F(BadCommand, MontecarloWithASolverConfigurationAsTheExperiment) {
  ExpectRejected({"montecarlo", kSource + "/configs/joint.yaml", "--runs", "2", "--out", Out(), "--quiet"},
                 {"joint.yaml", "key "});
}

TEST_F(BadCommand, SimulateWithAZeroCameraRate) {
  const std::string cfg = root_ + "/sim.yaml";
  WriteText(cfg, ReadText(kSource + "/configs/sim/seed_protocol_tiny.yaml"));
  TextFile t(cfg);
  t.Line(t.Find("  camera:")) = "  camera: 0";
  t.Save();
  ExpectRejected({"simulate", cfg, "--out", Out(), "--quiet"}, {"sim.yaml", "key rates.camera"});
}

// ---- datasets that pass the format checks but cannot be solved ----

TEST_F(BadCommand, CameraOnlySolveOfADatasetWithOneImage) {
  TextFile t(Data() + "/cam0_corners.csv");
  const std::string first = t.Line(2).substr(0, t.Line(2).find(','));
  std::vector<std::string> keep = {t.Line(1)};
  for (size_t i = 1; i < t.lines.size(); ++i)
    if (t.lines[i].rfind(first + ",", 0) == 0) keep.push_back(t.lines[i]);
  t.lines = keep;
  t.Save();
  ExpectRejected(Solve("camera_only.yaml"), {"cam0_corners.csv", "at least 3 images", "has 1"});
}

// Stamps in microseconds: 1000 times too small for nanoseconds, the IMU then covers 1 ms of a recording whose
// camera covers 0.2 s (and ends 1.7e18 ns before it).
TEST_F(BadCommand, ImuStampsInMicroseconds) {
  TextFile t(Data() + "/imu0.csv");
  for (int i = 2; i <= static_cast<int>(t.lines.size()); ++i) {
    const std::string s = t.Line(i).substr(0, t.Line(i).find(','));
    SetField(&t, i, 0, std::to_string(std::stoll(s) / 1000));
  }
  t.Save();
  ExpectRejected(Solve(), {"imu0.csv", "line 2", "microseconds"});
}

// A robot stream that jumps by three years (a controller clock reset): a spline over it would need 2e9 knots.
TEST_F(BadCommand, RobotStreamThatJumpsByYears) {
  TextFile t(Data() + "/robot_poses.csv");
  const int last = static_cast<int>(t.lines.size());
  const std::string s = t.Line(last).substr(0, t.Line(last).find(','));
  SetField(&t, last, 0, std::to_string(std::stoll(s) + 3LL * 365 * 86400 * 1'000'000'000LL));
  t.Save();
  ExpectRejected(Solve(), {"robot_poses.csv", "line " + std::to_string(last), "gap"});
}

TEST_F(BadCommand, TenMegabyteLineInTheRobotFile) {
  TextFile t(Data() + "/robot_poses.csv");
  SetField(&t, 3, 1, "0." + std::string(10'000'000, '1'));
  t.Save();
  ExpectRejected(Solve(), {"robot_poses.csv", "line 3", "bytes (at most 65536)"});
}

TEST_F(BadCommand, HugeButFiniteRobotPosition) {
  EditLine("robot_poses.csv", 4, 2, "1e308");
  ExpectRejected(Solve(), {"robot_poses.csv", "line 4", "1e+308"});
}

TEST_F(BadCommand, InfiniteGyroSampleThroughExportDataset) {
  EditLine("imu0.csv", 5, 1, "inf");
  ExpectRejected({"export-dataset", Yaml(), "--format", "euroc", "--out", Out()}, {"imu0.csv", "line 5"});
}

TEST_F(BadCommand, DuplicateTargetIdThroughCameraOnlySolve) {
  TextFile t(Data() + "/cam0_corners.csv");
  SetField(&t, 3, 1, t.Line(2).substr(t.Line(2).find(',') + 1, t.Line(2).find(',', t.Line(2).find(',') + 1) -
                                                                   t.Line(2).find(',') - 1));
  t.Save();
  ExpectRejected(Solve("camera_only.yaml"), {"cam0_corners.csv", "line 3", "duplicate"});
}

TEST_F(BadCommand, CornersBeyondTheImageSizeThroughStepwise) {
  SetYaml("  width:", "  width: 100");
  ExpectRejected({"stepwise", Yaml(), "--out", Out(), "--quiet"}, {"cam0_corners.csv", "line "});
}

TEST_F(BadCommand, AbsurdImageSize) {
  SetYaml("  width:", "  width: 2000000000");
  ExpectRejected(Solve(), {"problem.yaml", "key camera.width"});
}

// ---- importers ----

// Every image truncated to its first 2 kB (the JPEG header survives, the data does not).
TEST_F(BadCommand, ImportImagesOfWhichEveryOneIsTruncated) {
  const std::string dir = root_ + "/images";
  fs::create_directories(dir);
  int n = 0;
  for (const auto& e : fs::directory_iterator(kOpencvImages)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("left0", 0) != 0 || e.path().extension() != ".jpg") continue;
    WriteText(dir + "/" + f, ReadText(e.path().string()).substr(0, 2048));
    ++n;
  }
  ASSERT_GE(n, 5) << "no opencv-doc sample images in " << kOpencvImages;
  ExpectRejected({"import", "images", dir, "--chessboard", "9x6", "--square", "0.025", "--out", Out(), "--quiet"},
                 {"images", "found in none of the 9 images"});
}

TEST_F(BadCommand, ImportImagesOfWhichEveryOneIsNoImage) {
  const std::string dir = root_ + "/images";
  fs::create_directories(dir);
  for (int i = 0; i < 4; ++i) WriteText(dir + "/im" + std::to_string(i) + ".png", "not a png\n");
  ExpectRejected({"import", "images", dir, "--chessboard", "9x6", "--square", "0.025", "--out", Out(), "--quiet"},
                 {"images", "no readable image"});
}

// EuRoC/ASL cam0/data.csv listing two images with the same stamp.
TEST_F(BadCommand, ImportEurocWithTwoImagesOfOneStamp) {
  const std::string src = root_ + "/asl";
  ASSERT_EQ(RunRigcal({"export-dataset", Yaml(), "--format", "euroc", "--out", src}).status, 0);
  TextFile t(src + "/mav0/cam0/data.csv");
  SetField(&t, 3, 0, t.Line(2).substr(0, t.Line(2).find(',')));
  t.Save();
  ExpectRejected({"import", "euroc", src, "--out", Out(), "--quiet"}, {"mav0/cam0/data.csv", "line 3"});
}

TEST_F(BadCommand, ImportBouguetWithAPointIndexTwice) {
  const std::string src = root_ + "/bouguet";
  fs::create_directories(src);
  std::string csv = "# image,point,X_mm,Y_mm,Z_mm,u_px,v_px\n";
  for (int img = 1; img <= 3; ++img)
    for (int k = 0; k < 6; ++k)
      csv += "Image" + std::to_string(img) + ".tif," + std::to_string(img == 2 && k == 5 ? 4 : k) + "," +
             std::to_string(30 * (k % 3)) + "," + std::to_string(30 * (k / 3)) + ",0," + std::to_string(100 + 20 * k) +
             "," + std::to_string(80 + 10 * img + 20 * (k / 3)) + "\n";
  WriteText(src + "/corners.csv", csv);
  ExpectRejected({"import", "bouguet", src, "--size", "640x480", "--out", Out(), "--quiet"},
                 {"corners.csv", "line 13", "point 4"});
}

TEST_F(BadCommand, ReportOfAFolderWithoutAResult) {
  const std::string dir = root_ + "/empty_result";
  fs::create_directories(dir);
  ExpectRejected({"report", dir}, {"empty_result", "result.yaml"});
}

}  // namespace
}  // namespace rigcal
