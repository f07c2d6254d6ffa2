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
#include "rigcal/problem/common.h"
#include "rigcal/problem/convergence.h"
#include "rigcal/problem/information.h"
#include "rigcal/problem/observability.h"
#include "rigcal/problem/problem.h"
#include "rigcal/problem/result_builder.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/init.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {

namespace {

constexpr const char* kPoseOnlyFormat = "rigcal-pose-only-1";

double PositiveKey(const YamlMap& m, const std::string& key, double def) {
  const double v = m.GetDouble(key, def);
  if (!(v > 0)) m.Fail(key, "must be > 0");
  return v;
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

// The unknowns. eye_to_hand (dataset rig: eye_to_hand): q_tc / p_tc hold T_base_cam and q_bt / p_bt T_tool_target
// (pose_pair_residual.h).
struct Blocks {
  double q_tc[4], p_tc[3], q_bt[4], p_bt[3];
  double offset = 0.0, drift = 0.0;
  HandEyeRig rig;
};

// Unwhitened 6-vector residual of one camera pose at the blocks' values.
Eigen::Matrix<double, 6, 1> RawResidual(const PoseSpline& sp, const TargetPoseObs& o, double t_pc, const Blocks& b) {
  const PoseOnlyResidual f(&sp, o.T_cam_target, t_pc, Eigen::Matrix<double, 6, 1>::Ones(), RobustLoss{},
                           b.rig.eye_to_hand);
  Eigen::Matrix<double, 6, 1> r;
  f(b.q_tc, b.p_tc, b.q_bt, b.p_bt, &b.offset, &b.drift, r.data());
  return r;
}

// The recording after the initialisation: the fixed robot spline, the time references, the camera poses used
// (inside the robot recording) and the start values.
struct PoseOnlyInit {
  CalibState s;  // time references and the robot spline (held fixed)
  InitReport report;
  ClockInit clock;
  std::vector<int> used;  // indices into d.target_poses
  std::vector<double> cam_dt;
  int hand_eye_pairs = 0;
  double PcTime(const TargetPoseObs& o) const { return s.PcTime(o.stamp_ns); }
};

// Hand-eye / robot-world: Shah on time-aligned pairs with distinct tool rotations.
void InitHandEyePairs(const Dataset& d, const PoseOnlyConfig& c, PoseOnlyInit* in, Blocks* b) {
  if (c.nominal_tool_cam) {
    SetPose(*c.nominal_tool_cam, b->q_tc, b->p_tc);
    SetPose(*c.nominal_base_target, b->q_bt, b->p_bt);
    return;
  }
  std::vector<Pose> tool, cam;
  const double min_rot = c.min_rotation_deg * M_PI / 180.0;
  const auto& used = in->used;
  const int stride = std::max<int>(1, static_cast<int>(used.size()) / (20 * c.hand_eye_pairs));
  for (size_t k = 0; k < used.size() && static_cast<int>(tool.size()) < c.hand_eye_pairs; k += stride) {
    const TargetPoseObs& o = d.target_poses[used[k]];
    const Pose Tbt = in->s.spline.PoseAt(in->PcTime(o) + b->offset);
    if (!DistinctToolRotation(tool, Tbt.q, min_rot)) continue;
    tool.push_back(b->rig.Station(Tbt));  // the chain's station (pose_pair_residual.h)
    cam.push_back(o.T_cam_target);
  }
  if (tool.size() < 3)
    throw SolveError("pose_only: fewer than 3 pose pairs with distinct rotations (> " +
                     std::to_string(c.min_rotation_deg) + " deg) for the hand-eye initialisation");
  Pose T_base_target, T_tool_cam;
  RobotWorldHandEye(tool, cam, &T_base_target, &T_tool_cam);
  SetPose(T_tool_cam, b->q_tc, b->p_tc);
  SetPose(T_base_target, b->q_bt, b->p_bt);
  in->hand_eye_pairs = static_cast<int>(tool.size());
}

// The spline fitted to the robot poses, the clock offset by cross-correlating the angular speeds (the camera's in
// the place of the gyro), the camera poses inside the recording, the hand-eye start.
PoseOnlyInit InitPoseOnly(const Dataset& d, const PoseOnlyConfig& c, Blocks* b) {
  PoseOnlyInit in;
  CalibState& s = in.s;
  s.robot_ref_ns = d.robot.front().stamp_ns;
  s.pc_ref_ns = d.target_poses.front().stamp_ns;
  std::vector<double> robot_dt;
  for (size_t k = 1; k < d.robot.size(); ++k) robot_dt.push_back((d.robot[k].stamp_ns - d.robot[k - 1].stamp_ns) * 1e-9);
  for (size_t k = 1; k < d.target_poses.size(); ++k)
    in.cam_dt.push_back((d.target_poses[k].stamp_ns - d.target_poses[k - 1].stamp_ns) * 1e-9);
  JointConfig jc;
  jc.knot_spacing = c.knot_spacing > 0 ? c.knot_spacing : 2.0 * Median(robot_dt);
  jc.threads = c.threads;
  jc.clock_window = c.clock_window;
  jc.clock_center = c.clock_center;
  jc.clock_rate = c.clock_rate;
  FitSplineToRobot(d, jc, d.noise, &s, &in.report);
  if (c.nominal_offset) {
    s.SetAbsoluteOffset(*c.nominal_offset);
  } else {
    Dataset dd;
    dd.robot = d.robot;
    dd.imu = CameraRates(d.target_poses, c.speed_baseline);
    in.clock = InitClockOffset(dd, jc, s);
    s.clock[0] = in.clock.offset;
  }
  b->offset = s.clock[0];
  b->drift = 0.0;
  if (!c.quiet)
    std::fprintf(stderr, "init: clock.offset %.6f s%s (correlation peak %.3f, next best %.3f)\n", s.AbsoluteOffset(),
                 c.nominal_offset ? " (nominal)" : "", in.clock.peak, in.clock.second);
  // Camera poses inside the robot recording (with a margin of 0.5 s for the offset's refinement).
  const double margin = 0.5 + 2 * s.spline.dt;
  for (int i = 0; i < static_cast<int>(d.target_poses.size()); ++i) {
    const double tr = in.PcTime(d.target_poses[i]) + b->offset;
    if (tr > s.spline.t0 + margin && tr < s.spline.t_end() - margin) in.used.push_back(i);
  }
  if (in.used.size() < 10)
    throw SolveError("pose_only: fewer than 10 camera poses overlap the robot recording at clock.offset " +
                     std::to_string(s.AbsoluteOffset()) + " s");
  InitHandEyePairs(d, c, &in, b);
  if (!c.quiet)
    std::fprintf(stderr, "init: hand-eye (Shah) on %d pairs: %s t = (%.4f %.4f %.4f) m\n", in.hand_eye_pairs,
                 b->rig.x_name.c_str(), b->p_tc[0], b->p_tc[1], b->p_tc[2]);
  return in;
}

using Vec6 = Eigen::Matrix<double, 6, 1>;

// The whitened problem of the camera poses `subset` (indices into d.target_poses) at weights `sg` on the layer:
// calibration blocks in the order of the covariance (T_tool_cam t, r, T_base_target t, r, clock.offset,
// clock.drift); no nuisance blocks (pose-only's trajectory is the fixed robot spline — a plug-in of this problem:
// the layer's banded elimination has no knots to eliminate here).
std::unique_ptr<Problem> BuildPoseOnlyProblem(const Dataset& d, const PoseOnlyConfig& c, const PoseOnlyInit& in,
                                              const std::vector<int>& subset, const Vec6& sg, Blocks* bb) {
  auto pb = std::make_unique<Problem>();
  for (const std::string& p : {bb->rig.x_name, bb->rig.z_name}) {
    const bool tc = p == bb->rig.x_name;
    pb->AddCalibration(p + ".translation", tc ? bb->p_tc : bb->p_bt, 3, ManifoldKind::kVector,
                       {p + ".tx", p + ".ty", p + ".tz"});
    pb->AddCalibration(p + ".rotation", tc ? bb->q_tc : bb->q_bt, 4, ManifoldKind::kQuaternion,
                       {p + ".rx", p + ".ry", p + ".rz"});
  }
  pb->AddCalibration("clock.offset", &bb->offset, 1, ManifoldKind::kVector, {"clock.offset"});
  ParamBlock& drift = pb->AddCalibration("clock.drift", &bb->drift, 1, ManifoldKind::kVector, {"clock.drift"});
  if (!c.estimate_drift) pb->table().Fix(&drift, 0);
  for (int i : subset) {
    const TargetPoseObs& o = d.target_poses[i];
    pb->AddResidual(PoseOnlyResidual::Create(&in.s.spline, o.T_cam_target, in.PcTime(o), sg, c.loss, bb->rig.eye_to_hand),
                    {bb->q_tc, bb->p_tc, bb->q_bt, bb->p_bt, &bb->offset, &bb->drift}, Family::kTargetPose, i);
  }
  pb->Finalize();
  return pb;
}

ceres::Solver::Summary SolvePoseProblem(Problem* pb, const PoseOnlyConfig& c) {
  return SolveWithSolverKeys(c, ceres::DENSE_QR, &pb->ceres());
}

struct PoseOnlySolve {
  std::unique_ptr<Problem> pb;
  ceres::Solver::Summary sum;
  int iterations = 0, passes = 0;
  int n_params = 0;
  Vec6 sigma, sigma_hat;  // the last problem's weights (the noise stated) and the estimate at the solution
};

// Solve, re-estimating the noise from the residuals until it settles (at most 6 passes):
//   sigma_k^2 = sum_i r_ik^2 / (N - n / 6)  (per_axis; isotropic pools the three axes: / (3 N - n / 2)).
PoseOnlySolve SolveWithPoseNoise(const Dataset& d, const PoseOnlyConfig& c, const PoseOnlyInit& in, Blocks* b) {
  PoseOnlySolve o;
  Vec6 sigma;
  sigma << Eigen::Vector3d::Constant(c.rotation_rad), Eigen::Vector3d::Constant(c.position_m);
  o.n_params = 12 + 1 + (c.estimate_drift ? 1 : 0);
  const long N = static_cast<long>(in.used.size());
  if (6 * N <= o.n_params) throw SolveError("pose_only: not more residuals than parameters");
  const int max_passes = c.estimate_noise ? 6 : 1;
  o.sigma_hat = sigma;
  for (int pass = 0; pass < max_passes; ++pass) {
    o.sigma = sigma;
    o.pb = BuildPoseOnlyProblem(d, c, in, in.used, sigma, b);
    o.sum = SolvePoseProblem(o.pb.get(), c);
    o.iterations += static_cast<int>(o.sum.iterations.size()) - 1;
    ++o.passes;
    Vec6 ss = Vec6::Zero();
    for (int i : in.used) ss += RawResidual(in.s.spline, d.target_poses[i], in.PcTime(d.target_poses[i]), *b).cwiseAbs2();
    if (c.per_axis_noise) {
      o.sigma_hat = (ss / (N - o.n_params / 6.0)).cwiseSqrt();
    } else {
      const double sr = std::sqrt(ss.head<3>().sum() / (3.0 * N - o.n_params / 2.0));
      const double sp = std::sqrt(ss.tail<3>().sum() / (3.0 * N - o.n_params / 2.0));
      o.sigma_hat << Eigen::Vector3d::Constant(sr), Eigen::Vector3d::Constant(sp);
    }
    const Vec6& sh = o.sigma_hat;
    if (!c.quiet)
      std::fprintf(stderr, "solve: pose_only pass %d: %d iterations, clock.offset %.6f s, sigma rot %.3g %.3g %.3g "
                   "mrad, pos %.3g %.3g %.3g mm (%s)\n", pass + 1, static_cast<int>(o.sum.iterations.size()) - 1,
                   b->offset + in.s.RefDifference(), sh[0] * 1e3, sh[1] * 1e3, sh[2] * 1e3, sh[3] * 1e3, sh[4] * 1e3,
                   sh[5] * 1e3, ceres::TerminationTypeToString(o.sum.termination_type));
    if (!c.estimate_noise) break;
    const double change = ((o.sigma_hat - sigma).cwiseQuotient(sigma)).cwiseAbs().maxCoeff();
    sigma = o.sigma_hat;
    if (change < 1e-3) break;
  }
  return o;
}

// The covariances of pose-only (a plug-in: the layer gives the white one; HAC and the block jackknife are this
// problem's, because a target tracker's errors are correlated in time and depend on the pose along the path).
struct PoseCovariances {
  Eigen::MatrixXd white, hac, jack;
  Marginal marginal;
  double chi2 = 0;  // whitened, at the solution (the variance factor's)
  int hac_lag = 0, jack_blocks = 0;
};

// White: (J^T J)^-1 of the whitened residuals (the layer's information and marginal). Newey-West (HAC) sandwich
// from the scores g_i = J_i^T r_i, pose by pose in time order:
//   Cov = H^-1 Omega H^-1,  Omega = sum_i g_i g_i^T + sum_{l=1..L} (1 - l/(L+1)) sum_i (g_i g_{i-l}^T + g_{i-l} g_i^T),
// L = covariance.hac_lag_s / (median camera period).
void WhiteAndHac(const PoseOnlyConfig& c, const PoseOnlyInit& in, const Problem& pb, PoseCovariances* out) {
  std::vector<Eigen::VectorXd> scores;
  InformationOptions io;
  io.elimination = Elimination::kNone;
  io.threads = 1;
  io.throw_on_failed_evaluation = true;
  const int nc = pb.num_calibration();
  io.visit = [&scores, nc](const RecordJacobian& r) { scores.push_back(r.DenseJc(nc).transpose() * r.res); };
  const Information info = ComputeInformation(pb, io);
  out->chi2 = info.chi2;
  out->marginal = Marginalise(info.S, pb.table().CalibrationNames(), 1e-14);
  for (bool ok : out->marginal.observable)
    if (!ok)
      throw SolveError("pose_only: the covariance could not be computed (the data cannot determine every parameter; "
                       "is there rotation about two axes and motion in the recording?)");
  out->white = out->marginal.cov;
  const long N = static_cast<long>(scores.size());
  const int np = static_cast<int>(out->white.rows());
  Eigen::MatrixXd G(N, np);
  for (long i = 0; i < N; ++i) G.row(i) = scores[i].transpose();
  out->hac_lag = static_cast<int>(std::round(c.hac_lag_s / std::max(1e-9, Median(in.cam_dt))));
  out->hac_lag = std::min<int>(out->hac_lag, static_cast<int>(N) - 1);
  const Eigen::MatrixXd Omega = NeweyWestMeat(G.transpose(), out->hac_lag);
  out->hac = out->white * Omega * out->white;  // H^-1 = the white covariance of the whitened problem
}

// Block jackknife (covariance.method: block_jackknife): the used poses cut by PC time into blocks of
// covariance.block_jackknife_s; theta_k = the solution without block k (same weights, started at the solution),
// as tangent-space differences to the full solution (rotation: phi_k = Log(R_k R_hat^T));
//   Cov = (n - 1) / n * sum_k (theta_k - mean)(theta_k - mean)^T.
// Unlike the two above it needs no model of the errors' correlation: a slowly varying, trajectory-dependent
// error (a tracker or robot error that depends on the pose) enters as the spread of the delete-a-block
// solutions, provided the blocks are longer than the errors' correlation time.
void BlockJackknife(const Dataset& d, const PoseOnlyConfig& c, const PoseOnlyInit& in, const Vec6& sigma,
                    const Blocks& b, int np, PoseCovariances* out) {
  std::vector<std::vector<int>> groups;
  const double t_first = in.PcTime(d.target_poses[in.used.front()]);
  for (int i : in.used) {
    const size_t g = static_cast<size_t>(std::floor((in.PcTime(d.target_poses[i]) - t_first) / c.jackknife_block_s));
    if (groups.size() <= g) groups.resize(g + 1);
    groups[g].push_back(i);
  }
  groups.erase(std::remove_if(groups.begin(), groups.end(), [](const std::vector<int>& g) { return g.empty(); }),
               groups.end());
  out->jack_blocks = static_cast<int>(groups.size());
  if (out->jack_blocks < 3)
    throw SolveError("pose_only: block_jackknife needs at least 3 blocks of covariance.block_jackknife_s (" +
                     std::to_string(c.jackknife_block_s) + " s) in the recording, got " +
                     std::to_string(out->jack_blocks));
  std::vector<Eigen::VectorXd> th;
  for (const auto& g : groups) {
    std::vector<int> subset;
    std::set_difference(in.used.begin(), in.used.end(), g.begin(), g.end(), std::back_inserter(subset));
    Blocks bk = b;
    const std::unique_ptr<Problem> pk = BuildPoseOnlyProblem(d, c, in, subset, sigma, &bk);
    SolvePoseProblem(pk.get(), c);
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
  out->jack = Eigen::MatrixXd::Zero(np, np);
  for (const auto& t : th) out->jack += (t - mean) * (t - mean).transpose();
  out->jack *= (out->jack_blocks - 1.0) / out->jack_blocks;
}

// ResidualStats takes one sigma per vector; per_axis noise has three: the vector is added with the sigma that gives
// its whitened squared norm (e2 / sigma^2 = |r ./ sigma_k|^2).
double EquivalentSigma(const Eigen::Vector3d& r, const Eigen::Vector3d& sigma) {
  const double w2 = r.cwiseQuotient(sigma).squaredNorm();
  return w2 > 0 ? std::sqrt(r.squaredNorm() / w2) : sigma.mean();
}

const char* CovarianceName(PoseCovariance m) {
  return m == PoseCovariance::kBlockJackknife ? "block_jackknife" : m == PoseCovariance::kHac ? "hac" : "white";
}

YAML::Node PoseNoiseNode(const PoseOnlyConfig& c, const PoseOnlySolve& o, const PoseCovariances& cv, long N) {
  YAML::Node noise;
  noise["model"] = c.per_axis_noise ? "per_axis (camera frame)" : "isotropic";
  noise["source"] = c.estimate_noise ? "estimated from the residuals: sigma_k^2 = sum r_k^2 / (N - n/6), iterated"
                                     : "configured (noise.rotation_rad, noise.position_m)";
  for (int k = 0; k < 3; ++k) {
    const char* ax = k == 0 ? "x" : k == 1 ? "y" : "z";
    noise[std::string("rotation_rad_") + ax] = o.sigma[k];
    noise[std::string("position_m_") + ax] = o.sigma[3 + k];
  }
  for (int k = 0; k < 6; ++k) noise["estimated_at_solution"].push_back(o.sigma_hat[k]);
  noise["camera_poses"] = N;
  noise["parameters"] = o.n_params;
  noise["degrees_of_freedom"] = 6 * N - o.n_params;
  noise["covariance_method"] = CovarianceName(c.covariance);
  noise["hac_lag_poses"] = cv.hac_lag;
  if (c.covariance == PoseCovariance::kBlockJackknife) noise["block_jackknife_blocks"] = cv.jack_blocks;
  return noise;
}

YAML::Node PoseSolverNode(const Dataset& d, const PoseOnlyConfig& c, const PoseOnlyInit& in, const PoseOnlySolve& o) {
  YAML::Node solver;
  const long N = static_cast<long>(in.used.size());
  solver["problem"] = "pose_only";
  solver["camera_poses_used"] = N;
  solver["camera_poses_outside_robot_recording"] = static_cast<long>(d.target_poses.size()) - N;
  solver["robot_poses"] = static_cast<long>(d.robot.size());
  solver["trajectory"] = "cumulative cubic B-spline fitted to the robot poses, held fixed";
  solver["knot_spacing_s"] = in.s.spline.dt;
  solver["spline_fit_rms_m"] = in.report.spline_fit_rms_m;
  solver["spline_fit_rms_rad"] = in.report.spline_fit_rms_rad;
  solver["init_clock"] = c.nominal_offset ? "nominal (configuration)" : "cross-correlation of angular speeds";
  solver["init_clock_offset_s"] = c.nominal_offset ? *c.nominal_offset : in.clock.offset + in.s.RefDifference();
  solver["init_clock_peak"] = in.clock.peak;
  solver["init_clock_second_peak"] = in.clock.second;
  solver["init_hand_eye"] = c.nominal_tool_cam ? "nominal (configuration)" : "Shah (cv::calibrateRobotWorldHandEye)";
  solver["init_hand_eye_pairs"] = in.hand_eye_pairs;
  solver["iterations"] = o.iterations;
  solver["passes"] = o.passes;
  solver["termination"] = ceres::TerminationTypeToString(o.sum.termination_type);
  solver["final_cost"] = o.sum.final_cost;
  solver["loss"] = LossName(c.loss.type);
  solver["loss_scale_sigmas"] = c.loss.scale;
  solver["clock_drift"] = c.estimate_drift ? "estimated" : "fixed at 0";
  return solver;
}

// The result: estimates with the layer's statuses (the chosen covariance), residuals under the layer's keys,
// noise, the other covariance's sigmas, solver.
Result PoseOnlyResult(const Dataset& d, const PoseOnlyConfig& c, const PoseOnlyInit& in, const PoseOnlySolve& o,
                      const Blocks& b, PoseCovariances cv) {
  Result out;
  out.method = "pose_only";
  out.dataset = d.problem_file;
  AppendPoseEstimates(&out.estimates, b.rig.x_name, GetPose(b.q_tc, b.p_tc));
  AppendPoseEstimates(&out.estimates, b.rig.z_name, GetPose(b.q_bt, b.p_bt));
  out.extra["rig"] = b.rig.name();
  AppendEstimate(&out.estimates, "clock.offset", b.offset + in.s.RefDifference(), "s");
  AppendEstimate(&out.estimates, "clock.drift", b.drift, "1");
  Marginal chosen = cv.marginal;
  chosen.cov = c.covariance == PoseCovariance::kBlockJackknife ? cv.jack
               : c.covariance == PoseCovariance::kHac          ? cv.hac
                                                                : cv.white;
  FillEstimates(chosen, nullptr, nullptr, &out);
  ResidualStats st;
  long outliers = 0;
  std::string csv = std::string(kTargetPoseResidualsHeader);
  for (int i : in.used) {
    const Vec6 r = RawResidual(in.s.spline, d.target_poses[i], in.PcTime(d.target_poses[i]), b);
    csv += TargetPoseResidualRow(d.target_poses[i].stamp_ns, r);
    st.Add(sensor_key::kTargetPoseRotation, "rad", r.head<3>().squaredNorm(), 3,
           EquivalentSigma(r.head<3>(), o.sigma.head<3>()));
    st.Add(sensor_key::kTargetPosePosition, "m", r.tail<3>().squaredNorm(), 3,
           EquivalentSigma(r.tail<3>(), o.sigma.tail<3>()));
    if (c.loss.IsOutlier(r.cwiseQuotient(o.sigma).squaredNorm())) ++outliers;  // the loss acts on the 6-vector
  }
  out.residuals = st.Finish();
  out.files[kTargetPoseResidualsFile] = csv;
  for (const char* k : {sensor_key::kTargetPoseRotation, sensor_key::kTargetPosePosition})
    out.residuals[k].outliers = outliers;
  const long N = static_cast<long>(in.used.size());
  out.variance_factor = VarianceFactor(cv.chi2, 6 * N, o.n_params);
  out.extra["noise"] = PoseNoiseNode(c, o, cv, N);
  YAML::Node other;
  // The other of white / hac (hac when the chosen method is block_jackknife).
  const bool other_white = c.covariance == PoseCovariance::kHac;
  other["method"] = other_white ? "white: (J^T J)^-1 of the whitened residuals"
                                : "hac: Newey-West sandwich (Bartlett kernel) over covariance.hac_lag_s";
  const Eigen::MatrixXd& Co = other_white ? cv.white : cv.hac;
  for (size_t k = 0; k < cv.marginal.tangent_names.size(); ++k)
    other["sigma"][cv.marginal.tangent_names[k]] = std::sqrt(std::max(0.0, Co(k, k)));
  out.extra["covariance_other"] = other;
  out.solver = PoseSolverNode(d, c, in, o);
  return out;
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
    if (nm->Has("T_tool_cam")) c.nominal_tool_cam = GetPoseKey(*nm, "T_tool_cam");
    else nm->Ignore("T_tool_cam");
    if (nm->Has("T_base_target")) c.nominal_base_target = GetPoseKey(*nm, "T_base_target");
    else nm->Ignore("T_base_target");
    if (c.nominal_tool_cam.has_value() != c.nominal_base_target.has_value())
      nm->Fail(c.nominal_tool_cam ? "T_tool_cam" : "T_base_target",
               "give both T_tool_cam and T_base_target ([tx, ty, tz, rx, ry, rz], m and rad) or neither");
  }
  if (const auto tr = root.GetOptionalMap("trajectory")) {
    c.knot_spacing = tr->GetDouble("knot_spacing", 0.0);
    if (c.knot_spacing < 0) tr->Fail("knot_spacing", "must be >= 0 (s; 0 = twice the robot's sample period)");
  }
  c.loss = ReadLoss(root, "loss", c.loss);
  if (const auto n = root.GetOptionalMap("noise")) {
    c.per_axis_noise = n->GetEnum("model", {"per_axis", "isotropic"}, "per_axis") == "per_axis";
    c.estimate_noise = n->GetBool("estimate_from_residuals", true);
    c.rotation_rad = PositiveKey(*n, "rotation_rad", c.rotation_rad);
    c.position_m = PositiveKey(*n, "position_m", c.position_m);
  }
  if (const auto cv = root.GetOptionalMap("covariance")) {
    const std::string m = cv->GetEnum("method", {"white", "hac", "block_jackknife"}, "white");
    c.covariance = m == "hac"               ? PoseCovariance::kHac
                   : m == "block_jackknife" ? PoseCovariance::kBlockJackknife
                                            : PoseCovariance::kWhite;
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
  RequireOneCamera(d, "pose_only");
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
  Blocks b;
  b.rig = HandEyeRigOf(d.rig);
  if (b.rig.eye_to_hand && c.nominal_tool_cam)
    throw InputError(c.file.empty() ? "pose_only configuration" : c.file, "key nominal",
                     "nominal T_tool_cam / T_base_target are eye-in-hand start values; the dataset is eye_to_hand "
                     "(rig: eye_to_hand in " + d.problem_file + "): leave them out (Shah's method starts it)");
  const PoseOnlyInit in = InitPoseOnly(d, c, &b);
  const double t_init = WallSeconds() - t_start;
  const PoseOnlySolve o = SolveWithPoseNoise(d, c, in, &b);
  const double t_cov0 = WallSeconds();
  PoseCovariances cv;
  WhiteAndHac(c, in, *o.pb, &cv);
  if (c.covariance == PoseCovariance::kBlockJackknife)
    BlockJackknife(d, c, in, o.sigma, b, static_cast<int>(cv.white.rows()), &cv);
  const double t_cov = WallSeconds() - t_cov0;
  Result out = PoseOnlyResult(d, c, in, o, b, std::move(cv));
  YAML::Node times;
  times["initialisation_s"] = t_init;
  times["covariance_s"] = t_cov;
  times["total_s"] = WallSeconds() - t_start;
  out.solver["times"] = times;
  return out;
}

}  // namespace rigcal
