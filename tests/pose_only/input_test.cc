// The camera-from-target pose stream in the dataset (cam0_target_poses.csv): written and read back bit for bit,
// a dataset of robot + target poses alone is valid, and each bad input (NaN, non-unit quaternion, a stamp that
// does not increase, an empty stream) makes `rigcal validate` exit 2 naming the file and line, writing nothing.
// Also: ETH decimal-second stamps to ns exactly, and `rigcal solve --config configs/pose_only.yaml` end to end.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pose_only_sim.h"
#include "rigcal/core/error.h"
#include "rigcal/import/ethz.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/pose_only.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

struct RunOutput {
  int status = -1;
  std::string out;
};

RunOutput RunRigcal(const std::string& args) {
  const std::string cmd = std::string("'") + RIGCAL_BINARY + "' " + args + " 2>&1";
  RunOutput r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string Fresh(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("rigcal_pose_only_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string ReadText(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Dataset SmallDataset() {
  testing_pose::SimTruth t;
  t.duration = 4.0;
  return testing_pose::MakeSimDataset(t, 9);
}

TEST(TargetPoses, WrittenAndReadBackBitForBitWithoutATargetSection) {
  const std::string dir = Fresh("roundtrip");
  const Dataset d = SmallDataset();
  WriteDataset(d, dir);
  const std::string yaml = ReadText(dir + "/problem.yaml");
  EXPECT_EQ(yaml.find("target:"), std::string::npos);
  EXPECT_NE(yaml.find("target_poses:"), std::string::npos);
  const Dataset r = LoadDataset(dir + "/problem.yaml");
  EXPECT_EQ(r.target.type, "");
  EXPECT_FALSE(r.has_camera());
  ASSERT_EQ(r.target_poses.size(), d.target_poses.size());
  for (size_t i = 0; i < d.target_poses.size(); ++i) {
    EXPECT_EQ(r.target_poses[i].stamp_ns, d.target_poses[i].stamp_ns);
    EXPECT_EQ(r.target_poses[i].T_cam_target.p, d.target_poses[i].T_cam_target.p);
    EXPECT_EQ(r.target_poses[i].T_cam_target.q.coeffs(), d.target_poses[i].T_cam_target.q.coeffs());
  }
  EXPECT_EQ(RunRigcal("validate '" + dir + "/problem.yaml'").status, 0);
  fs::remove_all(dir);
}

// Replaces line `line` (1-based) of the target poses CSV and expects exit 2 naming the file and that line.
void ExpectBad(const std::string& name, int line, const std::string& replacement, const std::string& what) {
  const std::string dir = Fresh(name);
  WriteDataset(SmallDataset(), dir);
  const std::string csv = dir + "/cam0_target_poses.csv";
  std::vector<std::string> lines;
  {
    std::stringstream ss(ReadText(csv));
    std::string l;
    while (std::getline(ss, l)) lines.push_back(l);
  }
  if (line == 0) {
    lines.resize(1);  // header only
  } else {
    lines[line - 1] = replacement;
  }
  {
    std::ofstream out(csv);
    for (const auto& l : lines) out << l << "\n";
  }
  std::vector<std::string> before;
  for (const auto& e : fs::directory_iterator(dir)) before.push_back(e.path().string());
  const RunOutput r = RunRigcal("validate '" + dir + "/problem.yaml'");
  EXPECT_EQ(r.status, 2) << name << ": " << r.out;
  EXPECT_NE(r.out.find("cam0_target_poses.csv"), std::string::npos) << name << ": " << r.out;
  EXPECT_NE(r.out.find("line " + std::to_string(line == 0 ? 2 : line)), std::string::npos) << name << ": " << r.out;
  EXPECT_NE(r.out.find(what), std::string::npos) << name << ": " << r.out;
  std::vector<std::string> after;
  for (const auto& e : fs::directory_iterator(dir)) after.push_back(e.path().string());
  EXPECT_EQ(before.size(), after.size()) << name;
  fs::remove_all(dir);
}

TEST(TargetPoses, BadInputExits2NamingFileAndLine) {
  ExpectBad("nan", 5, "1700000000123000000,nan,0,1,0,0,0,1", "not finite");
  ExpectBad("quat", 4, "1700000000100000000,0,0,1,0,0,0,1.001", "quaternion norm");
  // Line 6's stamp set to that of line 5 (a duplicate) and before it.
  const Dataset d = SmallDataset();
  ExpectBad("dup", 6, std::to_string(d.target_poses[3].stamp_ns) + ",0,0,1,0,0,0,1", "duplicate stamp");
  ExpectBad("back", 6, std::to_string(d.target_poses[0].stamp_ns) + ",0,0,1,0,0,0,1", "strictly increasing");
  ExpectBad("empty", 0, "", "no records");
}

TEST(TargetPoses, CameraWithoutATargetSectionIsStillAnError) {
  const std::string dir = Fresh("notarget");
  WriteDataset(SmallDataset(), dir);
  {
    std::ofstream out(dir + "/problem.yaml", std::ios::app);
    out << "camera: {model: pinhole-radtan, width: 640, height: 480, detections: c.csv}\n";
  }
  EXPECT_THROW(LoadDataset(dir + "/problem.yaml"), InputError);
  fs::remove_all(dir);
}

TEST(EthzImport, DecimalSecondsBecomeNanosecondsExactly) {
  EXPECT_EQ(DecimalSecondsToNs("1487321563.1803279", "f", 1), 1487321563180327900LL);
  EXPECT_EQ(DecimalSecondsToNs("1487321620.0", "f", 1), 1487321620000000000LL);
  EXPECT_EQ(DecimalSecondsToNs("1487321563.68", "f", 1), 1487321563680000000LL);
  EXPECT_EQ(DecimalSecondsToNs("0.0000000015", "f", 1), 2LL);  // rounded half up
  EXPECT_EQ(DecimalSecondsToNs("-1.5", "f", 1), -1500000000LL);
  EXPECT_THROW(DecimalSecondsToNs("1.5e9", "f", 3), InputError);
  EXPECT_THROW(DecimalSecondsToNs("", "f", 3), InputError);
}

TEST(PoseOnlyCommand, SolveWritesResultAndPrintsEstimates) {
  const std::string dir = Fresh("cli");
  testing_pose::SimTruth t;
  t.duration = 12.0;
  WriteDataset(testing_pose::MakeSimDataset(t, 4), dir);
  const std::string out = dir + "/out";
  const RunOutput r = RunRigcal("solve '" + dir + "/problem.yaml' --config '" + std::string(RIGCAL_SOURCE_DIR) +
                          "/configs/pose_only.yaml' --out '" + out + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("clock.offset"), std::string::npos);
  const Result res = ReadResult(out + "/result.yaml");
  EXPECT_EQ(res.method, "pose_only");
  const Estimate* e = res.Find("clock.offset");
  ASSERT_TRUE(e && e->sigma);
  EXPECT_LT(std::abs(e->value - t.offset), 3 * *e->sigma);
  // Without robot poses: exit 2 naming the key, nothing written.
  const std::string dir2 = Fresh("cli2");
  Dataset d = testing_pose::MakeSimDataset(t, 4);
  d.robot.clear();
  WriteDataset(d, dir2);
  const RunOutput r2 = RunRigcal("solve '" + dir2 + "/problem.yaml' --config '" + std::string(RIGCAL_SOURCE_DIR) +
                           "/configs/pose_only.yaml' --out '" + dir2 + "/out'");
  EXPECT_EQ(r2.status, 2) << r2.out;
  EXPECT_NE(r2.out.find("robot"), std::string::npos) << r2.out;
  EXPECT_FALSE(fs::exists(dir2 + "/out"));
  fs::remove_all(dir);
  fs::remove_all(dir2);
}


// covariance.method: block_jackknife and its block length are read; a non-positive block length is an InputError
// naming the key.
TEST(PoseOnlyConfigFile, ReadsBlockJackknifeAndRejectsABadBlockLength) {
  const std::string dir = (fs::temp_directory_path() / "rigcal_pose_only_cfg").string();
  fs::create_directories(dir);
  const std::string f = dir + "/c.yaml";
  {
    std::ofstream out(f);
    out << "format: rigcal-pose-only-1\ncovariance:\n  method: block_jackknife\n  block_jackknife_s: 2.5\n";
  }
  const PoseOnlyConfig c = LoadPoseOnlyConfig(f);
  EXPECT_EQ(c.covariance, rigcal::PoseCovariance::kBlockJackknife);
  EXPECT_DOUBLE_EQ(c.jackknife_block_s, 2.5);
  {
    std::ofstream out(f);
    out << "format: rigcal-pose-only-1\ncovariance:\n  method: block_jackknife\n  block_jackknife_s: 0\n";
  }
  try {
    LoadPoseOnlyConfig(f);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("block_jackknife_s"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rigcal
