// The pose-pair problem at robot stations (pose_pairs.h), on the problem layer (problem/*.h).
#include "rigcal/solver/pose_pairs.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/problem/common.h"
#include "rigcal/problem/convergence.h"
#include "rigcal/problem/information.h"
#include "rigcal/problem/observability.h"
#include "rigcal/problem/problem.h"
#include "rigcal/problem/result_builder.h"
#include "rigcal/residuals/station_pose_residual.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/joint_config.h"
#include "rigcal/solver/solver_options.h"

namespace rigcal {

namespace {

constexpr const char* kFormat = "rigcal-pose-pairs-1";

// One station: the robot's pose and the camera's pose of the target with the same stamp.
struct Pair {
  int64_t stamp_ns;
  Pose T_base_tool;
  Pose T_cam_target;
};

// The rig's names and the robot side C_i = rig.Station(T_base_tool_i) of the loop C_i X B_i = Z
// (station_pose_residual.h; HandEyeRig in io/dataset.h).
using Rig = HandEyeRig;

std::vector<Pair> PairsOf(const Dataset& d) {
  const std::string what = d.problem_file.empty() ? "dataset" : d.problem_file;
  if (!d.has_robot() || !d.has_target_poses())
    throw InputError(what, "",
                     "the pose-pair problem needs robot poses and camera-from-target poses "
                     "(cam0_target_poses.csv) at the same stations");
  std::map<int64_t, Pose> robot;
  for (const auto& r : d.robot) robot[r.stamp_ns] = r.T_base_tool;
  std::vector<Pair> pairs;
  for (const auto& t : d.target_poses) {
    const auto it = robot.find(t.stamp_ns);
    if (it != robot.end()) pairs.push_back({t.stamp_ns, it->second, t.T_cam_target});
  }
  if (pairs.size() < 3)
    throw InputError(what, "",
                     std::to_string(pairs.size()) +
                         " robot poses have a camera-from-target pose of the "
                         "same stamp; the pose-pair problem needs at least 3 stations (pairs are matched by stamp)");
  return pairs;
}

cv::Mat ToCv(const Eigen::Matrix3d& R) {
  cv::Mat m;
  cv::eigen2cv(R, m);
  return m;
}
cv::Mat ToCv(const Eigen::Vector3d& t) {
  cv::Mat m;
  cv::eigen2cv(t, m);
  return m;
}

// Z from X: the chordal mean of the rotations of C_i X B_i and the mean of their translations.
Pose MeanLoop(const Rig& rig, const std::vector<Pair>& pairs, const Pose& X) {
  Eigen::Matrix3d Rsum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d psum = Eigen::Vector3d::Zero();
  for (const auto& p : pairs) {
    const Pose Z = rig.Station(p.T_base_tool) * X * p.T_cam_target;
    Rsum += Z.R();
    psum += Z.p;
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Rsum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = -1;
    R = svd.matrixU() * D * svd.matrixV().transpose();
  }
  return Pose(Eigen::Quaterniond(R), psum / static_cast<double>(pairs.size()));
}

// Park and Martin on all pairs (cv::calibrateHandEye): "gripper2base" = C_i^-1 ... as OpenCV defines it, the
// camera-to-gripper result is X for eye-in-hand; for eye-to-hand the inverted robot poses make it T_base_cam.
void Initialise(const Rig& rig, const std::vector<Pair>& pairs, Pose* X, Pose* Z) {
  std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
  for (const auto& p : pairs) {
    const Pose G = rig.Station(p.T_base_tool);
    R_g2b.push_back(ToCv(G.R()));
    t_g2b.push_back(ToCv(G.p));
    R_t2c.push_back(ToCv(p.T_cam_target.R()));
    t_t2c.push_back(ToCv(p.T_cam_target.p));
  }
  cv::Mat R, t;
  cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R, t, cv::CALIB_HAND_EYE_PARK);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  if (!Re.allFinite() || !te.allFinite()) throw SolveError("pose pairs: Park's hand-eye initialisation failed");
  *X = Pose(Eigen::Quaterniond(Re), te);
  *Z = MeanLoop(rig, pairs, *X);
}

// The six residual components of every pair at the current values (unwhitened: rad, m).
std::vector<Eigen::Matrix<double, 6, 1>> RawResiduals(const std::vector<Pair>& pairs,
                                                      const Rig& rig,
                                                      const double* qx,
                                                      const double* px,
                                                      const double* qz,
                                                      const double* pz) {
  std::vector<Eigen::Matrix<double, 6, 1>> out;
  const Eigen::Matrix<double, 6, 1> unit = Eigen::Matrix<double, 6, 1>::Ones();
  for (const auto& p : pairs) {
    const StationPoseResidual f(rig.Station(p.T_base_tool), p.T_cam_target, unit, RobustLoss{LossType::kNone, 3.0});
    Eigen::Matrix<double, 6, 1> r;
    f(qx, px, qz, pz, r.data());
    out.push_back(r);
  }
  return out;
}

// The a-posteriori sigmas (pose_pairs.h) from raw residuals; n free parameters.
Eigen::Matrix<double, 6, 1> NoiseFromResiduals(const std::vector<Eigen::Matrix<double, 6, 1>>& res,
                                               bool per_axis,
                                               int n) {
  Eigen::Matrix<double, 6, 1> ss = Eigen::Matrix<double, 6, 1>::Zero();
  for (const auto& r : res) ss += r.cwiseAbs2();
  const double N = static_cast<double>(res.size());
  Eigen::Matrix<double, 6, 1> s;
  if (per_axis) {
    const double dof = std::max(1.0, N - n / 6.0);
    for (int k = 0; k < 6; ++k) s[k] = std::sqrt(ss[k] / dof);
  } else {
    const double dof = std::max(1.0, 3 * N - n / 2.0);
    const double rot = std::sqrt(ss.head<3>().sum() / dof), pos = std::sqrt(ss.tail<3>().sum() / dof);
    s << rot, rot, rot, pos, pos, pos;
  }
  for (int k = 0; k < 6; ++k) s[k] = std::max(s[k], 1e-12);
  return s;
}

struct Blocks {
  double qx[4], px[3], qz[4], pz[3];
};

// Builds and solves the problem at the given sigmas; the problem is returned for the information.
std::unique_ptr<Problem> SolveOnce(const std::vector<Pair>& pairs,
                                   const Rig& rig,
                                   const PosePairsConfig& c,
                                   const Eigen::Matrix<double, 6, 1>& sigma,
                                   Blocks* b,
                                   ceres::Solver::Summary* summary) {
  auto pb = std::make_unique<Problem>();
  auto names = [](const std::string& prefix, const char* a, const char* bb, const char* cc) {
    return std::vector<std::string>{prefix + a, prefix + bb, prefix + cc};
  };
  pb->AddCalibration(rig.x_name + ".rotation", b->qx, 4, ManifoldKind::kQuaternion,
                     names(rig.x_name, ".rx", ".ry", ".rz"));
  pb->AddCalibration(rig.x_name + ".translation", b->px, 3, ManifoldKind::kVector,
                     names(rig.x_name, ".tx", ".ty", ".tz"));
  pb->AddCalibration(rig.z_name + ".rotation", b->qz, 4, ManifoldKind::kQuaternion,
                     names(rig.z_name, ".rx", ".ry", ".rz"));
  pb->AddCalibration(rig.z_name + ".translation", b->pz, 3, ManifoldKind::kVector,
                     names(rig.z_name, ".tx", ".ty", ".tz"));
  for (size_t i = 0; i < pairs.size(); ++i)
    pb->AddResidual(StationPoseResidual::Create(rig.Station(pairs[i].T_base_tool), pairs[i].T_cam_target, sigma, c.loss),
                    {b->qx, b->px, b->qz, b->pz}, Family::kTargetPose, static_cast<int>(i));
  pb->Finalize();
  ceres::Solver::Options so;
  ApplySolverKeys(c, &so);
  so.linear_solver_type = ceres::DENSE_QR;
  ceres::Solve(so, &pb->ceres(), summary);
  ThrowOnFailure(*summary);
  return pb;
}

}  // namespace

bool IsPosePairsConfig(const std::string& config_path) { return PeekFormat(config_path) == kFormat; }

PosePairsConfig LoadPosePairsConfig(const std::string& path) {
  PosePairsConfig c;
  c.file = path;
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format != kFormat) root.Fail("format", "expected '" + std::string(kFormat) + "', got '" + format + "'");
  c.loss = ReadLoss(root, "loss", c.loss);
  if (const auto n = root.GetOptionalMap("noise")) {
    c.per_axis_noise = n->GetEnum("model", {"per_axis", "isotropic"}, "per_axis") == "per_axis";
    c.estimate_noise = n->GetBool("estimate_from_residuals", c.estimate_noise);
    c.rotation_rad = n->GetDouble("rotation_rad", c.rotation_rad);
    c.position_m = n->GetDouble("position_m", c.position_m);
    if (!(c.rotation_rad > 0)) n->Fail("rotation_rad", "must be > 0 (rad)");
    if (!(c.position_m > 0)) n->Fail("position_m", "must be > 0 (m)");
  }
  if (const auto cv = root.GetOptionalMap("covariance")) {
    c.unobservable_ratio = cv->GetDouble("unobservable_ratio", c.unobservable_ratio);
    if (!(c.unobservable_ratio > 0 && c.unobservable_ratio < 1)) cv->Fail("unobservable_ratio", "must be in (0, 1)");
  }
  if (const auto s = root.GetOptionalMap("solver")) {
    ReadSolverKeys(*s, &c);
    c.max_variance_iterations = s->GetInt("max_variance_iterations", c.max_variance_iterations);
    if (c.max_variance_iterations < 1) s->Fail("max_variance_iterations", "must be >= 1");
  }
  root.Finish();
  return c;
}

Result SolvePosePairs(const Dataset& d, const PosePairsConfig& c) {
  RequireOneCamera(d, "pose_pairs");
  const auto t0 = std::chrono::steady_clock::now();
  const Rig rig = HandEyeRigOf(d.rig);
  const std::vector<Pair> pairs = PairsOf(d);
  Pose X, Z;
  Initialise(rig, pairs, &X, &Z);
  Blocks b;
  SetPose(X, b.qx, b.px);
  SetPose(Z, b.qz, b.pz);
  Eigen::Matrix<double, 6, 1> sigma;
  sigma << c.rotation_rad, c.rotation_rad, c.rotation_rad, c.position_m, c.position_m, c.position_m;
  const int n = 12;
  ceres::Solver::Summary summary;
  std::unique_ptr<Problem> pb;
  int variance_rounds = 0, iterations = 0;
  for (int round = 0; round < c.max_variance_iterations; ++round) {
    pb = SolveOnce(pairs, rig, c, sigma, &b, &summary);
    iterations += static_cast<int>(summary.iterations.size());
    ++variance_rounds;
    if (!c.estimate_noise) break;
    const auto res = RawResiduals(pairs, rig, b.qx, b.px, b.qz, b.pz);
    const Eigen::Matrix<double, 6, 1> next = NoiseFromResiduals(res, c.per_axis_noise, n);
    const double change = (next.array() / sigma.array() - 1.0).abs().maxCoeff();
    sigma = next;
    if (change < 1e-6) {  // the sigmas settled: solve once more at them for the information
      pb = SolveOnce(pairs, rig, c, sigma, &b, &summary);
      break;
    }
  }
  CheckConvergence(summary, c.max_iterations);
  if (!c.quiet)
    std::fprintf(stderr, "pose pairs (%s): %zu stations, %d variance rounds, %d iterations\n",
                 rig.name(), pairs.size(), variance_rounds, iterations);

  InformationOptions io;
  io.elimination = Elimination::kNone;
  io.threads = c.threads;
  io.throw_on_failed_evaluation = true;
  const Information info = ComputeInformation(*pb, io);
  const Marginal m = Marginalise(info.S, pb->table().CalibrationNames(), c.unobservable_ratio);
  if (!c.quiet) WarnObservability(m);

  Result r;
  r.method = "pose_pairs";
  r.dataset = d.name;
  AppendPoseEstimates(&r.estimates, rig.x_name, GetPose(b.qx, b.px));
  AppendPoseEstimates(&r.estimates, rig.z_name, GetPose(b.qz, b.pz));
  FillEstimates(m, nullptr, nullptr, &r);
  ResidualStats st;
  // normalized_rms with the mean of the three per-axis sigmas of each kind (ResidualStats takes one sigma).
  const auto raw = RawResiduals(pairs, rig, b.qx, b.px, b.qz, b.pz);
  std::string csv = std::string(kTargetPoseResidualsHeader);
  for (size_t i = 0; i < raw.size(); ++i) csv += TargetPoseResidualRow(pairs[i].stamp_ns, raw[i]);
  r.files[kTargetPoseResidualsFile] = csv;
  for (const auto& e : raw) {
    st.Add(sensor_key::kTargetPoseRotation, "rad", e.head<3>().squaredNorm(), 3, sigma.head<3>().mean(), &c.loss);
    st.Add(sensor_key::kTargetPosePosition, "m", e.tail<3>().squaredNorm(), 3, sigma.tail<3>().mean(), &c.loss);
  }
  r.residuals = st.Finish();
  r.variance_factor = VarianceFactor(info.chi2, info.num_residuals, pb->num_calibration());
  YAML::Node noise;
  const char* axes[6] = {"rotation_x_rad", "rotation_y_rad", "rotation_z_rad",
                         "position_x_m",   "position_y_m",   "position_z_m"};
  for (int k = 0; k < 6; ++k) noise[axes[k]] = sigma[k];
  noise["model"] = c.per_axis_noise ? "per_axis" : "isotropic";
  noise["estimated_from_residuals"] = c.estimate_noise;
  r.extra["noise"] = noise;
  r.extra["rig"] = rig.name();
  r.extra["observability"] = m.observability;
  r.solver["pairs"] = static_cast<int>(pairs.size());
  r.solver["iterations"] = iterations;
  r.solver["variance_rounds"] = variance_rounds;
  r.solver["termination"] = ceres::TerminationTypeToString(summary.termination_type);
  r.solver["initialisation"] = "Park (cv::calibrateHandEye)";
  r.solver["time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace rigcal
