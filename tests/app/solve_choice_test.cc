// `rigcal solve P` without --config: the problem chosen from what the dataset holds (solver/problem_choice.h).
// The choice itself on datasets of each content, then the real command on real datasets of four problems (the
// joint and camera_imu solves take minutes; their choice is checked on the datasets and by the message the
// command prints before it solves, which the bad-input case below shows is printed first).
#include <gtest/gtest.h>

#include <filesystem>

#include "../import/import_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/io/result.h"
#include "rigcal/solver/problem_choice.h"

namespace rigcal {
namespace {

using rigcal_import_test::FreshDir;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::SharedData;
namespace fs = std::filesystem;

Dataset Holding(bool robot, bool discrete, bool images, bool imu, bool poses) {
  Dataset d;
  if (robot) d.robot.push_back(RobotPose{});
  d.robot_discrete = discrete;
  if (images) d.images.push_back(ImageObs{});
  if (imu) d.imu.push_back(ImuSample{});
  if (poses) d.target_poses.push_back(TargetPoseObs{});
  return d;
}

TEST(SolveChoice, EachContentGetsItsProblem) {
  EXPECT_EQ(ChooseProblem(Holding(true, false, true, true, false)).problem, "joint");
  EXPECT_EQ(ChooseProblem(Holding(false, false, true, true, false)).problem, "camera_imu");
  EXPECT_EQ(ChooseProblem(Holding(false, false, true, false, false)).problem, "camera_only");
  EXPECT_EQ(ChooseProblem(Holding(true, true, true, false, false)).problem, "hand_eye");
  EXPECT_EQ(ChooseProblem(Holding(true, false, false, false, true)).problem, "pose_only");
  EXPECT_EQ(ChooseProblem(Holding(true, true, false, false, true)).problem, "pose_pairs");
  EXPECT_EQ(ChooseProblem(Holding(true, true, true, false, false)).config, "hand_eye.yaml");
  Dataset e2h = Holding(true, true, false, false, true);
  e2h.rig = "eye_to_hand";
  EXPECT_EQ(ChooseProblem(e2h).problem, "pose_pairs");
  Dataset e2h_stations = Holding(true, true, true, false, false);
  e2h_stations.rig = "eye_to_hand";
  EXPECT_EQ(ChooseProblem(e2h_stations).problem, "hand_eye");
  Dataset e2h_streams = Holding(true, false, false, false, true);
  e2h_streams.rig = "eye_to_hand";
  EXPECT_EQ(ChooseProblem(e2h_streams).problem, "pose_only");
  // Continuous motion, images and an IMU on the tool with the target: the joint problem.
  Dataset e2h_joint = Holding(true, false, true, true, false);
  e2h_joint.rig = "eye_to_hand";
  EXPECT_EQ(ChooseProblem(e2h_joint).problem, "joint");
}

TEST(SolveChoice, ContentsNoProblemFitsAreBadInputNamingWhatTheDatasetHolds) {
  Dataset imu_only = Holding(false, false, false, true, false);
  imu_only.problem_file = "x/problem.yaml";
  try {
    ChooseProblem(imu_only);
    ADD_FAILURE() << "an IMU alone was given a problem";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x/problem.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(IMU)"), std::string::npos) << e.what();
  }
  // Eye-to-hand with images alone (no robot): no eye-to-hand problem fits; the message names the key.
  Dataset e2h = Holding(false, false, true, false, false);
  e2h.rig = "eye_to_hand";
  e2h.problem_file = "y/problem.yaml";
  try {
    ChooseProblem(e2h);
    ADD_FAILURE() << "an eye-to-hand dataset without a robot was given a problem";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("y/problem.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("key rig"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("this one holds images"), std::string::npos) << e.what();
  }
}

// The real command: import, then `solve` without --config; the message names the problem and result.yaml's
// method is that problem's.
void ExpectChosen(const std::string& import_args, const std::string& name, const std::string& method) {
  const std::string data = FreshDir("choice_data_" + name), out = FreshDir("choice_out_" + name);
  ASSERT_EQ(RunRigcal("import " + import_args + " --out " + data + " --quiet"), 0) << import_args;
  std::string said;
  ASSERT_EQ(RunRigcal("solve " + data + "/problem.yaml --out " + out, &said), 0) << said;
  EXPECT_NE(said.find("solving the " + name + " problem with"), std::string::npos) << said;
  EXPECT_EQ(ReadResult(out + "/result.yaml").method, method);
}

TEST(SolveChoice, CameraOnlyDatasetIsSolvedAsCameraOnly) {
  if (!fs::exists(SharedData("bouguet_calib_example"))) GTEST_SKIP() << "no Bouguet data";
  ExpectChosen("bouguet " + SharedData("bouguet_calib_example"), "camera_only", "camera_only");
}

TEST(SolveChoice, StationsWithImagesAreSolvedAsHandEye) {
  if (!fs::exists(SharedData("visp_eye_in_hand"))) GTEST_SKIP() << "no ViSP data";
  ExpectChosen("visp " + SharedData("visp_eye_in_hand"), "hand_eye", "hand_eye");
}

TEST(SolveChoice, RobotAndTargetPoseStreamsAreSolvedAsPoseOnly) {
  if (!fs::exists(SharedData("ethz_robot_arm"))) GTEST_SKIP() << "no ETH data";
  ExpectChosen("ethz " + SharedData("ethz_robot_arm"), "pose_only", "pose_only");
}

TEST(SolveChoice, PosePairsAtStationsAreSolvedAsPosePairs) {
  if (!fs::exists(SharedData("moveit_eye_to_hand"))) GTEST_SKIP() << "no MoveIt data";
  ExpectChosen("moveit " + SharedData("moveit_eye_to_hand") + " --rig eye_to_hand", "pose_pairs", "pose_pairs");
}

// A joint and a camera_imu dataset: the command says its choice before it solves. With a bad output folder (a
// file) the solve stops at once after the message, so the choice is seen without the minutes of the solve.
void ExpectChoiceMessage(const std::string& problem_yaml, const std::string& name) {
  const std::string blocker = FreshDir("choice_blocker_" + name);
  fs::create_directories(blocker);
  rigcal_import_test::WriteText(blocker + "/file", "not a folder");
  std::string said;
  EXPECT_EQ(RunRigcal("solve " + problem_yaml + " --out " + blocker + "/file", &said), 2) << said;
  EXPECT_NE(said.find("solving the " + name + " problem with"), std::string::npos) << said;
}

TEST(SolveChoice, JointAndCameraImuDatasetsAreNamedBeforeTheSolve) {
  const std::string sim = FreshDir("choice_sim");
  ASSERT_EQ(RunRigcal("simulate " + std::string(RIGCAL_SOURCE_DIR) + "/configs/sim/seed_protocol_tiny.yaml --out " +
                      sim + " --quiet"),
            0);
  ExpectChoiceMessage(sim + "/problem.yaml", "joint");
  const std::string april = SharedData("euroc_imu_april");
  if (!fs::exists(april)) GTEST_SKIP() << "no EuRoC data";
  const std::string data = FreshDir("choice_euroc");
  ASSERT_EQ(RunRigcal("import euroc-april " + april + " --out " + data + " --quiet"), 0);
  ExpectChoiceMessage(data + "/problem.yaml", "camera_imu");
}

}  // namespace
}  // namespace rigcal
