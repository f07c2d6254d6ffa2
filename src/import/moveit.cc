// moveit importer (conventions in rigcal/import/moveit.h).
#include "rigcal/import/moveit.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>

#include "rigcal/core/error.h"

namespace rigcal {

namespace fs = std::filesystem;

namespace {

constexpr int64_t kSecond = 1000000000LL;

// Sample k's matrix `which` (0 eef_wrt_world, 1 obj_wrt_sensor) as a pose; InputError naming the sample.
Pose ReadMatrix(const YAML::Node& m, const std::string& file, size_t k, int which) {
  const std::string where = "sample " + std::to_string(k) + (which == 0 ? " (eef_wrt_world)" : " (obj_wrt_sensor)");
  if (!m.IsSequence() || m.size() != 4) throw InputError(file, where, "expected a 4 x 4 matrix given row by row");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    if (!m[r].IsSequence() || m[r].size() != 4)
      throw InputError(file, where, "row " + std::to_string(r) + " is not 4 numbers");
    for (int c = 0; c < 4; ++c) {
      double v;
      try {
        v = m[r][c].as<double>();
      } catch (const YAML::Exception&) {
        throw InputError(file, where, "entry (" + std::to_string(r) + ", " + std::to_string(c) + ") is not a number");
      }
      if (!std::isfinite(v))
        throw InputError(file, where, "entry (" + std::to_string(r) + ", " + std::to_string(c) + ") is not finite");
      M(r, c) = v;
    }
  }
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw InputError(file, where, "the last row is not 0 0 0 1");
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-6 || R.determinant() < 0)
    throw InputError(file, where, "the rotation block is not a rotation (|R^T R - I| = " + std::to_string(orth) + ")");
  return Pose(Eigen::Quaterniond(R).normalized(), M.topRightCorner<3, 1>());
}

}  // namespace

ImportOutput ImportMoveit(const std::string& src, const ImportOptions& o, const std::string& rig) {
  if (rig != "eye_to_hand" && rig != "eye_in_hand")
    throw InputError("command line", "--rig",
                     "moveit: say the rig: --rig eye_to_hand (camera fixed, target on the "
                     "tool) or --rig eye_in_hand (camera on the tool)");
  const std::string file = fs::is_directory(src) ? (fs::path(src) / "pose_samples.json").string() : src;
  if (!fs::is_regular_file(file)) throw InputError(file, "", "MoveIt's pose samples (a JSON file) not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file);  // JSON is YAML's flow style
  } catch (const YAML::Exception& e) {
    throw InputError(file, "line " + std::to_string(e.mark.line + 1), "not valid JSON: " + e.msg);
  }
  if (!root.IsSequence() || root.size() == 0) throw InputError(file, "", "expected a JSON array of pose samples");
  ImportOutput out;
  out.format = "moveit";
  out.source = src;
  out.inputs = {file};
  Dataset& d = out.dataset;
  d.name = !o.name.empty() ? o.name : fs::path(file).parent_path().filename().string();
  d.target.type = "";  // no corners: no target section
  d.robot_discrete = true;
  d.rig = rig;
  for (size_t k = 0; k < root.size(); ++k) {
    const YAML::Node s = root[k];
    if (!s.IsSequence() || s.size() != 2)
      throw InputError(file, "sample " + std::to_string(k), "expected a pair [eef_wrt_world, obj_wrt_sensor]");
    const int64_t stamp = static_cast<int64_t>(k) * kSecond;
    d.robot.push_back(RobotPose{stamp, ReadMatrix(s[0], file, k, 0)});
    d.target_poses.push_back(TargetPoseObs{stamp, ReadMatrix(s[1], file, k, 1)});
  }
  out.stamps_note = "sample k of the file stamped k * 1 s on both clocks (stations; pairs matched by stamp)";
  out.notes.push_back(
      "eef_wrt_world -> robot_poses.csv (T_base_tool), obj_wrt_sensor -> cam0_target_poses.csv "
      "(T_cam_target), " +
      std::to_string(d.robot.size()) + " stations; rig " + rig);
  return out;
}

}  // namespace rigcal
