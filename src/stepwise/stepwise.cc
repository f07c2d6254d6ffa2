// The stepwise protocol end to end: configuration and the run (stepwise.h).
#include "rigcal/stepwise/stepwise.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/models/camera.h"

namespace rigcal {
namespace stepwise {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

void RequirePositive(const YamlMap& m, const std::string& key, double v) {
  if (!(v > 0)) m.Fail(key, "must be > 0");
}
void RequireNonNegative(const YamlMap& m, const std::string& key, double v) {
  if (!(v >= 0)) m.Fail(key, "must be >= 0");
}

YAML::Node Vec(const Eigen::Vector3d& v) {
  YAML::Node n;
  for (int i = 0; i < 3; ++i) n.push_back(v[i]);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

void Add(Result* r, const std::string& name, double value, std::optional<double> sigma, const std::string& unit,
         const std::string& status) {
  r->estimates.push_back(Estimate{name, value, sigma, unit, status});
}

// Six estimates of a transform group: t* (m) then r* (rad, rotation vector).
void AddPose(Result* r, const std::string& group, const Pose& T, const std::optional<Eigen::Vector3d>& sigma_t,
             const std::optional<Eigen::Vector3d>& sigma_r, const std::string& status) {
  const Eigen::Vector3d rv = T.RotVec();
  const char* kAx = "xyz";
  for (int i = 0; i < 3; ++i)
    Add(r, group + ".t" + kAx[i], T.p[i], sigma_t ? std::optional<double>((*sigma_t)[i]) : std::nullopt, "m", status);
  for (int i = 0; i < 3; ++i)
    Add(r, group + ".r" + kAx[i], rv[i], sigma_r ? std::optional<double>((*sigma_r)[i]) : std::nullopt, "rad", status);
}

// Sets key-value pairs of the map `n` in this order: Put(n, "a", 1, "b", "x"). `n` is taken by reference (a
// default-constructed Node allocates on first use, so a copy would fill another node), or is a temporary such
// as n0["section"], which refers into n0.
template <class Node, class V, class... Rest>
void Put(Node&& n, const char* key, const V& value, const Rest&... rest) {
  n[key] = value;
  if constexpr (sizeof...(Rest) > 0) Put(n, rest...);
}

Eigen::Vector3d SqrtDiag(const Eigen::Matrix3d& c) { return c.diagonal().cwiseMax(0.0).cwiseSqrt(); }

}  // namespace

StepwiseOptions ParseStepwiseOptions(const YamlMap& m) {
  StepwiseOptions o;
  if (auto s = m.GetOptionalMap("target")) {
    o.target.z_from_marks = s->GetBool("z_from_marks", o.target.z_from_marks);
  }
  if (auto s = m.GetOptionalMap("camera")) {
    o.camera.max_images = s->GetInt("max_images", o.camera.max_images);
    RequireNonNegative(*s, "max_images", o.camera.max_images);
    o.camera.min_corners = s->GetInt("min_corners", o.camera.min_corners);
    if (o.camera.min_corners < 4) s->Fail("min_corners", "must be >= 4");
    o.camera.estimate_k3 = s->GetBool("estimate_k3", o.camera.estimate_k3);
    o.camera.max_iterations = s->GetInt("max_iterations", o.camera.max_iterations);
    RequirePositive(*s, "max_iterations", o.camera.max_iterations);
    o.camera.epsilon = s->GetDouble("epsilon", o.camera.epsilon);
    RequirePositive(*s, "epsilon", o.camera.epsilon);
  }
  if (auto s = m.GetOptionalMap("hand_eye")) {
    o.hand_eye.method = s->GetEnum("method", {"seed_average", "calibrate_hand_eye"}, o.hand_eye.method);
    o.hand_eye.max_images = s->GetInt("max_images", o.hand_eye.max_images);
    RequireNonNegative(*s, "max_images", o.hand_eye.max_images);
    o.hand_eye.max_hand_eye_images = s->GetInt("max_hand_eye_images", o.hand_eye.max_hand_eye_images);
    if (o.hand_eye.max_hand_eye_images < 3) s->Fail("max_hand_eye_images", "must be >= 3");
    o.hand_eye.max_robot_gap_s = s->GetDouble("max_robot_gap", o.hand_eye.max_robot_gap_s);
    RequirePositive(*s, "max_robot_gap", o.hand_eye.max_robot_gap_s);
  }
  if (auto s = m.GetOptionalMap("imu_axes")) {
    o.imu_axes.rule = s->GetEnum("rule", {"seed_rule", "apply", "apply_beyond_tolerance"}, o.imu_axes.rule);
    o.imu_axes.tolerance = s->GetDouble("tolerance", o.imu_axes.tolerance);
    RequireNonNegative(*s, "tolerance", o.imu_axes.tolerance);
    const Eigen::VectorXd rv = s->GetVector("nominal_r_tool_imu", Eigen::VectorXd(Eigen::Vector3d::Zero()));
    o.imu_axes.R_tool_imu_nominal = ExpR<double>(Eigen::Vector3d(rv[0], rv[1], rv[2]));
    o.imu_axes.trim_s = s->GetDouble("trim", o.imu_axes.trim_s);
    RequireNonNegative(*s, "trim", o.imu_axes.trim_s);
  }
  if (auto s = m.GetOptionalMap("lever_arm")) {
    o.lever_arm.mode = s->GetEnum("mode", {"co_located", "measured"}, o.lever_arm.mode);
    const Eigen::VectorXd p = s->GetVector("p_cam_imu", Eigen::VectorXd(Eigen::Vector3d::Zero()));
    o.lever_arm.p_cam_imu = Eigen::Vector3d(p[0], p[1], p[2]);
    if (s->Has("sigma")) {
      o.lever_arm.sigma = s->GetDouble("sigma");
      RequireNonNegative(*s, "sigma", *o.lever_arm.sigma);
    } else {
      s->Ignore("sigma");
    }
  }
  if (auto s = m.GetOptionalMap("clock")) {
    o.clock.filter_order = s->GetInt("filter_order", o.clock.filter_order);
    if (o.clock.filter_order < 1 || o.clock.filter_order > 12) s->Fail("filter_order", "must be in 1..12");
    o.clock.cutoff_hz = s->GetDouble("cutoff", o.clock.cutoff_hz);
    RequirePositive(*s, "cutoff", o.clock.cutoff_hz);
    o.clock.axis_mode = s->GetEnum("axis", {"projection", "nearest_axis"}, o.clock.axis_mode);
    if (auto t = s->GetOptionalMap("threshold")) {
      o.clock.threshold_mode = t->GetEnum("mode", {"relative", "absolute"}, o.clock.threshold_mode);
      o.clock.threshold_fraction = t->GetDouble("fraction", o.clock.threshold_fraction);
      RequirePositive(*t, "fraction", o.clock.threshold_fraction);
      o.clock.threshold_absolute = t->GetDouble("absolute", o.clock.threshold_absolute);
      RequirePositive(*t, "absolute", o.clock.threshold_absolute);
    }
    o.clock.baseline_s = s->GetDouble("baseline", o.clock.baseline_s);
    RequirePositive(*s, "baseline", o.clock.baseline_s);
    o.clock.min_quiet_s = s->GetDouble("min_quiet", o.clock.min_quiet_s);
    RequirePositive(*s, "min_quiet", o.clock.min_quiet_s);
    o.clock.min_lobe_s = s->GetDouble("min_lobe", o.clock.min_lobe_s);
    RequireNonNegative(*s, "min_lobe", o.clock.min_lobe_s);
  }
  m.Finish();
  return o;
}

StepwiseOptions LoadStepwiseOptions(const std::string& path) { return ParseStepwiseOptions(YamlMap::LoadFile(path)); }

YAML::Node StepwiseOptionsToYaml(const StepwiseOptions& o) {
  YAML::Node n;
  Put(n["target"], "z_from_marks", o.target.z_from_marks);
  Put(n["camera"], "max_images", o.camera.max_images, "min_corners", o.camera.min_corners, "estimate_k3",
      o.camera.estimate_k3, "max_iterations", o.camera.max_iterations, "epsilon", o.camera.epsilon);
  Put(n["hand_eye"], "method", o.hand_eye.method, "max_images", o.hand_eye.max_images, "max_hand_eye_images",
      o.hand_eye.max_hand_eye_images, "max_robot_gap", o.hand_eye.max_robot_gap_s);
  Put(n["imu_axes"], "rule", o.imu_axes.rule, "tolerance", o.imu_axes.tolerance, "nominal_r_tool_imu",
      Vec(LogR(o.imu_axes.R_tool_imu_nominal)), "trim", o.imu_axes.trim_s);
  Put(n["lever_arm"], "mode", o.lever_arm.mode, "p_cam_imu", Vec(o.lever_arm.p_cam_imu), "sigma",
      o.lever_arm.sigma ? YAML::Node(*o.lever_arm.sigma) : YAML::Node(YAML::NodeType::Null));
  YAML::Node threshold;
  Put(threshold, "mode", o.clock.threshold_mode, "fraction", o.clock.threshold_fraction, "absolute",
      o.clock.threshold_absolute);
  Put(n["clock"], "filter_order", o.clock.filter_order, "cutoff", o.clock.cutoff_hz, "axis", o.clock.axis_mode,
      "threshold", threshold, "baseline", o.clock.baseline_s, "min_quiet", o.clock.min_quiet_s, "min_lobe",
      o.clock.min_lobe_s);
  return n;
}

namespace {

// One progress line on stderr (none when quiet).
__attribute__((format(printf, 2, 3))) void Say(bool quiet, const char* fmt, ...) {
  if (quiet) return;
  va_list args;
  va_start(args, fmt);
  std::vfprintf(stderr, fmt, args);
  va_end(args);
  std::fprintf(stderr, "\n");
}

YAML::Node TargetDiagnostics(const TargetFromMarksResult& target, const Dataset& ds, const StepwiseOptions& o) {
  YAML::Node d;
  d["yaw_deg"] = target.yaw * kRadToDeg;
  d["distance_in_target_m"] = target.distance_in_target;
  d["distance_in_base_m"] = target.distance_in_base;
  d["marks_sigma_m"] = ds.marks_sigma;
  d["assumed"] = "tz = " + std::string(o.target.z_from_marks ? "mean z of the marks" : "0") + ", rx = ry = 0 (level)";
  return d;
}

YAML::Node ZhangDiagnostics(const ZhangResult& zhang, const std::vector<ImagePose>& poses, const StepwiseOptions& o) {
  YAML::Node d;
  d["images_used"] = static_cast<int>(zhang.images_used.size());
  d["images_eligible"] = zhang.images_eligible;
  d["rms_px"] = zhang.rms_px;
  d["k3"] = o.camera.estimate_k3 ? "estimated" : "fixed at 0";
  d["pnp_images"] = static_cast<int>(poses.size());
  std::vector<double> rms;
  for (const auto& p : poses) rms.push_back(p.rms_px);
  if (!rms.empty()) {
    std::nth_element(rms.begin(), rms.begin() + rms.size() / 2, rms.end());
    d["pnp_median_rms_px"] = rms[rms.size() / 2];
  }
  return d;
}

YAML::Node ClockDiagnostics(const ClockResult& clock, const StepwiseOptions& o) {
  YAML::Node d;
  Put(d, "pc_start_s", clock.detection.start, "pc_end_s", clock.detection.end, "robot_start_s", clock.robot_start,
      "robot_end_s", clock.robot_end, "offset_from_start_s", clock.offset_start, "offset_from_end_s",
      clock.offset_end, "threshold_m_s2", clock.threshold, "expected_peak_m_s2", clock.expected_peak,
      "still_level_m_s2", clock.detection.baseline, "filtered_noise_std_m_s2", clock.detection.noise_std,
      "imu_rate_hz", clock.sample_rate, "axis_mode", o.clock.axis_mode, "axis_in_imu", Vec(clock.axis_in_imu));
  d["filter"] = "Butterworth order " + std::to_string(o.clock.filter_order) + ", cut-off " +
                std::to_string(o.clock.cutoff_hz) + " Hz, forward-backward";
  d["sigma_note"] = "noise-only first order (filtered noise std / slope at the crossings); excludes the detection delay";
  return d;
}

YAML::Node HandEyeDiagnostics(const HandEyeResult& he, const StepwiseOptions& o) {
  YAML::Node d;
  d["method"] = o.hand_eye.method;
  d["images_used"] = he.images_used;
  d["spread_translation_mm"] = he.spread_t * 1e3;
  d["spread_rotation_deg"] = he.spread_r * kRadToDeg;
  if (o.hand_eye.method == "seed_average")
    d["sigma_note"] = "sample std / sqrt(n) per component (rotation: of Log(R_i R_mean^T)); images assumed independent";
  else
    d["sigma_note"] = "calibrateHandEye gives no uncertainty";
  return d;
}

YAML::Node ImuAxesDiagnostics(const ImuAxesResult& axes, const StepwiseOptions& o) {
  YAML::Node d;
  d["rule"] = o.imu_axes.rule;
  d["tolerance_sin"] = o.imu_axes.tolerance;
  d["within_tolerance"] = axes.within_tolerance;
  d["corrected"] = axes.corrected;
  for (const auto& a : axes.axes) {
    YAML::Node x;
    Put(x, "axis", a.axis, "sensor", a.sensor, "angle_deg", a.angle * kRadToDeg, "sin_angle", a.sin_angle,
        "linearity", a.linearity, "samples", a.samples, "measured_in_imu", Vec(a.measured_in_imu));
    d["axes"].push_back(x);
  }
  d["fitted_r_tool_imu"] = Vec(LogR(axes.R_tool_imu_fit));
  d["used_r_tool_imu"] = Vec(LogR(axes.R_tool_imu));
  return d;
}

// What the six steps produce, as DESIGN.md scalars with the protocol's sigma where a step gives one.
struct StepResults {
  TargetFromMarksResult target;
  ZhangResult zhang;
  ClockResult clock;
  HandEyeResult hand_eye;
  ImuAxesResult axes;
  LeverArmResult lever;
};

void AddEstimates(const StepResults& s, const StepwiseOptions& o, Result* res) {
  for (int k = 0; k < 9; ++k)
    Add(res, std::string("camera.") + IntrinsicName(LensModel::kPinholeRadTan, k), s.zhang.intrinsics[k],
        s.zhang.sigma[k], k < 4 ? "px" : "1", s.zhang.sigma[k] ? "estimated" : "fixed");
  {
    const Pose& T = s.target.T_base_target;
    const Eigen::Matrix3d& c = s.target.cov_xy_yaw;
    Add(res, "T_base_target.tx", T.p.x(), std::sqrt(c(0, 0)), "m", "estimated");
    Add(res, "T_base_target.ty", T.p.y(), std::sqrt(c(1, 1)), "m", "estimated");
    Add(res, "T_base_target.tz", T.p.z(), std::nullopt, "m", "assumed");
    const Eigen::Vector3d rv = T.RotVec();
    Add(res, "T_base_target.rx", rv.x(), std::nullopt, "rad", "assumed");
    Add(res, "T_base_target.ry", rv.y(), std::nullopt, "rad", "assumed");
    Add(res, "T_base_target.rz", rv.z(), std::sqrt(c(2, 2)), "rad", "estimated");
  }
  const HandEyeResult& he = s.hand_eye;
  AddPose(res, "T_tool_cam", he.T_tool_cam,
          he.cov_t ? std::optional<Eigen::Vector3d>(SqrtDiag(*he.cov_t)) : std::nullopt,
          he.cov_r ? std::optional<Eigen::Vector3d>(SqrtDiag(*he.cov_r)) : std::nullopt, "estimated");
  {
    // T_cam_imu: R = R_tool_cam^T R_tool_imu (step 4's), p = the lever arm (step 5).
    const Eigen::Matrix3d R_cam_imu = he.T_tool_cam.R().transpose() * s.axes.R_tool_imu;
    const Pose T(Eigen::Quaterniond(R_cam_imu), s.lever.p_cam_imu);
    const std::optional<Eigen::Vector3d> st =
        s.lever.sigma ? std::optional<Eigen::Vector3d>(Eigen::Vector3d::Constant(*s.lever.sigma)) : std::nullopt;
    const Eigen::Vector3d rv = T.RotVec();
    const char* kAx = "xyz";
    const std::string ts = o.lever_arm.mode == "measured" ? "measured" : "assumed";
    for (int i = 0; i < 3; ++i)
      Add(res, std::string("T_cam_imu.t") + kAx[i], T.p[i], st ? std::optional<double>((*st)[i]) : std::nullopt, "m",
          ts);
    for (int i = 0; i < 3; ++i)
      Add(res, std::string("T_cam_imu.r") + kAx[i], rv[i], std::nullopt, "rad",
          s.axes.corrected ? "estimated" : "assumed");
  }
  Add(res, "clock.offset", s.clock.offset, s.clock.sigma, "s", "estimated");
}

}  // namespace

Result RunStepwiseProtocol(const Dataset& ds, const StepwiseOptions& o, bool quiet) {
  const std::string& file = ds.problem_file;
  if (ds.rig == "eye_to_hand")
    throw InputError(file, "key rig",
                     "the stepwise protocol (seed/calibration_protocol.md) is that of an eye-in-hand rig (the target "
                     "on the floor, touched with the tool tip); this dataset is eye_to_hand: solve it jointly "
                     "(rigcal solve, configs/joint.yaml)");
  if (!ds.has_camera()) throw InputError(file, "key camera", "the stepwise protocol needs camera detections");
  if (!ds.has_robot()) throw InputError(file, "key robot", "the stepwise protocol needs robot poses");
  if (!ds.has_imu()) throw InputError(file, "key imu", "the stepwise protocol needs IMU data");
  Result res;
  res.method = "stepwise";
  res.dataset = ds.problem_file;
  YAML::Node diag;
  const std::vector<std::string> order = {"target_from_marks", "zhang", "clock_offset",
                                          "camera_in_tool",    "imu_axes", "lever_arm"};
  for (const auto& s : order) diag["order"].push_back(s);
  diag["order"].SetStyle(YAML::EmitterStyle::Flow);
  StepResults s;

  // Step 1.
  s.target = TargetFromMarks(ds.marks, ds.marks_sigma, o.target, file);
  Say(quiet, "stepwise 1/6 target from marks: x %.4f m, y %.4f m, yaw %.3f deg", s.target.T_base_target.p.x(),
      s.target.T_base_target.p.y(), s.target.yaw * kRadToDeg);
  diag["target_from_marks"] = TargetDiagnostics(s.target, ds, o);

  // Step 2.
  s.zhang = CalibrateZhang(ds, o.camera);
  Say(quiet, "stepwise 2/6 Zhang: %zu images, RMS %.3f px per corner (cv::calibrateCamera), fx %.2f fy %.2f cx %.2f "
      "cy %.2f",
      s.zhang.images_used.size(), s.zhang.rms_px, s.zhang.intrinsics[0], s.zhang.intrinsics[1],
      s.zhang.intrinsics[2], s.zhang.intrinsics[3]);
  const std::vector<ImagePose> poses = EstimateImagePoses(ds, s.zhang.intrinsics, o.camera.min_corners);
  diag["zhang"] = ZhangDiagnostics(s.zhang, poses, o);
  // Cameras 1, 2, ... (more_cameras): step 2 on each camera's own images, then its pose in camera 0 from the images
  // both took (steps.h, EstimateCameraInCamera0); their estimates listed after camera 0's.
  Result more;
  for (int k = 1; k < ds.camera_count(); ++k) {
    const Dataset dk = ds.CameraAlone(k);
    const ZhangResult zk = CalibrateZhang(dk, o.camera);
    const std::vector<ImagePose> pk = EstimateImagePoses(dk, zk.intrinsics, o.camera.min_corners);
    const CameraInCamera0Result ck = EstimateCameraInCamera0(poses, ds.images, pk, dk.images);
    const std::string pre = CameraPrefix(k), pose = "T_cam0_cam" + std::to_string(k);
    Say(quiet, "stepwise 2/6 camera %d: Zhang on %zu images, RMS %.3f px, fx %.2f; %s from %d shared images, "
        "spread %.2f mm %.3f deg", k, zk.images_used.size(), zk.rms_px, zk.intrinsics[0], pose.c_str(),
        ck.images_used, ck.T_cam0_cam.spread_t * 1e3, ck.T_cam0_cam.spread_r * kRadToDeg);
    for (int e = 0; e < 9; ++e)
      Add(&more, pre + "camera." + IntrinsicName(LensModel::kPinholeRadTan, e), zk.intrinsics[e], zk.sigma[e],
          e < 4 ? "px" : "1", zk.sigma[e] ? "estimated" : "fixed");
    AddPose(&more, pose, ck.T_cam0_cam.T, SqrtDiag(ck.T_cam0_cam.cov_t), SqrtDiag(ck.T_cam0_cam.cov_r), "estimated");
    YAML::Node dn = ZhangDiagnostics(zk, pk, o);
    dn["camera"] = k;
    dn["detections"] = dk.camera.detections_file;
    dn[pose]["images_used"] = ck.images_used;
    dn[pose]["spread_translation_mm"] = ck.T_cam0_cam.spread_t * 1e3;
    dn[pose]["spread_rotation_deg"] = ck.T_cam0_cam.spread_r * kRadToDeg;
    dn[pose]["method"] = "per shared image T_cam0_target T_camk_target^-1 (solvePnP, each camera's Zhang intrinsics), "
                         "averaged; sigma the sample std / sqrt(n) (images assumed independent)";
    diag["more_cameras"].push_back(dn);
  }

  // Step 6 (before 3 and 4: both need the robot time of PC-stamped data).
  s.clock = EstimateClockOffset(ds, o.imu_axes.R_tool_imu_nominal, o.clock);
  Say(quiet, "stepwise 6/6 clock: offset %.6f s (start %.6f, end %.6f)", s.clock.offset, s.clock.offset_start,
      s.clock.offset_end);
  diag["clock_offset"] = ClockDiagnostics(s.clock, o);

  // Step 3.
  s.hand_eye = EstimateToolCam(ds.robot, poses, s.target.T_base_target, s.clock.offset, o.hand_eye);
  Say(quiet, "stepwise 3/6 camera in tool (%s): %d images, spread %.2f mm %.3f deg", o.hand_eye.method.c_str(),
      s.hand_eye.images_used, s.hand_eye.spread_t * 1e3, s.hand_eye.spread_r * kRadToDeg);
  diag["camera_in_tool"] = HandEyeDiagnostics(s.hand_eye, o);

  // Step 4.
  s.axes = EstimateImuAxes(ds, s.clock.offset, o.imu_axes);
  for (const auto& a : s.axes.axes)
    Say(quiet, "stepwise 4/6 IMU axis %-5s (%s): %.3f deg from expected", a.axis.c_str(), a.sensor.c_str(),
        a.angle * kRadToDeg);
  if (!s.axes.within_tolerance && !s.axes.corrected)
    Say(quiet, "stepwise 4/6 warning: an IMU axis is beyond the %.3g tolerance; the seed's rule leaves it uncorrected",
        o.imu_axes.tolerance);
  diag["imu_axes"] = ImuAxesDiagnostics(s.axes, o);

  // Step 5.
  s.lever = LeverArm(o.lever_arm);
  diag["lever_arm"]["mode"] = o.lever_arm.mode;
  diag["lever_arm"]["p_cam_imu_m"] = Vec(s.lever.p_cam_imu);

  AddEstimates(s, o, &res);
  res.estimates.insert(res.estimates.end(), more.estimates.begin(), more.estimates.end());
  diag["config"] = StepwiseOptionsToYaml(o);
  res.extra["stepwise"] = diag;
  return res;
}

}  // namespace stepwise
}  // namespace rigcal
