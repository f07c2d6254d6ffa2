// The problem a dataset calls for (problem_choice.h).
#include "rigcal/solver/problem_choice.h"

#include "rigcal/core/error.h"

namespace rigcal {

ProblemChoice ChooseProblem(const Dataset& d) {
  const bool robot = d.has_robot(), stations = robot && d.robot_discrete;
  const bool camera = d.has_camera(), imu = d.has_imu(), poses = d.has_target_poses();
  std::string holds;
  auto add = [&holds](bool has, const char* what) {
    if (has) holds += (holds.empty() ? "" : " + ") + std::string(what);
  };
  add(robot, stations ? "robot stations" : "robot poses");
  add(camera, "images");
  add(imu, "IMU");
  add(poses, "camera-from-target poses");
  if (holds.empty()) holds = "nothing";
  const std::string file = d.problem_file.empty() ? "dataset" : d.problem_file;
  if (d.rig == "eye_to_hand") {
    if (stations && poses && !camera && !imu) return {"pose_pairs", "pose_pairs.yaml", holds};
    if (robot && !stations && poses && !camera && !imu) return {"pose_only", "pose_only.yaml", holds};
    if (stations && camera && !imu) return {"hand_eye", "hand_eye.yaml", holds};
    if (robot && !stations && camera && imu) return {"joint", "joint.yaml", holds};
    throw InputError(file, "key rig",
                     "an eye_to_hand dataset is solved from robot stations and images (configs/hand_eye.yaml), "
                     "robot stations and camera-from-target poses (configs/pose_pairs.yaml), robot and "
                     "camera-from-target pose streams (configs/pose_only.yaml) or continuous robot poses, images "
                     "and an IMU on the tool (configs/joint.yaml); this one holds " +
                         holds);
  }
  if (stations && poses && !camera && !imu) return {"pose_pairs", "pose_pairs.yaml", holds};
  if (robot && !stations && poses && !camera && !imu) return {"pose_only", "pose_only.yaml", holds};
  if (stations && camera && !imu) return {"hand_eye", "hand_eye.yaml", holds};
  if (robot && !stations && camera && imu) return {"joint", "joint.yaml", holds};
  if (!robot && camera && imu) return {"camera_imu", "camera_imu.yaml", holds};
  if (!robot && camera && !imu && !poses) return {"camera_only", "camera_only.yaml", holds};
  throw InputError(file, "",
                   "no problem fits what this dataset holds (" + holds +
                       "): joint needs robot poses, "
                       "images and an IMU; camera_imu images and an IMU; camera_only images; hand_eye robot "
                       "stations and images; pose_only robot poses and camera-from-target poses; pose_pairs "
                       "robot stations and camera-from-target poses. Pass --config to choose one");
}

}  // namespace rigcal
