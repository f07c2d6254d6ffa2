#include "rigcal/solver/calib_state.h"

#include <algorithm>
#include <cmath>

#include "rigcal/models/imu_model.h"
#include "rigcal/problem/common.h"

namespace rigcal {

namespace {
void Add(std::vector<Estimate>* out, const std::string& name, double value, const char* unit) {
  AppendEstimate(out, name, value, unit);
}
void AddPose(std::vector<Estimate>* out, const std::string& prefix, const Pose& T) {
  AppendPoseEstimates(out, prefix, T);
}
}  // namespace

void AppendEstimate(std::vector<Estimate>* out, const std::string& name, double value, const char* unit) {
  Estimate e;
  e.name = name;
  e.value = value;
  e.unit = unit;
  out->push_back(e);
}

void AppendPoseEstimates(std::vector<Estimate>* out, const std::string& prefix, const Pose& T) {
  const Eigen::Vector3d r = T.RotVec();
  AppendEstimate(out, prefix + ".tx", T.p.x(), "m");
  AppendEstimate(out, prefix + ".ty", T.p.y(), "m");
  AppendEstimate(out, prefix + ".tz", T.p.z(), "m");
  AppendEstimate(out, prefix + ".rx", r.x(), "rad");
  AppendEstimate(out, prefix + ".ry", r.y(), "rad");
  AppendEstimate(out, prefix + ".rz", r.z(), "rad");
}

Pose CalibState::T_tool_cam() const { return GetPose(q_tool_cam, p_tool_cam); }
Pose CalibState::T_base_target() const { return GetPose(q_base_target, p_base_target); }
Pose CalibState::T_cam_imu() const { return GetPose(q_cam_imu, p_cam_imu); }
Pose ExtraCamera::T_cam0_cam() const { return GetPose(q_cam0_cam, p_cam0_cam); }

const char* CalibState::SlotName(int slot) const {
  static const char* kEyeInHand[3] = {"T_tool_cam", "T_base_target", "T_cam_imu"};
  static const char* kEyeToHand[3] = {"T_base_cam", "T_tool_target", "T_target_imu"};
  return (eye_to_hand ? kEyeToHand : kEyeInHand)[slot];
}

void CalibState::SetPose(const Pose& T, double* q, double* p) const { rigcal::SetPose(T, q, p); }

Eigen::Vector3d CalibState::GravityBase() const { return GravityFromTilt(gravity_tilt, gravity_magnitude); }

void BiasWalk::Locate(double t, int* k, double* lambda) const {
  const int n = knots();
  if (n < 2) {
    *k = 0;
    *lambda = 0;
    return;
  }
  const double x = (t - t0) / dt;
  int i = static_cast<int>(std::floor(x));
  i = std::clamp(i, 0, n - 2);
  *k = i;
  *lambda = std::clamp(x - i, 0.0, 1.0);
}

namespace {

Eigen::Vector3d WalkValue(const BiasWalk& w, const double* knot0, double t) {
  const Eigen::Vector3d b0(knot0[0], knot0[1], knot0[2]);
  if (!w.on()) return b0;
  int k;
  double l;
  w.Locate(t, &k, &l);
  const double* a = k == 0 ? knot0 : w.rest[k - 1].data();
  const double* b = w.rest[k].data();
  return (1 - l) * Eigen::Vector3d(a[0], a[1], a[2]) + l * Eigen::Vector3d(b[0], b[1], b[2]);
}

}  // namespace

Eigen::Vector3d CalibState::GyroBiasAt(double t_pc) const { return WalkValue(gyro_walk, gyro_bias, t_pc); }
Eigen::Vector3d CalibState::AccelBiasAt(double t_pc) const { return WalkValue(accel_walk, accel_bias, t_pc); }

std::vector<Estimate> StateEstimates(const CalibState& s, bool with_camera, bool with_imu, bool with_robot) {
  std::vector<Estimate> out;
  if (with_camera) {
    const int n = s.lens == LensModel::kEquidistant ? 8 : 9;
    for (int i = 0; i < n; ++i)
      Add(&out, std::string("camera.") + IntrinsicName(s.lens, i), s.intrinsics[i], i < 4 ? "px" : "1");
    if (with_robot) {
      AddPose(&out, s.SlotName(0), s.T_tool_cam());
      AddPose(&out, s.SlotName(1), s.T_base_target());
    }
    for (size_t k = 1; k <= s.cams.size(); ++k) {
      const ExtraCamera& cam = s.cams[k - 1];
      const std::string prefix = "cam" + std::to_string(k) + ".";
      const int nk = cam.lens == LensModel::kEquidistant ? 8 : 9;
      for (int i = 0; i < nk; ++i)
        Add(&out, prefix + "camera." + IntrinsicName(cam.lens, i), cam.intrinsics[i], i < 4 ? "px" : "1");
      AddPose(&out, "T_cam0_cam" + std::to_string(k), cam.T_cam0_cam());
    }
  }
  if (with_imu) {
    AddPose(&out, s.SlotName(2), s.T_cam_imu());
    static const char* kA[] = {"M00", "M10", "M11", "M20", "M21", "M22"};
    for (int i = 0; i < 6; ++i) Add(&out, std::string("imu.accel.") + kA[i], s.accel_M[i], "1");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        Add(&out, "imu.gyro.M" + std::to_string(r) + std::to_string(c), s.gyro_M[3 * r + c], "1");
    static const char* kXyz[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) Add(&out, std::string("imu.accel.bias.") + kXyz[i], s.accel_bias[i], "m/s^2");
    for (int i = 0; i < 3; ++i) Add(&out, std::string("imu.gyro.bias.") + kXyz[i], s.gyro_bias[i], "rad/s");
    // With a random walk: the bias at the last knot (the last IMU sample) too; the knots between go to imu_bias.csv.
    if (s.accel_walk.on())
      for (int i = 0; i < 3; ++i)
        Add(&out, std::string("imu.accel.bias_end.") + kXyz[i], s.accel_walk.rest.back()[i], "m/s^2");
    if (s.gyro_walk.on())
      for (int i = 0; i < 3; ++i)
        Add(&out, std::string("imu.gyro.bias_end.") + kXyz[i], s.gyro_walk.rest.back()[i], "rad/s");
    const Eigen::Vector3d g = s.GravityBase();
    for (int i = 0; i < 3; ++i) Add(&out, std::string("gravity.") + kXyz[i], g[i], "m/s^2");
  }
  Add(&out, "clock.offset", s.AbsoluteOffset(), "s");
  Add(&out, "clock.drift", s.clock[1], "1");
  Add(&out, "clock.camera_latency", s.clock[2], "s");
  if (with_camera)
    for (size_t k = 1; k <= s.cams.size(); ++k)
      Add(&out, "cam" + std::to_string(k) + ".clock.camera_latency", s.cams[k - 1].latency[0], "s");
  return out;
}

CalibState StateFromResult(const Result& r, const Dataset& d) {
  CalibState s;
  s.eye_to_hand = d.rig == "eye_to_hand" && d.has_robot();
  s.lens = LensModelFromString(d.camera.model);
  s.gravity_magnitude = d.gravity_magnitude;
  if (d.has_robot()) s.robot_ref_ns = d.robot.front().stamp_ns;
  s.pc_ref_ns = INT64_MAX;
  if (d.has_imu()) s.pc_ref_ns = std::min(s.pc_ref_ns, d.imu.front().stamp_ns);
  if (d.has_camera()) s.pc_ref_ns = std::min(s.pc_ref_ns, d.images.front().stamp_ns);
  if (s.pc_ref_ns == INT64_MAX) s.pc_ref_ns = s.robot_ref_ns;
  auto get = [&](const std::string& n, double* dst) {
    if (const Estimate* e = r.Find(n)) *dst = e->value;
  };
  for (int i = 0; i < kNumIntrinsics; ++i) get(std::string("camera.") + IntrinsicName(s.lens, i), &s.intrinsics[i]);
  auto pose = [&](const std::string& g, double* q, double* p) {
    Eigen::Vector3d t(p[0], p[1], p[2]), rv = LogQ(QuatFromArray(q));
    get(g + ".tx", &t[0]);
    get(g + ".ty", &t[1]);
    get(g + ".tz", &t[2]);
    get(g + ".rx", &rv[0]);
    get(g + ".ry", &rv[1]);
    get(g + ".rz", &rv[2]);
    s.SetPose(Pose::FromRotVec(rv, t), q, p);
  };
  pose(s.SlotName(0), s.q_tool_cam, s.p_tool_cam);
  pose(s.SlotName(1), s.q_base_target, s.p_base_target);
  pose(s.SlotName(2), s.q_cam_imu, s.p_cam_imu);
  static const char* kA[] = {"M00", "M10", "M11", "M20", "M21", "M22"};
  for (int i = 0; i < 6; ++i) get(std::string("imu.accel.") + kA[i], &s.accel_M[i]);
  for (int i = 0; i < 9; ++i) get("imu.gyro.M" + std::to_string(i / 3) + std::to_string(i % 3), &s.gyro_M[i]);
  static const char* kXyz[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    get(std::string("imu.accel.bias.") + kXyz[i], &s.accel_bias[i]);
    get(std::string("imu.gyro.bias.") + kXyz[i], &s.gyro_bias[i]);
  }
  // Gravity vector -> tilt: g_base = Exp([tx, ty, 0]) (0, 0, -g); small-angle inverse, then exact by iteration.
  const Estimate* gx = r.Find("gravity.x");
  const Estimate* gy = r.Find("gravity.y");
  const Estimate* gz = r.Find("gravity.z");
  if (gx && gy && gz) {
    const Eigen::Vector3d g = Eigen::Vector3d(gx->value, gy->value, gz->value).normalized();
    // Rotation taking -z to g: axis (-z) x g, angle acos(-g_z); its z component vanishes.
    const Eigen::Vector3d axis = Eigen::Vector3d(0, 0, -1).cross(g);
    const double angle = std::atan2(axis.norm(), -g.z());
    if (axis.norm() > 1e-15) {
      const Eigen::Vector3d tilt = axis.normalized() * angle;
      s.gravity_tilt[0] = tilt.x();
      s.gravity_tilt[1] = tilt.y();
    }
  }
  double offset = 0.0;
  get("clock.offset", &offset);
  s.SetAbsoluteOffset(offset);
  get("clock.drift", &s.clock[1]);
  get("clock.camera_latency", &s.clock[2]);
  return s;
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
