#include "rigcal/sim/simulator.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/progress.h"
#include "rigcal/models/imu_model.h"

namespace rigcal {

// ---------------------------------------------------------------------------------------------------------
// Ground-truth names (DESIGN.md).

const char* SimPoseName(bool eye_to_hand, int slot) {
  static const char* kEyeInHand[3] = {"T_tool_cam", "T_base_target", "T_cam_imu"};
  static const char* kEyeToHand[3] = {"T_base_cam", "T_tool_target", "T_target_imu"};
  return (eye_to_hand ? kEyeToHand : kEyeInHand)[slot];
}

std::vector<TruthBinding> BindTruth(SimTruth* t, LensModel lens, bool eye_to_hand) {
  std::vector<TruthBinding> b;
  for (int i = 0; i < kNumIntrinsics; ++i) {
    const std::string n = IntrinsicName(lens, i);
    if (n == "unused") continue;
    b.push_back({"camera." + n, &t->intrinsics[i], i < 4 ? "px" : "1"});
  }
  const char* kPoseNames[6] = {"tx", "ty", "tz", "rx", "ry", "rz"};
  auto pose = [&](const std::string& prefix, double* v) {
    for (int i = 0; i < 6; ++i) b.push_back({prefix + "." + kPoseNames[i], &v[i], i < 3 ? "m" : "rad"});
  };
  pose(SimPoseName(eye_to_hand, 0), t->T_tool_cam);
  pose(SimPoseName(eye_to_hand, 1), t->T_base_target);
  pose(SimPoseName(eye_to_hand, 2), t->T_cam_imu);
  const char* kAccelM[6] = {"M00", "M10", "M11", "M20", "M21", "M22"};
  for (int i = 0; i < 6; ++i) b.push_back({std::string("imu.accel.") + kAccelM[i], &t->accel_M[i], "1"});
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      b.push_back({"imu.gyro.M" + std::to_string(r) + std::to_string(c), &t->gyro_M[3 * r + c], "1"});
  const char* kXyz[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) b.push_back({std::string("imu.accel.bias.") + kXyz[i], &t->accel_bias[i], "m/s^2"});
  for (int i = 0; i < 3; ++i) b.push_back({std::string("imu.gyro.bias.") + kXyz[i], &t->gyro_bias[i], "rad/s"});
  for (int i = 0; i < 3; ++i) b.push_back({std::string("gravity.") + kXyz[i], &t->gravity[i], "m/s^2"});
  b.push_back({"clock.offset", &t->clock_offset, "s"});
  b.push_back({"clock.drift", &t->clock_drift, "1"});
  b.push_back({"clock.camera_latency", &t->camera_latency, "s"});
  for (size_t k = 1; k <= t->cams.size(); ++k) {
    SimTruth::Camera& cam = t->cams[k - 1];
    const std::string prefix = "cam" + std::to_string(k) + ".";
    for (int i = 0; i < kNumIntrinsics; ++i) {
      const std::string n = IntrinsicName(cam.lens, i);
      if (n != "unused") b.push_back({prefix + "camera." + n, &cam.intrinsics[i], i < 4 ? "px" : "1"});
    }
    pose("T_cam0_cam" + std::to_string(k), cam.T_cam0_cam);
    b.push_back({prefix + "clock.camera_latency", &cam.camera_latency, "s"});
  }
  return b;
}

std::vector<TruthValue> TruthList(const SimTruth& truth, LensModel lens, bool eye_to_hand) {
  SimTruth copy = truth;
  std::vector<TruthValue> out;
  for (const auto& b : BindTruth(&copy, lens, eye_to_hand)) out.push_back({b.name, *b.value, b.unit});
  return out;
}

SimTruth SimConfig::EffectiveTruth() const {
  SimTruth t = nominal;
  const auto bindings = BindTruth(&t, lens, eye_to_hand);
  for (const auto& [name, value] : truth_overrides)
    for (const auto& b : bindings)
      if (b.name == name) *b.value = value;
  return t;
}

// ---------------------------------------------------------------------------------------------------------
// Configuration.

namespace {

// A sub-map, or an empty one when the key is absent (every key has a default).
YamlMap Section(const YamlMap& m, const std::string& key) {
  if (m.Has(key)) return m.GetMap(key);
  m.Ignore(key);
  return YamlMap::LoadString("{}", m.file());
}

// The admissible range of a scalar key.
enum class Range { kAny, kPositive, kNonNegative, kFraction, kAmplitudeRad };

// One optional scalar key of a section: read into *value (its default on entry), checked against its range.
struct ScalarKey {
  const char* key;
  double* value;
  Range range;
};

void ReadScalars(const YamlMap& m, std::initializer_list<ScalarKey> keys) {
  for (const ScalarKey& k : keys) {
    const double v = m.GetDouble(k.key, *k.value);
    if (k.range == Range::kPositive && !(v > 0.0)) m.Fail(k.key, "must be > 0");
    if ((k.range == Range::kNonNegative || k.range == Range::kAmplitudeRad) && !(v >= 0.0))
      m.Fail(k.key, "must be >= 0");
    if (k.range == Range::kFraction && !(v >= 0.0 && v <= 1.0)) m.Fail(k.key, "must be in [0, 1]");
    if (k.range == Range::kAmplitudeRad && v > 1.5) m.Fail(k.key, "must be <= 1.5 rad");
    *k.value = v;
  }
}

// An optional integer key of at least `min` (`what`: the message otherwise).
int IntAtLeast(const YamlMap& m, const std::string& key, int def, int min, const char* what) {
  const int v = m.GetInt(key, def);
  if (v < min) m.Fail(key, what);
  return v;
}

void ReadVector(const YamlMap& m, const std::string& key, double* v, int n) {
  const Eigen::VectorXd def = Eigen::Map<const Eigen::VectorXd>(v, n);
  const Eigen::VectorXd x = m.GetVector(key, def);
  for (int i = 0; i < n; ++i) v[i] = x[i];
}

void ReadPose(const YamlMap& root, const std::string& key, double* pose6) {
  const YamlMap m = Section(root, key);
  ReadVector(m, "translation", pose6, 3);
  ReadVector(m, "rotation", pose6 + 3, 3);
}

void ParseTrajectory(const YamlMap& y, SimConfig* c) {
  TrajectoryOptions& o = c->trajectory;
  const YamlMap tr = Section(y, "trajectory");
  ReadScalars(tr, {{"ramp", &o.ramp, Range::kNonNegative}, {"home_height", &c->home_height, Range::kPositive}});
  const YamlMap ts = Section(tr, "time_sync");
  ReadScalars(
      ts, {{"amplitude", &o.sync_amplitude, Range::kNonNegative}, {"frequency", &o.sync_frequency, Range::kPositive}});
  o.sync_cycles = IntAtLeast(ts, "cycles", o.sync_cycles, 0, "must be >= 0");
  ReadScalars(ts, {{"still", &o.sync_still, Range::kNonNegative}});
  ReadScalars(Section(tr, "axes"), {{"translation_amplitude", &o.axis_translation_amplitude, Range::kNonNegative},
                                    {"rotation_amplitude", &o.axis_rotation_amplitude, Range::kAmplitudeRad},
                                    {"frequency", &o.axis_frequency, Range::kPositive},
                                    {"duration", &o.axis_duration, Range::kNonNegative},
                                    {"gap", &o.axis_gap, Range::kNonNegative}});
  ReadScalars(Section(tr, "experiment"),
              {{"duration", &o.experiment_duration, Range::kNonNegative},
               {"translation_amplitude", &o.experiment_translation_amplitude, Range::kNonNegative},
               {"rotation_amplitude", &o.experiment_rotation_amplitude, Range::kAmplitudeRad},
               {"max_frequency", &o.experiment_max_frequency, Range::kPositive},
               {"ramp", &o.experiment_ramp, Range::kNonNegative}});
}

// A camera's lens, size and intrinsics (camera: and each entry of more_cameras:).
void ReadLens(const YamlMap& cam, LensModel* lens, int* width, int* height, double* intrinsics) {
  *lens = LensModelFromString(cam.GetEnum("model", {"pinhole-radtan", "equidistant"}, "pinhole-radtan"));
  *width = IntAtLeast(cam, "width", *width, 1, "must be > 0");
  *height = IntAtLeast(cam, "height", *height, 1, "must be > 0");
  ReadScalars(cam, {{"fx", &intrinsics[0], Range::kPositive},
                    {"fy", &intrinsics[1], Range::kPositive},
                    {"cx", &intrinsics[2], Range::kAny},
                    {"cy", &intrinsics[3], Range::kAny}});
  if (*lens == LensModel::kEquidistant) {
    double d[4] = {0.0, 0.0, 0.0, 0.0};
    ReadVector(cam, "distortion", d, 4);
    for (int i = 0; i < 4; ++i) intrinsics[4 + i] = d[i];
    intrinsics[8] = 0.0;
  } else {
    ReadVector(cam, "distortion", intrinsics + 4, 5);
  }
}

// more_cameras: cameras 1, 2, ... as camera: (without its other noise keys) plus T_cam0_cam, camera_latency and
// optionally corner_noise (px; camera 0's when absent; the correlation time is camera 0's).
void ParseMoreCameras(const YamlMap& y, SimConfig* c) {
  if (!y.Has("more_cameras")) return;
  const std::vector<YamlMap> list = y.GetMapList("more_cameras");
  if (list.empty()) y.Fail("more_cameras", "is empty (leave the key out for one camera)");
  if (list.size() > 15) y.Fail("more_cameras", "at most 15 further cameras, got " + std::to_string(list.size()));
  for (const YamlMap& m : list) {
    SimTruth::Camera cam;
    SimConfig::CameraSize size;
    ReadLens(m, &cam.lens, &size.width, &size.height, cam.intrinsics);
    ReadPose(m, "T_cam0_cam", cam.T_cam0_cam);
    ReadScalars(m, {{"camera_latency", &cam.camera_latency, Range::kAny}});
    if (m.Has("corner_noise")) ReadScalars(m, {{"corner_noise", &size.corner_px, Range::kNonNegative}});
    m.Finish();
    c->nominal.cams.push_back(cam);
    c->more_cameras.push_back(size);
  }
}

void ParseCameraAndTarget(const YamlMap& y, SimConfig* c) {
  SimTruth& t = c->nominal;
  const YamlMap cam = Section(y, "camera");
  ReadLens(cam, &c->lens, &c->width, &c->height, t.intrinsics);
  ReadScalars(cam, {{"corner_noise", &c->corner_px, Range::kNonNegative},
                    {"corner_noise_correlation", &c->corner_correlation_s, Range::kNonNegative}});
  c->min_corners = IntAtLeast(cam, "min_corners", c->min_corners, 1, "must be >= 1");

  const YamlMap tg = Section(y, "target");
  c->target_rows = IntAtLeast(tg, "rows", c->target_rows, 1, "must be > 0");
  c->target_cols = IntAtLeast(tg, "cols", c->target_cols, 1, "must be > 0");
  ReadScalars(tg, {{"square", &c->target_square, Range::kPositive}});
}

void ParseImuAndGravity(const YamlMap& y, SimConfig* c) {
  SimTruth& t = c->nominal;
  const YamlMap imu = Section(y, "imu");
  ReadScalars(imu, {{"gyro_noise_density", &c->gyro_noise_density, Range::kNonNegative},
                    {"accel_noise_density", &c->accel_noise_density, Range::kNonNegative},
                    {"gyro_bias_random_walk", &c->gyro_bias_random_walk, Range::kNonNegative},
                    {"accel_bias_random_walk", &c->accel_bias_random_walk, Range::kNonNegative}});
  ReadVector(imu, "accel_M", t.accel_M, 6);
  ReadVector(imu, "gyro_M", t.gyro_M, 9);
  ReadVector(imu, "accel_bias", t.accel_bias, 3);
  ReadVector(imu, "gyro_bias", t.gyro_bias, 3);

  const YamlMap g = Section(y, "gravity");
  ReadScalars(g, {{"magnitude", &c->gravity_magnitude, Range::kPositive}});
  ReadVector(g, "tilt", c->gravity_tilt, 2);
  const Eigen::Vector3d gv = GravityFromTilt(c->gravity_tilt, c->gravity_magnitude);
  for (int i = 0; i < 3; ++i) t.gravity[i] = gv[i];
}

void ParseClockRobotMarks(const YamlMap& y, SimConfig* c) {
  SimTruth& t = c->nominal;
  const YamlMap clk = Section(y, "clock");
  ReadScalars(clk, {{"offset", &t.clock_offset, Range::kAny}, {"drift", &t.clock_drift, Range::kAny}});
  if (std::abs(t.clock_drift) >= 0.01) clk.Fail("drift", "must be within +-0.01");
  ReadScalars(clk, {{"camera_latency", &t.camera_latency, Range::kAny}});

  ReadScalars(Section(y, "robot"), {{"position_noise", &c->robot_position_noise, Range::kNonNegative},
                                    {"rotation_noise", &c->robot_rotation_noise, Range::kNonNegative}});

  if (c->eye_to_hand) {  // the marks are touched on the floor target of an eye-in-hand rig
    if (y.Has("marks"))
      y.Fail("marks", "an eye_to_hand rig has no calibration marks (its target is on the tool)");
    y.Ignore("marks");
    c->marks.clear();
    return;
  }
  const YamlMap mk = Section(y, "marks");
  ReadScalars(mk, {{"sigma", &c->marks_sigma, Range::kNonNegative}});
  if (mk.Has("points")) {
    c->marks.clear();
    for (const YamlMap& p : mk.GetMapList("points")) {
      SimMark m;
      m.name = p.GetString("name");
      const Eigen::VectorXd v = p.GetVector("point_in_target", 3);
      m.point_in_target = v;
      c->marks.push_back(m);
    }
  } else {
    mk.Ignore("points");
  }
}

void ParseOutliers(const YamlMap& y, SimConfig* c) {
  const YamlMap out = Section(y, "outliers");
  ReadScalars(out, {{"corner_fraction", &c->corner_outlier_fraction, Range::kFraction},
                    {"corner_min_px", &c->corner_outlier_min_px, Range::kPositive},
                    {"corner_max_px", &c->corner_outlier_max_px, Range::kPositive}});
  if (c->corner_outlier_max_px < c->corner_outlier_min_px) out.Fail("corner_max_px", "must be >= corner_min_px");
  ReadScalars(out, {{"imu_fraction", &c->imu_outlier_fraction, Range::kFraction},
                    {"gyro_spike", &c->imu_gyro_spike, Range::kNonNegative},
                    {"accel_spike", &c->imu_accel_spike, Range::kNonNegative}});
}

// Ground-truth overrides by DESIGN.md name.
void ParseTruthOverrides(const YamlMap& y, SimConfig* c) {
  const YamlMap tm = Section(y, "truth");
  SimTruth scratch = c->nominal;
  const auto bindings = BindTruth(&scratch, c->lens, c->eye_to_hand);
  for (const std::string& key : tm.Keys()) {
    const bool known =
        std::any_of(bindings.begin(), bindings.end(), [&](const TruthBinding& b) { return b.name == key; });
    if (!known)
      tm.Fail(key, std::string("unknown ground-truth name (DESIGN.md scalar names, e.g. clock.offset, ") +
                       SimPoseName(c->eye_to_hand, 2) + ".tz, camera.fx)");
    const double v = tm.GetDouble(key);
    if (key == "clock.drift" && std::abs(v) >= 0.01) tm.Fail(key, "must be within +-0.01");
    if ((key == "camera.fx" || key == "camera.fy") && !(v > 0.0)) tm.Fail(key, "must be > 0");
    c->truth_overrides.emplace_back(key, v);
  }
}

}  // namespace

SimConfig ParseSimConfig(const YamlMap& y) {
  SimConfig c;
  c.file = y.file();
  const int64_t seed = y.GetInt64("seed", 1);
  if (seed < 0) y.Fail("seed", "must be >= 0");
  c.seed = static_cast<uint64_t>(seed);
  c.name = y.GetString("name", c.name);
  if (c.name.empty()) y.Fail("name", "must not be empty");
  c.eye_to_hand = y.GetEnum("rig", {"eye_in_hand", "eye_to_hand"}, "eye_in_hand") == "eye_to_hand";
  c.trajectory.motion = MotionKindFromString(y.GetEnum("motion", MotionKindNames(), "full"));
  ReadScalars(Section(y, "rates"), {{"camera", &c.camera_rate, Range::kPositive},
                                    {"imu", &c.imu_rate, Range::kPositive},
                                    {"robot", &c.robot_rate, Range::kPositive}});
  ReadScalars(Section(y, "logging"),
              {{"pc_lead", &c.pc_lead, Range::kNonNegative}, {"pc_tail", &c.pc_tail, Range::kNonNegative}});
  ParseTrajectory(y, &c);
  ParseCameraAndTarget(y, &c);
  ParseMoreCameras(y, &c);
  ParseImuAndGravity(y, &c);
  ReadPose(y, SimPoseName(c.eye_to_hand, 0), c.nominal.T_tool_cam);
  ReadPose(y, SimPoseName(c.eye_to_hand, 1), c.nominal.T_base_target);
  ReadPose(y, SimPoseName(c.eye_to_hand, 2), c.nominal.T_cam_imu);
  ParseClockRobotMarks(y, &c);
  ParseOutliers(y, &c);
  ParseTruthOverrides(y, &c);
  y.Finish();
  return c;
}

SimConfig LoadSimConfig(const std::string& path) { return ParseSimConfig(YamlMap::LoadFile(path)); }

namespace {

void EmitSeq(YAML::Emitter& e, const double* v, int n) {
  e << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < n; ++i) e << v[i];
  e << YAML::EndSeq;
}

void EmitPose(YAML::Emitter& e, const char* key, const double* pose6) {
  e << YAML::Key << key << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "translation" << YAML::Value;
  EmitSeq(e, pose6, 3);
  e << YAML::Key << "rotation" << YAML::Value;
  EmitSeq(e, pose6 + 3, 3);
  e << YAML::EndMap;
}

}  // namespace

std::string SimConfigToYaml(const SimConfig& c) {
  const TrajectoryOptions& o = c.trajectory;
  const SimTruth& t = c.nominal;
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  e << YAML::Key << "seed" << YAML::Value << c.seed;
  e << YAML::Key << "name" << YAML::Value << c.name;
  if (c.eye_to_hand) e << YAML::Key << "rig" << YAML::Value << "eye_to_hand";
  e << YAML::Key << "motion" << YAML::Value << MotionKindName(o.motion);
  e << YAML::Key << "rates" << YAML::Value << YAML::BeginMap << YAML::Key << "camera" << YAML::Value << c.camera_rate
    << YAML::Key << "imu" << YAML::Value << c.imu_rate << YAML::Key << "robot" << YAML::Value << c.robot_rate
    << YAML::EndMap;
  e << YAML::Key << "logging" << YAML::Value << YAML::BeginMap << YAML::Key << "pc_lead" << YAML::Value << c.pc_lead
    << YAML::Key << "pc_tail" << YAML::Value << c.pc_tail << YAML::EndMap;
  e << YAML::Key << "trajectory" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "ramp" << YAML::Value << o.ramp << YAML::Key << "home_height" << YAML::Value << c.home_height;
  e << YAML::Key << "time_sync" << YAML::Value << YAML::BeginMap << YAML::Key << "amplitude" << YAML::Value
    << o.sync_amplitude << YAML::Key << "frequency" << YAML::Value << o.sync_frequency << YAML::Key << "cycles"
    << YAML::Value << o.sync_cycles << YAML::Key << "still" << YAML::Value << o.sync_still << YAML::EndMap;
  e << YAML::Key << "axes" << YAML::Value << YAML::BeginMap << YAML::Key << "translation_amplitude" << YAML::Value
    << o.axis_translation_amplitude << YAML::Key << "rotation_amplitude" << YAML::Value << o.axis_rotation_amplitude
    << YAML::Key << "frequency" << YAML::Value << o.axis_frequency << YAML::Key << "duration" << YAML::Value
    << o.axis_duration << YAML::Key << "gap" << YAML::Value << o.axis_gap << YAML::EndMap;
  e << YAML::Key << "experiment" << YAML::Value << YAML::BeginMap << YAML::Key << "duration" << YAML::Value
    << o.experiment_duration << YAML::Key << "translation_amplitude" << YAML::Value
    << o.experiment_translation_amplitude << YAML::Key << "rotation_amplitude" << YAML::Value
    << o.experiment_rotation_amplitude << YAML::Key << "max_frequency" << YAML::Value << o.experiment_max_frequency
    << YAML::Key << "ramp" << YAML::Value << o.experiment_ramp << YAML::EndMap;
  e << YAML::EndMap;
  e << YAML::Key << "camera" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "model" << YAML::Value << LensModelName(c.lens);
  e << YAML::Key << "width" << YAML::Value << c.width << YAML::Key << "height" << YAML::Value << c.height;
  e << YAML::Key << "fx" << YAML::Value << t.intrinsics[0] << YAML::Key << "fy" << YAML::Value << t.intrinsics[1];
  e << YAML::Key << "cx" << YAML::Value << t.intrinsics[2] << YAML::Key << "cy" << YAML::Value << t.intrinsics[3];
  e << YAML::Key << "distortion" << YAML::Value;
  EmitSeq(e, t.intrinsics + 4, c.lens == LensModel::kEquidistant ? 4 : 5);
  e << YAML::Key << "corner_noise" << YAML::Value << c.corner_px;
  if (c.corner_correlation_s > 0) e << YAML::Key << "corner_noise_correlation" << YAML::Value << c.corner_correlation_s;
  e << YAML::Key << "min_corners" << YAML::Value
    << c.min_corners << YAML::EndMap;
  if (!t.cams.empty()) {
    e << YAML::Key << "more_cameras" << YAML::Value << YAML::BeginSeq;
    for (size_t k = 0; k < t.cams.size(); ++k) {
      const SimTruth::Camera& cam = t.cams[k];
      e << YAML::BeginMap;
      e << YAML::Key << "model" << YAML::Value << LensModelName(cam.lens);
      e << YAML::Key << "width" << YAML::Value << c.more_cameras[k].width << YAML::Key << "height" << YAML::Value
        << c.more_cameras[k].height;
      if (c.more_cameras[k].corner_px >= 0) e << YAML::Key << "corner_noise" << YAML::Value << c.more_cameras[k].corner_px;
      e << YAML::Key << "fx" << YAML::Value << cam.intrinsics[0] << YAML::Key << "fy" << YAML::Value
        << cam.intrinsics[1];
      e << YAML::Key << "cx" << YAML::Value << cam.intrinsics[2] << YAML::Key << "cy" << YAML::Value
        << cam.intrinsics[3];
      e << YAML::Key << "distortion" << YAML::Value;
      EmitSeq(e, cam.intrinsics + 4, cam.lens == LensModel::kEquidistant ? 4 : 5);
      EmitPose(e, "T_cam0_cam", cam.T_cam0_cam);
      e << YAML::Key << "camera_latency" << YAML::Value << cam.camera_latency;
      e << YAML::EndMap;
    }
    e << YAML::EndSeq;
  }
  e << YAML::Key << "target" << YAML::Value << YAML::BeginMap << YAML::Key << "rows" << YAML::Value << c.target_rows
    << YAML::Key << "cols" << YAML::Value << c.target_cols << YAML::Key << "square" << YAML::Value << c.target_square
    << YAML::EndMap;
  e << YAML::Key << "imu" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "gyro_noise_density" << YAML::Value << c.gyro_noise_density;
  e << YAML::Key << "accel_noise_density" << YAML::Value << c.accel_noise_density;
  e << YAML::Key << "gyro_bias_random_walk" << YAML::Value << c.gyro_bias_random_walk;
  e << YAML::Key << "accel_bias_random_walk" << YAML::Value << c.accel_bias_random_walk;
  e << YAML::Key << "accel_M" << YAML::Value;
  EmitSeq(e, t.accel_M, 6);
  e << YAML::Key << "gyro_M" << YAML::Value;
  EmitSeq(e, t.gyro_M, 9);
  e << YAML::Key << "accel_bias" << YAML::Value;
  EmitSeq(e, t.accel_bias, 3);
  e << YAML::Key << "gyro_bias" << YAML::Value;
  EmitSeq(e, t.gyro_bias, 3);
  e << YAML::EndMap;
  e << YAML::Key << "gravity" << YAML::Value << YAML::BeginMap << YAML::Key << "magnitude" << YAML::Value
    << c.gravity_magnitude << YAML::Key << "tilt" << YAML::Value;
  EmitSeq(e, c.gravity_tilt, 2);
  e << YAML::EndMap;
  EmitPose(e, SimPoseName(c.eye_to_hand, 0), t.T_tool_cam);
  EmitPose(e, SimPoseName(c.eye_to_hand, 1), t.T_base_target);
  EmitPose(e, SimPoseName(c.eye_to_hand, 2), t.T_cam_imu);
  e << YAML::Key << "clock" << YAML::Value << YAML::BeginMap << YAML::Key << "offset" << YAML::Value << t.clock_offset
    << YAML::Key << "drift" << YAML::Value << t.clock_drift << YAML::Key << "camera_latency" << YAML::Value
    << t.camera_latency << YAML::EndMap;
  e << YAML::Key << "robot" << YAML::Value << YAML::BeginMap << YAML::Key << "position_noise" << YAML::Value
    << c.robot_position_noise << YAML::Key << "rotation_noise" << YAML::Value << c.robot_rotation_noise << YAML::EndMap;
  if (!c.eye_to_hand) {
    e << YAML::Key << "marks" << YAML::Value << YAML::BeginMap << YAML::Key << "sigma" << YAML::Value
      << c.marks_sigma;
    e << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
    for (const SimMark& m : c.marks) {
      e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << m.name << YAML::Key
        << "point_in_target" << YAML::Value;
      EmitSeq(e, m.point_in_target.data(), 3);
      e << YAML::EndMap;
    }
    e << YAML::EndSeq << YAML::EndMap;
  }
  e << YAML::Key << "outliers" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "corner_fraction" << YAML::Value << c.corner_outlier_fraction;
  e << YAML::Key << "corner_min_px" << YAML::Value << c.corner_outlier_min_px;
  e << YAML::Key << "corner_max_px" << YAML::Value << c.corner_outlier_max_px;
  e << YAML::Key << "imu_fraction" << YAML::Value << c.imu_outlier_fraction;
  e << YAML::Key << "gyro_spike" << YAML::Value << c.imu_gyro_spike;
  e << YAML::Key << "accel_spike" << YAML::Value << c.imu_accel_spike;
  e << YAML::EndMap;
  e << YAML::Key << "truth" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, value] : c.truth_overrides) e << YAML::Key << name << YAML::Value << value;
  e << YAML::EndMap;
  e << YAML::EndMap;
  return std::string("# rigcal simulate: the effective configuration of this dataset (rigcal simulate reads it)\n") +
         e.c_str() + "\n";
}

// ---------------------------------------------------------------------------------------------------------
// Simulation.

namespace {

Pose PoseFrom6(const double* v) {
  return Pose::FromRotVec(Eigen::Vector3d(v[3], v[4], v[5]), Eigen::Vector3d(v[0], v[1], v[2]));
}

// Independent random stream per sensor, so that changing one sensor's settings leaves the others' noise alone.
std::mt19937_64 Engine(uint64_t seed, uint32_t stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed & 0xffffffffu), static_cast<uint32_t>(seed >> 32), stream};
  return std::mt19937_64(seq);
}

Eigen::Vector3d Gauss3(std::mt19937_64& rng, std::normal_distribution<double>& n) {
  const double x = n(rng), y = n(rng), z = n(rng);
  return Eigen::Vector3d(x, y, z);
}

// Largest normalised radius (pinhole-radtan: r = |(X/Z, Y/Z)|; equidistant: theta) up to which the lens
// mapping's radial part is monotone. Points beyond it are dropped: there the distortion polynomial folds
// back and would put far-off points wrongly into the image.
double MonotoneLimit(LensModel lens, const double* k) {
  const double limit = lens == LensModel::kEquidistant ? 0.5 * M_PI - 1e-6 : 10.0;
  const double step = 1e-3;
  double prev = 0.0;
  for (double r = step; r < limit; r += step) {
    double rd;
    if (lens == LensModel::kEquidistant) {
      const double t2 = r * r;
      rd = r * (1.0 + t2 * (k[4] + t2 * (k[5] + t2 * (k[6] + t2 * k[7]))));
    } else {
      const double r2 = r * r;
      rd = r * (1.0 + r2 * (k[4] + r2 * (k[5] + r2 * k[8])));
    }
    if (rd <= prev) return r - step;
    prev = rd;
  }
  return limit;
}

}  // namespace

Pose HomePose(const SimConfig& c, const SimTruth& truth) {
  const Eigen::Vector3d centre_in_target(0.5 * (c.target_cols - 1) * c.target_square,
                                         0.5 * (c.target_rows - 1) * c.target_square, 0.0);
  if (c.eye_to_hand) {
    // The board's centre home_height in front of the fixed camera on its optical axis, the board's axes along the
    // camera's: T_base_tool = T_base_cam T_cam_target T_tool_target^-1.
    const Pose T_cam_target(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, c.home_height) - centre_in_target);
    return PoseFrom6(truth.T_tool_cam) * T_cam_target * PoseFrom6(truth.T_base_target).Inverse();
  }
  const Pose T_base_target = PoseFrom6(truth.T_base_target);
  const Pose T_tool_cam = PoseFrom6(truth.T_tool_cam);
  const Eigen::Vector3d x_axis = T_base_target.R().col(0);
  const double yaw = std::atan2(x_axis.y(), x_axis.x());
  const Eigen::Quaterniond q_home = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) *
                                    Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
  const Eigen::Vector3d cam_home = T_base_target * centre_in_target + Eigen::Vector3d(0.0, 0.0, c.home_height);
  return Pose(q_home, cam_home - q_home * T_tool_cam.p);
}

namespace {

// The clocks of one simulation and the stream counts (README "Conventions").
// t_robot = t_pc + offset + drift (t_pc - t_pc_first): the drift scales PC time from the first PC stamp (the
// solver's reference instant), so clock.offset is the offset there. The PC logging starts pc_lead before the
// robot's motion: t_robot(t_pc_first) = -pc_lead.
struct SimClocks {
  double offset = 0.0, drift = 0.0, latency = 0.0, pc_first = 0.0;
  int64_t pc_start_ns = 0, robot_count = 0, imu_count = 0, cam_count = 0;
  double RobotTime(double t_pc) const { return t_pc + offset + drift * (t_pc - pc_first); }
};

// Robot: stamps k / rate from 0 to the motion's end. PC: pc_lead before to pc_tail after.
SimClocks MakeClocks(const SimConfig& c, const SimTruth& truth, double duration) {
  SimClocks k;
  k.offset = truth.clock_offset;
  k.drift = truth.clock_drift;
  k.latency = truth.camera_latency;
  k.pc_first = -c.pc_lead - k.offset;
  const double pc_end = k.pc_first + (duration + c.pc_tail + c.pc_lead) / (1.0 + k.drift);
  k.pc_start_ns = std::llround(k.pc_first * 1e9);
  const double pc_span = pc_end - k.pc_first;
  k.robot_count = static_cast<int64_t>(std::floor(duration * c.robot_rate + 1e-9)) + 1;
  k.imu_count = static_cast<int64_t>(std::floor(pc_span * c.imu_rate + 1e-9)) + 1;
  k.cam_count = static_cast<int64_t>(std::floor(pc_span * c.camera_rate + 1e-9)) + 1;
  return k;
}

void DescribeDataset(const SimConfig& c, const SimTruth& truth, const SimTrajectory& traj, Dataset* ds) {
  ds->name = c.name;
  ds->rig = c.eye_to_hand ? "eye_to_hand" : "eye_in_hand";
  ds->target.type = "checkerboard";
  ds->target.rows = c.target_rows;
  ds->target.cols = c.target_cols;
  ds->target.square = c.target_square;
  MakeCheckerboardPoints(&ds->target);
  ds->camera.model = LensModelName(c.lens);
  ds->camera.width = c.width;
  ds->camera.height = c.height;
  ds->camera.detections_file = "cam0_corners.csv";
  for (size_t k = 1; k <= truth.cams.size(); ++k) {
    CameraData cam;
    cam.spec.model = LensModelName(truth.cams[k - 1].lens);
    cam.spec.width = c.more_cameras[k - 1].width;
    cam.spec.height = c.more_cameras[k - 1].height;
    cam.spec.detections_file = CornersFileName(static_cast<int>(k));
    ds->more_cameras.push_back(cam);
  }
  ds->imu_file = "imu0.csv";
  ds->robot_file = "robot_poses.csv";
  ds->ground_truth_file = "ground_truth.yaml";
  ds->robot_discrete = false;
  ds->noise.corner_px = c.corner_px;
  ds->noise.gyro_noise_density = c.gyro_noise_density;
  ds->noise.accel_noise_density = c.accel_noise_density;
  ds->noise.gyro_bias_random_walk = c.gyro_bias_random_walk;
  ds->noise.accel_bias_random_walk = c.accel_bias_random_walk;
  ds->noise.robot_position_m = c.robot_position_noise;
  ds->noise.robot_rotation_rad = c.robot_rotation_noise;
  ds->gravity_magnitude = Eigen::Vector3d(truth.gravity[0], truth.gravity[1], truth.gravity[2]).norm();
  ds->marks_sigma = c.marks_sigma;
  ds->protocol = traj.protocol();
}

// The progress count and the random deviates shared by the sensors. One normal distribution serves every
// sensor's stream in turn, as it always has: it caches the second deviate of each pair it draws, which carries
// over from one sensor to the next (a distribution per sensor would change every simulated dataset).
struct SimDraws {
  Progress& progress;
  long done = 0;
  std::normal_distribution<double> normal{0.0, 1.0};
  std::uniform_real_distribution<double> uniform{0.0, 1.0};
  void Tick(long every) {
    if (++done % every == 0) progress.Update(done);
  }
};

// Robot poses: p_meas = p + n_p, R_meas = Exp(n_r) R.
void SimulateRobot(const SimConfig& c, const SimTrajectory& traj, const SimClocks& k, SimDraws& draw, Dataset* ds) {
  std::mt19937_64 rng = Engine(c.seed, 1);
  ds->robot.reserve(k.robot_count);
  for (int64_t i = 0; i < k.robot_count; ++i) {
    RobotPose rp;
    rp.stamp_ns = std::llround(i * 1e9 / c.robot_rate);
    const Pose T = traj.Evaluate(rp.stamp_ns * 1e-9).T_base_tool;
    const Eigen::Vector3d np = c.robot_position_noise * Gauss3(rng, draw.normal);
    const Eigen::Vector3d nr = c.robot_rotation_noise * Gauss3(rng, draw.normal);
    rp.T_base_tool = Pose(ExpQ(nr) * T.q, T.p + np);
    ds->robot.push_back(rp);
    draw.Tick(4096);
  }
}

// IMU: PredictImu from the exact tool state, + bias + white noise (+ spikes). With a random-walk density the
// bias of sample i + 1 is b_i + rw sqrt(dt) n_i, drawn from a stream of its own (the white noise and the
// spikes are those of the same seed without the walk); the bias at every sample goes to *path.
void SimulateImu(const SimConfig& c,
                 const SimTruth& truth,
                 const SimTrajectory& traj,
                 const SimClocks& k,
                 SimDraws& draw,
                 Dataset* ds,
                 std::vector<ImuBiasSample>* path) {
  std::mt19937_64 rng = Engine(c.seed, 2), walk_rng = Engine(c.seed, 5);
  std::normal_distribution<double> walk_normal(0.0, 1.0);  // its own: the shared one's cache stays untouched
  std::normal_distribution<double>& normal = draw.normal;
  std::uniform_real_distribution<double>& uniform = draw.uniform;
  // The IMU hangs from the camera (eye-in-hand) or from the target (eye-to-hand) on the tool.
  const Pose T_tool_cam = PoseFrom6(c.eye_to_hand ? truth.T_base_target : truth.T_tool_cam),
             T_cam_imu = PoseFrom6(truth.T_cam_imu);
  const Eigen::Matrix3d R_tool_cam = T_tool_cam.R(), R_cam_imu = T_cam_imu.R();
  const Eigen::Matrix3d M_g = GyroMatrix(truth.gyro_M), M_a = AccelMatrix(truth.accel_M);
  const Eigen::Vector3d g_base(truth.gravity[0], truth.gravity[1], truth.gravity[2]);
  Eigen::Vector3d b_g(truth.gyro_bias), b_a(truth.accel_bias);
  const double dt = 1.0 / c.imu_rate;
  const double sigma_g = c.gyro_noise_density * std::sqrt(c.imu_rate);
  const double sigma_a = c.accel_noise_density * std::sqrt(c.imu_rate);
  const double walk_g = c.gyro_bias_random_walk * std::sqrt(dt);
  const double walk_a = c.accel_bias_random_walk * std::sqrt(dt);
  const bool walk = walk_g > 0.0 || walk_a > 0.0;
  ds->imu.reserve(k.imu_count);
  for (int64_t i = 0; i < k.imu_count; ++i) {
    ImuSample s;
    s.stamp_ns = k.pc_start_ns + std::llround(i * 1e9 / c.imu_rate);
    const ToolState st = traj.Evaluate(k.RobotTime(s.stamp_ns * 1e-9));
    PredictImu(st.T_base_tool.R(), st.a_base, st.w_tool, st.alpha_tool, R_tool_cam, T_tool_cam.p, R_cam_imu,
               T_cam_imu.p, M_g, b_g, M_a, b_a, g_base, &s.gyro, &s.accel);
    s.gyro += sigma_g * Gauss3(rng, normal);
    s.accel += sigma_a * Gauss3(rng, normal);
    if (c.imu_outlier_fraction > 0.0 && uniform(rng) < c.imu_outlier_fraction) {
      for (int a = 0; a < 3; ++a) {
        s.gyro[a] += (uniform(rng) < 0.5 ? -1.0 : 1.0) * c.imu_gyro_spike;
        s.accel[a] += (uniform(rng) < 0.5 ? -1.0 : 1.0) * c.imu_accel_spike;
      }
    }
    if (walk) {
      path->push_back({s.stamp_ns, b_g, b_a});
      b_g += walk_g * Gauss3(walk_rng, walk_normal);
      b_a += walk_a * Gauss3(walk_rng, walk_normal);
    }
    ds->imu.push_back(s);
    draw.Tick(4096);
  }
}

// The measured corners of one image: exact projection with distortion, + noise (+ gross outliers); corners
// outside the image, behind the camera or beyond the lens mapping's monotone range dropped.
// The corners' noise state with a correlation time (camera.corner_noise_correlation): per target corner an AR(1)
// process over the images, n_j <- rho n_j + sqrt(1 - rho^2) xi, rho = exp(-dt / tau) (dt: the time since that corner
// was last projected); with tau = 0 the noise is white (n_j = xi, as always).
struct CornerNoiseState {
  double tau = 0.0;
  std::vector<Eigen::Vector2d> n;
  std::vector<double> last_t;
  Eigen::Vector2d Next(int j, double t, const Eigen::Vector2d& xi) {
    if (!(tau > 0.0)) return xi;
    if (n.empty()) {
      n.assign(static_cast<size_t>(j) + 1, Eigen::Vector2d::Zero());
      last_t.assign(static_cast<size_t>(j) + 1, -1e300);
    }
    if (static_cast<size_t>(j) >= n.size()) {
      n.resize(static_cast<size_t>(j) + 1, Eigen::Vector2d::Zero());
      last_t.resize(static_cast<size_t>(j) + 1, -1e300);
    }
    const double rho = std::exp(-(t - last_t[j]) / tau);
    n[j] = rho * n[j] + std::sqrt(std::max(0.0, 1.0 - rho * rho)) * xi;
    last_t[j] = t;
    return n[j];
  }
};

// One camera's projection: lens, intrinsics and image size.
struct SimLens {
  LensModel lens;
  const double* intrinsics;
  int width, height;
};

ImageObs ProjectCorners(const SimConfig& c,
                        const SimLens& cam,
                        double corner_px,
                        const Pose& T_cam_target,
                        double r_limit,
                        const std::vector<Eigen::Vector3d>& points,
                        std::mt19937_64& rng,
                        SimDraws& draw,
                        double t,
                        CornerNoiseState* correlated) {
  std::normal_distribution<double>& normal = draw.normal;
  std::uniform_real_distribution<double>& uniform = draw.uniform;
  const double umax = cam.width - 1.0, vmax = cam.height - 1.0;
  auto inside = [&](const Eigen::Vector2d& uv) {
    return uv.x() >= 0.0 && uv.x() <= umax && uv.y() >= 0.0 && uv.y() <= vmax;
  };
  ImageObs im;
  for (size_t j = 0; j < points.size(); ++j) {
    const Eigen::Vector3d X = T_cam_target * points[j];
    if (X.z() <= 1e-6) continue;
    const double rn = std::hypot(X.x(), X.y()) / X.z();
    if ((cam.lens == LensModel::kEquidistant ? std::atan(rn) : rn) > r_limit) continue;
    Eigen::Vector2d uv;
    if (!Project(cam.lens, cam.intrinsics, X, uv.data())) continue;
    // Noise is drawn for every projected corner, so the noise of one corner does not depend on others.
    const double nu = normal(rng);
    const double nv = normal(rng);
    Eigen::Vector2d meas = uv + corner_px * correlated->Next(static_cast<int>(j), t, Eigen::Vector2d(nu, nv));
    if (c.corner_outlier_fraction > 0.0 && uniform(rng) < c.corner_outlier_fraction) {
      for (int attempt = 0; attempt < 32; ++attempt) {
        const double d = c.corner_outlier_min_px + (c.corner_outlier_max_px - c.corner_outlier_min_px) * uniform(rng);
        const double a = 2.0 * M_PI * uniform(rng);
        const Eigen::Vector2d cand = uv + d * Eigen::Vector2d(std::cos(a), std::sin(a));
        if (inside(cand)) {
          meas = cand;
          break;
        }
      }
    }
    if (!inside(meas)) continue;
    im.ids.push_back(static_cast<int>(j));
    im.uv.push_back(meas);
  }
  return im;
}

void SimulateCamera(const SimConfig& c,
                    const SimTruth& truth,
                    const SimTrajectory& traj,
                    const SimClocks& k,
                    SimDraws& draw,
                    Dataset* ds) {
  const Pose T_tool_cam0 = PoseFrom6(truth.T_tool_cam), T_base_target = PoseFrom6(truth.T_base_target);
  // Camera k >= 1 (more_cameras): T_X_camk = T_X_cam0 T_cam0_camk, at camera 0's stamps with its own latency, its
  // own random stream.
  for (size_t cam = 0; cam <= truth.cams.size(); ++cam) {
    const SimTruth::Camera* extra = cam == 0 ? nullptr : &truth.cams[cam - 1];
    const SimLens lens = extra ? SimLens{extra->lens, extra->intrinsics, c.more_cameras[cam - 1].width,
                                         c.more_cameras[cam - 1].height}
                               : SimLens{c.lens, truth.intrinsics, c.width, c.height};
    const Pose T_tool_cam = extra ? T_tool_cam0 * PoseFrom6(extra->T_cam0_cam) : T_tool_cam0;
    const double latency = extra ? extra->camera_latency : k.latency;
    std::mt19937_64 rng = Engine(c.seed, cam == 0 ? 3u : 100u + static_cast<uint32_t>(cam));
    const double r_limit = MonotoneLimit(lens.lens, lens.intrinsics);
    CornerNoiseState correlated;
    correlated.tau = c.corner_correlation_s;
    std::vector<ImageObs>& images = cam == 0 ? ds->images : ds->more_cameras[cam - 1].images;
    for (int64_t i = 0; i < k.cam_count; ++i) {
      const int64_t stamp_ns = k.pc_start_ns + std::llround(i * 1e9 / c.camera_rate);
      const double t = k.RobotTime(stamp_ns * 1e-9 - latency);
      const Pose T_bt = traj.Evaluate(t).T_base_tool;
      // eye_to_hand: T_tool_cam holds T_base_cam and T_base_target T_tool_target (SimPoseName).
      const Pose T_cam_target = c.eye_to_hand ? T_tool_cam.Inverse() * T_bt * T_base_target
                                              : (T_bt * T_tool_cam).Inverse() * T_base_target;
      const double corner_px =
          extra && c.more_cameras[cam - 1].corner_px >= 0 ? c.more_cameras[cam - 1].corner_px : c.corner_px;
      ImageObs im = ProjectCorners(c, lens, corner_px, T_cam_target, r_limit, ds->target.points, rng, draw, t, &correlated);
      im.stamp_ns = stamp_ns;
      if (static_cast<int>(im.ids.size()) >= c.min_corners) images.push_back(std::move(im));
      if (cam == 0) draw.Tick(1024);
    }
  }
}

// Calibration marks touched with the tool tip.
void SimulateMarks(const SimConfig& c, const SimTruth& truth, SimDraws& draw, Dataset* ds) {
  std::mt19937_64 rng = Engine(c.seed, 4);
  const Pose T_base_target = PoseFrom6(truth.T_base_target);
  for (const SimMark& m : c.marks) {
    CalibrationMark cm;
    cm.name = m.name;
    cm.point_in_target = m.point_in_target;
    cm.measured_in_base = T_base_target * m.point_in_target + c.marks_sigma * Gauss3(rng, draw.normal);
    ds->marks.push_back(cm);
  }
}

}  // namespace

SimOutput Simulate(const SimConfig& c) {
  const SimTruth truth = c.EffectiveTruth();
  SimOutput out{Dataset(), TruthList(truth, c.lens, c.eye_to_hand), SimTrajectory(c.trajectory, HomePose(c, truth)), truth, {}};
  DescribeDataset(c, truth, out.trajectory, &out.dataset);
  const SimClocks k = MakeClocks(c, truth, out.trajectory.duration());
  Progress progress("simulate", k.robot_count + k.imu_count + k.cam_count, c.quiet);
  SimDraws draw{progress};
  SimulateRobot(c, out.trajectory, k, draw, &out.dataset);
  SimulateImu(c, truth, out.trajectory, k, draw, &out.dataset, &out.bias_path);
  SimulateCamera(c, truth, out.trajectory, k, draw, &out.dataset);
  SimulateMarks(c, truth, draw, &out.dataset);
  progress.Done();
  return out;
}

std::string BiasPathCsv(const std::vector<ImuBiasSample>& path) {
  std::string s =
      "#timestamp [ns],bg_x [rad s^-1],bg_y [rad s^-1],bg_z [rad s^-1],ba_x [m s^-2],ba_y [m s^-2],ba_z [m s^-2]\n";
  char line[256];
  for (const ImuBiasSample& b : path) {
    std::snprintf(line, sizeof line, "%lld,%.12e,%.12e,%.12e,%.12e,%.12e,%.12e\n", static_cast<long long>(b.stamp_ns),
                  b.gyro_bias.x(), b.gyro_bias.y(), b.gyro_bias.z(), b.accel_bias.x(), b.accel_bias.y(),
                  b.accel_bias.z());
    s += line;
  }
  return s;
}

}  // namespace rigcal
