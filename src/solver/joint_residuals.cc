// The joint problem's residuals per measurement (raw, for statistics and the residual files).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <functional>

#include "joint_problem.h"
#include "rigcal/core/output.h"
#include "rigcal/problem/result_builder.h"
#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/imu_residual.h"
#include "rigcal/residuals/rig_image_residual.h"
#include "rigcal/solver/joint_solver.h"

namespace rigcal {

namespace {

// Calls back with the raw (unwhitened, no robust loss) residual of every measurement inside the
// spline's span: camera (image index, corner index, du, dv in px), IMU (sample index, predicted
// gyro and accel), robot (pose index, position error m, rotation error rad).
struct ResidualVisitor {
  std::function<void(int, int, int, double, double)> corner;  // camera, image index in its stream, corner, du, dv
  std::function<void(int, const Eigen::Vector3d&, const Eigen::Vector3d&)> imu;
  std::function<void(int, const Eigen::Vector3d&, const Eigen::Vector3d&)> robot;
};

void VisitResiduals(const Dataset& d, const CalibState& s, const ResidualVisitor& v) {
  const PoseSpline& sp = s.spline;
  auto knots = [&](int seg, const double* q[4], const double* p[4]) {
    for (int k = 0; k < 4; ++k) {
      q[k] = sp.q[seg + k].data();
      p[k] = sp.p[seg + k].data();
    }
  };
  const int n_cam = d.has_camera() ? 1 + static_cast<int>(s.cams.size()) : 0;
  for (int k = 0; v.corner && k < n_cam; ++k) {
    const std::vector<ImageObs>& images = d.images_of(k);
    const ExtraCamera* cam = k == 0 ? nullptr : &s.cams[k - 1];
    // Camera k: T_X_camk = T_X_cam0 T_cam0_camk and its own latency (residuals/rig_image_residual.h).
    double q_x[4], p_x[3];
    std::copy(s.q_tool_cam, s.q_tool_cam + 4, q_x);
    std::copy(s.p_tool_cam, s.p_tool_cam + 3, p_x);
    if (cam) rig_detail::ComposeCamera(s.q_tool_cam, s.p_tool_cam, cam->q_cam0_cam, cam->p_cam0_cam, q_x, p_x);
    const std::array<double, 3> clock_k = s.CameraClock(k);
    for (int i = 0; i < static_cast<int>(images.size()); ++i) {
      const ImageObs& im = images[i];
      const double t_pc = s.PcTime(im.stamp_ns);
      int seg;
      double u;
      if (im.ids.empty() || !sp.Locate(RobotTime(clock_k.data(), t_pc, true), &seg, &u)) continue;
      std::vector<Eigen::Vector3d> pts;
      for (int id : im.ids) pts.push_back(d.target.points[id]);
      ImageResidual f(cam ? cam->lens : s.lens, pts, im.uv, t_pc, sp.t0 + seg * sp.dt, 1.0 / sp.dt, 1.0,
                      RobustLoss{}, s.eye_to_hand);
      const double *q[4], *p[4];
      knots(seg, q, p);
      std::vector<double> r(2 * pts.size());
      if (!f(q[0], q[1], q[2], q[3], p[0], p[1], p[2], p[3], q_x, p_x, s.q_base_target, s.p_base_target,
             cam ? cam->intrinsics : s.intrinsics, clock_k.data(), r.data()))
        continue;
      for (size_t j = 0; j < pts.size(); ++j) v.corner(k, i, static_cast<int>(j), r[2 * j], r[2 * j + 1]);
    }
  }
  if (v.imu && d.has_imu()) {
    for (int i = 0; i < static_cast<int>(d.imu.size()); ++i) {
      const ImuSample& m = d.imu[i];
      const double t_pc = s.PcTime(m.stamp_ns);
      int seg;
      double u;
      if (!sp.Locate(RobotTime(s.clock, t_pc, false), &seg, &u)) continue;
      ImuResidual f(m.gyro, m.accel, t_pc, sp.t0 + seg * sp.dt, 1.0 / sp.dt, 1.0, 1.0, s.gravity_magnitude,
                    RobustLoss{}, RobustLoss{});
      const double *q[4], *p[4];
      knots(seg, q, p);
      double r[6];
      const Eigen::Vector3d bg = s.GyroBiasAt(t_pc), ba = s.AccelBiasAt(t_pc);  // constant without a walk
      f(q[0], q[1], q[2], q[3], p[0], p[1], p[2], p[3], s.q_mount(), s.p_mount(), s.q_cam_imu, s.p_cam_imu, s.gyro_M,
        bg.data(), s.accel_M, ba.data(), s.gravity_tilt, s.clock, r);
      v.imu(i, m.gyro + Eigen::Vector3d(r[0], r[1], r[2]), m.accel + Eigen::Vector3d(r[3], r[4], r[5]));
    }
  }
  if (v.robot && d.has_robot()) {
    for (int i = 0; i < static_cast<int>(d.robot.size()); ++i) {
      const RobotPose& rp = d.robot[i];
      const double t = s.RobotTime(rp.stamp_ns);
      int seg;
      double u;
      if (!sp.Locate(t, &seg, &u)) continue;
      const Pose T = sp.PoseAt(t);
      v.robot(i, T.p - rp.T_base_tool.p, LogQ(Eigen::Quaterniond(rp.T_base_tool.q.conjugate() * T.q)));
    }
  }
}

}  // namespace

namespace {

// Every measurement's residual for statistics: its sensor key and unit, its squared norm e2 (unit^2), its
// components, its whitening sigma per component and its robust loss (the configuration's).
using MeasurementFn = std::function<void(const std::string& key, const char* unit, double e2, int components,
                                         double sigma, const RobustLoss& loss)>;
void VisitMeasurements(const Dataset& d, const CalibState& s, const JointConfig& c, const NoiseStd& noise,
                       const MeasurementFn& fn) {
  namespace k = sensor_key;
  ResidualVisitor v;
  v.corner = [&](int cam, int, int, double du, double dv) {
    fn(CameraPrefix(cam) + k::kCamera, "px", du * du + dv * dv, 2, noise.Corner(cam), c.camera_loss);
  };
  v.imu = [&](int i, const Eigen::Vector3d& w_pred, const Eigen::Vector3d& a_pred) {
    fn(k::kGyro, "rad/s", (w_pred - d.imu[i].gyro).squaredNorm(), 3, noise.gyro, c.gyro_loss);
    fn(k::kAccel, "m/s^2", (a_pred - d.imu[i].accel).squaredNorm(), 3, noise.accel, c.accel_loss);
  };
  v.robot = [&](int, const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) {
    fn(k::kRobotPosition, "m", dp.squaredNorm(), 3, noise.robot_pos, c.robot_loss);
    fn(k::kRobotRotation, "rad", dr.squaredNorm(), 3, noise.robot_rot, c.robot_loss);
  };
  VisitResiduals(d, s, v);
}

}  // namespace

std::map<std::string, SensorResiduals> EvaluateResiduals(const Dataset& d, const CalibState& s, const JointConfig& c) {
  ResidualStats st;
  VisitMeasurements(d, s, c, Whitening(d, EffectiveNoise(d.noise, c)),
                    [&st](const std::string& key, const char* unit, double e2, int components, double sigma,
                          const RobustLoss& loss) { st.Add(key, unit, e2, components, sigma, &loss); });
  return st.Finish();
}

double LossRatioAt(const Dataset& d, const CalibState& s, const JointConfig& c, const NoiseStd& noise) {
  double squares = 0, robust = 0;
  VisitMeasurements(d, s, c, noise,
                    [&](const std::string&, const char*, double e2, int, double sigma, const RobustLoss& loss) {
                      if (loss.type == LossType::kNone || !(sigma > 0)) return;
                      const double w = e2 / (sigma * sigma);
                      double r = std::sqrt(w);
                      loss.Apply(&r, 1);  // r^2 = rho(w)
                      squares += w;
                      robust += r * r;
                    });
  return robust > 0 ? squares / robust : 1.0;
}

void WriteResidualFiles(const Dataset& d, const JointOutput& jo, const std::string& dir) {
  const CalibState& s = jo.state;
  const std::string cam_header = "stamp_ns,corner_id,u,v,du,dv\n";
  std::vector<std::string> cam(d.has_camera() ? 1 + s.cams.size() : 0, cam_header);
  std::string imu;
  imu =
      "stamp_ns,gyro_meas_x,gyro_meas_y,gyro_meas_z,gyro_pred_x,gyro_pred_y,gyro_pred_z,"
      "accel_meas_x,accel_meas_y,accel_meas_z,accel_pred_x,accel_pred_y,accel_pred_z\n";
  // std::to_chars writes what printf's %.Nf / %.Ng write (C++17 [charconv]), without its locale and varargs.
  const auto num = [](std::string* out, double x, std::chars_format f, int precision) {
    char b[64];
    const auto r = std::to_chars(b, b + sizeof b, x, f, precision);
    out->append(b, r.ptr);
  };
  const auto integer = [](std::string* out, long long x) {
    char b[24];
    const auto r = std::to_chars(b, b + sizeof b, x);
    out->append(b, r.ptr);
  };
  constexpr auto kFixed = std::chars_format::fixed, kGeneral = std::chars_format::general;
  ResidualVisitor v;
  v.corner = [&](int k, int i, int j, double du, double dv) {
    const ImageObs& im = d.images_of(k)[i];
    std::string* o = &cam[k];
    integer(o, static_cast<long long>(im.stamp_ns));
    o->push_back(',');
    integer(o, im.ids[j]);
    for (const double x : {im.uv[j].x(), im.uv[j].y()}) {
      o->push_back(',');
      num(o, x, kFixed, 4);
    }
    for (const double x : {du, dv}) {
      o->push_back(',');
      num(o, x, kFixed, 5);
    }
    o->push_back('\n');
  };
  v.imu = [&](int i, const Eigen::Vector3d& w, const Eigen::Vector3d& a) {
    const ImuSample& m = d.imu[i];
    integer(&imu, static_cast<long long>(m.stamp_ns));
    for (const Eigen::Vector3d* x : {&m.gyro, &w, &m.accel, &a})
      for (int c = 0; c < 3; ++c) {
        imu.push_back(',');
        num(&imu, (*x)[c], kGeneral, 7);
      }
    imu.push_back('\n');
  };
  std::string robot = "stamp_ns,dp_x,dp_y,dp_z,dr_x,dr_y,dr_z\n";
  v.robot = [&](int i, const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) {
    integer(&robot, static_cast<long long>(d.robot[i].stamp_ns));
    for (const Eigen::Vector3d* x : {&dp, &dr})
      for (int c = 0; c < 3; ++c) {
        robot.push_back(',');
        num(&robot, (*x)[c], kGeneral, 6);
      }
    robot.push_back('\n');
  };
  VisitResiduals(d, s, v);
  // Camera 0's corners in residuals_camera.csv, camera k's in residuals_camK.csv (as camera_only's rig).
  for (size_t k = 0; k < cam.size(); ++k)
    WriteFileAtomic(dir + (k == 0 ? "/residuals_camera.csv" : "/residuals_cam" + std::to_string(k) + ".csv"), cam[k]);
  if (d.has_robot()) WriteFileAtomic(dir + "/residuals_robot.csv", robot);
  if (d.has_imu()) WriteFileAtomic(dir + "/residuals_imu.csv", imu);
  if (!jo.init.clock.lags.empty()) {
    std::string cc = "offset_s,correlation\n";
    for (size_t k = 0; k < jo.init.clock.lags.size(); ++k) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.6f,%.6f\n", jo.init.clock.lags[k], jo.init.clock.corr[k]);
      cc += buf;
    }
    WriteFileAtomic(dir + "/clock_correlation.csv", cc);
  }
}

}  // namespace rigcal
