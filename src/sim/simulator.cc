#include "rigcal/sim/simulator.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/progress.h"
#include "rigcal/models/imu_model.h"

namespace rigcal {

// ---------------------------------------------------------------------------------------------------------
// Ground-truth names (DESIGN.md).

std::vector<TruthBinding> BindTruth(SimTruth* t, LensModel lens) {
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
  pose("T_tool_cam", t->T_tool_cam);
  pose("T_base_target", t->T_base_target);
  pose("T_cam_imu", t->T_cam_imu);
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
  return b;
}

std::vector<TruthValue> TruthList(const SimTruth& truth, LensModel lens) {
  SimTruth copy = truth;
  std::vector<TruthValue> out;
  for (const auto& b : BindTruth(&copy, lens)) out.push_back({b.name, *b.value, b.unit});
  return out;
}

SimTruth SimConfig::EffectiveTruth() const {
  SimTruth t = nominal;
  const auto bindings = BindTruth(&t, lens);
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

double Positive(const YamlMap& m, const std::string& key, double def) {
  const double v = m.GetDouble(key, def);
  if (!(v > 0.0)) m.Fail(key, "must be > 0");
  return v;
}

double NonNegative(const YamlMap& m, const std::string& key, double def) {
  const double v = m.GetDouble(key, def);
  if (!(v >= 0.0)) m.Fail(key, "must be >= 0");
  return v;
}

double Fraction(const YamlMap& m, const std::string& key, double def) {
  const double v = m.GetDouble(key, def);
  if (!(v >= 0.0 && v <= 1.0)) m.Fail(key, "must be in [0, 1]");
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

}  // namespace

SimConfig ParseSimConfig(const YamlMap& y) {
  SimConfig c;
  c.file = y.file();
  const int64_t seed = y.GetInt64("seed", 1);
  if (seed < 0) y.Fail("seed", "must be >= 0");
  c.seed = static_cast<uint64_t>(seed);
  c.name = y.GetString("name", c.name);
  if (c.name.empty()) y.Fail("name", "must not be empty");
  c.trajectory.motion = MotionKindFromString(y.GetEnum("motion", MotionKindNames(), "full"));

  const YamlMap rates = Section(y, "rates");
  c.camera_rate = Positive(rates, "camera", c.camera_rate);
  c.imu_rate = Positive(rates, "imu", c.imu_rate);
  c.robot_rate = Positive(rates, "robot", c.robot_rate);

  const YamlMap log = Section(y, "logging");
  c.pc_lead = NonNegative(log, "pc_lead", c.pc_lead);
  c.pc_tail = NonNegative(log, "pc_tail", c.pc_tail);

  TrajectoryOptions& o = c.trajectory;
  const YamlMap tr = Section(y, "trajectory");
  o.ramp = NonNegative(tr, "ramp", o.ramp);
  c.home_height = Positive(tr, "home_height", c.home_height);
  const YamlMap ts = Section(tr, "time_sync");
  o.sync_amplitude = NonNegative(ts, "amplitude", o.sync_amplitude);
  o.sync_frequency = Positive(ts, "frequency", o.sync_frequency);
  o.sync_cycles = ts.GetInt("cycles", o.sync_cycles);
  if (o.sync_cycles < 0) ts.Fail("cycles", "must be >= 0");
  o.sync_still = NonNegative(ts, "still", o.sync_still);
  const YamlMap ax = Section(tr, "axes");
  o.axis_translation_amplitude = NonNegative(ax, "translation_amplitude", o.axis_translation_amplitude);
  o.axis_rotation_amplitude = NonNegative(ax, "rotation_amplitude", o.axis_rotation_amplitude);
  if (o.axis_rotation_amplitude > 1.5) ax.Fail("rotation_amplitude", "must be <= 1.5 rad");
  o.axis_frequency = Positive(ax, "frequency", o.axis_frequency);
  o.axis_duration = NonNegative(ax, "duration", o.axis_duration);
  o.axis_gap = NonNegative(ax, "gap", o.axis_gap);
  const YamlMap ex = Section(tr, "experiment");
  o.experiment_duration = NonNegative(ex, "duration", o.experiment_duration);
  o.experiment_translation_amplitude = NonNegative(ex, "translation_amplitude", o.experiment_translation_amplitude);
  o.experiment_rotation_amplitude = NonNegative(ex, "rotation_amplitude", o.experiment_rotation_amplitude);
  if (o.experiment_rotation_amplitude > 1.5) ex.Fail("rotation_amplitude", "must be <= 1.5 rad");
  o.experiment_max_frequency = Positive(ex, "max_frequency", o.experiment_max_frequency);
  o.experiment_ramp = NonNegative(ex, "ramp", o.experiment_ramp);

  SimTruth& t = c.nominal;
  const YamlMap cam = Section(y, "camera");
  c.lens = LensModelFromString(cam.GetEnum("model", {"pinhole-radtan", "equidistant"}, "pinhole-radtan"));
  c.width = cam.GetInt("width", c.width);
  if (c.width <= 0) cam.Fail("width", "must be > 0");
  c.height = cam.GetInt("height", c.height);
  if (c.height <= 0) cam.Fail("height", "must be > 0");
  t.intrinsics[0] = Positive(cam, "fx", t.intrinsics[0]);
  t.intrinsics[1] = Positive(cam, "fy", t.intrinsics[1]);
  t.intrinsics[2] = cam.GetDouble("cx", t.intrinsics[2]);
  t.intrinsics[3] = cam.GetDouble("cy", t.intrinsics[3]);
  if (c.lens == LensModel::kEquidistant) {
    double d[4] = {0.0, 0.0, 0.0, 0.0};
    ReadVector(cam, "distortion", d, 4);
    for (int i = 0; i < 4; ++i) t.intrinsics[4 + i] = d[i];
    t.intrinsics[8] = 0.0;
  } else {
    ReadVector(cam, "distortion", t.intrinsics + 4, 5);
  }
  c.corner_px = NonNegative(cam, "corner_noise", c.corner_px);
  c.min_corners = cam.GetInt("min_corners", c.min_corners);
  if (c.min_corners < 1) cam.Fail("min_corners", "must be >= 1");

  const YamlMap tg = Section(y, "target");
  c.target_rows = tg.GetInt("rows", c.target_rows);
  if (c.target_rows <= 0) tg.Fail("rows", "must be > 0");
  c.target_cols = tg.GetInt("cols", c.target_cols);
  if (c.target_cols <= 0) tg.Fail("cols", "must be > 0");
  c.target_square = Positive(tg, "square", c.target_square);

  const YamlMap imu = Section(y, "imu");
  c.gyro_noise_density = NonNegative(imu, "gyro_noise_density", c.gyro_noise_density);
  c.accel_noise_density = NonNegative(imu, "accel_noise_density", c.accel_noise_density);
  c.gyro_bias_random_walk = NonNegative(imu, "gyro_bias_random_walk", c.gyro_bias_random_walk);
  c.accel_bias_random_walk = NonNegative(imu, "accel_bias_random_walk", c.accel_bias_random_walk);
  ReadVector(imu, "accel_M", t.accel_M, 6);
  ReadVector(imu, "gyro_M", t.gyro_M, 9);
  ReadVector(imu, "accel_bias", t.accel_bias, 3);
  ReadVector(imu, "gyro_bias", t.gyro_bias, 3);

  const YamlMap g = Section(y, "gravity");
  c.gravity_magnitude = Positive(g, "magnitude", c.gravity_magnitude);
  ReadVector(g, "tilt", c.gravity_tilt, 2);
  const Eigen::Vector3d gv = GravityFromTilt(c.gravity_tilt, c.gravity_magnitude);
  for (int i = 0; i < 3; ++i) t.gravity[i] = gv[i];

  ReadPose(y, "T_tool_cam", t.T_tool_cam);
  ReadPose(y, "T_base_target", t.T_base_target);
  ReadPose(y, "T_cam_imu", t.T_cam_imu);

  const YamlMap clk = Section(y, "clock");
  t.clock_offset = clk.GetDouble("offset", t.clock_offset);
  t.clock_drift = clk.GetDouble("drift", t.clock_drift);
  if (std::abs(t.clock_drift) >= 0.01) clk.Fail("drift", "must be within +-0.01");
  t.camera_latency = clk.GetDouble("camera_latency", t.camera_latency);

  const YamlMap rb = Section(y, "robot");
  c.robot_position_noise = NonNegative(rb, "position_noise", c.robot_position_noise);
  c.robot_rotation_noise = NonNegative(rb, "rotation_noise", c.robot_rotation_noise);

  const YamlMap mk = Section(y, "marks");
  c.marks_sigma = NonNegative(mk, "sigma", c.marks_sigma);
  if (mk.Has("points")) {
    c.marks.clear();
    for (const YamlMap& p : mk.GetMapList("points")) {
      SimMark m;
      m.name = p.GetString("name");
      const Eigen::VectorXd v = p.GetVector("point_in_target", 3);
      m.point_in_target = v;
      c.marks.push_back(m);
    }
  } else {
    mk.Ignore("points");
  }

  const YamlMap out = Section(y, "outliers");
  c.corner_outlier_fraction = Fraction(out, "corner_fraction", c.corner_outlier_fraction);
  c.corner_outlier_min_px = Positive(out, "corner_min_px", c.corner_outlier_min_px);
  c.corner_outlier_max_px = Positive(out, "corner_max_px", c.corner_outlier_max_px);
  if (c.corner_outlier_max_px < c.corner_outlier_min_px) out.Fail("corner_max_px", "must be >= corner_min_px");
  c.imu_outlier_fraction = Fraction(out, "imu_fraction", c.imu_outlier_fraction);
  c.imu_gyro_spike = NonNegative(out, "gyro_spike", c.imu_gyro_spike);
  c.imu_accel_spike = NonNegative(out, "accel_spike", c.imu_accel_spike);

  // Ground-truth overrides by DESIGN.md name.
  const YamlMap tm = Section(y, "truth");
  SimTruth scratch;
  const auto bindings = BindTruth(&scratch, c.lens);
  for (const std::string& key : tm.Keys()) {
    const bool known =
        std::any_of(bindings.begin(), bindings.end(), [&](const TruthBinding& b) { return b.name == key; });
    if (!known)
      tm.Fail(key, "unknown ground-truth name (DESIGN.md scalar names, e.g. clock.offset, T_cam_imu.tz, camera.fx)");
    const double v = tm.GetDouble(key);
    if (key == "clock.drift" && std::abs(v) >= 0.01) tm.Fail(key, "must be within +-0.01");
    if ((key == "camera.fx" || key == "camera.fy") && !(v > 0.0)) tm.Fail(key, "must be > 0");
    c.truth_overrides.emplace_back(key, v);
  }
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
  e << YAML::Key << "corner_noise" << YAML::Value << c.corner_px << YAML::Key << "min_corners" << YAML::Value
    << c.min_corners << YAML::EndMap;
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
  EmitPose(e, "T_tool_cam", t.T_tool_cam);
  EmitPose(e, "T_base_target", t.T_base_target);
  EmitPose(e, "T_cam_imu", t.T_cam_imu);
  e << YAML::Key << "clock" << YAML::Value << YAML::BeginMap << YAML::Key << "offset" << YAML::Value << t.clock_offset
    << YAML::Key << "drift" << YAML::Value << t.clock_drift << YAML::Key << "camera_latency" << YAML::Value
    << t.camera_latency << YAML::EndMap;
  e << YAML::Key << "robot" << YAML::Value << YAML::BeginMap << YAML::Key << "position_noise" << YAML::Value
    << c.robot_position_noise << YAML::Key << "rotation_noise" << YAML::Value << c.robot_rotation_noise << YAML::EndMap;
  e << YAML::Key << "marks" << YAML::Value << YAML::BeginMap << YAML::Key << "sigma" << YAML::Value << c.marks_sigma;
  e << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
  for (const SimMark& m : c.marks) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << m.name << YAML::Key << "point_in_target"
      << YAML::Value;
    EmitSeq(e, m.point_in_target.data(), 3);
    e << YAML::EndMap;
  }
  e << YAML::EndSeq << YAML::EndMap;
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
  const Pose T_base_target = PoseFrom6(truth.T_base_target);
  const Pose T_tool_cam = PoseFrom6(truth.T_tool_cam);
  const Eigen::Vector3d x_axis = T_base_target.R().col(0);
  const double yaw = std::atan2(x_axis.y(), x_axis.x());
  const Eigen::Quaterniond q_home = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) *
                                    Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
  const Eigen::Vector3d centre_in_target(0.5 * (c.target_cols - 1) * c.target_square,
                                         0.5 * (c.target_rows - 1) * c.target_square, 0.0);
  const Eigen::Vector3d cam_home = T_base_target * centre_in_target + Eigen::Vector3d(0.0, 0.0, c.home_height);
  return Pose(q_home, cam_home - q_home * T_tool_cam.p);
}

SimOutput Simulate(const SimConfig& c) {
  const SimTruth truth = c.EffectiveTruth();
  SimOutput out{Dataset(), TruthList(truth, c.lens), SimTrajectory(c.trajectory, HomePose(c, truth)), truth};
  const SimTrajectory& traj = out.trajectory;
  Dataset& ds = out.dataset;

  const Pose T_tool_cam = PoseFrom6(truth.T_tool_cam);
  const Pose T_base_target = PoseFrom6(truth.T_base_target);
  const Pose T_cam_imu = PoseFrom6(truth.T_cam_imu);
  const double offset = truth.clock_offset, drift = truth.clock_drift, latency = truth.camera_latency;
  // t_robot = t_pc + offset + drift (t_pc - t_pc_first): the drift scales PC time from the first PC
  // stamp (the solver's reference instant, README "Conventions"), so clock.offset is the offset there.
  // The PC logging starts pc_lead before the robot's motion: t_robot(t_pc_first) = -pc_lead.
  const double pc_first = -c.pc_lead - offset;
  auto robot_time = [&](double t_pc) { return t_pc + offset + drift * (t_pc - pc_first); };

  // Dataset description.
  ds.name = c.name;
  ds.target.type = "checkerboard";
  ds.target.rows = c.target_rows;
  ds.target.cols = c.target_cols;
  ds.target.square = c.target_square;
  MakeCheckerboardPoints(&ds.target);
  ds.camera.model = LensModelName(c.lens);
  ds.camera.width = c.width;
  ds.camera.height = c.height;
  ds.camera.detections_file = "cam0_corners.csv";
  ds.imu_file = "imu0.csv";
  ds.robot_file = "robot_poses.csv";
  ds.ground_truth_file = "ground_truth.yaml";
  ds.robot_discrete = false;
  ds.noise.corner_px = c.corner_px;
  ds.noise.gyro_noise_density = c.gyro_noise_density;
  ds.noise.accel_noise_density = c.accel_noise_density;
  ds.noise.gyro_bias_random_walk = c.gyro_bias_random_walk;
  ds.noise.accel_bias_random_walk = c.accel_bias_random_walk;
  ds.noise.robot_position_m = c.robot_position_noise;
  ds.noise.robot_rotation_rad = c.robot_rotation_noise;
  const Eigen::Vector3d g_base(truth.gravity[0], truth.gravity[1], truth.gravity[2]);
  ds.gravity_magnitude = g_base.norm();
  ds.marks_sigma = c.marks_sigma;
  ds.protocol = traj.protocol();

  // Stream time spans. Robot: stamps k / rate from 0 to the motion's end. PC: pc_lead before to pc_tail after.
  const int64_t robot_count = static_cast<int64_t>(std::floor(traj.duration() * c.robot_rate + 1e-9)) + 1;
  const double pc_start = pc_first;
  const double pc_end = pc_first + (traj.duration() + c.pc_tail + c.pc_lead) / (1.0 + drift);
  const int64_t pc_start_ns = std::llround(pc_start * 1e9);
  const double pc_span = pc_end - pc_start;
  const int64_t imu_count = static_cast<int64_t>(std::floor(pc_span * c.imu_rate + 1e-9)) + 1;
  const int64_t cam_count = static_cast<int64_t>(std::floor(pc_span * c.camera_rate + 1e-9)) + 1;
  Progress progress("simulate", robot_count + imu_count + cam_count, c.quiet);
  long done = 0;
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  // Robot poses: p_meas = p + n_p, R_meas = Exp(n_r) R.
  {
    std::mt19937_64 rng = Engine(c.seed, 1);
    ds.robot.reserve(robot_count);
    for (int64_t k = 0; k < robot_count; ++k) {
      RobotPose rp;
      rp.stamp_ns = std::llround(k * 1e9 / c.robot_rate);
      const Pose T = traj.Evaluate(rp.stamp_ns * 1e-9).T_base_tool;
      const Eigen::Vector3d np = c.robot_position_noise * Gauss3(rng, normal);
      const Eigen::Vector3d nr = c.robot_rotation_noise * Gauss3(rng, normal);
      rp.T_base_tool = Pose(ExpQ(nr) * T.q, T.p + np);
      ds.robot.push_back(rp);
      if (++done % 4096 == 0) progress.Update(done);
    }
  }

  // IMU: PredictImu from the exact tool state, + bias (+ random walk) + white noise (+ spikes).
  {
    std::mt19937_64 rng = Engine(c.seed, 2);
    const Eigen::Matrix3d R_tool_cam = T_tool_cam.R(), R_cam_imu = T_cam_imu.R();
    const Eigen::Matrix3d M_g = GyroMatrix(truth.gyro_M), M_a = AccelMatrix(truth.accel_M);
    Eigen::Vector3d b_g(truth.gyro_bias), b_a(truth.accel_bias);
    const double dt = 1.0 / c.imu_rate;
    const double sigma_g = c.gyro_noise_density * std::sqrt(c.imu_rate);
    const double sigma_a = c.accel_noise_density * std::sqrt(c.imu_rate);
    const double walk_g = c.gyro_bias_random_walk * std::sqrt(dt);
    const double walk_a = c.accel_bias_random_walk * std::sqrt(dt);
    ds.imu.reserve(imu_count);
    for (int64_t i = 0; i < imu_count; ++i) {
      ImuSample s;
      s.stamp_ns = pc_start_ns + std::llround(i * 1e9 / c.imu_rate);
      const ToolState st = traj.Evaluate(robot_time(s.stamp_ns * 1e-9));
      PredictImu(st.T_base_tool.R(), st.a_base, st.w_tool, st.alpha_tool, R_tool_cam, T_tool_cam.p, R_cam_imu,
                 T_cam_imu.p, M_g, b_g, M_a, b_a, g_base, &s.gyro, &s.accel);
      s.gyro += sigma_g * Gauss3(rng, normal);
      s.accel += sigma_a * Gauss3(rng, normal);
      if (c.imu_outlier_fraction > 0.0 && uniform(rng) < c.imu_outlier_fraction) {
        for (int k = 0; k < 3; ++k) {
          s.gyro[k] += (uniform(rng) < 0.5 ? -1.0 : 1.0) * c.imu_gyro_spike;
          s.accel[k] += (uniform(rng) < 0.5 ? -1.0 : 1.0) * c.imu_accel_spike;
        }
      }
      if (walk_g > 0.0) b_g += walk_g * Gauss3(rng, normal);
      if (walk_a > 0.0) b_a += walk_a * Gauss3(rng, normal);
      ds.imu.push_back(s);
      if (++done % 4096 == 0) progress.Update(done);
    }
  }

  // Camera: exact projection with distortion, + noise; corners outside the image or behind the camera dropped.
  {
    std::mt19937_64 rng = Engine(c.seed, 3);
    const double r_limit = MonotoneLimit(c.lens, truth.intrinsics);
    const double umax = c.width - 1.0, vmax = c.height - 1.0;
    auto inside = [&](const Eigen::Vector2d& uv) {
      return uv.x() >= 0.0 && uv.x() <= umax && uv.y() >= 0.0 && uv.y() <= vmax;
    };
    for (int64_t i = 0; i < cam_count; ++i) {
      ImageObs im;
      im.stamp_ns = pc_start_ns + std::llround(i * 1e9 / c.camera_rate);
      const double t = robot_time(im.stamp_ns * 1e-9 - latency);
      const Pose T_cam_target = (traj.Evaluate(t).T_base_tool * T_tool_cam).Inverse() * T_base_target;
      for (size_t j = 0; j < ds.target.points.size(); ++j) {
        const Eigen::Vector3d X = T_cam_target * ds.target.points[j];
        if (X.z() <= 1e-6) continue;
        const double rn = std::hypot(X.x(), X.y()) / X.z();
        if ((c.lens == LensModel::kEquidistant ? std::atan(rn) : rn) > r_limit) continue;
        Eigen::Vector2d uv;
        if (!Project(c.lens, truth.intrinsics, X, uv.data())) continue;
        // Noise is drawn for every projected corner, so the noise of one corner does not depend on others.
        const double nu = normal(rng);
        const double nv = normal(rng);
        Eigen::Vector2d meas = uv + c.corner_px * Eigen::Vector2d(nu, nv);
        if (c.corner_outlier_fraction > 0.0 && uniform(rng) < c.corner_outlier_fraction) {
          for (int attempt = 0; attempt < 32; ++attempt) {
            const double d =
                c.corner_outlier_min_px + (c.corner_outlier_max_px - c.corner_outlier_min_px) * uniform(rng);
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
      if (static_cast<int>(im.ids.size()) >= c.min_corners) ds.images.push_back(std::move(im));
      if (++done % 1024 == 0) progress.Update(done);
    }
  }

  // Calibration marks touched with the tool tip.
  {
    std::mt19937_64 rng = Engine(c.seed, 4);
    for (const SimMark& m : c.marks) {
      CalibrationMark cm;
      cm.name = m.name;
      cm.point_in_target = m.point_in_target;
      cm.measured_in_base = T_base_target * m.point_in_target + c.marks_sigma * Gauss3(rng, normal);
      ds.marks.push_back(cm);
    }
  }
  progress.Done();
  return out;
}

}  // namespace rigcal
