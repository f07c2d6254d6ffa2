#include "rigcal/solver/calib_state.h"

#include <algorithm>

#include "rigcal/models/imu_model.h"

namespace rigcal {

namespace {
Pose MakePose(const double* q, const double* p) {
  return Pose(QuatFromArray(q), Eigen::Vector3d(p[0], p[1], p[2]));
}
void Add(std::vector<Estimate>* out, const std::string& name, double value, const char* unit) {
  Estimate e;
  e.name = name;
  e.value = value;
  e.unit = unit;
  out->push_back(e);
}
void AddPose(std::vector<Estimate>* out, const std::string& prefix, const Pose& T) {
  const Eigen::Vector3d r = T.RotVec();
  Add(out, prefix + ".tx", T.p.x(), "m");
  Add(out, prefix + ".ty", T.p.y(), "m");
  Add(out, prefix + ".tz", T.p.z(), "m");
  Add(out, prefix + ".rx", r.x(), "rad");
  Add(out, prefix + ".ry", r.y(), "rad");
  Add(out, prefix + ".rz", r.z(), "rad");
}
}  // namespace

Pose CalibState::T_tool_cam() const { return MakePose(q_tool_cam, p_tool_cam); }
Pose CalibState::T_base_target() const { return MakePose(q_base_target, p_base_target); }
Pose CalibState::T_cam_imu() const { return MakePose(q_cam_imu, p_cam_imu); }

void CalibState::SetPose(const Pose& T, double* q, double* p) const {
  q[0] = T.q.x();
  q[1] = T.q.y();
  q[2] = T.q.z();
  q[3] = T.q.w();
  for (int i = 0; i < 3; ++i) p[i] = T.p[i];
}

Eigen::Vector3d CalibState::GravityBase() const { return GravityFromTilt(gravity_tilt, gravity_magnitude); }

std::vector<Estimate> StateEstimates(const CalibState& s, bool with_camera, bool with_imu, bool with_robot) {
  std::vector<Estimate> out;
  if (with_camera) {
    const int n = s.lens == LensModel::kEquidistant ? 8 : 9;
    for (int i = 0; i < n; ++i)
      Add(&out, std::string("camera.") + IntrinsicName(s.lens, i), s.intrinsics[i], i < 4 ? "px" : "1");
    if (with_robot) {
      AddPose(&out, "T_tool_cam", s.T_tool_cam());
      AddPose(&out, "T_base_target", s.T_base_target());
    }
  }
  if (with_imu) {
    AddPose(&out, "T_cam_imu", s.T_cam_imu());
    static const char* kA[] = {"M00", "M10", "M11", "M20", "M21", "M22"};
    for (int i = 0; i < 6; ++i) Add(&out, std::string("imu.accel.") + kA[i], s.accel_M[i], "1");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        Add(&out, "imu.gyro.M" + std::to_string(r) + std::to_string(c), s.gyro_M[3 * r + c], "1");
    static const char* kXyz[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) Add(&out, std::string("imu.accel.bias.") + kXyz[i], s.accel_bias[i], "m/s^2");
    for (int i = 0; i < 3; ++i) Add(&out, std::string("imu.gyro.bias.") + kXyz[i], s.gyro_bias[i], "rad/s");
    const Eigen::Vector3d g = s.GravityBase();
    for (int i = 0; i < 3; ++i) Add(&out, std::string("gravity.") + kXyz[i], g[i], "m/s^2");
  }
  Add(&out, "clock.offset", s.AbsoluteOffset(), "s");
  Add(&out, "clock.drift", s.clock[1], "1");
  Add(&out, "clock.camera_latency", s.clock[2], "s");
  return out;
}

bool InterpolateRobot(const std::vector<RobotPose>& robot, const CalibState& s, double t, Pose* T) {
  if (robot.empty()) return false;
  const double t_first = s.RobotTime(robot.front().stamp_ns), t_last = s.RobotTime(robot.back().stamp_ns);
  if (t < t_first || t > t_last) return false;
  auto it = std::lower_bound(robot.begin(), robot.end(), t,
                             [&](const RobotPose& p, double tt) { return s.RobotTime(p.stamp_ns) < tt; });
  if (it == robot.begin()) {
    *T = it->T_base_tool;
    return true;
  }
  const RobotPose& b = *it;
  const RobotPose& a = *(it - 1);
  const double ta = s.RobotTime(a.stamp_ns), tb = s.RobotTime(b.stamp_ns);
  *T = Interpolate(a.T_base_tool, b.T_base_tool, tb > ta ? (t - ta) / (tb - ta) : 0.0);
  return true;
}

}  // namespace rigcal
