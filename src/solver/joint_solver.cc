// The joint and camera_imu calibrations on the problem layer (problem/*.h): initialisation (init.h), the
// degenerate-motion holds, the segment rounds of the solve, the information with the trajectory marginalised and
// the result.
#include "rigcal/solver/joint_solver.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <limits>
#include <string>
#include <vector>
#include <cmath>
#include <cstdio>
#include <functional>
#include <future>
#include <memory>
#include <optional>

#include "joint_problem.h"
#include "rigcal/core/error.h"
#include "rigcal/core/progress.h"
#include "rigcal/models/imu_model.h"
#include "rigcal/problem/convergence.h"
#include "rigcal/problem/covariance_widening.h"
#include "rigcal/problem/lm.h"
#include "rigcal/problem/time_correlation.h"
#include "rigcal/problem/observability.h"
#include "rigcal/problem/result_builder.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "rigcal/solver/solver_options.h"

namespace rigcal {

namespace {

// What the robot's motion excites, from its poses: the spread of the tool's angular velocity (singular values of
// the stacked body rates, rad/s RMS per principal axis) and of its position (m RMS per principal axis).
struct MotionSummary {
  Eigen::Vector3d rotation_rms = Eigen::Vector3d::Zero();     // rad/s, descending
  Eigen::Vector3d translation_rms = Eigen::Vector3d::Zero();  // m, descending
  std::string kind;     // full | no_translation | pure_translation | single_axis_rotation | static
  std::string message;  // "" for full
};

MotionSummary SummariseMotion(const Dataset& d) {
  MotionSummary m;
  const size_t n = d.robot.size();
  if (n < 3) return m;
  Eigen::Matrix3d W = Eigen::Matrix3d::Zero(), P = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& r : d.robot) mean += r.T_base_tool.p;
  mean /= n;
  // Body rates over about 0.1 s (robot noise averaged away).
  const int step = std::max<int>(
      1, static_cast<int>(
             std::round(0.1 / std::max(1e-6, static_cast<double>(d.robot.back().stamp_ns - d.robot.front().stamp_ns) *
                                                 1e-9 / (n - 1)))));
  int count = 0;
  for (size_t k = 0; k + step < n; k += step) {
    const double dt = static_cast<double>(d.robot[k + step].stamp_ns - d.robot[k].stamp_ns) * 1e-9;
    if (!(dt > 0)) continue;
    const Eigen::Vector3d w =
        LogQ(Eigen::Quaterniond(d.robot[k].T_base_tool.q.conjugate() * d.robot[k + step].T_base_tool.q)) / dt;
    W += w * w.transpose();
    ++count;
  }
  for (const auto& r : d.robot) P += (r.T_base_tool.p - mean) * (r.T_base_tool.p - mean).transpose();
  W /= std::max(1, count);
  P /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ew(W), ep(P);
  for (int i = 0; i < 3; ++i) {
    m.rotation_rms[i] = std::sqrt(std::max(0.0, ew.eigenvalues()[2 - i]));
    m.translation_rms[i] = std::sqrt(std::max(0.0, ep.eigenvalues()[2 - i]));
  }
  // Thresholds: 0.01 rad/s RMS of rate (robot noise gives ~1e-3) and 2 mm RMS of position.
  const int rot_axes = (m.rotation_rms.array() > 0.01).count();
  const bool moves = m.translation_rms[0] > 0.002;
  if (rot_axes == 0 && !moves) {
    m.kind = "static";
    m.message =
        "the rig did not move: nothing that needs motion can be determined (clock offset, hand-eye, IMU "
        "extrinsics and misalignment)";
  } else if (rot_axes == 0) {
    m.kind = "pure_translation";
    m.message =
        "the tool only translated: the rotation parts of the hand-eye, the IMU lever arm and the gyro's "
        "misalignment need rotation";
  } else if (rot_axes == 1) {
    m.kind = "single_axis_rotation";
    m.message =
        "the tool rotated about one axis only: translations along that axis (hand-eye, lever arm) and "
        "the parameters that need rotation about a second axis cannot be determined";
  } else if (!moves || m.translation_rms[0] < 0.01) {
    m.kind = "no_translation";
    m.message =
        "the tool hardly translated: the accelerometer's scale and the lever arm rest on rotation and "
        "gravity alone";
  } else {
    m.kind = "full";
  }
  return m;
}

// Everything one SolveJoint call carries from step to step.
struct JointRun {
  JointRun(const Dataset& data, const JointConfig& config, JointOutput* output)
      : d_in(data),
        c(config),
        out(output),
        s(output->state),
        holds(config.degenerate_action, config.degenerate_prior_scale) {}
  const Dataset& d_in;
  JointConfig c;
  JointOutput* out;
  CalibState& s;
  bool camera_imu = false, use_camera = false, use_imu = false;
  std::string intrinsics_source;  // "" = the configuration's nominal or Zhang's method
  NoiseSpec noise_spec;
  NoiseStd noise{};
  // Without a robot, the camera's poses from the images (solvePnP) play the robot's part in the initialisation: a
  // pseudo-robot stream T_base_tool := T_target_cam on the PC clock; `d` is the dataset the problem is built on.
  Dataset pseudo;
  const Dataset* d = nullptr;
  MotionSummary motion;
  HoldSet holds;
  std::unique_ptr<JointProblem> jp;
  ceres::Solver::Summary summary;
  int total_iterations = 0;
  YAML::Node round_log;
  Information info;
  Marginal marg;
  std::vector<Tie> ties;
  // The information at the solution with nothing held (the hold check and the tie analysis), once per solution.
  std::optional<std::pair<Eigen::MatrixXd, std::vector<std::string>>> free_info;
  double t_start = 0, t_init = 0, t_solve = 0, t_cov = 0, t_vc = 0;
  // Exclusive wall and CPU seconds per phase (result.yaml solver.times.phases): every solve, whichever phase asked
  // for it, counts as "solve"; the Ceres breakdown summed over all of them.
  struct Clock {
    double wall = 0, cpu = 0;
  };
  Clock solve_clock;
  std::vector<std::pair<std::string, Clock>> phases;
  double ceres_jacobian_s = 0, ceres_residual_s = 0, ceres_linear_s = 0, ceres_other_s = 0;
  YAML::Node bias_node;      // result.yaml imu_bias: the model chosen per sensor and why
  YAML::Node variance_node;  // result.yaml variance_components:
  YAML::Node correlation_node;  // result.yaml time_correlation:
  bool marg_current = false;    // info and marg are those of the current solution (SolveRounds clears it)
  // jp is HoldAtStart's probe, built on the current noise, state and holds (none) and not solved yet: the first
  // round of SolveRounds uses it.
  bool jp_unsolved = false;
  // The state is a solution of an earlier SolveRounds (a warm start for the next; RecheckHolds' restart clears it).
  bool at_solution = false;
  // ... stopped at solver.intermediate_function_tolerance (FinishSolve goes on to solver.function_tolerance).
  bool loose = false;
  // EstimateTimeCorrelation's binned scores per sensor group and their bins, while they are those of the current
  // solution (SolveRounds clears them): WidenRemainingCorrelation sums them instead of a pass of its own.
  std::optional<BinnedScores> group_scores;
  int group_bins = 0;
};

// The configuration as solved: camera_imu holds the two robot transforms and the clock offset; the input checks.
void PrepareConfig(JointRun* r) {
  JointConfig& c = r->c;
  const Dataset& d = r->d_in;
  r->camera_imu = c.rig == "camera_imu";
  r->use_camera = c.use_camera && d.has_camera();
  r->use_imu = c.use_imu && d.has_imu();
  if (r->camera_imu) {
    if (!r->use_camera || !r->use_imu)
      throw InputError(d.problem_file, "", "rig camera_imu needs both camera detections and IMU samples");
    // base = target, tool = camera: the two robot transforms are the identity, held; no robot residuals and no
    // robot clock.
    c.use_robot = false;
    for (BlockChoice* b : {&c.blocks.tool_cam_rotation, &c.blocks.tool_cam_translation, &c.blocks.base_target_rotation,
                           &c.blocks.base_target_translation, &c.blocks.clock_offset}) {
      b->mode = BlockMode::kFixed;
      b->nominal.reset();
    }
  } else if (!d.has_robot() || !c.use_robot) {
    throw InputError(d.problem_file, "key robot",
                     "the joint solver (rig: robot) needs robot poses; for a camera and an IMU without a robot use "
                     "configs/camera_imu.yaml (rig: camera_imu)");
  }
  if (!r->use_camera && !r->use_imu) throw InputError(d.problem_file, "", "neither camera nor IMU data to calibrate");
  // The dataset's nominal intrinsics (dataset_intrinsics: fixed | start), unless the configuration gives its own.
  const auto& ni = d.camera.nominal_intrinsics;
  if (r->use_camera && ni && c.dataset_intrinsics != "ignore" && !c.blocks.intrinsics.nominal) {
    c.blocks.intrinsics.nominal = Eigen::VectorXd(ni->values);
    if (c.dataset_intrinsics == "fixed") c.blocks.intrinsics.mode = BlockMode::kFixed;
    r->intrinsics_source = std::string(c.dataset_intrinsics == "fixed" ? "held at" : "started from") +
                           " the dataset's nominal intrinsics (" + ni->source + ")";
    if (!c.quiet) std::fprintf(stderr, "init: intrinsics %s\n", r->intrinsics_source.c_str());
  }
  r->noise_spec = EffectiveNoise(d.noise, c);
  r->noise = Whitening(d, r->noise_spec);
}

// Time references, lens and the nominal values of the configuration.
void SetStartState(JointRun* r) {
  CalibState& s = r->s;
  const Dataset& d = r->d_in;
  const BlockSelection& b = r->c.blocks;
  s.gravity_magnitude = d.gravity_magnitude;
  // Eye-to-hand (problem.yaml rig: eye_to_hand): the camera in the base, the target and the IMU on the tool; the
  // same slots under the names T_base_cam, T_tool_target, T_target_imu (calib_state.h).
  s.eye_to_hand = !r->camera_imu && d.rig == "eye_to_hand";
  s.pc_ref_ns = INT64_MAX;
  if (r->use_imu) s.pc_ref_ns = std::min(s.pc_ref_ns, d.imu.front().stamp_ns);
  if (r->use_camera) s.pc_ref_ns = std::min(s.pc_ref_ns, d.images.front().stamp_ns);
  s.robot_ref_ns = r->camera_imu ? s.pc_ref_ns : d.robot.front().stamp_ns;
  s.lens = LensModelFromString(d.camera.model);
  auto set_vec = [](const BlockChoice& ch, double* dst, int n) {
    if (ch.nominal)
      for (int i = 0; i < n; ++i) dst[i] = (*ch.nominal)[i];
  };
  set_vec(b.accel_M, s.accel_M, 6);
  set_vec(b.accel_bias, s.accel_bias, 3);
  set_vec(b.gyro_M, s.gyro_M, 9);
  set_vec(b.gyro_bias, s.gyro_bias, 3);
  set_vec(b.gravity, s.gravity_tilt, 2);
  set_vec(b.cam_imu_translation, s.p_cam_imu, 3);
  if (b.cam_imu_rotation.nominal) {
    const Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(b.cam_imu_rotation.nominal->head<3>()));
    s.q_cam_imu[0] = q.x(), s.q_cam_imu[1] = q.y(), s.q_cam_imu[2] = q.z(), s.q_cam_imu[3] = q.w();
  }
  if (b.clock_drift.nominal) s.clock[1] = (*b.clock_drift.nominal)[0];
  if (b.clock_camera_latency.nominal) s.clock[2] = (*b.clock_camera_latency.nominal)[0];
}

// camera_imu: intrinsics, the camera poses standing in for the robot's, and the camera latency.
void InitialiseCameraPoses(JointRun* r) {
  const JointConfig& c = r->c;
  CalibState& s = r->s;
  InitReport& init = r->out->init;
  InitIntrinsics(r->d_in, c, &s, &init);
  if (!c.quiet)
    std::fprintf(stderr, "init: intrinsics %s: fx %.2f fy %.2f cx %.2f cy %.2f\n",
                 c.blocks.intrinsics.nominal ? "from the configuration" : "by Zhang's method", s.intrinsics[0],
                 s.intrinsics[1], s.intrinsics[2], s.intrinsics[3]);
  r->pseudo = CameraPoseDataset(r->d_in, s, &init, c.threads);
  if (!c.quiet)
    std::fprintf(stderr, "init: %zu camera poses from the images (solvePnP) stand in for the robot's\n",
                 r->pseudo.robot.size());
  if (!c.blocks.clock_camera_latency.nominal && c.blocks.clock_camera_latency.mode != BlockMode::kFixed) {
    // The cross-correlation of gyro and camera angular speeds: its "offset" is the camera latency.
    JointConfig cc = c;
    cc.clock_window = std::min(c.clock_window, 1.0);
    init.clock = InitClockOffset(r->pseudo, cc, s);
    s.clock[2] = init.clock.offset;
    if (!c.quiet)
      std::fprintf(stderr, "init: camera latency %.3f ms from the angular-speed cross-correlation (peak %.3f)\n",
                   s.clock[2] * 1e3, init.clock.peak);
    init.clock.lags.clear();
    init.clock.corr.clear();
  }
  const int64_t shift = static_cast<int64_t>(std::llround(s.clock[2] * 1e9));
  for (auto& rp : r->pseudo.robot) rp.stamp_ns -= shift;
}

// The clock offset: configured, or the cross-correlation of angular speed, then of the specific force; without
// either it stays at init.clock_center (the degenerate-motion check then holds it when the data cannot determine it).
void InitialiseClockOffset(JointRun* r) {
  const JointConfig& c = r->c;
  CalibState& s = r->s;
  InitReport& init = r->out->init;
  if (c.blocks.clock_offset.nominal) {
    s.SetAbsoluteOffset((*c.blocks.clock_offset.nominal)[0]);
    return;
  }
  if (r->camera_imu) {
    s.clock[0] = 0.0;
    return;
  }
  if (!r->use_imu) {
    s.SetAbsoluteOffset(c.clock_center);
    return;
  }
  const char* source = "angular-speed";
  try {
    init.clock = InitClockOffset(*r->d, c, s);
  } catch (const SolveError& e) {
    std::fprintf(stderr, "warning: %s; trying the specific force\n", e.what());
    source = "specific-force";
    try {
      init.clock = InitClockOffsetFromAccel(*r->d, c, s);
    } catch (const SolveError& e2) {
      std::fprintf(stderr, "warning: %s; the clock offset starts at init.clock_center = %g s\n", e2.what(),
                   c.clock_center);
      source = nullptr;
      init.clock = ClockInit{};
      init.clock.offset = c.clock_center - s.RefDifference();
    }
  }
  s.clock[0] = init.clock.offset;
  if (!c.quiet && source)
    std::fprintf(stderr, "init: clock offset %.6f s from the %s cross-correlation (peak %.3f, next %.3f)\n",
                 s.AbsoluteOffset(), source, init.clock.peak, init.clock.second);
}

// Intrinsics (Zhang), hand-eye / robot-world (Shah) and the camera-IMU rotation.
void InitialiseExtrinsics(JointRun* r, std::future<void>* intrinsics) {
  const JointConfig& c = r->c;
  CalibState& s = r->s;
  InitReport& init = r->out->init;
  const Dataset& d = *r->d;
  if (r->camera_imu) {
    // T_tool_cam = T_base_target = identity (the state's default).
  } else if (r->use_camera) {
    intrinsics->get();  // Zhang's intrinsics (Initialise started them); rethrows their error
    if (!c.quiet)
      std::fprintf(
          stderr, "init: intrinsics by Zhang's method on %d images (RMS %.3f px): fx %.2f fy %.2f cx %.2f cy %.2f\n",
          init.images_zhang, init.zhang_rms_px, s.intrinsics[0], s.intrinsics[1], s.intrinsics[2], s.intrinsics[3]);
    InitHandEye(d, c, &s, &init);
    if (!c.quiet)
      std::fprintf(stderr, "init: hand-eye / robot-world (Shah) on %d frames: %s t = (%.4f %.4f %.4f) m\n",
                   init.hand_eye_frames, s.SlotName(0), s.p_tool_cam[0], s.p_tool_cam[1], s.p_tool_cam[2]);
  } else {
    // IMU without a camera: T_tool_cam must be given (it places the IMU).
    InitHandEye(d, c, &s, &init);
  }
  if (r->use_imu && !c.blocks.cam_imu_rotation.nominal) InitCamImuRotation(d, &s, &init);
  if (r->use_camera) InitExtraCameras(r->d_in, c, &s, c.quiet);
}

// camera_imu: the image poses are noisy and sparser than the knots: fitted directly they would give the spline wild
// angular rates between images. A smooth spline first (knots at 0.1 s, or the configured spacing if coarser), then
// the configured one fitted to 200 Hz samples of it.
void FitCameraTrajectory(JointRun* r) {
  const JointConfig& c = r->c;
  CalibState& s = r->s;
  Dataset& pseudo = r->pseudo;
  JointConfig coarse = c;
  coarse.knot_spacing = std::max(0.1, c.knot_spacing);
  FitSplineToRobot(pseudo, coarse, pseudo.noise, &s, &r->out->init);
  if (!(coarse.knot_spacing > c.knot_spacing)) return;
  const PoseSpline smooth = s.spline;
  const int64_t t_first = pseudo.robot.front().stamp_ns, t_last = pseudo.robot.back().stamp_ns;
  std::vector<RobotPose> samples;
  for (int64_t t = t_first; t <= t_last; t += 5000000) {
    RobotPose rp;
    rp.stamp_ns = t;
    rp.T_base_tool = smooth.PoseAt(s.RobotTime(t));
    samples.push_back(rp);
  }
  if (samples.back().stamp_ns != t_last) samples.push_back({t_last, smooth.PoseAt(s.RobotTime(t_last))});
  const std::vector<RobotPose> images = std::move(pseudo.robot);
  pseudo.robot = std::move(samples);
  InitReport fine;
  FitSplineToRobot(pseudo, c, pseudo.noise, &s, &fine);
  pseudo.robot = images;
}

// Steps 1-5 of the initialisation (init.h).
void Initialise(JointRun* r) {
  const JointConfig& c = r->c;
  CalibState& s = r->s;
  const double t0 = WallSeconds();
  if (r->camera_imu) InitialiseCameraPoses(r);
  r->d = r->camera_imu ? &r->pseudo : &r->d_in;
  // Zhang's intrinsics need the images alone: they run on a thread of their own while the clock offset is found
  // (the two write different members of the state and of the report; the messages keep their order).
  std::future<void> intrinsics;
  if (!r->camera_imu && r->use_camera)
    intrinsics = std::async(std::launch::async, [r] { InitIntrinsics(*r->d, r->c, &r->s, &r->out->init); });
  InitialiseClockOffset(r);
  InitialiseExtrinsics(r, &intrinsics);
  if (r->camera_imu)
    FitCameraTrajectory(r);
  else
    FitSplineToRobot(*r->d, c, r->noise_spec, &s, &r->out->init);
  if (!c.quiet)
    std::fprintf(stderr, "init: spline with %d knots (%.3f s) fitted to %zu %s poses (RMS %.2e m, %.2e rad)\n",
                 s.spline.num_knots(), s.spline.dt, r->d->robot.size(), r->camera_imu ? "camera" : "robot",
                 r->out->init.spline_fit_rms_m, r->out->init.spline_fit_rms_rad);
  if (r->camera_imu && !c.blocks.gravity.nominal) {
    InitGravity(r->d_in, &s);
    if (!c.quiet) {
      const Eigen::Vector3d g = s.GravityBase();
      std::fprintf(stderr, "init: gravity in the target frame (%.3f %.3f %.3f) m/s^2 from the mean specific force\n",
                   g.x(), g.y(), g.z());
    }
  }
  r->t_init = WallSeconds() - t0;
}

// The IMU biases: constant, or random walks with knots every imu_bias.knot_spacing (README, IMU biases as random
// walks). The rule of model auto: a walk when the recording lasts longer than noise_density / random_walk.
void SetUpBiasWalks(JointRun* r) {
  const JointConfig& c = r->c;
  CalibState& s = r->s;
  s.gyro_walk = BiasWalk{};
  s.accel_walk = BiasWalk{};
  if (!r->use_imu) return;
  const Dataset& d = r->d_in;
  const double t_first = s.PcTime(d.imu.front().stamp_ns), t_last = s.PcTime(d.imu.back().stamp_ns);
  const double T = t_last - t_first;
  const NoiseSpec& n = r->noise_spec;
  struct Sensor {
    const char* name;
    double nd, rw;
    bool estimated;
    BiasWalk* walk;
    const double* b0;
    const char* unit;
  };
  const Sensor sensors[2] = {
      {"gyro", n.gyro_noise_density, n.gyro_bias_random_walk, c.blocks.gyro_bias.mode != BlockMode::kFixed,
       &s.gyro_walk, s.gyro_bias, "rad/s^2/sqrt(Hz)"},
      {"accel", n.accel_noise_density, n.accel_bias_random_walk, c.blocks.accel_bias.mode != BlockMode::kFixed,
       &s.accel_walk, s.accel_bias, "m/s^3/sqrt(Hz)"}};
  YAML::Node node;
  node["rule"] =
      "model auto: a random walk when the recording is longer than the characteristic time noise_density / "
      "random_walk (the walk then moves the bias by more than the white noise lets a constant bias be known); "
      "knots every knot_spacing s, linear between them, prior (b_k+1 - b_k) / (density sqrt(dt))";
  node["model_configured"] = c.bias_model;
  node["recording_s"] = T;
  for (const Sensor& x : sensors) {
    const double tc = x.rw > 0 ? x.nd / x.rw : std::numeric_limits<double>::infinity();
    std::string why;
    bool on = false;
    if (!x.estimated) {
      why = "the bias is fixed";
    } else if (!(x.rw > 0)) {
      why = "the dataset's random-walk density is 0";
    } else if (c.bias_model == "constant") {
      why = "imu_bias.model: constant";
    } else if (c.bias_model == "random_walk") {
      on = true;
      why = "imu_bias.model: random_walk";
    } else {
      on = T > tc;
      char buf[160];
      std::snprintf(buf, sizeof buf, "recording %.1f s %s the characteristic time %.3g s", T, on ? ">" : "<=", tc);
      why = buf;
    }
    YAML::Node sn;
    sn["model"] = on ? "random_walk" : "constant";
    sn["reason"] = why;
    sn["noise_density"] = x.nd;
    sn["random_walk_density"] = x.rw;
    sn["random_walk_unit"] = x.unit;
    if (std::isfinite(tc)) sn["characteristic_time_s"] = tc;
    if (on && T > 0) {
      // At most kMaxBiasIntervals per sensor: the knots are dense calibration columns of the covariance (a
      // longer recording gets wider knots).
      constexpr int kMaxBiasIntervals = 120;
      const int intervals =
          std::clamp(static_cast<int>(std::ceil(T / c.bias_knot_spacing - 1e-9)), 1, kMaxBiasIntervals);
      x.walk->t0 = t_first;
      x.walk->dt = T / intervals;
      x.walk->density = x.rw;
      x.walk->rest.assign(intervals, {x.b0[0], x.b0[1], x.b0[2]});
      sn["knots"] = intervals + 1;
      sn["knot_spacing_s"] = x.walk->dt;
    }
    node[x.name] = sn;
    if (!c.quiet)
      std::fprintf(stderr, "init: %s bias %s (%s)%s\n", x.name, on ? "a random walk" : "constant", why.c_str(),
                   on ? (", " + std::to_string(x.walk->knots()) + " knots").c_str() : "");
  }
  r->bias_node = node;
}

// Degenerate motion: what the robot excited, and the directions the information at the start leaves
// undetermined; each is held (degenerate.action) and said so.
void HoldAtStart(JointRun* r) {
  const JointConfig& c = r->c;
  if (!r->camera_imu) {
    const MotionSummary& m = r->motion = SummariseMotion(*r->d);
    if (!m.message.empty())
      std::fprintf(stderr,
                   "warning: motion %s: %s (tool rate RMS per principal axis %.3g %.3g %.3g rad/s, position "
                   "RMS %.3g %.3g %.3g m)\n",
                   m.kind.c_str(), m.message.c_str(), m.rotation_rms[0], m.rotation_rms[1], m.rotation_rms[2],
                   m.translation_rms[0], m.translation_rms[1], m.translation_rms[2]);
  }
  if (c.degenerate_action == "none") return;
  // Without motion the Gauss-Newton information about the clock offset comes only from the trajectory's fit to
  // robot noise (its velocity is noise): not information about the offset. Held whatever the eigenvalues say.
  std::vector<std::pair<std::string, std::string>> forced;
  if (r->motion.kind == "static" && c.blocks.clock_offset.mode != BlockMode::kFixed)
    forced.push_back({"clock.offset", "no motion: its apparent information is the trajectory fitting robot noise"});
  std::vector<Hold> list;
  std::unique_ptr<JointProblem> probe;
  try {
    probe = std::make_unique<JointProblem>(*r->d, c, r->noise, &r->s);
    const Information info0 = probe->ComputeInformation("schur");
    list = ChooseHolds(info0.S, probe->CalibrationNames(), c.degenerate_ratio, c.degenerate_weak_factor, forced,
                       c.quiet);
  } catch (const SolveError& e) {
    std::fprintf(stderr, "warning: the observability check at the start failed (%s); nothing held\n", e.what());
    probe.reset();
  }
  for (const Hold& h : list) r->holds.Add(h);
  // Nothing held: the probe is the problem the first solve would build (the same data, noise, state and no hold
  // priors); SolveRounds takes it instead of building it again. Its information cache stays: the solve's first
  // iteration starts from those normal equations (problem/lm.h). Ceres's engine drops it (its memory is better spent
  // on Ceres's Jacobian).
  if (probe && r->holds.list().empty()) {
    if (c.engine == "ceres") probe->problem().information_cache().reset();
    r->jp = std::move(probe);
    r->jp_unsolved = true;
  }
}

// Ceres's split of one solve added to the run's totals, and its line in result.yaml solver.rounds.
void RecordSolve(JointRun* r, const ceres::Solver::Summary& sum, int round, bool without_losses) {
  r->ceres_jacobian_s += sum.jacobian_evaluation_time_in_seconds;
  r->ceres_residual_s += sum.residual_evaluation_time_in_seconds;
  r->ceres_linear_s += sum.linear_solver_time_in_seconds;
  r->ceres_other_s += sum.total_time_in_seconds - sum.jacobian_evaluation_time_in_seconds -
                      sum.residual_evaluation_time_in_seconds - sum.linear_solver_time_in_seconds;
  const int iterations = static_cast<int>(sum.iterations.size()) - 1;
  r->total_iterations += iterations;
  YAML::Node rl;
  rl["round"] = round;
  rl["iterations"] = iterations;
  rl["initial_cost"] = sum.initial_cost;
  rl["final_cost"] = sum.final_cost;
  rl["termination"] = ceres::TerminationTypeToString(sum.termination_type);
  if (without_losses) rl["without_losses"] = true;
  r->round_log.push_back(rl);
}

// One solve of a joint problem by solver.engine: rigcal's Levenberg-Marquardt on the banded-plus-arrow normal
// equations (problem/lm.h, the default) or Ceres's SPARSE_NORMAL_CHOLESKY (the reference).
void RunSolver(const JointConfig& c, const ceres::Solver::Options& so, Problem* problem,
               ceres::Solver::Summary* sum) {
  if (c.engine == "ceres") {
    ceres::Solve(so, &problem->ceres(), sum);
    return;
  }
  InformationOptions io;
  io.elimination = Elimination::kBanded;
  io.band = kSplineBand;
  io.threads = c.threads;
  SolveBandedLm(so, io, problem, sum);
}

bool AnyRobustLoss(const JointConfig& c) {
  for (const RobustLoss* l : {&c.camera_loss, &c.gyro_loss, &c.accel_loss, &c.robot_loss})
    if (l->type != LossType::kNone) return true;
  return false;
}

// A start far from the solution (solver.loss_free_start_ratio; README, Speed): a measurement far beyond its robust
// loss's scale enters the Gauss-Newton model through the square root of its loss, and Levenberg-Marquardt then
// makes the slow, re-weighted progress of iteratively re-weighted least squares (EuRoC imu_april from its solvePnP
// spline: 32 iterations with the losses, 11 without). When the measurements' sum of squares at the start exceeds
// the configured multiple of their robust cost (LossRatioAt: EuRoC 19, the seed experiment 1.3), the problem is
// first solved without the losses, and the solve with them starts there. That solve starts its trust region at
// solver.loss_free_trust_region: plain least squares, its Gauss-Newton model predicts the steps (EuRoC: 10
// iterations at Ceres's 1e4, 3 at 1e8, the same solution). True when it ran. A failed solve (a
// non-finite cost) puts the start back and returns false.
bool PresolveWithoutLosses(JointRun* r, const ceres::Solver::Options& base) {
  const JointConfig& c = r->c;
  if (!AnyRobustLoss(c) || !(c.loss_free_start_ratio > 0)) return false;
  const double ratio = LossRatioAt(*r->d, r->s, c, r->noise);
  const bool far = ratio > c.loss_free_start_ratio;
  if (!c.quiet)
    std::fprintf(stderr,
                 "solve: at the start the measurements' sum of squares is %.2f times their robust cost (%s %.2f, "
                 "solver.loss_free_start_ratio)%s\n",
                 ratio, far ? "above" : "not above", c.loss_free_start_ratio,
                 far ? ": solving without the losses first" : "");
  if (!far) return false;
  // The probe of the observability check is dropped first (round 1 builds the problem again): two problems of a
  // long recording need not be held at once.
  r->jp.reset();
  r->jp_unsolved = false;
  JointConfig plain = c;
  plain.camera_loss = plain.gyro_loss = plain.accel_loss = plain.robot_loss = RobustLoss{};
  const CalibState start = r->s;
  ceres::Solver::Summary sum;
  {
    JointProblem jp(*r->d, plain, r->noise, &r->s, r->holds.sigmas());
    ceres::Solver::Options so = base;
    so.initial_trust_region_radius = c.loss_free_trust_region;
    ProgressCallback cb(c.quiet);
    so.callbacks.push_back(&cb);
    RunSolver(c, so, &jp.problem(), &sum);
  }
  RecordSolve(r, sum, 0, true);
  ThrowIfInterrupted("the solve without the robust losses");
  if (sum.termination_type == ceres::FAILURE || !std::isfinite(sum.final_cost)) {
    std::fprintf(stderr, "warning: the solve without the robust losses failed (%s); starting from the start\n",
                 sum.message.c_str());
    r->s = start;
    return false;
  }
  return true;
}

// Solves, rebuilding when a measurement's spline segment changed with the clock (the joint's segment rounds);
// the convergence policy of problem/convergence.h on the last round. A solve that starts at a solution (an earlier
// solve of this run, a segment round, the solve without the losses) starts Levenberg-Marquardt's trust region at
// solver.warm_trust_region: Ceres's default for a cold start damps the first steps of a solve that is already in
// Gauss-Newton's reach (EuRoC's variance-component solves: 8-10 iterations each, 2-4 with it).
// A solve that the noise's estimation follows (intermediate) stops at solver.intermediate_function_tolerance: the
// robust losses' slow last stretch is run once, in the final solve (FinishSolve), not in every round.
// reuse: the first round solves r->jp as it is (FinishSolve: the noise and holds it was built with are current; the
// re-solves after a noise estimate: Renoised).
void SolveRounds(JointRun* r, bool intermediate = false, bool reuse = false) {
  const JointConfig& c = r->c;
  const double t0 = WallSeconds(), cpu0 = CpuSeconds();
  r->marg_current = false;
  r->group_scores.reset();
  ceres::Solver::Options base;
  base.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  base.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  ApplySolverKeys(c, &base);
  if (intermediate) base.function_tolerance = std::max(c.function_tolerance, c.intermediate_function_tolerance);
  bool warm = r->at_solution;
  if (!warm) warm = PresolveWithoutLosses(r, base);
  for (int round = 1; round <= c.max_segment_rounds; ++round) {
    if (!(round == 1 && (r->jp_unsolved || reuse) && r->jp))
      r->jp = std::make_unique<JointProblem>(*r->d, c, r->noise, &r->s, r->holds.sigmas());
    r->jp_unsolved = false;
    ceres::Problem& problem = r->jp->problem().ceres();
    ceres::Solver::Options so = base;
    if (warm || round > 1) so.initial_trust_region_radius = c.warm_trust_region;
    ProgressCallback cb(c.quiet);
    so.callbacks.push_back(&cb);
    if (!c.quiet)
      std::fprintf(stderr, "solve: round %d: %d residual blocks, %d calibration parameters, %d trajectory parameters\n",
                   round, problem.NumResidualBlocks(), r->jp->num_calib_tangent(), 6 * r->s.spline.num_knots());
    RunSolver(c, so, &r->jp->problem(), &r->summary);
    RecordSolve(r, r->summary, round, false);
    ThrowOnFailure(r->summary);
    const int changed = r->jp->SegmentChanges();
    if (changed == 0) break;
    if (!c.quiet) std::fprintf(stderr, "solve: %d measurements moved to another spline segment; rebuilding\n", changed);
  }
  CheckConvergence(r->summary, c.max_iterations);
  r->at_solution = true;
  // Loose when the intermediate tolerance is what stopped it (Ceres's test: |cost change| <= tolerance x the cost,
  // on the trial step it then does not take) and the final tolerance would not have: a stop on the gradient or the
  // step size, or a trial step below function_tolerance, is where the final solve would stop too. (The trial step is
  // not among the summary's iterations; until session 22 this read the last step taken, which is never below the
  // tolerance that stopped the solve, and no solve was ever loose.)
  r->loose = intermediate && base.function_tolerance > c.function_tolerance &&
             StoppingRelativeChange(r->summary) > c.function_tolerance;
  r->t_solve += WallSeconds() - t0;
  r->solve_clock.wall += WallSeconds() - t0;
  r->solve_clock.cpu += CpuSeconds() - cpu0;
}

// After a noise estimate (the variance components, the time-correlation check) only the noise differs from what
// r->jp was built with: its whitening set in place (JointProblem::Renoise), true when SolveRounds may then solve it
// as it is rather than build it again.
bool Renoised(JointRun* r) { return r->jp && r->jp->Renoise(r->noise); }

// The final solve at solver.function_tolerance when the last one stopped at the intermediate tolerance (the variance
// components settled, or the time-correlation check left the noise as it was): it goes on from there on the same
// problem.
void FinishSolve(JointRun* r) {
  if (!r->loose) return;
  if (!r->c.quiet) std::fprintf(stderr, "solve: the final solve, to solver.function_tolerance\n");
  SolveRounds(r, false, true);
}

// The variance-component groups of the joint problem's rows: the sensors', then camera k's corners (k >= 1) as
// group kVcGroups + k - 1 (each camera its own pixel noise).
enum VcGroup { kVcCorners, kVcGyro, kVcAccel, kVcRobotRot, kVcRobotPos, kVcGyroWalk, kVcAccelWalk, kVcGroups };

int NumVcGroups(const NoiseStd& n) { return kVcGroups + static_cast<int>(n.cam_corner_px.size()); }

int VcGroupOf(const ResidualRecord& rec, int row) {
  switch (rec.family) {
    case Family::kCorners:
      return rec.camera > 0 ? kVcGroups + rec.camera - 1 : kVcCorners;
    case Family::kImu:
      return row < 3 ? kVcGyro : kVcAccel;
    case Family::kRobotPose:
      return row < 3 ? kVcRobotRot : kVcRobotPos;
    case Family::kGyroWalk:
      return kVcGyroWalk;
    case Family::kAccelWalk:
      return kVcAccelWalk;
    default:
      return -1;
  }
}

double* VcSigma(NoiseStd* n, int g) {
  if (g >= kVcGroups) return &n->cam_corner_px.at(g - kVcGroups);
  double* p[kVcGroups] = {&n->corner_px, &n->gyro, &n->accel, &n->robot_rot, &n->robot_pos, &n->gyro_walk,
                          &n->accel_walk};
  return p[g];
}

// result.yaml's name and unit of group g.
std::string VcName(int g) {
  static const char* kName[kVcGroups] = {"corners",        "gyro",          "accel",          "robot_rotation",
                                         "robot_position", "gyro_bias_walk", "accel_bias_walk"};
  return g < kVcGroups ? kName[g] : CameraPrefix(g - kVcGroups + 1) + "corners";
}
const char* VcUnit(int g) {
  static const char* kUnit[kVcGroups] = {"px",  "rad/s", "m/s^2", "rad", "m", "rad/s^2/sqrt(Hz)",
                                         "m/s^3/sqrt(Hz)"};
  return g < kVcGroups ? kUnit[g] : "px";
}

// Helmert's variance components: per group sigma_k <- sigma_k sqrt(ss_k / redundancy_k), solving again until
// every factor is within variance_components.tolerance of 1 (README, Noise estimated from the data).
void EstimateVarianceComponents(JointRun* r) {
  const JointConfig& c = r->c;
  if (!c.estimate_variance) return;
  const double t0 = WallSeconds();
  const NoiseStd configured = r->noise;
  const int n_groups = NumVcGroups(r->noise);
  YAML::Node node, rounds;
  bool converged = false;
  GroupRedundancy gr;
  std::vector<double> f(n_groups, 1.0);
  for (int round = 1; round <= c.variance_max_rounds; ++round) {
    InformationOptions io;
    io.elimination = Elimination::kBanded;
    io.band = kSplineBand;
    io.threads = c.threads;
    const bool walks = c.estimate_walk_variance;
    const auto group = [walks](const ResidualRecord& rec, int row) {
      const int g = VcGroupOf(rec, row);
      return (g == kVcGyroWalk || g == kVcAccelWalk) && !walks ? -1 : g;
    };
    gr = ComputeGroupRedundancy(r->jp->problem(), io, group, n_groups, c.variance_probes);
    // Settled when every factor is within the tolerance of 1, or within its own standard error
    // 1 / sqrt(2 redundancy) (a walk's density rests on a few hundred rows: iterating below that chases noise).
    bool settled = true;
    std::string line;
    YAML::Node rn;
    for (int g = 0; g < n_groups; ++g) {
      f[g] = 1.0;
      if (gr.rows[g] == 0) continue;
      const double red = gr.Redundancy(g);
      // A group whose rows its parameters take almost entirely (redundancy below 0.5) says nothing of its noise.
      // Helmert's sqrt(ss / redundancy) over the rows within 4 robust sigmas (GroupRedundancy::TrimmedFactor):
      // the outliers a robust loss down-weighs would still pull the sum of squares, and the re-weighted solve
      // would then let them in.
      if (red > 0.5) f[g] = std::clamp(gr.TrimmedFactor(g, 4.0), 0.1, 10.0);
      if (std::abs(f[g] - 1) >= std::max(c.variance_tolerance, 1.0 / std::sqrt(2.0 * std::max(red, 1.0))))
        settled = false;
      char buf[96];
      std::snprintf(buf, sizeof buf, " %s %.3f", VcName(g).c_str(), f[g]);
      line += buf;
      rn[VcName(g)] = f[g];
    }
    rounds.push_back(rn);
    if (!c.quiet) std::fprintf(stderr, "variance components, round %d: noise factor%s\n", round, line.c_str());
    if (settled) {
      converged = true;
      break;
    }
    if (round == c.variance_max_rounds) break;
    for (int g = 0; g < n_groups; ++g) *VcSigma(&r->noise, g) *= f[g];
    r->free_info.reset();
    SolveRounds(r, /*intermediate=*/true, Renoised(r));
  }
  if (!converged)
    std::fprintf(stderr,
                 "warning: the variance components did not settle within %d solves (variance_components.max_rounds); "
                 "the sigmas use the noise of the last solve\n",
                 c.variance_max_rounds);
  node["method"] =
      "Helmert: sigma_k^2 <- sigma_k^2 ss_k / redundancy_k per group over the rows within 4 robust sigmas "
      "(1.4826 median|r| sqrt(rows / redundancy); the redundancy scaled by the rows kept), "
      "redundancy_k = rows_k - tr(H^-1 H_k) (Hutchinson, " + std::to_string(c.variance_probes) +
      " probes); solved again until every factor is within " +
      std::to_string(c.variance_tolerance) + " of 1";
  node["converged"] = converged;
  node["rounds"] = rounds;
  YAML::Node groups;
  NoiseStd cfg = configured;
  for (int g = 0; g < n_groups; ++g) {
    if (gr.rows[g] == 0) continue;
    YAML::Node gn;
    gn["configured"] = *VcSigma(&cfg, g);
    gn["estimated"] = *VcSigma(&r->noise, g);
    gn["unit"] = VcUnit(g);
    gn["factor"] = *VcSigma(&r->noise, g) / *VcSigma(&cfg, g);
    gn["last_round_factor"] = f[g];
    gn["rows"] = gr.rows[g];
    gn["sum_of_squares"] = gr.ss[g];
    gn["redundancy"] = gr.Redundancy(g);
    groups[VcName(g)] = gn;
  }
  node["groups"] = groups;
  node["note"] =
      "estimated: the figure the sigmas use (per IMU sample for gyro and accel: noise density x sqrt(rate)); factor "
      "= estimated / configured";
  r->variance_node = node;
  r->t_vc = WallSeconds() - t0;
}

const std::pair<Eigen::MatrixXd, std::vector<std::string>>& FreeInformation(JointRun* r) {
  if (!r->free_info) {
    JointProblem probe(*r->d, r->c, r->noise, &r->s);
    r->free_info.emplace(probe.ComputeInformation("schur").S, probe.CalibrationNames());
  }
  return *r->free_info;
}

void ComputeMarginal(JointRun* r) {
  r->info = r->jp->ComputeInformation(r->c.covariance_method);
  r->marg = Marginalise(r->info.S, r->jp->CalibrationNames(), r->c.unobservable_ratio);
  r->marg_current = true;
}

// The check at the start used the information at the initial estimate, which a degenerate initialisation can
// misrepresent. When the solution shows a parameter unobservable or weaker than degenerate.weak_factor x its weak
// threshold, the hold choice is redone there (the first holds kept) and the problem solved again from the start.
void RecheckHolds(JointRun* r, const CalibState& s_start) {
  const JointConfig& c = r->c;
  if (c.degenerate_action == "none" || !(c.degenerate_weak_factor > 0)) return;
  if (!NeedsHoldRecheck(r->marg, c.degenerate_weak_factor)) return;
  std::vector<Hold> more;
  try {
    std::vector<std::pair<std::string, std::string>> forced;
    for (const Hold& h : r->holds.list()) forced.push_back({h.name, h.reason});
    const auto& fi = FreeInformation(r);
    more = ChooseHolds(fi.first, fi.second, c.degenerate_ratio, c.degenerate_weak_factor, forced, true);
  } catch (const SolveError& e) {
    std::fprintf(stderr, "warning: the observability check at the solution failed (%s)\n", e.what());
  }
  const size_t before = r->holds.list().size();
  if (more.size() <= before) return;
  for (size_t k = before; k < more.size(); ++k) {
    Hold h = more[k];
    h.reason = "at the solution: " + h.reason;
    r->holds.Add(h);
  }
  if (!c.quiet)
    std::fprintf(stderr, "solve: solving again from the start with %zu parameters held\n", r->holds.list().size());
  r->s = s_start;
  r->at_solution = false;
  r->free_info.reset();
  SolveRounds(r);
  ComputeMarginal(r);
}

// The reduced scores of the joint problem's rows per group (group(family, row)) in time bins of
// covariance.correlation_bin s (ComputeBinnedScores; priors, which have no segment, left out), the row meat over
// *meat_columns (all without the list). False, with a warning, when the trajectory's elimination fails.
bool TimeBinnedScores(JointRun* r, const RowGroup& group, int num_groups, BinnedScores* out,
                      int* num_bins, const std::vector<int>* meat_columns) {
  const PoseSpline& sp = r->s.spline;
  const double bin_s = r->c.correlation_bin_s;
  const int segments = std::max(1, sp.num_knots() - 3);
  const int nb = std::max(1, static_cast<int>(std::ceil(segments * sp.dt / bin_s - 1e-9)));
  const auto bin = [&](const ResidualRecord& rec) {
    if (rec.segment < 0) return -1;
    return std::min(nb - 1, static_cast<int>(std::floor((rec.segment + 0.5) * sp.dt / bin_s)));
  };
  InformationOptions io;
  io.elimination = Elimination::kBanded;
  io.band = kSplineBand;
  io.threads = r->c.threads;
  try {
    *out = ComputeBinnedScores(r->jp->problem(), io, bin, nb, group, num_groups, meat_columns);
  } catch (const SolveError& e) {
    std::fprintf(stderr, "warning: the time-correlation check failed (%s); the sigmas are the model's\n", e.what());
    return false;
  }
  *num_bins = nb;
  return true;
}

// Noise correlated in time (covariance.time_correlation; README, Sigmas under errors correlated in time). The
// model's covariance holds for errors independent between rows; real recordings have errors that persist over many
// frames and samples (a lens or target model a little off along a slowly changing view, vibration, unmodelled
// dynamics), whose information is smaller. Per sensor group g (corners, gyro, accelerometer, robot rotation and
// position) the reduced scores of its rows, binned by correlation_bin s (ComputeBinnedScores), give the long-run
// (Newey-West, Bartlett over correlation_lags bins) and the row-by-row meat; their ratio, weighted by the model's
// variances C_ii (the bias walks' later knots left out),
//   rho_g = sum_i C_ii HAC_g,ii / sum_i C_ii rowmeat_g,ii,
// is 1 within se_g = sqrt(2 sum_l w_l^2 / bins) when the group's errors are independent, and larger when they are
// correlated: its information is then that of rho_g times fewer independent rows. Where rho_g exceeds 1 + 3 se_g the
// group's noise is scaled by sqrt(rho_g) (as a variance component; an IMU sensor's bias-walk density with it) and the
// problem solved again: the sigmas of every
// parameter follow from the information as before, so their correlations and the Mahalanobis geometry stay those of
// the model. A recording without correlated errors is left as it is (3 standard errors: 0.1 % by chance).
void EstimateTimeCorrelation(JointRun* r) {
  const JointConfig& c = r->c;
  if (!c.time_correlation || c.covariance_method == "ceres") return;
  const double t0 = WallSeconds();
  ComputeMarginal(r);
  // The measurement groups (the walks' priors are not in time): the sensors', then cameras 1, 2, ...'s corners.
  constexpr int kSensorGroups = kVcRobotPos + 1;
  const int n_groups = kSensorGroups + static_cast<int>(r->noise.cam_corner_px.size());
  const auto vc_group = [](int g) { return g < kSensorGroups ? g : kVcGroups + (g - kSensorGroups); };
  const auto group = [](const ResidualRecord& rec, int row) {
    const int g = VcGroupOf(rec, row);
    return g < kSensorGroups ? g : g >= kVcGroups ? kSensorGroups + (g - kVcGroups) : -1;
  };
  // The weights: the model's variances of the calibration, without the bias walks' knots after the first (each
  // rests on its own second of data; hundreds of them would outweigh the dozens of calibration entries). The row
  // meat is needed for the weighted columns only.
  Eigen::VectorXd Cd = r->marg.cov.diagonal();
  if (Cd.size() != r->jp->problem().num_calibration() ||
      Cd.size() != static_cast<Eigen::Index>(r->marg.tangent_names.size()))
    return;
  std::vector<int> weighted;
  for (Eigen::Index i = 0; i < Cd.size(); ++i) {
    if (r->marg.tangent_names[i].find("_knot") != std::string::npos) Cd[i] = 0.0;
    if (Cd[i] != 0.0) weighted.push_back(static_cast<int>(i));
  }
  BinnedScores bs;
  int nb = 0;
  if (!TimeBinnedScores(r, group, n_groups, &bs, &nb, &weighted)) return;
  r->group_scores = bs;
  r->group_bins = nb;
  const int L = std::min(c.correlation_lags, nb - 1);
  YAML::Node groups;
  bool any = false;
  std::vector<double> factor(n_groups, 1.0);
  std::string line;
  for (int g = 0; g < n_groups; ++g) {
    const Eigen::MatrixXd& G = bs.G[g];
    int used = 0;
    for (long n : bs.rows[g]) used += n > 0;
    if (used == 0) continue;
    const Eigen::VectorXd hac = NeweyWestMeat(G, L).diagonal();
    const double den = Cd.dot(bs.row_meat.col(g));
    if (!(den > 0)) continue;
    const double rho = Cd.dot(hac) / den;
    const double se = NeweyWestNullSpread(L, used);
    if (rho > 1.0 + 3.0 * se) {
      factor[g] = std::sqrt(rho);
      any = true;
    }
    YAML::Node gn;
    gn["long_run_ratio"] = rho;
    gn["null_se"] = se;
    gn["bins"] = used;
    gn["noise_factor"] = factor[g];
    groups[VcName(vc_group(g))] = gn;
    char buf[96];
    std::snprintf(buf, sizeof buf, " %s %.2f", VcName(vc_group(g)).c_str(), rho);
    line += buf;
  }
  YAML::Node node;
  node["method"] =
      "per sensor group: the long-run (Newey-West, Bartlett) over the row-by-row meat of its reduced scores, "
      "weighted by the model's variances; where it exceeds 1 + 3 null_se the group's noise is scaled by its square "
      "root and the problem solved again";
  node["bin_s"] = c.correlation_bin_s;
  node["lags"] = L;
  node["groups"] = groups;
  node["solved_again"] = any;
  if (!c.quiet) std::fprintf(stderr, "time correlation: long-run ratio%s\n", line.c_str());
  if (any) {
    std::string scaled;
    for (int g = 0; g < n_groups; ++g)
      if (factor[g] > 1.0) {
        *VcSigma(&r->noise, vc_group(g)) *= factor[g];
        // An IMU sensor's error model is scaled as a whole: its bias walk's density with its white noise (the prior
        // between the knots keeps its strength against the sensor's data, as Kalibr's users inflate both figures).
        if (g == kVcGyro) r->noise.gyro_walk *= factor[g];
        if (g == kVcAccel) r->noise.accel_walk *= factor[g];
        char buf[64];
        std::snprintf(buf, sizeof buf, " %s x%.2f", VcName(vc_group(g)).c_str(), factor[g]);
        scaled += buf;
      }
    if (!c.quiet)
      std::fprintf(stderr, "time correlation: noise scaled by the square root (%s); solving again\n", scaled.c_str());
    r->free_info.reset();
    SolveRounds(r, false, Renoised(r));
  }
  r->correlation_node = node;
  r->t_vc += WallSeconds() - t0;
}

// What the sensor groups' scaling leaves (covariance.time_correlation, after EstimateTimeCorrelation): per
// parameter i the Newey-West variance of its reduced scores over all rows against the model's, q_i = (C M C)_ii /
// C_ii, M = sum over |b - b'| <= L of (1 - |b - b'| / (L + 1)) G_b G_b'^T. With independent errors q_i is 1 within se
// = sqrt(2 sum_l w_l^2 / bins); where it exceeds 1 + 3 se the errors that parameter rests on are still correlated
// beyond what the group's noise factor took (a bias walk's knot resting on one stretch of the recording), and its
// sigma is widened to sqrt(q_i) times the model's by removing information along its coordinate only
// (WidenAlongInformation, rigcal/problem/covariance_widening.h: no combination of parameters becomes more certain;
// scaling its row and column of C instead bent its correlations and made combinations the data pin down look many
// sigmas off). The parameters are taken largest q_i first; one that the earlier ones already widened enough is left.
// Returns the node of result.yaml's time_correlation.parameters.
YAML::Node WidenRemainingCorrelation(JointRun* r) {
  const JointConfig& c = r->c;
  YAML::Node node;
  const auto all = [](const ResidualRecord& rec, int row) {  // the measurement rows (EstimateTimeCorrelation's)
    const int g = VcGroupOf(rec, row);
    return (g >= 0 && g <= kVcRobotPos) || g >= kVcGroups ? 0 : -1;
  };
  BinnedScores bs;
  int nb = 0;
  if (r->group_scores) {  // the same rows as `all`, at the same solution: their sum over the groups
    const BinnedScores& gs = *r->group_scores;
    nb = r->group_bins;
    bs.G.assign(1, Eigen::MatrixXd::Zero(gs.G[0].rows(), gs.G[0].cols()));
    bs.rows.assign(1, std::vector<long>(nb, 0));
    for (size_t g = 0; g < gs.G.size(); ++g) {
      bs.G[0] += gs.G[g];
      for (int b = 0; b < nb; ++b) bs.rows[0][b] += gs.rows[g][b];
    }
  } else if (const std::vector<int> none; !TimeBinnedScores(r, all, 1, &bs, &nb, &none)) {  // G only
    return node;
  }
  Eigen::MatrixXd& C = r->marg.cov;
  if (C.rows() != bs.G[0].rows()) return node;
  const LongRunWidening w = WidenByLongRunScores(&C, bs.G[0], bs.rows[0], c.correlation_lags);
  const double se = w.null_se;
  YAML::Node widened;
  for (const auto& [i, f] : w.flagged) widened[r->marg.tangent_names[i]] = f;
  // Every sigma that moved (the flagged ones by sqrt(q_i), the others by their correlation with them).
  YAML::Node moved;
  AddSigmaFactorsThatMoved(C, w.model_var, r->marg.tangent_names, &moved);
  node["null_se"] = se;
  node["widened"] = static_cast<int>(widened.size());
  node["sigma_factors"] = widened;
  node["sigma_factors_with_correlated"] = moved;
  if (!c.quiet && !w.flagged.empty())  // sorted by q, largest first
    std::fprintf(stderr,
                 "time correlation: %zu sigmas widened beyond their groups' factors (largest %.2f), %zu with the "
                 "parameters correlated with them\n",
                 w.flagged.size(), w.flagged.front().second, moved.size());
  return node;
}

// The covariance, the hold recheck at the solution and what the held values carry with them.
void Covariance(JointRun* r, const CalibState& s_start) {
  const double t0 = WallSeconds();
  if (!r->marg_current) ComputeMarginal(r);  // EstimateTimeCorrelation's, when it did not solve again
  RecheckHolds(r, s_start);
  if (!r->holds.list().empty()) {
    // What the held values carry with them, from the information at the solution with nothing held.
    try {
      const auto& fi = FreeInformation(r);
      r->ties = FindTies(fi.first, fi.second, r->c.degenerate_ratio, r->c.degenerate_weak_factor, r->holds.list());
    } catch (const SolveError& e) {
      std::fprintf(stderr, "warning: the tie analysis of the held parameters failed (%s)\n", e.what());
    }
    WarnTies(r->ties, r->c.degenerate_weak_factor);
  }
  if (r->correlation_node.IsMap()) r->correlation_node["parameters"] = WidenRemainingCorrelation(r);
  r->t_cov = WallSeconds() - t0;
  WarnObservability(r->marg);
}

// imu_bias.csv: every knot of the walks with its sigma (the marginal covariance); a constant bias repeats its value.
std::string BiasWalkCsv(const JointRun& r) {
  const CalibState& s = r.s;
  std::map<std::string, int> idx;
  for (size_t k = 0; k < r.marg.tangent_names.size(); ++k) idx[r.marg.tangent_names[k]] = static_cast<int>(k);
  auto sigma = [&](const std::string& n) {
    const auto it = idx.find(n);
    return it == idx.end() ? 0.0 : std::sqrt(std::max(0.0, r.marg.cov(it->second, it->second)));
  };
  const BiasWalk& ref = s.gyro_walk.on() ? s.gyro_walk : s.accel_walk;
  std::string out =
      "stamp_ns,t_s,bg_x,bg_y,bg_z,sigma_bg_x,sigma_bg_y,sigma_bg_z,ba_x,ba_y,ba_z,sigma_ba_x,sigma_ba_y,"
      "sigma_ba_z\n";
  char buf[512];
  for (int k = 0; k < ref.knots(); ++k) {
    const double t = ref.t0 + k * ref.dt;
    const long long stamp = static_cast<long long>(s.pc_ref_ns + std::llround(t * 1e9));
    std::snprintf(buf, sizeof buf, "%lld,%.6f", stamp, t);
    out += buf;
    for (const auto& [prefix, walk] : {std::pair<std::string, const BiasWalk*>{"imu.gyro.bias", &s.gyro_walk},
                                       std::pair<std::string, const BiasWalk*>{"imu.accel.bias", &s.accel_walk}}) {
      const Eigen::Vector3d b = prefix == "imu.gyro.bias" ? s.GyroBiasAt(t) : s.AccelBiasAt(t);
      const std::string base = walk->on() && k > 0 ? prefix + "_knot" + std::to_string(k) : prefix;
      std::snprintf(buf, sizeof buf, ",%.9e,%.9e,%.9e,%.4e,%.4e,%.4e", b.x(), b.y(), b.z(), sigma(base + ".x"),
                    sigma(base + ".y"), sigma(base + ".z"));
      out += buf;
    }
    out += "\n";
  }
  return out;
}

// The estimates with sigmas and statuses (gravity.x/y/z derived from the two tilt coordinates), the residual
// statistics and the variance factor.
void FillEstimatesAndResiduals(JointRun* r) {
  const CalibState& s = r->s;
  Result& res = r->out->result;
  res.method = "joint";
  res.dataset = r->d_in.problem_file;
  res.estimates = StateEstimates(s, r->use_camera, r->use_imu, !r->camera_imu);
  if (r->camera_imu)
    res.estimates.erase(std::remove_if(res.estimates.begin(), res.estimates.end(),
                                       [](const Estimate& e) { return e.name == "clock.offset"; }),
                        res.estimates.end());
  const DerivedTerms gravity = [&s](const std::string& name) {
    std::vector<std::pair<std::string, double>> terms;
    // The bias at the last knot of a walk.
    for (const auto& [prefix, w] : {std::pair<std::string, const BiasWalk*>{"imu.gyro.bias", &s.gyro_walk},
                                    std::pair<std::string, const BiasWalk*>{"imu.accel.bias", &s.accel_walk}})
      if (name.rfind(prefix + "_end.", 0) == 0)
        return std::vector<std::pair<std::string, double>>{
            {prefix + "_knot" + std::to_string(w->knots() - 1) + name.substr(name.size() - 2), 1.0}};
    if (name.rfind("gravity.", 0) != 0) return terms;
    const int axis = name.back() - 'x';
    for (int k = 0; k < 2; ++k) {
      double tp[2] = {s.gravity_tilt[0], s.gravity_tilt[1]}, tm[2] = {tp[0], tp[1]};
      tp[k] += 1e-6;
      tm[k] -= 1e-6;
      terms.push_back(
          {k == 0 ? "gravity.tilt_x" : "gravity.tilt_y",
           (GravityFromTilt(tp, s.gravity_magnitude)[axis] - GravityFromTilt(tm, s.gravity_magnitude)[axis]) / 2e-6});
    }
    return terms;
  };
  FillEstimates(r->marg, &r->holds, gravity, &res);
  res.residuals = EvaluateResiduals(r->d_in, s, r->c);
  if (s.gyro_walk.on() || s.accel_walk.on()) res.files[kImuBiasFile] = BiasWalkCsv(*r);
  res.variance_factor = VarianceFactor(r->info.chi2, r->info.num_residuals,
                                       static_cast<long>(r->marg.tangent_names.size()) + 6L * s.spline.num_knots());
}

YAML::Node SolverNode(const JointRun& r) {
  const ceres::Solver::Summary& summary = r.summary;
  const ceres::Problem& problem = r.jp->problem().ceres();
  YAML::Node solver;
  solver["iterations"] = r.total_iterations;
  solver["engine"] = r.c.engine;
  solver["rounds"] = r.round_log;
  solver["termination"] = ceres::TerminationTypeToString(summary.termination_type);
  solver["message"] = summary.message;
  solver["final_cost"] = summary.final_cost;
  solver["residual_blocks"] = problem.NumResidualBlocks();
  solver["residuals"] = problem.NumResiduals();
  solver["calibration_parameters"] = static_cast<int>(r.marg.tangent_names.size());
  solver["trajectory_knots"] = r.s.spline.num_knots();
  solver["knot_spacing_s"] = r.s.spline.dt;
  solver["skipped_images_outside_trajectory"] = r.jp->skipped_images();
  solver["skipped_imu_outside_trajectory"] = r.jp->skipped_imu();
  YAML::Node times;
  times["initialisation_s"] = r.t_init;
  times["solve_s"] = r.t_solve;
  times["covariance_s"] = r.t_cov;
  times["variance_components_s"] = r.t_vc;
  times["total_s"] = WallSeconds() - r.t_start;
  YAML::Node phases;
  for (const auto& [name, clock] : r.phases) {
    YAML::Node ph;
    ph["wall_s"] = clock.wall;
    ph["cpu_s"] = clock.cpu;
    phases[name] = ph;
  }
  times["phases"] = phases;
  YAML::Node ceres_total;
  ceres_total["jacobian_evaluation_s"] = r.ceres_jacobian_s;
  ceres_total["residual_evaluation_s"] = r.ceres_residual_s;
  ceres_total["linear_solver_s"] = r.ceres_linear_s;
  ceres_total["other_s"] = r.ceres_other_s;
  times["minimizer_all_solves"] = ceres_total;
  times["note"] =
      "phases: exclusive wall and CPU (all threads) seconds; every solve counts as solve, whichever phase asked for "
      "it (variance components and the time-correlation check solve again when they change the noise); results "
      "ends before result.yaml is written; minimizer_all_solves: the minimiser's own split summed over every solve "
      "(solver.engine banded: Jacobians = the passes that evaluate the Jacobians and accumulate J^T J, linear "
      "solver = the factorisations and solves; ceres: Ceres's Summary times)";
  solver["times"] = times;
  const std::string noise_source = r.c.estimate_variance ? "sigma from the noise estimated by variance components"
                                                           : "sigma from the configured noise";
  solver["covariance_method"] = (r.c.covariance_method == "ceres" ? "ceres::Covariance SPARSE_QR (reference); "
                                                                  : "Schur complement over the trajectory (CHOLMOD); ") +
                                noise_source;
  YAML::Node ct;
  ct["jacobian_evaluation_s"] = summary.jacobian_evaluation_time_in_seconds;
  ct["residual_evaluation_s"] = summary.residual_evaluation_time_in_seconds;
  ct["linear_solver_s"] = summary.linear_solver_time_in_seconds;
  ct["minimizer_s"] = summary.minimizer_time_in_seconds;
  ct["preprocessor_s"] = summary.preprocessor_time_in_seconds;
  solver["last_round_breakdown"] = ct;
  return solver;
}

YAML::Node InitNode(const JointRun& r) {
  const InitReport& in = r.out->init;
  YAML::Node init;
  init["clock_offset_s"] = in.clock.lags.empty() ? r.s.AbsoluteOffset() : in.clock.offset + r.s.RefDifference();
  init["clock_correlation_peak"] = in.clock.peak;
  init["clock_correlation_next_best"] = in.clock.second;
  init["zhang_images"] = in.images_zhang;
  init["zhang_rms_px"] = in.zhang_rms_px;
  init["hand_eye_frames"] = in.hand_eye_frames;
  init["cam_imu_rotation_samples"] = in.cam_imu_samples;
  init["spline_fit_rms_m"] = in.spline_fit_rms_m;
  init["spline_fit_rms_rad"] = in.spline_fit_rms_rad;
  if (!r.intrinsics_source.empty()) init["intrinsics"] = r.intrinsics_source;
  return init;
}

YAML::Node ObservabilityNode(const JointRun& r) {
  YAML::Node obs = r.marg.observability;
  obs["held"] = r.holds.ToYaml();
  obs["tied_to_held"] = TiesToYaml(r.ties);
  obs["tied_to_held_note"] =
      "estimated parameters whose sigma (conditional on the held values) at least doubles in variance when each "
      "held value is free within degenerate.weak_factor x its weak threshold: they are only as right as the held "
      "values";
  if (!r.camera_imu) {
    const MotionSummary& motion = r.motion;
    YAML::Node m;
    m["kind"] = motion.kind;
    m["message"] = motion.message;
    m["tool_rate_rms_rad_s"] =
        std::vector<double>{motion.rotation_rms[0], motion.rotation_rms[1], motion.rotation_rms[2]};
    m["tool_position_rms_m"] =
        std::vector<double>{motion.translation_rms[0], motion.translation_rms[1], motion.translation_rms[2]};
    obs["motion"] = m;
  }
  return obs;
}

// The result's further sections: solver, initialisation, observability, time references, projection uncertainty
// (mrcal's definition, worst-direction stdev over a 16 x 12 grid, point at infinity, from the marginal covariance
// of the intrinsics alone: the point is held in the camera frame) and the rig.
void FillSections(JointRun* r) {
  Result& res = r->out->result;
  const CalibState& s = r->s;
  res.solver = SolverNode(*r);
  res.extra["initialisation"] = InitNode(*r);
  res.extra["observability"] = ObservabilityNode(*r);
  YAML::Node refs;
  refs["robot_reference_ns"] = s.robot_ref_ns;
  refs["pc_reference_ns"] = s.pc_ref_ns;
  refs["note"] = "clock.drift scales PC time measured from pc_reference_ns";
  res.extra["time_references"] = refs;
  if (r->bias_node) res.extra["imu_bias"] = r->bias_node;
  if (r->variance_node) res.extra["variance_components"] = r->variance_node;
  if (r->correlation_node.IsMap()) res.extra["time_correlation"] = r->correlation_node;
  if (r->use_camera && res.Find("camera.fx") && res.Find("camera.fx")->sigma) {
    const ProjectionUncertaintyGrid g = ProjectionUncertaintyOfResult(
        res, s.lens, r->d_in.camera.width, r->d_in.camera.height, ProjectionUncertaintyOptions{});
    YAML::Node pu = ProjectionUncertaintySummary(g, kProjectionUncertaintyFile);
    pu["grid_rows"] = ProjectionUncertaintyGridNode(g);
    res.extra["projection_uncertainty"] = pu;
  }
  // Cameras 1, 2, ...: each its own grid (projection_uncertainty_camK, projection_uncertainty_camK.csv).
  for (int k = 1; r->use_camera && k <= static_cast<int>(s.cams.size()); ++k) {
    const std::string pre = CameraPrefix(k);
    if (!res.Find(pre + "camera.fx") || !res.Find(pre + "camera.fx")->sigma) continue;
    const CameraSpec& spec = r->d_in.camera_spec(k);
    const ProjectionUncertaintyGrid g = ProjectionUncertaintyOfResult(res, s.cams[k - 1].lens, spec.width,
                                                                      spec.height, ProjectionUncertaintyOptions{}, pre);
    YAML::Node pu = ProjectionUncertaintySummary(g, ProjectionUncertaintyFile(k));
    pu["grid_rows"] = ProjectionUncertaintyGridNode(g);
    res.extra[ProjectionUncertaintySection(k)] = pu;
  }
  if (r->camera_imu) {
    YAML::Node rig;
    rig["rig"] = "camera_imu";
    rig["frames"] =
        "no robot: base = target, tool = camera; gravity.* is gravity in the target frame; the "
        "trajectory is T_target_cam on the PC clock; clock.camera_latency: t_true = t_cam_stamp - latency";
    rig["camera_poses_for_init"] = r->out->init.hand_eye_frames;
    res.extra["rig"] = rig;
  } else if (s.eye_to_hand) {
    YAML::Node rig;
    rig["rig"] = "eye_to_hand";
    rig["frames"] =
        "the camera fixed in the base (T_base_cam), the target on the tool (T_tool_target), the IMU on the tool "
        "with the target (T_target_imu: p_target = T_target_imu p_imu); T_cam_target(t) = T_base_cam^-1 "
        "T_base_tool(t) T_tool_target";
    res.extra["rig"] = rig;
  }
}

}  // namespace

void RefitTrajectory(const Dataset& d, const JointConfig& c, CalibState* s) {
  InitReport r;
  FitSplineToRobot(d, c, EffectiveNoise(d.noise, c), s, &r);
}

JointOutput SolveJoint(const Dataset& d_in, const JointConfig& c_in) {
  JointOutput out;
  JointRun run(d_in, c_in, &out);
  run.t_start = WallSeconds();
  // Runs one phase, recording its exclusive wall and CPU seconds (the solves inside it go to "solve").
  const auto phase = [&run](const char* name, const std::function<void()>& fn) {
    const double w0 = WallSeconds(), c0 = CpuSeconds();
    const JointRun::Clock s0 = run.solve_clock;
    fn();
    JointRun::Clock t;
    t.wall = WallSeconds() - w0 - (run.solve_clock.wall - s0.wall);
    t.cpu = CpuSeconds() - c0 - (run.solve_clock.cpu - s0.cpu);
    run.phases.push_back({name, t});
  };
  phase("initialisation", [&] {
    PrepareConfig(&run);
    SetStartState(&run);
    Initialise(&run);
    SetUpBiasWalks(&run);
  });
  phase("observability_check", [&] { HoldAtStart(&run); });
  const CalibState s_start = run.s;
  SolveRounds(&run, /*intermediate=*/run.c.estimate_variance);
  phase("variance_components", [&] { EstimateVarianceComponents(&run); });
  phase("time_correlation", [&] { EstimateTimeCorrelation(&run); });
  FinishSolve(&run);
  phase("covariance", [&] { Covariance(&run, s_start); });
  run.phases.push_back({"solve", run.solve_clock});
  phase("results", [&] { FillEstimatesAndResiduals(&run); });
  // FillSections writes solver.times: the phases are complete by then (its own seconds are small).
  FillSections(&run);
  return out;
}

}  // namespace rigcal
