#include "rigcal/solver/joint_config.h"

#include <cmath>

#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/problem/common.h"

namespace rigcal {

namespace {

BlockMode ParseMode(const YamlMap& m, const std::string& key) {
  const std::string v = m.GetEnum(key, {"estimate", "fixed", "prior"}, "estimate");
  return v == "fixed" ? BlockMode::kFixed : v == "prior" ? BlockMode::kPrior : BlockMode::kEstimate;
}

}  // namespace

std::vector<std::string> ReadFixedIntrinsics(const YamlMap& root) {
  if (!root.Has("fixed_intrinsics")) {
    root.Ignore("fixed_intrinsics");
    return {};
  }
  const std::vector<std::string> names = root.GetStringList("fixed_intrinsics");
  static const char* kNames[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4"};
  for (const auto& n : names) {
    bool ok = false;
    for (const char* k : kNames) ok = ok || n == k;
    if (!ok) root.Fail("fixed_intrinsics", "unknown intrinsic '" + n + "' (fx fy cx cy k1 k2 p1 p2 k3 k4)");
  }
  return names;
}

namespace {

// An eye-to-hand name of a pose slot (T_base_cam, T_tool_target, T_target_imu, with or without .rotation /
// .translation) as the slot's configuration name (T_tool_cam, T_base_target, T_cam_imu; calib_state.h), so that a
// configuration may use either; other keys unchanged.
std::string SlotKey(const std::string& key) {
  static const std::pair<const char*, const char*> kAlias[] = {
      {"T_base_cam", "T_tool_cam"}, {"T_tool_target", "T_base_target"}, {"T_target_imu", "T_cam_imu"}};
  for (const auto& [e2h, slot] : kAlias) {
    const std::string a = e2h;
    if (key == a || key.rfind(a + ".", 0) == 0) return slot + key.substr(a.size());
  }
  return key;
}

// blocks:, fixed_intrinsics:, nominal: and priors: (the selection).
void ReadBlocks(const YamlMap& root, JointConfig* cp) {
  JointConfig& c = *cp;
  auto refs = c.blocks.Entries();
  if (auto b = root.GetOptionalMap("blocks")) {
    for (const auto& given : b->Keys()) {
      const std::string key = SlotKey(given);
      bool found = false;
      for (auto& r : refs) {
        const std::string n = r.name;
        // "T_tool_cam" sets both of its parts.
        const bool whole = n.rfind(key + ".", 0) == 0 && key.rfind("T_", 0) == 0;
        if (n == key || whole) {
          r.choice->mode = ParseMode(*b, given);
          found = true;
        }
      }
      if (!found)
        b->Fail(given,
                "unknown block (known: camera.intrinsics, T_tool_cam[.rotation|.translation], "
                "T_base_target[...], T_cam_imu[...] (eye-to-hand: T_base_cam, T_tool_target, T_target_imu), "
                "imu.accel.M, imu.accel.bias, imu.gyro.M, imu.gyro.bias, gravity, clock.offset, clock.drift, "
                "clock.camera_latency)");
    }
  }
  c.blocks.fixed_intrinsics = ReadFixedIntrinsics(root);
  for (const char* section : {"nominal", "priors"}) {
    auto m = root.GetOptionalMap(section);
    if (!m) continue;
    for (const auto& key : m->Keys()) {
      BlockSelection::Entry* ref = nullptr;
      for (auto& r : refs)
        if (SlotKey(key) == r.name) ref = &r;
      if (!ref) m->Fail(key, "unknown block");
      if (std::string(section) == "nominal") {
        ref->choice->nominal = m->GetVector(key, ref->size);
      } else {
        const YamlMap p = m->GetMap(key);
        if (p.Has("mean"))
          ref->choice->prior_mean = p.GetVector("mean", ref->size);
        else
          p.Ignore("mean");
        const Eigen::VectorXd sigma = p.GetVector("sigma", ref->size);
        for (int i = 0; i < sigma.size(); ++i)
          if (!(sigma[i] > 0)) p.Fail("sigma", "every sigma must be > 0");
        ref->choice->prior_sigma = sigma;
      }
    }
  }
  for (auto& r : refs) {
    if (r.choice->mode == BlockMode::kPrior && !r.choice->prior_sigma)
      root.Fail("blocks", std::string("block ") + r.name + " is 'prior' but priors." + r.name + ".sigma is not given");
  }
}

// trajectory:, losses: and noise:.
void ReadMeasurementKeys(const YamlMap& root, JointConfig* cp) {
  JointConfig& c = *cp;
  if (auto t = root.GetOptionalMap("trajectory")) {
    c.knot_spacing = t->GetDouble("knot_spacing", c.knot_spacing);
    if (!(c.knot_spacing > 0)) t->Fail("knot_spacing", "must be > 0 (s)");
  }
  if (auto l = root.GetOptionalMap("losses")) {
    c.camera_loss = ReadLoss(*l, "camera", c.camera_loss);
    c.gyro_loss = ReadLoss(*l, "gyro", c.gyro_loss);
    c.accel_loss = ReadLoss(*l, "accel", c.accel_loss);
    c.robot_loss = ReadLoss(*l, "robot", c.robot_loss);
  }
  if (auto n = root.GetOptionalMap("noise")) {
    for (const char* k :
         {"corner_px", "gyro_noise_density", "accel_noise_density", "robot_position_m", "robot_rotation_rad"}) {
      if (n->Has(k)) {
        const double v = n->GetDouble(k);
        if (!(v > 0)) n->Fail(k, "must be > 0");
        c.noise_overrides[k] = v;
      } else {
        n->Ignore(k);
      }
    }
  }
}

// init:.
void ReadInitKeys(const YamlMap& root, JointConfig* cp) {
  JointConfig& c = *cp;
  if (auto i = root.GetOptionalMap("init")) {
    c.clock_window = i->GetDouble("clock_window", c.clock_window);
    c.clock_center = i->GetDouble("clock_center", c.clock_center);
    c.clock_rate = i->GetDouble("clock_rate", c.clock_rate);
    c.init_max_images = i->GetInt("max_images", c.init_max_images);
    c.init_hand_eye_images = i->GetInt("hand_eye_images", c.init_hand_eye_images);
    c.init_min_rotation_deg = i->GetDouble("min_rotation_deg", c.init_min_rotation_deg);
    if (!(c.clock_window > 0)) i->Fail("clock_window", "must be > 0 (s)");
    if (!(c.clock_rate > 0)) i->Fail("clock_rate", "must be > 0 (Hz)");
  }
}

// solver:, degenerate: and covariance:.
void ReadSolverKeysOfJoint(const YamlMap& root, JointConfig* cp) {
  JointConfig& c = *cp;
  if (auto s = root.GetOptionalMap("solver")) {
    ReadSolverKeys(*s, &c);
    c.max_segment_rounds = s->GetInt("max_segment_rounds", c.max_segment_rounds);
    c.engine = s->GetEnum("engine", {"banded", "ceres"}, c.engine);
    c.warm_trust_region = s->GetDouble("warm_trust_region", c.warm_trust_region);
    if (!(c.warm_trust_region >= 1.0 && c.warm_trust_region <= 1e16))
      s->Fail("warm_trust_region", "must be in [1, 1e16] (Levenberg-Marquardt's first trust-region radius)");
    c.intermediate_function_tolerance =
        s->GetDouble("intermediate_function_tolerance", c.intermediate_function_tolerance);
    if (!(c.intermediate_function_tolerance > 0 && c.intermediate_function_tolerance < 1))
      s->Fail("intermediate_function_tolerance", "must be in (0, 1) (a relative cost change)");
    c.loss_free_start_ratio = s->GetDouble("loss_free_start_ratio", c.loss_free_start_ratio);
    if (!(c.loss_free_start_ratio == 0.0 || (c.loss_free_start_ratio >= 1.0 && std::isfinite(c.loss_free_start_ratio))))
      s->Fail("loss_free_start_ratio", "must be 0 (off) or a finite ratio >= 1");
    c.loss_free_trust_region = s->GetDouble("loss_free_trust_region", c.loss_free_trust_region);
    if (!(c.loss_free_trust_region >= 1.0 && c.loss_free_trust_region <= 1e16))
      s->Fail("loss_free_trust_region", "must be in [1, 1e16] (Levenberg-Marquardt's first trust-region radius)");
  }
  if (auto s = root.GetOptionalMap("degenerate")) {
    c.degenerate_action = s->GetEnum("action", {"fix", "prior", "none"}, c.degenerate_action);
    c.degenerate_prior_scale = s->GetDouble("prior_scale", c.degenerate_prior_scale);
    c.degenerate_ratio = s->GetDouble("ratio", c.degenerate_ratio);
    if (!(c.degenerate_ratio > 0 && c.degenerate_ratio < 1)) s->Fail("ratio", "must be in (0, 1)");
    if (!(c.degenerate_prior_scale > 0)) s->Fail("prior_scale", "must be > 0");
    c.degenerate_weak_factor = s->GetDouble("weak_factor", c.degenerate_weak_factor);
    if (!(c.degenerate_weak_factor >= 0)) s->Fail("weak_factor", "must be >= 0 (0: weak parameters are not held)");
  }
  if (auto s = root.GetOptionalMap("imu_bias")) {
    c.bias_model = s->GetEnum("model", {"auto", "constant", "random_walk"}, c.bias_model);
    c.bias_knot_spacing = s->GetDouble("knot_spacing", c.bias_knot_spacing);
    if (!(c.bias_knot_spacing > 0)) s->Fail("knot_spacing", "must be > 0 (s)");
  }
  if (auto s = root.GetOptionalMap("variance_components")) {
    c.estimate_variance = s->GetBool("estimate", c.estimate_variance);
    c.estimate_walk_variance = s->GetBool("walk_densities", c.estimate_walk_variance);
    c.variance_max_rounds = s->GetInt("max_rounds", c.variance_max_rounds);
    c.variance_tolerance = s->GetDouble("tolerance", c.variance_tolerance);
    c.variance_probes = s->GetInt("probes", c.variance_probes);
    if (c.variance_max_rounds < 1) s->Fail("max_rounds", "must be >= 1");
    if (!(c.variance_tolerance > 0 && c.variance_tolerance < 1)) s->Fail("tolerance", "must be in (0, 1)");
    if (c.variance_probes < 1) s->Fail("probes", "must be >= 1");
  }
  if (auto s = root.GetOptionalMap("covariance")) {
    c.unobservable_ratio = s->GetDouble("unobservable_ratio", c.unobservable_ratio);
    c.covariance_method = s->GetEnum("method", {"schur", "ceres"}, c.covariance_method);
    c.time_correlation = s->GetBool("time_correlation", c.time_correlation);
    c.correlation_bin_s = s->GetDouble("correlation_bin", c.correlation_bin_s);
    c.correlation_lags = s->GetInt("correlation_lags", c.correlation_lags);
    if (!(c.correlation_bin_s >= 1e-3 && c.correlation_bin_s <= 1e6))
      s->Fail("correlation_bin", "must be in [0.001, 1e6] s");
    if (c.correlation_lags < 0 || c.correlation_lags > 100000) s->Fail("correlation_lags", "must be in [0, 100000]");
  }
}

}  // namespace

JointConfig LoadJointConfig(const std::string& path) {
  JointConfig c;
  // The defaults: a level-headed full joint calibration.
  c.blocks.clock_drift.mode = BlockMode::kFixed;
  c.blocks.clock_camera_latency.mode = BlockMode::kFixed;
  if (path.empty()) return c;
  c.file = path;
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format != "rigcal-joint-1") root.Fail("format", "expected 'rigcal-joint-1', got '" + format + "'");
  c.rig = root.GetEnum("rig", {"robot", "camera_imu"}, c.rig);
  c.dataset_intrinsics = root.GetEnum("dataset_intrinsics", {"fixed", "start", "ignore"}, c.dataset_intrinsics);
  if (auto s = root.GetOptionalMap("sensors")) {
    c.use_camera = s->GetBool("camera", true);
    c.use_imu = s->GetBool("imu", true);
    c.use_robot = s->GetBool("robot", true);
  }
  ReadBlocks(root, &c);
  ReadMeasurementKeys(root, &c);
  ReadInitKeys(root, &c);
  ReadSolverKeysOfJoint(root, &c);
  root.Finish();
  return c;
}

NoiseSpec EffectiveNoise(const NoiseSpec& d, const JointConfig& c) {
  NoiseSpec n = d;
  for (const auto& [k, v] : c.noise_overrides) {
    if (k == "corner_px") n.corner_px = v;
    if (k == "gyro_noise_density") n.gyro_noise_density = v;
    if (k == "accel_noise_density") n.accel_noise_density = v;
    if (k == "robot_position_m") n.robot_position_m = v;
    if (k == "robot_rotation_rad") n.robot_rotation_rad = v;
  }
  return n;
}

}  // namespace rigcal
