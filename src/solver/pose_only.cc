// The pose-only problem (model, noise, covariance and initialisation documented in rigcal/solver/pose_only.h).
#include "rigcal/solver/pose_only.h"

#include <ceres/ceres.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <memory>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/progress.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/solver/solver_options.h"
#include "rigcal/residuals/manifolds.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/init.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {

namespace {

constexpr const char* kPoseOnlyFormat = "rigcal-pose-only-1";

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double PositiveKey(const YamlMap& m, const std::string& key, double def) {
  const double v = m.GetDouble(key, def);
  if (!(v > 0)) m.Fail(key, "must be > 0");
  return v;
}

Pose PoseKey(const YamlMap& m, const std::string& key) {
  const Eigen::VectorXd v = m.GetVector(key, 6);
  return Pose::FromRotVec(v.tail<3>(), v.head<3>());
}

// Camera angular velocity (camera frame, rad/s) over a baseline of at least `baseline` s, stamped at the
// midpoint: w = Log(R_i^T R_j) / (t_j - t_i). Pairs spanning a tracking gap (> 2 baselines) are skipped.
// Returned as IMU samples so that InitClockOffset correlates their norm with the robot's angular speed.
std::vector<ImuSample> CameraRates(const std::vector<TargetPoseObs>& poses, double baseline) {
  std::vector<ImuSample> out;
  size_t j = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < poses.size() && (poses[j].stamp_ns - poses[i].stamp_ns) * 1e-9 < baseline) ++j;
    if (j >= poses.size()) break;
    const double dt = (poses[j].stamp_ns - poses[i].stamp_ns) * 1e-9;
    if (dt > 2.0 * baseline) continue;
    // T_target_cam rotation: R_cam_target^T; body rate of the camera from R_target_cam_i^T R_target_cam_j.
    const Eigen::Quaterniond qi = poses[i].T_cam_target.q.conjugate(), qj = poses[j].T_cam_target.q.conjugate();
    ImuSample s;
    s.stamp_ns = poses[i].stamp_ns + (poses[j].stamp_ns - poses[i].stamp_ns) / 2;
    s.gyro = LogQ(Eigen::Quaterniond(qi.conjugate() * qj)) / dt;
    out.push_back(s);
  }
  return out;
}

struct Blocks {
  double q_tc[4], p_tc[3], q_bt[4], p_bt[3];
  double offset = 0.0, drift = 0.0;
};

void SetPoseArrays(const Pose& T, double* q, double* p) {
  q[0] = T.q.x(), q[1] = T.q.y(), q[2] = T.q.z(), q[3] = T.q.w();
  for (int k = 0; k < 3; ++k) p[k] = T.p[k];
}

Pose PoseOf(const double* q, const double* p) { return Pose(QuatFromArray(q), Eigen::Vector3d(p[0], p[1], p[2])); }

// Unwhitened 6-vector residual of one camera pose at the blocks' values.
Eigen::Matrix<double, 6, 1> RawResidual(const PoseSpline& sp, const TargetPoseObs& o, double t_pc, const Blocks& b) {
  const PoseOnlyResidual f(&sp, o.T_cam_target, t_pc, Eigen::Matrix<double, 6, 1>::Ones(), RobustLoss{});
  Eigen::Matrix<double, 6, 1> r;
  f(b.q_tc, b.p_tc, b.q_bt, b.p_bt, &b.offset, &b.drift, r.data());
  return r;
}

}  // namespace

bool IsPoseOnlyConfig(const std::string& config_path) { return PeekFormat(config_path) == kPoseOnlyFormat; }

PoseOnlyConfig LoadPoseOnlyConfig(const std::string& path) {
  PoseOnlyConfig c;
  c.file = path;
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format != kPoseOnlyFormat) root.Fail("format", "expected '" + std::string(kPoseOnlyFormat) + "', got '" + format + "'");
  if (const auto cl = root.GetOptionalMap("clock")) {
    c.estimate_drift = cl->GetEnum("drift", {"estimate", "fixed"}, "fixed") == "estimate";
  }
  if (const auto nm = root.GetOptionalMap("nominal")) {
    if (nm->Has("clock.offset")) c.nominal_offset = nm->GetDouble("clock.offset");
    else nm->Ignore("clock.offset");
    if (nm->Has("T_tool_cam")) c.nominal_tool_cam = PoseKey(*nm, "T_tool_cam");
    else nm->Ignore("T_tool_cam");
    if (nm->Has("T_base_target")) c.nominal_base_target = PoseKey(*nm, "T_base_target");
    else nm->Ignore("T_base_target");
    if (c.nominal_tool_cam.has_value() != c.nominal_base_target.has_value())
      nm->Fail(c.nominal_tool_cam ? "T_tool_cam" : "T_base_target",
               "give both T_tool_cam and T_base_target ([tx, ty, tz, rx, ry, rz], m and rad) or neither");
  }
  if (const auto tr = root.GetOptionalMap("trajectory")) {
    c.knot_spacing = tr->GetDouble("knot_spacing", 0.0);
    if (c.knot_spacing < 0) tr->Fail("knot_spacing", "must be >= 0 (s; 0 = twice the robot's sample period)");
  }
  if (const auto l = root.GetOptionalMap("loss")) {
    const std::string type = l->GetEnum("type", {"none", "huber", "cauchy"}, "none");
    c.loss.type = type == "huber" ? LossType::kHuber : type == "cauchy" ? LossType::kCauchy : LossType::kNone;
    c.loss.scale = PositiveKey(*l, "scale", 3.0);
  }
  if (const auto n = root.GetOptionalMap("noise")) {
    c.per_axis_noise = n->GetEnum("model", {"per_axis", "isotropic"}, "per_axis") == "per_axis";
    c.estimate_noise = n->GetBool("estimate_from_residuals", true);
    c.rotation_rad = PositiveKey(*n, "rotation_rad", c.rotation_rad);
    c.position_m = PositiveKey(*n, "position_m", c.position_m);
  }
  if (const auto cv = root.GetOptionalMap("covariance")) {
    const std::string m = cv->GetEnum("method", {"white", "hac", "block_jackknife"}, "white");
    c.hac_covariance = m == "hac";
    c.jackknife_covariance = m == "block_jackknife";
    c.hac_lag_s = PositiveKey(*cv, "hac_lag_s", c.hac_lag_s);
    c.jackknife_block_s = PositiveKey(*cv, "block_jackknife_s", c.jackknife_block_s);
  }
  if (const auto in = root.GetOptionalMap("init")) {
    c.clock_window = PositiveKey(*in, "clock_window", c.clock_window);
    c.clock_center = in->GetDouble("clock_center", c.clock_center);
    c.clock_rate = PositiveKey(*in, "clock_rate", c.clock_rate);
    c.speed_baseline = PositiveKey(*in, "speed_baseline", c.speed_baseline);
    c.hand_eye_pairs = in->GetInt("hand_eye_pairs", c.hand_eye_pairs);
    if (c.hand_eye_pairs < 3) in->Fail("hand_eye_pairs", "must be >= 3");
    c.min_rotation_deg = PositiveKey(*in, "min_rotation_deg", c.min_rotation_deg);
  }
  if (const auto so = root.GetOptionalMap("solver")) {
    c.max_iterations = so->GetInt("max_iterations", c.max_iterations);
    if (c.max_iterations < 1) so->Fail("max_iterations", "must be >= 1");
    c.threads = so->GetInt("threads", c.threads);
    if (c.threads < 1) so->Fail("threads", "must be >= 1");
    c.function_tolerance = PositiveKey(*so, "function_tolerance", c.function_tolerance);
    c.gradient_tolerance = PositiveKey(*so, "gradient_tolerance", c.gradient_tolerance);
    c.parameter_tolerance = PositiveKey(*so, "parameter_tolerance", c.parameter_tolerance);
  }
  root.Finish();
  return c;
}

Result SolvePoseOnly(const Dataset& d, const PoseOnlyConfig& c) {
  const double t_start = WallSeconds();
  if (!d.has_robot()) throw InputError(d.problem_file, "key robot", "pose_only needs robot poses");
  if (d.robot_discrete)
    throw InputError(d.problem_file, "key robot.discrete",
                     "pose_only needs continuous robot poses (robot.discrete: false); stations are solved by "
                     "configs/hand_eye.yaml");
  if (!d.has_target_poses())
    throw InputError(d.problem_file, "key target_poses", "pose_only needs camera-from-target poses (target_poses.file)");
  if (d.robot.size() < 10 || d.target_poses.size() < 10)
    throw SolveError("pose_only: fewer than 10 robot or camera poses");

  // Time references and the robot spline (held fixed).
  CalibState s;
  s.robot_ref_ns = d.robot.front().stamp_ns;
  s.pc_ref_ns = d.target_poses.front().stamp_ns;
  std::vector<double> robot_dt;
  for (size_t k = 1; k < d.robot.size(); ++k) robot_dt.push_back((d.robot[k].stamp_ns - d.robot[k - 1].stamp_ns) * 1e-9);
  std::vector<double> cam_dt;
  for (size_t k = 1; k < d.target_poses.size(); ++k)
    cam_dt.push_back((d.target_poses[k].stamp_ns - d.target_poses[k - 1].stamp_ns) * 1e-9);
  JointConfig jc;
  jc.knot_spacing = c.knot_spacing > 0 ? c.knot_spacing : 2.0 * Median(robot_dt);
  jc.threads = c.threads;
  jc.clock_window = c.clock_window;
  jc.clock_center = c.clock_center;
  jc.clock_rate = c.clock_rate;
  InitReport init_report;
  FitSplineToRobot(d, jc, d.noise, &s, &init_report);
  const PoseSpline& sp = s.spline;

  // Clock offset: cross-correlation of the angular speeds (the camera's in the place of the gyro).
  Blocks b;
  ClockInit clock_init;
  if (c.nominal_offset) {
    s.SetAbsoluteOffset(*c.nominal_offset);
  } else {
    Dataset dd;
    dd.robot = d.robot;
    dd.imu = CameraRates(d.target_poses, c.speed_baseline);
    clock_init = InitClockOffset(dd, jc, s);
    s.clock[0] = clock_init.offset;
  }
  b.offset = s.clock[0];
  b.drift = 0.0;
  if (!c.quiet)
    std::fprintf(stderr, "init: clock.offset %.6f s%s (correlation peak %.3f, next best %.3f)\n", s.AbsoluteOffset(),
                 c.nominal_offset ? " (nominal)" : "", clock_init.peak, clock_init.second);

  // Camera poses inside the robot recording (with a margin of 0.5 s for the offset's refinement).
  const double margin = 0.5 + 2 * sp.dt;
  auto t_pc = [&](const TargetPoseObs& o) { return s.PcTime(o.stamp_ns); };
  std::vector<int> used;
  for (int i = 0; i < static_cast<int>(d.target_poses.size()); ++i) {
    const double tr = t_pc(d.target_poses[i]) + b.offset;
    if (tr > sp.t0 + margin && tr < sp.t_end() - margin) used.push_back(i);
  }
  if (used.size() < 10)
    throw SolveError("pose_only: fewer than 10 camera poses overlap the robot recording at clock.offset " +
                     std::to_string(s.AbsoluteOffset()) + " s");

  // Hand-eye / robot-world: Shah on time-aligned pairs with distinct tool rotations.
  int hand_eye_pairs = 0;
  if (c.nominal_tool_cam) {
    SetPoseArrays(*c.nominal_tool_cam, b.q_tc, b.p_tc);
    SetPoseArrays(*c.nominal_base_target, b.q_bt, b.p_bt);
  } else {
    std::vector<Pose> tool, cam;
    const double min_rot = c.min_rotation_deg * M_PI / 180.0;
    const int stride = std::max<int>(1, static_cast<int>(used.size()) / (20 * c.hand_eye_pairs));
    for (size_t k = 0; k < used.size() && static_cast<int>(tool.size()) < c.hand_eye_pairs; k += stride) {
      const TargetPoseObs& o = d.target_poses[used[k]];
      const Pose Tbt = sp.PoseAt(t_pc(o) + b.offset);
      if (!DistinctToolRotation(tool, Tbt.q, min_rot)) continue;
      tool.push_back(Tbt);
      cam.push_back(o.T_cam_target);
    }
    if (tool.size() < 3)
      throw SolveError("pose_only: fewer than 3 pose pairs with distinct rotations (> " +
                       std::to_string(c.min_rotation_deg) + " deg) for the hand-eye initialisation");
    Pose T_base_target, T_tool_cam;
    RobotWorldHandEye(tool, cam, &T_base_target, &T_tool_cam);
    SetPoseArrays(T_tool_cam, b.q_tc, b.p_tc);
    SetPoseArrays(T_base_target, b.q_bt, b.p_bt);
    hand_eye_pairs = static_cast<int>(tool.size());
  }
  if (!c.quiet)
    std::fprintf(stderr, "init: hand-eye (Shah) on %d pairs: T_tool_cam t = (%.4f %.4f %.4f) m\n", hand_eye_pairs,
                 b.p_tc[0], b.p_tc[1], b.p_tc[2]);
  const double t_init = WallSeconds() - t_start;

  // Solve, re-estimating the noise from the residuals until it settles.
  Eigen::Matrix<double, 6, 1> sigma;
  sigma << Eigen::Vector3d::Constant(c.rotation_rad), Eigen::Vector3d::Constant(c.position_m);
  const int n_params = 12 + 1 + (c.estimate_drift ? 1 : 0);
  const long N = static_cast<long>(used.size());
  if (6 * N <= n_params) throw SolveError("pose_only: not more residuals than parameters");
  LeftQuaternionManifold qm;
  ceres::Solver::Summary sum;
  int iterations = 0, passes = 0;
  Eigen::Matrix<double, 6, 1> sigma_hat = sigma;
  std::unique_ptr<ceres::Problem> problem;
  const int max_passes = c.estimate_noise ? 6 : 1;
  Eigen::Matrix<double, 6, 1> sigma_built = sigma;  // the weights of the last problem (= the stated noise)
  // Builds the whitened problem of the camera poses `subset` (indices into d.target_poses) at weights `sg` on
  // the blocks `bb` and solves it from their current values.
  auto build_and_solve = [&](const std::vector<int>& subset, const Eigen::Matrix<double, 6, 1>& sg, Blocks* bb,
                             std::unique_ptr<ceres::Problem>* pr, ceres::Solver::Summary* smry) {
    ceres::Problem::Options po;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    *pr = std::make_unique<ceres::Problem>(po);
    ceres::Problem& P = **pr;
    P.AddParameterBlock(bb->q_tc, 4, &qm);
    P.AddParameterBlock(bb->q_bt, 4, &qm);
    P.AddParameterBlock(bb->p_tc, 3);
    P.AddParameterBlock(bb->p_bt, 3);
    P.AddParameterBlock(&bb->offset, 1);
    P.AddParameterBlock(&bb->drift, 1);
    if (!c.estimate_drift) P.SetParameterBlockConstant(&bb->drift);
    for (int i : subset) {
      const TargetPoseObs& o = d.target_poses[i];
      P.AddResidualBlock(PoseOnlyResidual::Create(&sp, o.T_cam_target, t_pc(o), sg, c.loss), nullptr, bb->q_tc,
                         bb->p_tc, bb->q_bt, bb->p_bt, &bb->offset, &bb->drift);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    ApplySolverKeys(c, &so);
    ceres::Solve(so, &P, smry);
    ThrowIfInterrupted("the pose-only solve");
  };
  for (int pass = 0; pass < max_passes; ++pass) {
    sigma_built = sigma;
    build_and_solve(used, sigma, &b, &problem, &sum);
    iterations += static_cast<int>(sum.iterations.size()) - 1;
    ++passes;
    if (!sum.IsSolutionUsable()) throw SolveError("pose_only: the solver failed: " + sum.message);
    // A-posteriori noise.
    Eigen::Matrix<double, 6, 1> ss = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i : used) ss += RawResidual(sp, d.target_poses[i], t_pc(d.target_poses[i]), b).cwiseAbs2();
    if (c.per_axis_noise) {
      sigma_hat = (ss / (N - n_params / 6.0)).cwiseSqrt();
    } else {
      const double sr = std::sqrt(ss.head<3>().sum() / (3.0 * N - n_params / 2.0));
      const double sp_ = std::sqrt(ss.tail<3>().sum() / (3.0 * N - n_params / 2.0));
      sigma_hat << Eigen::Vector3d::Constant(sr), Eigen::Vector3d::Constant(sp_);
    }
    if (!c.quiet)
      std::fprintf(stderr, "solve: pose_only pass %d: %d iterations, clock.offset %.6f s, sigma rot %.3g %.3g %.3g "
                   "mrad, pos %.3g %.3g %.3g mm (%s)\n", pass + 1, static_cast<int>(sum.iterations.size()) - 1,
                   b.offset + s.RefDifference(), sigma_hat[0] * 1e3, sigma_hat[1] * 1e3, sigma_hat[2] * 1e3,
                   sigma_hat[3] * 1e3, sigma_hat[4] * 1e3, sigma_hat[5] * 1e3,
                   ceres::TerminationTypeToString(sum.termination_type));
    if (!c.estimate_noise) break;
    const double change = ((sigma_hat - sigma).cwiseQuotient(sigma)).cwiseAbs().maxCoeff();
    sigma = sigma_hat;
    if (change < 1e-3) break;
  }
  // The stated noise is the last problem's weights (the estimate of the last pass differs by < 0.1 % when the
  // iteration converged; both are written).
  sigma = sigma_built;

  // Covariance: ceres::Covariance (DENSE_SVD) in the tangent spaces; residual blocks are weighted by `sigma`.
  const double t_cov0 = WallSeconds();
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.min_reciprocal_condition_number = 1e-14;
  ceres::Covariance cov(co);
  std::vector<const double*> blocks = {b.p_tc, b.q_tc, b.p_bt, b.q_bt, &b.offset};
  if (c.estimate_drift) blocks.push_back(&b.drift);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < blocks.size(); ++i)
    for (size_t j = i; j < blocks.size(); ++j) pairs.emplace_back(blocks[i], blocks[j]);
  if (!cov.Compute(pairs, problem.get()))
    throw SolveError("pose_only: the covariance could not be computed (the data cannot determine every parameter; "
                     "is there rotation about two axes and motion in the recording?)");
  const int np = n_params;
  Eigen::MatrixXd C(np, np);
  C.setZero();
  std::vector<int> start = {0, 3, 6, 9, 12, 13};
  std::vector<int> size = {3, 3, 3, 3, 1, 1};
  for (size_t i = 0; i < blocks.size(); ++i)
    for (size_t j = i; j < blocks.size(); ++j) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(size[i], size[j]);
      cov.GetCovarianceBlockInTangentSpace(blocks[i], blocks[j], m.data());
      C.block(start[i], start[j], size[i], size[j]) = m;
      C.block(start[j], start[i], size[j], size[i]) = m.transpose();
    }
  // Newey-West (HAC) sandwich from the whitened Jacobian and residuals, pose by pose in time order.
  Eigen::MatrixXd C_hac;
  int hac_lag = 0;
  {
    ceres::Problem::EvaluateOptions eo;
    std::vector<double*> pb = {b.p_tc, b.q_tc, b.p_bt, b.q_bt, &b.offset};
    if (c.estimate_drift) pb.push_back(&b.drift);
    eo.parameter_blocks = pb;
    std::vector<double> res;
    ceres::CRSMatrix J;
    problem->Evaluate(eo, nullptr, &res, nullptr, &J);
    Eigen::MatrixXd Jd = Eigen::MatrixXd::Zero(J.num_rows, J.num_cols);
    for (int r = 0; r < J.num_rows; ++r)
      for (int k = J.rows[r]; k < J.rows[r + 1]; ++k) Jd(r, J.cols[k]) = J.values[k];
    const Eigen::Map<const Eigen::VectorXd> rv(res.data(), res.size());
    Eigen::MatrixXd G(N, np);  // scores g_i^T
    for (long i = 0; i < N; ++i) G.row(i) = (Jd.middleRows(6 * i, 6).transpose() * rv.segment(6 * i, 6)).transpose();
    hac_lag = static_cast<int>(std::round(c.hac_lag_s / std::max(1e-9, Median(cam_dt))));
    hac_lag = std::min<int>(hac_lag, static_cast<int>(N) - 1);
    Eigen::MatrixXd Omega = G.transpose() * G;
    for (int l = 1; l <= hac_lag; ++l) {
      const double w = 1.0 - static_cast<double>(l) / (hac_lag + 1);
      const Eigen::MatrixXd X = G.bottomRows(N - l).transpose() * G.topRows(N - l);
      Omega += w * (X + X.transpose());
    }
    // H^-1 = C (the white covariance, whitened problem), so Cov_hac = C Omega C.
    C_hac = C * Omega * C;
  }
  // Block jackknife (covariance.method: block_jackknife): the used poses cut by PC time into blocks of
  // covariance.block_jackknife_s; theta_k = the solution without block k (same weights, started at the solution),
  // as tangent-space differences to the full solution (rotation: phi_k = Log(R_k R_hat^T));
  //   Cov = (n - 1) / n * sum_k (theta_k - mean)(theta_k - mean)^T.
  // Unlike the two above it needs no model of the errors' correlation: a slowly varying, trajectory-dependent
  // error (a tracker or robot error that depends on the pose) enters as the spread of the delete-a-block
  // solutions, provided the blocks are longer than the errors' correlation time.
  Eigen::MatrixXd C_jack;
  int jack_blocks = 0;
  if (c.jackknife_covariance) {
    std::vector<std::vector<int>> groups;
    const double t_first = t_pc(d.target_poses[used.front()]);
    for (int i : used) {
      const size_t g = static_cast<size_t>(std::floor((t_pc(d.target_poses[i]) - t_first) / c.jackknife_block_s));
      if (groups.size() <= g) groups.resize(g + 1);
      groups[g].push_back(i);
    }
    groups.erase(std::remove_if(groups.begin(), groups.end(), [](const std::vector<int>& g) { return g.empty(); }),
                 groups.end());
    jack_blocks = static_cast<int>(groups.size());
    if (jack_blocks < 3)
      throw SolveError("pose_only: block_jackknife needs at least 3 blocks of covariance.block_jackknife_s (" +
                       std::to_string(c.jackknife_block_s) + " s) in the recording, got " +
                       std::to_string(jack_blocks));
    std::vector<Eigen::VectorXd> th;
    for (const auto& g : groups) {
      std::vector<int> subset;
      std::set_difference(used.begin(), used.end(), g.begin(), g.end(), std::back_inserter(subset));
      Blocks bk = b;
      std::unique_ptr<ceres::Problem> pk;
      ceres::Solver::Summary sk;
      build_and_solve(subset, sigma, &bk, &pk, &sk);
      if (!sk.IsSolutionUsable()) throw SolveError("pose_only: a block-jackknife solve failed: " + sk.message);
      Eigen::VectorXd t(np);
      for (int k = 0; k < 3; ++k) t[k] = bk.p_tc[k] - b.p_tc[k], t[6 + k] = bk.p_bt[k] - b.p_bt[k];
      t.segment<3>(3) = LogQ(Eigen::Quaterniond(QuatFromArray(bk.q_tc) * QuatFromArray(b.q_tc).conjugate()));
      t.segment<3>(9) = LogQ(Eigen::Quaterniond(QuatFromArray(bk.q_bt) * QuatFromArray(b.q_bt).conjugate()));
      t[12] = bk.offset - b.offset;
      if (np > 13) t[13] = bk.drift - b.drift;
      th.push_back(t);
    }
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(np);
    for (const auto& t : th) mean += t / static_cast<double>(th.size());
    C_jack = Eigen::MatrixXd::Zero(np, np);
    for (const auto& t : th) C_jack += (t - mean) * (t - mean).transpose();
    C_jack *= (jack_blocks - 1.0) / jack_blocks;
  }
  const double t_cov = WallSeconds() - t_cov0;
  const Eigen::MatrixXd& C_used = c.jackknife_covariance ? C_jack : c.hac_covariance ? C_hac : C;

  // Residual statistics at the solution.
  double ss_rot = 0, ss_pos = 0, max_rot = 0, max_pos = 0, ss_white = 0;
  long outliers = 0;
  YAML::Node poses_node;
  for (int i : used) {
    const auto r = RawResidual(sp, d.target_poses[i], t_pc(d.target_poses[i]), b);
    ss_rot += r.head<3>().squaredNorm();
    ss_pos += r.tail<3>().squaredNorm();
    max_rot = std::max(max_rot, r.head<3>().norm());
    max_pos = std::max(max_pos, r.tail<3>().norm());
    const double w2 = r.cwiseQuotient(sigma).squaredNorm();
    ss_white += w2;
    if (c.loss.IsOutlier(w2)) ++outliers;
  }

  // Result.
  Result out;
  out.method = "pose_only";
  out.dataset = d.problem_file;
  s.SetPose(PoseOf(b.q_tc, b.p_tc), s.q_tool_cam, s.p_tool_cam);
  AppendPoseEstimates(&out.estimates, "T_tool_cam", PoseOf(b.q_tc, b.p_tc));
  AppendPoseEstimates(&out.estimates, "T_base_target", PoseOf(b.q_bt, b.p_bt));
  AppendEstimate(&out.estimates, "clock.offset", b.offset + s.RefDifference(), "s");
  AppendEstimate(&out.estimates, "clock.drift", b.drift, "1");
  const std::vector<std::string> names = {
      "T_tool_cam.tx",    "T_tool_cam.ty",    "T_tool_cam.tz",    "T_tool_cam.rx",    "T_tool_cam.ry",
      "T_tool_cam.rz",    "T_base_target.tx", "T_base_target.ty", "T_base_target.tz", "T_base_target.rx",
      "T_base_target.ry", "T_base_target.rz", "clock.offset",     "clock.drift"};
  out.covariance_names.assign(names.begin(), names.begin() + np);
  out.covariance = C_used;
  for (auto& e : out.estimates) {
    const auto it = std::find(out.covariance_names.begin(), out.covariance_names.end(), e.name);
    if (it == out.covariance_names.end()) {
      e.status = "fixed";
      continue;
    }
    const int k = static_cast<int>(it - out.covariance_names.begin());
    e.status = "estimated";
    e.sigma = std::sqrt(std::max(0.0, C_used(k, k)));
  }
  SensorResiduals rr, rp;
  rr.count = rp.count = N;
  rr.rms = std::sqrt(ss_rot / (3.0 * N));
  rp.rms = std::sqrt(ss_pos / (3.0 * N));
  rr.max = max_rot;
  rp.max = max_pos;
  rr.unit = "rad";
  rp.unit = "m";
  rr.outliers = rp.outliers = outliers;
  double wr = 0, wp = 0;
  for (int i : used) {
    const auto r = RawResidual(sp, d.target_poses[i], t_pc(d.target_poses[i]), b).cwiseQuotient(sigma);
    wr += r.head<3>().squaredNorm();
    wp += r.tail<3>().squaredNorm();
  }
  rr.normalized_rms = std::sqrt(wr / (3.0 * N));
  rp.normalized_rms = std::sqrt(wp / (3.0 * N));
  out.residuals["target_pose_rotation"] = rr;
  out.residuals["target_pose_position"] = rp;
  out.variance_factor = ss_white / (6.0 * N - n_params);

  YAML::Node noise;
  noise["model"] = c.per_axis_noise ? "per_axis (camera frame)" : "isotropic";
  noise["source"] = c.estimate_noise ? "estimated from the residuals: sigma_k^2 = sum r_k^2 / (N - n/6), iterated"
                                     : "configured (noise.rotation_rad, noise.position_m)";
  for (int k = 0; k < 3; ++k) {
    const char* ax = k == 0 ? "x" : k == 1 ? "y" : "z";
    noise[std::string("rotation_rad_") + ax] = sigma[k];
    noise[std::string("position_m_") + ax] = sigma[3 + k];
  }
  for (int k = 0; k < 6; ++k) noise["estimated_at_solution"].push_back(sigma_hat[k]);
  noise["camera_poses"] = N;
  noise["parameters"] = n_params;
  noise["degrees_of_freedom"] = 6 * N - n_params;
  noise["covariance_method"] = c.jackknife_covariance ? "block_jackknife" : c.hac_covariance ? "hac" : "white";
  noise["hac_lag_poses"] = hac_lag;
  if (c.jackknife_covariance) noise["block_jackknife_blocks"] = jack_blocks;
  out.extra["noise"] = noise;
  YAML::Node other;
  // The other of white / hac (hac when the chosen method is block_jackknife).
  const bool other_white = c.hac_covariance && !c.jackknife_covariance;
  other["method"] = other_white ? "white: (J^T J)^-1 of the whitened residuals"
                                : "hac: Newey-West sandwich (Bartlett kernel) over covariance.hac_lag_s";
  for (int k = 0; k < np; ++k) {
    const Eigen::MatrixXd& Co = other_white ? C : C_hac;
    other["sigma"][out.covariance_names[k]] = std::sqrt(std::max(0.0, Co(k, k)));
  }
  out.extra["covariance_other"] = other;

  YAML::Node solver;
  solver["problem"] = "pose_only";
  solver["camera_poses_used"] = N;
  solver["camera_poses_outside_robot_recording"] = static_cast<long>(d.target_poses.size()) - N;
  solver["robot_poses"] = static_cast<long>(d.robot.size());
  solver["trajectory"] = "cumulative cubic B-spline fitted to the robot poses, held fixed";
  solver["knot_spacing_s"] = sp.dt;
  solver["spline_fit_rms_m"] = init_report.spline_fit_rms_m;
  solver["spline_fit_rms_rad"] = init_report.spline_fit_rms_rad;
  solver["init_clock"] = c.nominal_offset ? "nominal (configuration)" : "cross-correlation of angular speeds";
  solver["init_clock_offset_s"] = c.nominal_offset ? *c.nominal_offset : clock_init.offset + s.RefDifference();
  solver["init_clock_peak"] = clock_init.peak;
  solver["init_clock_second_peak"] = clock_init.second;
  solver["init_hand_eye"] = c.nominal_tool_cam ? "nominal (configuration)" : "Shah (cv::calibrateRobotWorldHandEye)";
  solver["init_hand_eye_pairs"] = hand_eye_pairs;
  solver["iterations"] = iterations;
  solver["passes"] = passes;
  solver["termination"] = ceres::TerminationTypeToString(sum.termination_type);
  solver["final_cost"] = sum.final_cost;
  solver["loss"] = LossName(c.loss.type);
  solver["loss_scale_sigmas"] = c.loss.scale;
  solver["clock_drift"] = c.estimate_drift ? "estimated" : "fixed at 0";
  YAML::Node times;
  times["initialisation_s"] = t_init;
  times["covariance_s"] = t_cov;
  times["total_s"] = WallSeconds() - t_start;
  solver["times"] = times;
  out.solver = solver;
  return out;
}

}  // namespace rigcal
