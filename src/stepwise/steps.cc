// The steps of the seed's stepwise protocol (formulas in steps.h).
#include "rigcal/stepwise/steps.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <stdexcept>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/stepwise/filter.h"

namespace rigcal {
namespace stepwise {

namespace {

constexpr double kPi = 3.14159265358979323846;

double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// Indices 0..n-1, at most k of them spread evenly (k <= 0 or k >= n: all).
std::vector<size_t> SpreadEvenly(size_t n, int k) {
  std::vector<size_t> idx;
  if (k <= 0 || static_cast<size_t>(k) >= n) {
    for (size_t i = 0; i < n; ++i) idx.push_back(i);
    return idx;
  }
  if (k == 1) return {n / 2};
  for (int i = 0; i < k; ++i) idx.push_back(static_cast<size_t>(std::llround(double(i) * double(n - 1) / (k - 1))));
  return idx;
}

Pose PoseFromCv(const cv::Mat& rvec, const cv::Mat& tvec) {
  Eigen::Vector3d rv, t;
  for (int i = 0; i < 3; ++i) {
    rv[i] = rvec.at<double>(i);
    t[i] = tvec.at<double>(i);
  }
  return Pose::FromRotVec(rv, t);
}

// (tx, ty, yaw) of the level two-mark transform from the measured xy of A and B.
Eigen::Vector3d TwoMarkXYYaw(const Eigen::Vector2d& pa, const Eigen::Vector2d& pb, const Eigen::Vector2d& ma,
                             const Eigen::Vector2d& mb) {
  const Eigen::Vector2d dp = pb - pa, dm = mb - ma;
  double yaw = std::atan2(dm.y(), dm.x()) - std::atan2(dp.y(), dp.x());
  yaw = std::atan2(std::sin(yaw), std::cos(yaw));
  const Eigen::Rotation2Dd R(yaw);
  const Eigen::Vector2d t = 0.5 * (ma + mb) - R * (0.5 * (pa + pb));
  return Eigen::Vector3d(t.x(), t.y(), yaw);
}

}  // namespace

// ---------------------------------------------------------------- step 1
TargetFromMarksResult TargetFromMarks(const std::vector<CalibrationMark>& marks, double marks_sigma,
                                      const TargetFromMarksOptions& options, const std::string& file) {
  if (marks.size() != 2)
    throw InputError(file, "key calibration_marks.marks",
                     "the stepwise protocol needs exactly two calibration marks, found " + std::to_string(marks.size()));
  const Eigen::Vector2d pa = marks[0].point_in_target.head<2>(), pb = marks[1].point_in_target.head<2>();
  const Eigen::Vector2d ma = marks[0].measured_in_base.head<2>(), mb = marks[1].measured_in_base.head<2>();
  if ((pb - pa).norm() < 1e-6 || (mb - ma).norm() < 1e-6)
    throw InputError(file, "key calibration_marks.marks", "the two calibration marks coincide");
  TargetFromMarksResult r;
  const Eigen::Vector3d x = TwoMarkXYYaw(pa, pb, ma, mb);
  r.yaw = x.z();
  const double tz = options.z_from_marks ? 0.5 * (marks[0].measured_in_base.z() + marks[1].measured_in_base.z()) : 0.0;
  r.T_base_target = Pose::FromRotVec(Eigen::Vector3d(0, 0, x.z()), Eigen::Vector3d(x.x(), x.y(), tz));
  r.distance_in_target = (pb - pa).norm();
  r.distance_in_base = (mb - ma).norm();
  // Jacobian by central differences over the 4 measured coordinates.
  Eigen::Matrix<double, 3, 4> J;
  const double h = 1e-6;
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector2d a1 = ma, b1 = mb, a2 = ma, b2 = mb;
    if (k < 2) {
      a1[k] += h;
      a2[k] -= h;
    } else {
      b1[k - 2] += h;
      b2[k - 2] -= h;
    }
    Eigen::Vector3d d = TwoMarkXYYaw(pa, pb, a1, b1) - TwoMarkXYYaw(pa, pb, a2, b2);
    d.z() = std::atan2(std::sin(d.z()), std::cos(d.z()));
    J.col(k) = d / (2 * h);
  }
  r.cov_xy_yaw = marks_sigma * marks_sigma * J * J.transpose();
  return r;
}

// ---------------------------------------------------------------- step 2
ZhangResult CalibrateZhang(const Dataset& dataset, const ZhangOptions& options) {
  const std::string& file = dataset.problem_file;
  if (dataset.camera.model != "pinhole-radtan")
    throw InputError(file, "key camera.model",
                     "the stepwise protocol (Zhang's method, Bouguet's toolbox) supports pinhole-radtan only, not '" +
                         dataset.camera.model + "'");
  ZhangResult r;
  std::vector<size_t> eligible;
  for (size_t i = 0; i < dataset.images.size(); ++i)
    if (static_cast<int>(dataset.images[i].ids.size()) >= std::max(options.min_corners, 4)) eligible.push_back(i);
  r.images_eligible = static_cast<int>(eligible.size());
  if (eligible.size() < 3)
    throw InputError(file, "key camera.detections",
                     "Zhang's method needs at least 3 images with >= " + std::to_string(options.min_corners) +
                         " corners, found " + std::to_string(eligible.size()));
  for (size_t k : SpreadEvenly(eligible.size(), options.max_images)) r.images_used.push_back(eligible[k]);
  if (FirstPointOffPlane(dataset.target.points, 1e-12) >= 0)
    throw InputError(file, "key target", "Zhang's method (calibrateCamera without a guess) needs a planar target");

  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (size_t i : r.images_used) {
    const ImageObs& im = dataset.images[i];
    std::vector<cv::Point3f> op;
    std::vector<cv::Point2f> ip;
    for (size_t j = 0; j < im.ids.size(); ++j) {
      const Eigen::Vector3d& P = dataset.target.points.at(im.ids[j]);
      op.emplace_back(float(P.x()), float(P.y()), float(P.z()));
      ip.emplace_back(float(im.uv[j].x()), float(im.uv[j].y()));
    }
    object_points.push_back(op);
    image_points.push_back(ip);
  }
  cv::Mat K, dist, std_intr, std_extr, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  int flags = 0;
  if (!options.estimate_k3) flags |= cv::CALIB_FIX_K3;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, options.max_iterations, options.epsilon);
  try {
    r.rms_px = cv::calibrateCamera(object_points, image_points,
                                           cv::Size(dataset.camera.width, dataset.camera.height), K, dist, rvecs, tvecs,
                                           std_intr, std_extr, per_view, flags, crit);
  } catch (const cv::Exception& e) {
    throw SolveError(std::string("calibrateCamera failed: ") + e.what());
  }
  r.intrinsics[0] = K.at<double>(0, 0);
  r.intrinsics[1] = K.at<double>(1, 1);
  r.intrinsics[2] = K.at<double>(0, 2);
  r.intrinsics[3] = K.at<double>(1, 2);
  for (int k = 0; k < 5; ++k) r.intrinsics[4 + k] = k < static_cast<int>(dist.total()) ? dist.at<double>(k) : 0.0;
  for (int k = 0; k < 9; ++k) {
    const bool fixed = (k == 8 && !options.estimate_k3);
    if (!fixed && k < static_cast<int>(std_intr.total())) r.sigma[k] = std_intr.at<double>(k);
  }
  if (!std::isfinite(r.rms_px) || !(r.intrinsics[0] > 0)) throw SolveError("calibrateCamera returned no solution");
  return r;
}

std::vector<ImagePose> EstimateImagePoses(const Dataset& dataset, const double intr[9], int min_corners) {
  cv::Mat K = (cv::Mat_<double>(3, 3) << intr[0], 0, intr[2], 0, intr[1], intr[3], 0, 0, 1);
  cv::Mat dist = (cv::Mat_<double>(1, 5) << intr[4], intr[5], intr[6], intr[7], intr[8]);
  std::vector<ImagePose> out;
  for (size_t i = 0; i < dataset.images.size(); ++i) {
    const ImageObs& im = dataset.images[i];
    if (static_cast<int>(im.ids.size()) < std::max(min_corners, 4)) continue;
    std::vector<cv::Point3d> op;
    std::vector<cv::Point2d> ip;
    for (size_t j = 0; j < im.ids.size(); ++j) {
      const Eigen::Vector3d& P = dataset.target.points.at(im.ids[j]);
      op.emplace_back(P.x(), P.y(), P.z());
      ip.emplace_back(im.uv[j].x(), im.uv[j].y());
    }
    cv::Mat rvec, tvec;
    bool ok = false;
    try {
      ok = cv::solvePnP(op, ip, K, dist, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) continue;
    std::vector<cv::Point2d> proj;
    cv::projectPoints(op, rvec, tvec, K, dist, proj);
    double ss = 0;
    for (size_t j = 0; j < ip.size(); ++j) ss += std::pow(proj[j].x - ip[j].x, 2) + std::pow(proj[j].y - ip[j].y, 2);
    ImagePose p;
    p.image = i;
    p.t_pc = Seconds(im.stamp_ns);
    p.T_cam_target = PoseFromCv(rvec, tvec);
    p.rms_px = std::sqrt(ss / (2.0 * ip.size()));
    out.push_back(p);
  }
  return out;
}

// ---------------------------------------------------------------- step 6
BurstDetection DetectBurst(const std::vector<double>& t, const std::vector<double>& s, double threshold,
                           double baseline_s, double min_quiet_s, double min_lobe_s) {
  BurstDetection d;
  const size_t n = std::min(t.size(), s.size());
  if (n < 3) return d;
  size_t nb = 0;
  double sum = 0;
  while (nb < n && t[nb] <= t[0] + baseline_s) sum += s[nb++];
  if (nb < 2 || nb >= n) return d;
  d.baseline = sum / nb;
  double ss = 0;
  for (size_t i = 0; i < nb; ++i) ss += (s[i] - d.baseline) * (s[i] - d.baseline);
  d.noise_std = std::sqrt(ss / (nb - 1));
  auto e = [&](size_t i) { return std::abs(s[i] - d.baseline); };
  for (size_t i = 0; i < nb; ++i)
    if (e(i) > threshold) return d;  // not still at the start of the record
  // Lobes: maximal runs of samples above the threshold, [first, last]; shorter ones are ignored.
  struct Lobe {
    size_t first, last;
  };
  std::vector<Lobe> lobes;
  for (size_t i = nb; i < n;) {
    if (e(i) <= threshold) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j + 1 < n && e(j + 1) > threshold) ++j;
    if (t[j] - t[i] >= min_lobe_s) lobes.push_back({i, j});
    if (j + 1 >= n) break;  // runs to the end of the record: no end crossing
    i = j + 1;
  }
  if (lobes.empty()) return d;
  // The burst: the first lobe and every following lobe closer than min_quiet_s to the previous one.
  size_t last = 0;
  while (last + 1 < lobes.size() && t[lobes[last + 1].first] - t[lobes[last].last] < min_quiet_s) ++last;
  const size_t i0 = lobes[0].first, i1 = lobes[last].last;
  if (i1 + 1 >= n || t[n - 1] - t[i1] < min_quiet_s) return d;  // no quiet spell after it
  const double dt0 = t[i0] - t[i0 - 1];
  d.slope_start = (e(i0) - e(i0 - 1)) / dt0;
  d.start = t[i0 - 1] + (threshold - e(i0 - 1)) / (e(i0) - e(i0 - 1)) * dt0;
  const double dt1 = t[i1 + 1] - t[i1];
  d.slope_end = (e(i1) - e(i1 + 1)) / dt1;
  d.end = t[i1] + (e(i1) - threshold) / (e(i1) - e(i1 + 1)) * dt1;
  d.found = true;
  return d;
}

ClockResult EstimateClockOffset(const Dataset& dataset, const Eigen::Matrix3d& R_tool_imu_nominal,
                                const ClockOptions& o) {
  const std::string& file = dataset.problem_file;
  const ProtocolSegment* seg = nullptr;
  for (const auto& s : dataset.protocol)
    if (s.kind == "time_sync") {
      seg = &s;
      break;
    }
  if (!seg) throw InputError(file, "key protocol", "the stepwise clock calibration needs a time_sync segment");
  if (!dataset.has_imu()) throw InputError(file, "key imu", "the stepwise clock calibration needs IMU data");
  if (!dataset.has_robot()) throw InputError(file, "key robot", "the stepwise clock calibration needs robot poses");
  Eigen::Vector3d e_base;
  if (seg->axis == "x" || seg->axis.empty()) {
    e_base = Eigen::Vector3d::UnitX();
  } else if (seg->axis == "y") {
    e_base = Eigen::Vector3d::UnitY();
  } else if (seg->axis == "z") {
    e_base = Eigen::Vector3d::UnitZ();
  } else {
    throw InputError(file, "key protocol", "time_sync axis must be x, y or z, not '" + seg->axis + "'");
  }
  ClockResult r;
  const Eigen::Matrix3d R_base_tool0 = dataset.robot.front().T_base_tool.R();
  Eigen::Vector3d d = R_tool_imu_nominal.transpose() * R_base_tool0.transpose() * e_base;
  if (o.axis_mode == "nearest_axis") {
    int k;
    d.cwiseAbs().maxCoeff(&k);
    const double sign = d[k] >= 0 ? 1.0 : -1.0;
    d = Eigen::Vector3d::Zero();
    d[k] = sign;
  } else if (o.axis_mode != "projection") {
    throw InputError("stepwise configuration", "key clock.axis", "must be projection or nearest_axis");
  }
  r.axis_in_imu = d;
  const size_t n = dataset.imu.size();
  std::vector<double> t(n), s(n), dts;
  const int64_t t0 = dataset.imu.front().stamp_ns;
  for (size_t i = 0; i < n; ++i) {
    t[i] = Seconds(dataset.imu[i].stamp_ns - t0);
    s[i] = dataset.imu[i].accel.dot(d);
    if (i) dts.push_back(t[i] - t[i - 1]);
  }
  if (dts.empty()) throw InputError(file, "key imu", "too few IMU samples");
  std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
  r.sample_rate = 1.0 / dts[dts.size() / 2];
  std::vector<double> f;
  try {
    f = FiltFilt(DesignButterworthLowPass(o.filter_order, o.cutoff_hz, r.sample_rate), o.filter_order, s);
  } catch (const std::invalid_argument& e) {
    throw InputError("stepwise configuration", "key clock", e.what());
  }
  const double w = 2.0 * kPi * seg->frequency;
  r.expected_peak = seg->amplitude * w * w;
  if (o.threshold_mode == "relative") {
    if (!(r.expected_peak > 0))
      throw InputError(file, "key protocol", "time_sync needs frequency and amplitude for a relative threshold");
    r.threshold = o.threshold_fraction * r.expected_peak;
  } else if (o.threshold_mode == "absolute") {
    r.threshold = o.threshold_absolute;
  } else {
    throw InputError("stepwise configuration", "key clock.threshold.mode", "must be relative or absolute");
  }
  r.detection = DetectBurst(t, f, r.threshold, o.baseline_s, o.min_quiet_s, o.min_lobe_s);
  if (!r.detection.found)
    throw SolveError("clock offset: the time-sync sine was not found in the accelerometer (threshold " +
                     std::to_string(r.threshold) + " m/s^2 above the level of the first " +
                     std::to_string(o.baseline_s) + " s, which must be still)");
  const double tpc0 = Seconds(t0);
  r.detection.start += tpc0;
  r.detection.end += tpc0;
  r.robot_start = Seconds(dataset.robot.front().stamp_ns) + seg->start;
  r.robot_end = r.robot_start + seg->duration;
  r.offset_start = r.robot_start - r.detection.start;
  r.offset_end = r.robot_end - r.detection.end;
  r.offset = 0.5 * (r.offset_start + r.offset_end);
  // Filtered white noise: sigma_f = sigma_raw sqrt(sum h_k^2), h = the forward-backward filter's impulse
  // response, sigma_raw = std of the raw projection over the baseline window (a window this short
  // cannot show the filtered noise itself, which is correlated over ~1 / cutoff).
  {
    double sum_raw = 0, ss_raw = 0;
    size_t nb = 0;
    for (size_t i = 0; i < n && t[i] <= o.baseline_s; ++i, ++nb) sum_raw += s[i];
    for (size_t i = 0; i < nb; ++i) ss_raw += std::pow(s[i] - sum_raw / nb, 2);
    const size_t half = static_cast<size_t>(std::ceil(8.0 * r.sample_rate / o.cutoff_hz));
    std::vector<double> impulse(2 * half + 1, 0.0);
    impulse[half] = 1.0;
    const auto h = FiltFilt(DesignButterworthLowPass(o.filter_order, o.cutoff_hz, r.sample_rate), o.filter_order,
                            impulse);
    double hh = 0;
    for (double v : h) hh += v * v;
    r.detection.noise_std = std::sqrt(ss_raw / std::max<size_t>(nb - 1, 1)) * std::sqrt(hh);
  }
  const double s1 = r.detection.noise_std / std::max(std::abs(r.detection.slope_start), 1e-12);
  const double s2 = r.detection.noise_std / std::max(std::abs(r.detection.slope_end), 1e-12);
  r.sigma = 0.5 * std::sqrt(s1 * s1 + s2 * s2);
  return r;
}

// ---------------------------------------------------------------- step 3
std::optional<Pose> InterpolateRobot(const std::vector<RobotPose>& robot, double t_robot, double max_gap_s) {
  if (robot.empty()) return std::nullopt;
  const double tf = Seconds(robot.front().stamp_ns), tl = Seconds(robot.back().stamp_ns);
  if (t_robot < tf || t_robot > tl) return std::nullopt;
  if (robot.size() == 1) return robot.front().T_base_tool;
  auto it = std::lower_bound(robot.begin(), robot.end(), t_robot,
                             [](const RobotPose& p, double t) { return Seconds(p.stamp_ns) < t; });
  if (it == robot.begin()) return it->T_base_tool;
  const RobotPose& b = *it;
  const RobotPose& a = *(it - 1);
  const double ta = Seconds(a.stamp_ns), tb = Seconds(b.stamp_ns);
  if (tb - ta > max_gap_s) return std::nullopt;
  return Interpolate(a.T_base_tool, b.T_base_tool, (t_robot - ta) / (tb - ta));
}

Eigen::Quaterniond AverageRotations(const std::vector<Eigen::Quaterniond>& q) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (const auto& qi : q) {
    const Eigen::Vector4d v = qi.normalized().coeffs();
    M += v * v.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  const Eigen::Vector4d v = es.eigenvectors().col(3);
  Eigen::Quaterniond r(v[3], v[0], v[1], v[2]);
  return r.normalized();
}

PoseSampleMean MeanOfPoseSamples(const std::vector<Eigen::Quaterniond>& q, const std::vector<Eigen::Vector3d>& t) {
  const size_t n = q.size();
  const Eigen::Quaterniond qm = AverageRotations(q);
  Eigen::Vector3d tm = Eigen::Vector3d::Zero();
  for (const auto& ti : t) tm += ti / double(n);
  Eigen::Matrix3d ct = Eigen::Matrix3d::Zero(), cr = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d dt = t[i] - tm;
    const Eigen::Vector3d dr = RotationErrorLeft(q[i], qm);
    ct += dt * dt.transpose();
    cr += dr * dr.transpose();
  }
  PoseSampleMean m;
  m.spread_t = std::sqrt(ct.trace() / n);
  m.spread_r = std::sqrt(cr.trace() / n);
  m.cov_t = ct / double(n - 1) / double(n);
  m.cov_r = cr / double(n - 1) / double(n);
  m.T = Pose(qm, tm);
  return m;
}

CameraInCamera0Result EstimateCameraInCamera0(const std::vector<ImagePose>& poses0,
                                              const std::vector<ImageObs>& images0,
                                              const std::vector<ImagePose>& posesk,
                                              const std::vector<ImageObs>& imagesk) {
  std::map<int64_t, const ImagePose*> at;
  for (const ImagePose& p : poses0) at[images0.at(p.image).stamp_ns] = &p;
  std::vector<Eigen::Quaterniond> q;
  std::vector<Eigen::Vector3d> t;
  for (const ImagePose& p : posesk) {
    const auto it = at.find(imagesk.at(p.image).stamp_ns);
    if (it == at.end()) continue;
    const Pose T = it->second->T_cam_target * p.T_cam_target.Inverse();
    q.push_back(T.q);
    t.push_back(T.p);
  }
  if (q.size() < 2)
    throw SolveError("camera in camera 0: fewer than 2 images that both cameras took (same stamp) with a pose");
  CameraInCamera0Result r;
  r.T_cam0_cam = MeanOfPoseSamples(q, t);
  r.images_used = static_cast<int>(q.size());
  return r;
}

HandEyeResult EstimateToolCam(const std::vector<RobotPose>& robot, const std::vector<ImagePose>& poses_in,
                              const Pose& T_base_target, double clock_offset, const HandEyeOptions& o) {
  std::vector<ImagePose> poses;
  std::vector<Pose> T_base_tool;
  for (const auto& p : poses_in) {
    auto T = InterpolateRobot(robot, p.t_pc + clock_offset, o.max_robot_gap_s);
    if (!T) continue;
    poses.push_back(p);
    T_base_tool.push_back(*T);
  }
  HandEyeResult r;
  if (o.method == "seed_average") {
    std::vector<Eigen::Quaterniond> q;
    std::vector<Eigen::Vector3d> t;
    for (size_t k : SpreadEvenly(poses.size(), o.max_images)) {
      const Pose T = T_base_tool[k].Inverse() * T_base_target * poses[k].T_cam_target.Inverse();
      q.push_back(T.q);
      t.push_back(T.p);
    }
    const size_t n = q.size();
    if (n < 2) throw SolveError("camera in tool frame: fewer than 2 images with a robot pose at their time");
    const PoseSampleMean m = MeanOfPoseSamples(q, t);
    r.spread_t = m.spread_t;
    r.spread_r = m.spread_r;
    r.cov_t = m.cov_t;
    r.cov_r = m.cov_r;
    r.T_tool_cam = m.T;
    r.images_used = static_cast<int>(n);
  } else if (o.method == "calibrate_hand_eye") {
    std::vector<cv::Mat> Rg, tg, Rc, tc;
    for (size_t k : SpreadEvenly(poses.size(), o.max_hand_eye_images)) {
      cv::Mat R1, t1, R2, t2;
      cv::eigen2cv(Eigen::Matrix3d(T_base_tool[k].R()), R1);
      cv::eigen2cv(Eigen::Vector3d(T_base_tool[k].p), t1);
      cv::eigen2cv(Eigen::Matrix3d(poses[k].T_cam_target.R()), R2);
      cv::eigen2cv(Eigen::Vector3d(poses[k].T_cam_target.p), t2);
      Rg.push_back(R1);
      tg.push_back(t1);
      Rc.push_back(R2);
      tc.push_back(t2);
    }
    if (Rg.size() < 3) throw SolveError("calibrateHandEye needs at least 3 stations with a robot pose");
    cv::Mat R, tv;
    try {
      cv::calibrateHandEye(Rg, tg, Rc, tc, R, tv, cv::CALIB_HAND_EYE_PARK);
    } catch (const cv::Exception& e) {
      throw SolveError(std::string("calibrateHandEye failed: ") + e.what());
    }
    Eigen::Matrix3d Re;
    Eigen::Vector3d te;
    cv::cv2eigen(R, Re);
    cv::cv2eigen(tv, te);
    r.T_tool_cam = Pose(Eigen::Quaterniond(Re), te);
    r.images_used = static_cast<int>(Rg.size());
    // Spread of the implied target poses T_base_tool T_tool_cam T_cam_target about their mean.
    std::vector<Eigen::Quaterniond> q;
    std::vector<Eigen::Vector3d> t;
    for (size_t k = 0; k < poses.size(); ++k) {
      const Pose T = T_base_tool[k] * r.T_tool_cam * poses[k].T_cam_target;
      q.push_back(T.q);
      t.push_back(T.p);
    }
    const Eigen::Quaterniond qm = AverageRotations(q);
    Eigen::Vector3d tm = Eigen::Vector3d::Zero();
    for (const auto& ti : t) tm += ti / double(t.size());
    double st = 0, sr = 0;
    for (size_t i = 0; i < t.size(); ++i) {
      st += (t[i] - tm).squaredNorm();
      sr += RotationErrorLeft(q[i], qm).squaredNorm();
    }
    r.spread_t = std::sqrt(st / t.size());
    r.spread_r = std::sqrt(sr / t.size());
  } else {
    throw InputError("stepwise configuration", "key hand_eye.method",
                     "must be seed_average or calibrate_hand_eye, not '" + o.method + "'");
  }
  return r;
}

// ---------------------------------------------------------------- step 4
Eigen::Vector3d PrincipalDirection(const std::vector<Eigen::Vector3d>& v, double* linearity) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& x : v) m += x / double(v.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& x : v) C += (x - m) * (x - m).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  if (linearity) *linearity = es.eigenvalues()[2] / std::max(es.eigenvalues().sum(), 1e-300);
  return es.eigenvectors().col(2).normalized();
}

Eigen::Matrix3d FitRotation(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  // H = sum from_i to_i^T = U S V^T;  R = V diag(1, 1, det(V U^T)) U^T.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) H += from[i] * to[i].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return V * D * U.transpose();
}

ImuAxesResult EstimateImuAxes(const Dataset& dataset, double clock_offset, const ImuAxesOptions& o) {
  if (o.rule != "seed_rule" && o.rule != "apply" && o.rule != "apply_beyond_tolerance")
    throw InputError("stepwise configuration", "key imu_axes.rule", "must be seed_rule, apply or apply_beyond_tolerance");
  ImuAxesResult r;
  r.R_tool_imu = o.R_tool_imu_nominal;
  r.R_tool_imu_fit = o.R_tool_imu_nominal;
  if (!dataset.has_imu() || !dataset.has_robot()) return r;
  const double robot0 = Seconds(dataset.robot.front().stamp_ns);
  const std::vector<std::string> kAxes = {"x", "y", "z", "roll", "pitch", "yaw"};
  std::vector<Eigen::Vector3d> from, to;
  for (const auto& seg : dataset.protocol) {
    if (seg.kind != "axis") continue;
    const auto it = std::find(kAxes.begin(), kAxes.end(), seg.axis);
    if (it == kAxes.end())
      throw InputError(dataset.problem_file, "key protocol", "axis segment with unknown axis '" + seg.axis + "'");
    const int k = static_cast<int>(it - kAxes.begin());
    const bool rot = k >= 3;
    const double a = robot0 + seg.start + o.trim_s - clock_offset;  // PC clock
    const double b = robot0 + seg.start + seg.duration - o.trim_s - clock_offset;
    std::vector<Eigen::Vector3d> v;
    for (const auto& s : dataset.imu) {
      const double t = Seconds(s.stamp_ns);
      if (t >= a && t <= b) v.push_back(rot ? s.gyro : s.accel);
    }
    if (v.size() < 10) continue;
    AxisFit f;
    f.axis = seg.axis;
    f.sensor = rot ? "gyro" : "accel";
    f.samples = static_cast<int>(v.size());
    const Eigen::Vector3d e_tool = Eigen::Vector3d::Unit(k % 3);
    f.expected_in_imu = o.R_tool_imu_nominal.transpose() * e_tool;
    f.measured_in_imu = PrincipalDirection(v, &f.linearity);
    if (f.measured_in_imu.dot(f.expected_in_imu) < 0) f.measured_in_imu = -f.measured_in_imu;
    f.sin_angle = f.measured_in_imu.cross(f.expected_in_imu).norm();
    f.angle = std::atan2(f.sin_angle, f.measured_in_imu.dot(f.expected_in_imu));
    r.within_tolerance = r.within_tolerance && f.sin_angle <= o.tolerance;
    r.axes.push_back(f);
    from.push_back(f.measured_in_imu);
    to.push_back(e_tool);
  }
  if (from.size() >= 2) r.R_tool_imu_fit = FitRotation(from, to);
  const bool apply = o.rule == "apply" || (o.rule == "apply_beyond_tolerance" && !r.within_tolerance);
  if (apply && from.size() >= 2) {
    r.R_tool_imu = r.R_tool_imu_fit;
    r.corrected = true;
  }
  return r;
}

// ---------------------------------------------------------------- step 5
LeverArmResult LeverArm(const LeverArmOptions& o) {
  LeverArmResult r;
  if (o.mode == "co_located") return r;
  if (o.mode != "measured")
    throw InputError("stepwise configuration", "key lever_arm.mode", "must be co_located or measured");
  r.p_cam_imu = o.p_cam_imu;
  r.sigma = o.sigma;
  return r;
}

}  // namespace stepwise
}  // namespace rigcal
