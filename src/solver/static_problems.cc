// Static-pose problems: camera_only and hand_eye (conventions in rigcal/solver/static_problems.h).
#include "rigcal/solver/static_problems.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/init.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "rigcal/solver/joint_config.h"

#include <ceres/ceres.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "rigcal/core/error.h"
#include "rigcal/core/pose.h"
#include "rigcal/core/progress.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/solver/solver_options.h"
#include "rigcal/models/camera.h"
#include "rigcal/residuals/manifolds.h"

namespace rigcal {

namespace {

constexpr const char* kCameraOnlyFormat = "rigcal-camera-only-1";
constexpr const char* kHandEyeFormat = "rigcal-hand-eye-1";

// ---------------------------------------------------------------------------
// Residuals.

// Whitened reprojection errors of the corners X_j seen at uv_j from the target pose (R_cam_target, p_cam_target):
//   r_j = (Project(intr, R X_j + p) - uv_j) * w,   w = 1 / sigma_px, then the robust loss per corner.
template <typename T>
bool ProjectCorners(LensModel lens, const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector2d>& uv,
                    double w, const RobustLoss& loss, const Quat<T>& q_ct, const Vec3<T>& p_ct, const T* intr,
                    T* r) {
  for (size_t j = 0; j < X.size(); ++j) {
    const Vec3<T> Xc = q_ct * X[j].cast<T>() + p_ct;
    T uvp[2];
    if (!Project(lens, intr, Xc, uvp)) return false;
    r[2 * j] = (uvp[0] - T(uv[j].x())) * T(w);
    r[2 * j + 1] = (uvp[1] - T(uv[j].y())) * T(w);
    loss.Apply(r + 2 * j, 2);
  }
  return true;
}

struct ImageData {
  int index = -1;  // into Dataset::images
  std::vector<Eigen::Vector3d> X;
  std::vector<Eigen::Vector2d> uv;
};

// camera_only: parameters q_cam_target (4), p_cam_target (3), intrinsics (9).
struct PerImageCost {
  PerImageCost(LensModel lens, const ImageData* im, double w, RobustLoss loss) : lens_(lens), im_(im), w_(w), loss_(loss) {}
  template <typename T>
  bool operator()(const T* q, const T* p, const T* intr, T* r) const {
    return ProjectCorners(lens_, im_->X, im_->uv, w_, loss_, QuatFromArray(q), Vec3<T>(p[0], p[1], p[2]), intr, r);
  }
  LensModel lens_;
  const ImageData* im_;
  double w_;
  RobustLoss loss_;
};

// hand_eye: parameters q_tool_cam, p_tool_cam, q_base_target, p_base_target, intrinsics; the station's
// T_base_tool is a constant:  T_cam_target = (T_base_tool T_tool_cam)^-1 T_base_target.
struct StationCost {
  StationCost(LensModel lens, const ImageData* im, const Pose& T_base_tool, double w, RobustLoss loss)
      : lens_(lens), im_(im), T_bt_(T_base_tool), w_(w), loss_(loss) {}
  template <typename T>
  bool operator()(const T* q_tc, const T* p_tc, const T* q_bg, const T* p_bg, const T* intr, T* r) const {
    const Quat<T> q_bt = T_bt_.q.cast<T>();
    const Vec3<T> p_bt = T_bt_.p.cast<T>();
    const Quat<T> q_bc = q_bt * QuatFromArray(q_tc);
    const Vec3<T> p_bc = q_bt * Vec3<T>(p_tc[0], p_tc[1], p_tc[2]) + p_bt;
    const Quat<T> q_cb = q_bc.conjugate();
    const Quat<T> q_cg = q_cb * QuatFromArray(q_bg);
    const Vec3<T> p_cg = q_cb * (Vec3<T>(p_bg[0], p_bg[1], p_bg[2]) - p_bc);
    return ProjectCorners(lens_, im_->X, im_->uv, w_, loss_, q_cg, p_cg, intr, r);
  }
  LensModel lens_;
  const ImageData* im_;
  Pose T_bt_;
  double w_;
  RobustLoss loss_;
};

// hand_eye with the robot poses estimated (robot_poses: estimated): the station's pose T_base_tool_i is a
// variable (parameters 0, 1) measured by the controller with noise sigma_rot (rad), sigma_pos (m):
//   corners as StationCost with T_base_tool_i, then the robot residual (DESIGN.md)
//   r = [Log(R_meas^T R_i) / sigma_rot; (p_i - p_meas) / sigma_pos]   (6 rows after the 2 m corner rows).
struct NoisyStationCost {
  NoisyStationCost(LensModel lens, const ImageData* im, const Pose& T_base_tool, double w, double w_rot,
                   double w_pos, RobustLoss loss)
      : lens_(lens), im_(im), T_meas_(T_base_tool), w_(w), w_rot_(w_rot), w_pos_(w_pos), loss_(loss) {}
  template <typename T>
  bool operator()(const T* q_bt, const T* p_bt, const T* q_tc, const T* p_tc, const T* q_bg, const T* p_bg,
                  const T* intr, T* r) const {
    const Quat<T> qbt = QuatFromArray(q_bt);
    const Vec3<T> pbt(p_bt[0], p_bt[1], p_bt[2]);
    const Quat<T> q_bc = qbt * QuatFromArray(q_tc);
    const Vec3<T> p_bc = qbt * Vec3<T>(p_tc[0], p_tc[1], p_tc[2]) + pbt;
    const Quat<T> q_cb = q_bc.conjugate();
    const Quat<T> q_cg = q_cb * QuatFromArray(q_bg);
    const Vec3<T> p_cg = q_cb * (Vec3<T>(p_bg[0], p_bg[1], p_bg[2]) - p_bc);
    if (!ProjectCorners(lens_, im_->X, im_->uv, w_, loss_, q_cg, p_cg, intr, r)) return false;
    T* rr = r + 2 * im_->X.size();
    const Vec3<T> e_rot = LogQ(Quat<T>(T_meas_.q.conjugate().cast<T>() * qbt));
    for (int k = 0; k < 3; ++k) rr[k] = e_rot[k] * T(w_rot_);
    for (int k = 0; k < 3; ++k) rr[3 + k] = (pbt[k] - T(T_meas_.p[k])) * T(w_pos_);
    return true;
  }
  LensModel lens_;
  const ImageData* im_;
  Pose T_meas_;
  double w_, w_rot_, w_pos_;
  RobustLoss loss_;
};

// ---------------------------------------------------------------------------
// Initialisation helpers.

cv::Mat CameraMatrix(const double* in) { return (cv::Mat_<double>(3, 3) << in[0], 0, in[2], 0, in[1], in[3], 0, 0, 1); }

cv::Mat DistCoeffs(LensModel lens, const double* in) {
  if (lens == LensModel::kEquidistant) return (cv::Mat_<double>(4, 1) << in[4], in[5], in[6], in[7]);
  return (cv::Mat_<double>(5, 1) << in[4], in[5], in[6], in[7], in[8]);
}

bool Has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

// T_cam_target of one image by solvePnP with the given intrinsics (fisheye: undistorted first).
bool PnP(LensModel lens, const double* intr, const ImageData& im, Pose* T) {
  if (im.X.size() < 4) return false;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> pix;
  for (size_t j = 0; j < im.X.size(); ++j) {
    obj.emplace_back(im.X[j].x(), im.X[j].y(), im.X[j].z());
    pix.emplace_back(im.uv[j].x(), im.uv[j].y());
  }
  cv::Mat rvec, tvec;
  bool ok;
  if (lens == LensModel::kEquidistant) {
    std::vector<cv::Point2d> und;
    cv::fisheye::undistortPoints(pix, und, CameraMatrix(intr), DistCoeffs(lens, intr));
    ok = cv::solvePnP(obj, und, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE);
  } else {
    ok = cv::solvePnP(obj, pix, CameraMatrix(intr), DistCoeffs(lens, intr), rvec, tvec, false,
                      cv::SOLVEPNP_ITERATIVE);
  }
  if (!ok) return false;
  *T = Pose::FromRotVec(Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
                        Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  return T->p.z() > 0;
}

// Zhang's method on the images with at least half of the most corners any image has (spread, up to max_images).
// Fixed distortion entries are held at 0 (CALIB_FIX_K1..K3, CALIB_ZERO_TANGENT_DIST when p1 and p2 are fixed).
double ZhangInit(LensModel lens, const std::vector<ImageData>& ims, int width, int height, const StaticConfig& c,
                 double* intr, int* used) {
  size_t most = 0;
  for (const auto& im : ims) most = std::max(most, im.X.size());
  std::vector<int> good;
  for (int i = 0; i < static_cast<int>(ims.size()); ++i)
    if (ims[i].X.size() >= std::max<size_t>(6, most / 2)) good.push_back(i);
  std::vector<int> pick;
  const int n = std::max(3, c.init_max_images);
  if (static_cast<int>(good.size()) <= n) {
    pick = good;
  } else {
    for (int k = 0; k < n; ++k) pick.push_back(good[static_cast<int>((k + 0.5) * good.size() / n)]);
  }
  if (pick.size() < 3) throw SolveError("initialisation: fewer than 3 images show enough of the target for Zhang's method");
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> pix;
  for (int k : pick) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p;
    for (size_t j = 0; j < ims[k].X.size(); ++j) {
      o.emplace_back(ims[k].X[j].x(), ims[k].X[j].y(), ims[k].X[j].z());
      p.emplace_back(ims[k].uv[j].x(), ims[k].uv[j].y());
    }
    obj.push_back(o);
    pix.push_back(p);
  }
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  double rms = 0;
  const auto& f = c.fixed_intrinsics;
  try {
    if (lens == LensModel::kEquidistant) {
      int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      if (Has(f, "k1")) flags |= cv::fisheye::CALIB_FIX_K1;
      if (Has(f, "k2")) flags |= cv::fisheye::CALIB_FIX_K2;
      if (Has(f, "k3")) flags |= cv::fisheye::CALIB_FIX_K3;
      if (Has(f, "k4")) flags |= cv::fisheye::CALIB_FIX_K4;
      rms = cv::fisheye::calibrate(obj, pix, cv::Size(width, height), K, dist, rvecs, tvecs, flags);
      for (int i = 0; i < 4; ++i) intr[4 + i] = dist.at<double>(i);
      intr[8] = 0;
    } else {
      int flags = 0;
      if (Has(f, "k1")) flags |= cv::CALIB_FIX_K1;
      if (Has(f, "k2")) flags |= cv::CALIB_FIX_K2;
      if (Has(f, "k3")) flags |= cv::CALIB_FIX_K3;
      if (Has(f, "p1") && Has(f, "p2")) flags |= cv::CALIB_ZERO_TANGENT_DIST;
      rms = cv::calibrateCamera(obj, pix, cv::Size(width, height), K, dist, rvecs, tvecs, flags);
      for (int i = 0; i < 5; ++i) intr[4 + i] = dist.at<double>(i);
    }
  } catch (const cv::Exception& e) {
    throw SolveError(std::string("initialisation: Zhang's method failed: ") + e.what());
  }
  intr[0] = K.at<double>(0, 0);
  intr[1] = K.at<double>(1, 1);
  intr[2] = K.at<double>(0, 2);
  intr[3] = K.at<double>(1, 2);
  *used = static_cast<int>(pick.size());
  if (!std::isfinite(rms) || !(intr[0] > 0)) throw SolveError("initialisation: Zhang's method returned no solution");
  return rms;
}

// ---------------------------------------------------------------------------
// The problem: global blocks (intrinsics, T_tool_cam, T_base_target) and per-image local poses.

// Problems with a 6-dof variable per image (parameters 0 and 1 of its cost): the board poses of camera_only,
// the station poses of hand_eye with robot_poses: estimated.
bool HasLocalPoses(const StaticConfig& c) { return c.kind == StaticKind::kCameraOnly || c.robot_poses_estimated; }

struct Block {
  std::string name;
  double* data = nullptr;
  int ambient = 0;
  bool quat = false;
  std::vector<int> free;                   // free tangent coordinates
  std::vector<std::string> tangent_names;  // of the free coordinates
  int offset = -1;                         // column among the global tangent coordinates
};

struct Record {
  ceres::CostFunction* cost = nullptr;  // owned by the problem
  std::vector<double*> params;
  int image = -1;                       // index into the ImageData list
};

struct StaticState {
  LensModel lens = LensModel::kPinholeRadTan;
  double intr[9] = {0};
  std::vector<std::array<double, 4>> q;  // per image q_cam_target (camera_only)
  std::vector<std::array<double, 3>> p;
  double q_tc[4] = {0, 0, 0, 1}, p_tc[3] = {0, 0, 0};
  double q_bg[4] = {0, 0, 0, 1}, p_bg[3] = {0, 0, 0};
};

void SetPose(const Pose& T, double* q, double* p) {
  q[0] = T.q.x(), q[1] = T.q.y(), q[2] = T.q.z(), q[3] = T.q.w();
  for (int i = 0; i < 3; ++i) p[i] = T.p[i];
}
Pose GetPose(const double* q, const double* p) { return Pose(QuatFromArray(q), Eigen::Vector3d(p[0], p[1], p[2])); }

struct Built {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<Block> global;
  std::vector<Record> records;
  int n_global = 0;
};

// Builds the Ceres problem with weight w = 1 / sigma_px.
// With the robot poses estimated, the stations' poses are s->q, s->p (T_base_tool_i) and sigma_rot (rad),
// sigma_pos (m) weight their measurement residuals.
Built BuildProblem(const StaticConfig& c, const std::vector<ImageData>& ims, const std::vector<Pose>& stations,
                   double sigma_px, StaticState* s, LeftQuaternionManifold* qm,
                   std::vector<std::unique_ptr<ceres::Manifold>>* owned, double sigma_rot = 1.0,
                   double sigma_pos = 1.0) {
  Built b;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  b.problem = std::make_unique<ceres::Problem>(po);
  const double w = 1.0 / sigma_px;
  for (size_t i = 0; i < ims.size(); ++i) {
    const int m = 2 * static_cast<int>(ims[i].X.size());
    Record r;
    r.image = static_cast<int>(i);
    if (c.kind == StaticKind::kCameraOnly) {
      r.cost = new ceres::AutoDiffCostFunction<PerImageCost, ceres::DYNAMIC, 4, 3, 9>(
          new PerImageCost(s->lens, &ims[i], w, c.loss), m);
      r.params = {s->q[i].data(), s->p[i].data(), s->intr};
    } else if (c.robot_poses_estimated) {
      r.cost = new ceres::AutoDiffCostFunction<NoisyStationCost, ceres::DYNAMIC, 4, 3, 4, 3, 4, 3, 9>(
          new NoisyStationCost(s->lens, &ims[i], stations[i], w, 1.0 / sigma_rot, 1.0 / sigma_pos, c.loss), m + 6);
      r.params = {s->q[i].data(), s->p[i].data(), s->q_tc, s->p_tc, s->q_bg, s->p_bg, s->intr};
    } else {
      r.cost = new ceres::AutoDiffCostFunction<StationCost, ceres::DYNAMIC, 4, 3, 4, 3, 9>(
          new StationCost(s->lens, &ims[i], stations[i], w, c.loss), m);
      r.params = {s->q_tc, s->p_tc, s->q_bg, s->p_bg, s->intr};
    }
    b.problem->AddResidualBlock(r.cost, nullptr, r.params);
    b.records.push_back(r);
  }
  if (HasLocalPoses(c))
    for (size_t i = 0; i < ims.size(); ++i) b.problem->SetManifold(s->q[i].data(), qm);
  // Global blocks.
  Block in;
  in.name = "camera.intrinsics";
  in.data = s->intr;
  in.ambient = 9;
  std::vector<int> fixed;
  const int n_intr = s->lens == LensModel::kEquidistant ? 8 : 9;
  for (int k = 0; k < 9; ++k) {
    const std::string nm = IntrinsicName(s->lens, k);
    if (!c.estimate_intrinsics || k >= n_intr || Has(c.fixed_intrinsics, nm)) {
      fixed.push_back(k);
    } else {
      in.free.push_back(k);
      in.tangent_names.push_back("camera." + nm);
    }
  }
  if (in.free.empty()) {
    b.problem->SetParameterBlockConstant(s->intr);
  } else if (!fixed.empty()) {
    owned->push_back(std::make_unique<ceres::SubsetManifold>(9, fixed));
    b.problem->SetManifold(s->intr, owned->back().get());
  }
  if (!in.free.empty()) b.global.push_back(in);
  if (c.kind == StaticKind::kHandEye) {
    for (const char* pre : {"T_tool_cam", "T_base_target"}) {
      const bool tc = std::string(pre) == "T_tool_cam";
      Block rq;
      rq.name = std::string(pre) + ".rotation";
      rq.data = tc ? s->q_tc : s->q_bg;
      rq.ambient = 4;
      rq.quat = true;
      rq.free = {0, 1, 2};
      rq.tangent_names = {std::string(pre) + ".rx", std::string(pre) + ".ry", std::string(pre) + ".rz"};
      b.problem->SetManifold(rq.data, qm);
      Block rt;
      rt.name = std::string(pre) + ".translation";
      rt.data = tc ? s->p_tc : s->p_bg;
      rt.ambient = 3;
      rt.free = {0, 1, 2};
      rt.tangent_names = {std::string(pre) + ".tx", std::string(pre) + ".ty", std::string(pre) + ".tz"};
      b.global.push_back(rq);
      b.global.push_back(rt);
    }
  }
  for (auto& g : b.global) {
    g.offset = b.n_global;
    b.n_global += static_cast<int>(g.free.size());
  }
  return b;
}

// Tangent-space Jacobian (m x free) of one parameter block from its ambient Jacobian (row-major m x ambient).
Eigen::MatrixXd TangentJacobian(const double* x, const double* ja, int m, int ambient, bool quat,
                                const std::vector<int>& free, const LeftQuaternionManifold& qm) {
  Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Ja(ja, m, ambient);
  Eigen::MatrixXd Jt;
  if (quat) {
    Eigen::Matrix<double, 4, 3, Eigen::RowMajor> P;
    qm.PlusJacobian(x, P.data());
    Jt = Ja * P;
  } else {
    Jt = Ja;
  }
  Eigen::MatrixXd out(m, free.size());
  for (size_t k = 0; k < free.size(); ++k) out.col(k) = Jt.col(free[k]);
  return out;
}

// Information of the global tangent coordinates with the per-image poses marginalised:
//   S = sum_i (J_gi^T J_gi - J_gi^T J_li (J_li^T J_li)^-1 J_li^T J_gi)     (whitened, robust-weighted residuals).
// camera_only also returns each image's blocks H_ii (6x6, pose tangent [phi, dp]) and H_gi (global x 6) when
// asked (for the projection uncertainty through the board poses).
// Whitened residuals and tangent Jacobians of one record (global columns, local pose columns).
struct RecordJacobian {
  Eigen::VectorXd res;
  Eigen::MatrixXd jg, jl;
};

Eigen::MatrixXd MarginalInformation(const Built& b, const StaticConfig& c, const LeftQuaternionManifold& qm,
                                    std::vector<Eigen::Matrix<double, 6, 6>>* h_ll = nullptr,
                                    std::vector<Eigen::MatrixXd>* h_gl = nullptr,
                                    std::vector<RecordJacobian>* rec = nullptr) {
  const int ng = b.n_global;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(ng, ng);
  std::map<const double*, const Block*> gmap;
  for (const auto& g : b.global) gmap[g.data] = &g;
  for (const auto& r : b.records) {
    const int m = r.cost->num_residuals();
    const auto& sizes = r.cost->parameter_block_sizes();
    std::vector<std::vector<double>> jac(sizes.size());
    std::vector<double*> jp(sizes.size());
    for (size_t k = 0; k < sizes.size(); ++k) {
      jac[k].assign(static_cast<size_t>(m) * sizes[k], 0.0);
      jp[k] = jac[k].data();
    }
    std::vector<double> res(m);
    if (!r.cost->Evaluate(r.params.data(), res.data(), jp.data()))
      throw SolveError("covariance: a residual could not be evaluated (a corner behind the camera?)");
    Eigen::MatrixXd Jg = Eigen::MatrixXd::Zero(m, ng);
    for (size_t k = 0; k < sizes.size(); ++k) {
      auto it = gmap.find(r.params[k]);
      if (it == gmap.end()) continue;
      const Block& g = *it->second;
      Jg.middleCols(g.offset, g.free.size()) =
          TangentJacobian(r.params[k], jac[k].data(), m, sizes[k], g.quat, g.free, qm);
    }
    S += Jg.transpose() * Jg;
    if (HasLocalPoses(c)) {
      Eigen::MatrixXd Jl(m, 6);
      Jl.leftCols(3) = TangentJacobian(r.params[0], jac[0].data(), m, 4, true, {0, 1, 2}, qm);
      Jl.rightCols(3) = TangentJacobian(r.params[1], jac[1].data(), m, 3, false, {0, 1, 2}, qm);
      const Eigen::Matrix<double, 6, 6> Hll = Jl.transpose() * Jl;
      const Eigen::MatrixXd Hgl = Jg.transpose() * Jl;
      S -= Hgl * Hll.ldlt().solve(Hgl.transpose());
      if (h_ll) h_ll->push_back(Hll);
      if (h_gl) h_gl->push_back(Hgl);
      if (rec) rec->push_back({Eigen::Map<Eigen::VectorXd>(res.data(), m), Jg, Jl});
    }
  }
  return 0.5 * (S + S.transpose());
}

// Variance components (Helmert / Foerstner) of the hand_eye problem with estimated robot poses: per group k
// (corner pixels, robot rotation, robot position) the whitened sum of squares ss_k and the redundancy
//   red_k = sum over the group's rows of (1 - [J H^-1 J^T]_rr),   sum_k red_k = rows - parameters,
// with H^-1 by blocks from the Schur complement (S^-1 = s_inv):
//   C_gg = S^-1, C_gl = -S^-1 H_gl H_ll^-1, C_ll = H_ll^-1 + H_ll^-1 H_gl^T S^-1 H_gl H_ll^-1.
// The update sigma_k <- sigma_k sqrt(ss_k / red_k) is iterated to its fixed point by the caller.
struct GroupStats {
  double ss[3] = {0, 0, 0};
  double red[3] = {0, 0, 0};
};

GroupStats VarianceComponents(const std::vector<RecordJacobian>& rec, const std::vector<Eigen::Matrix<double, 6, 6>>& h_ll,
                              const std::vector<Eigen::MatrixXd>& h_gl, const Eigen::MatrixXd& s_inv) {
  GroupStats g;
  const int ng = static_cast<int>(s_inv.rows());
  for (size_t i = 0; i < rec.size(); ++i) {
    const Eigen::Matrix<double, 6, 6> hi = h_ll[i].inverse();
    const Eigen::MatrixXd cgl = -s_inv * h_gl[i] * hi;
    const Eigen::Matrix<double, 6, 6> cll = hi + hi * h_gl[i].transpose() * s_inv * h_gl[i] * hi;
    const int m = static_cast<int>(rec[i].res.size());
    Eigen::MatrixXd A(m, ng + 6);
    A << rec[i].jg, rec[i].jl;
    Eigen::MatrixXd C(ng + 6, ng + 6);
    C << s_inv, cgl, cgl.transpose(), cll;
    const Eigen::VectorXd p = ((A * C).cwiseProduct(A)).rowwise().sum();
    for (int r = 0; r < m; ++r) {
      const int k = r < m - 6 ? 0 : r < m - 3 ? 1 : 2;
      g.ss[k] += rec[i].res[r] * rec[i].res[r];
      g.red[k] += 1.0 - p[r];
    }
  }
  return g;
}

// Var(q) as mrcal 2.2 computes it for a camera at the reference (camera_only): the state b = [intrinsics (free
// entries), board poses T_cam_target_i (left tangent [phi_i, dp_i])], Var(b) = sigma^2 H^-1 (H = J^T J of the
// pixel residuals, no regularisation), and the query point p_cam is mapped into every board frame with the
// estimate, p_i = T_i^-1 p_cam, and back through the perturbed poses and averaged ("mean frames"):
//   p_cam(b) = (1/N) sum_i T_i(b) p_i,  dp_cam/d[phi_i, dp_i] = (1/N) [-[p_cam - p_cam_target_i]_x, I]
// (at infinity only rotations act on the direction v: (1/N) [-[v]_x, 0]). With F = dq/db = [F_g, F_1 .. F_N]:
//   Y_i = H_ii^-1 F_i^T,  rhs = F_g^T - sum_i H_gi Y_i,  Var(q) = sigma^2 (rhs^T S^-1 rhs + sum_i F_i Y_i),
// the block elimination of F H^-1 F^T with S the Schur complement (S^-1 = cov / sigma^2 as computed).
PixelCovarianceFn MeanFramesCovariance(LensModel lens, const double* intr, const std::vector<int>& free,
                                       const Eigen::MatrixXd& cov_g, const std::vector<Eigen::Matrix<double, 6, 6>>& h_ll,
                                       const std::vector<Eigen::MatrixXd>& h_gl, const std::vector<Eigen::Vector3d>& p_ct,
                                       double sigma2_scale) {
  std::array<double, 9> in;
  std::copy(intr, intr + 9, in.begin());
  std::vector<Eigen::Matrix<double, 6, 6>> h_inv;
  for (const auto& H : h_ll) h_inv.push_back(H.inverse());
  const Eigen::MatrixXd s_inv = cov_g / sigma2_scale;
  return [=](const Eigen::Vector3d& p, bool at_infinity) -> Eigen::Matrix2d {
    Eigen::Matrix<double, 2, 9> Ji;
    Eigen::Matrix<double, 2, 3> Jp;
    if (!ProjectionJacobians(lens, in.data(), p, &Ji, &Jp)) return Eigen::Matrix2d::Constant(NAN).eval();
    const int ng = static_cast<int>(free.size());
    const double invn = 1.0 / static_cast<double>(h_ll.size());
    Eigen::MatrixXd rhs(ng, 2);
    for (int k = 0; k < ng; ++k) rhs.row(k) = Ji.col(free[k]).transpose();
    Eigen::Matrix2d local = Eigen::Matrix2d::Zero();
    for (size_t i = 0; i < h_ll.size(); ++i) {
      Eigen::Matrix<double, 3, 6> dp = Eigen::Matrix<double, 3, 6>::Zero();
      const Eigen::Vector3d a = at_infinity ? p : Eigen::Vector3d(p - p_ct[i]);
      dp.leftCols(3) << 0, a.z(), -a.y(), -a.z(), 0, a.x(), a.y(), -a.x(), 0;  // -[a]_x
      if (!at_infinity) dp.rightCols(3).setIdentity();
      const Eigen::Matrix<double, 2, 6> Fi = invn * Jp * dp;
      const Eigen::Matrix<double, 6, 2> Y = h_inv[i] * Fi.transpose();
      rhs -= h_gl[i] * Y;
      local += Fi * Y;
    }
    const Eigen::Matrix2d V = rhs.transpose() * s_inv * rhs + local;
    return (sigma2_scale * 0.5 * (V + V.transpose())).eval();
  };
}

// Pixel residual statistics at the current state: sum of squared pixel errors, max corner error, and per image
// RMS (px per component).
struct PixelStats {
  double ss = 0, max = 0;
  long corners = 0;
  long outliers = 0;
  std::vector<double> image_rms;
};

PixelStats Pixels(const Built& b, const std::vector<ImageData>& ims, double sigma_px, const RobustLoss& loss,
                  const StaticConfig& c, const StaticState& s, const std::vector<Pose>& stations) {
  PixelStats st;
  for (const auto& r : b.records) {
    const ImageData& im = ims[r.image];
    Pose T;
    if (c.kind == StaticKind::kCameraOnly) {
      T = GetPose(s.q[r.image].data(), s.p[r.image].data());
    } else {
      const Pose T_bt = c.robot_poses_estimated ? GetPose(s.q[r.image].data(), s.p[r.image].data()) : stations[r.image];
      T = (T_bt * GetPose(s.q_tc, s.p_tc)).Inverse() * GetPose(s.q_bg, s.p_bg);
    }
    double iss = 0;
    for (size_t j = 0; j < im.X.size(); ++j) {
      double uv[2];
      if (!Project(s.lens, s.intr, Eigen::Vector3d(T * im.X[j]), uv)) continue;
      const double e2 = (Eigen::Vector2d(uv[0], uv[1]) - im.uv[j]).squaredNorm();
      iss += e2;
      st.max = std::max(st.max, std::sqrt(e2));
      if (loss.IsOutlier(e2 / (sigma_px * sigma_px))) ++st.outliers;
    }
    st.ss += iss;
    st.corners += static_cast<long>(im.X.size());
    st.image_rms.push_back(im.X.empty() ? 0.0 : std::sqrt(iss / (2.0 * im.X.size())));
  }
  return st;
}

// One LM solve; returns the summary.
ceres::Solver::Summary RunSolver(Built* b, const StaticConfig& c) {
  ceres::Solver::Options so;
  so.linear_solver_type = HasLocalPoses(c) ? ceres::DENSE_SCHUR : ceres::DENSE_QR;
  ApplySolverKeys(c, &so);
  ceres::Solver::Summary sum;
  ceres::Solve(so, b->problem.get(), &sum);
  ThrowIfInterrupted("the solve");
  if (sum.termination_type == ceres::FAILURE || !std::isfinite(sum.final_cost))
    throw SolveError("the solver failed: " + sum.message);
  if (sum.termination_type == ceres::NO_CONVERGENCE)
    throw SolveError("no convergence within " + std::to_string(c.max_iterations) +
                     " iterations (solver.max_iterations); final cost " + std::to_string(sum.final_cost));
  return sum;
}

RobustLoss ParseLoss(const YamlMap& root) {
  RobustLoss l{LossType::kNone, 3.0};
  auto m = root.GetOptionalMap("loss");
  if (!m) return l;
  const std::string type = m->GetEnum("type", {"none", "huber", "cauchy"}, "none");
  l.type = type == "huber" ? LossType::kHuber : type == "cauchy" ? LossType::kCauchy : LossType::kNone;
  l.scale = m->GetDouble("scale", 3.0);
  if (!(l.scale > 0)) m->Fail("scale", "must be > 0 (in sigmas)");
  return l;
}

void AddEstimate(Result* r, const std::string& name, double v, const char* unit) {
  AppendEstimate(&r->estimates, name, v, unit);
}

void AddPoseEstimates(Result* r, const std::string& pre, const Pose& T) { AppendPoseEstimates(&r->estimates, pre, T); }

YAML::Node PoseNode(const Pose& T) {
  YAML::Node n;
  const Eigen::Vector3d rv = T.RotVec();
  for (int i = 0; i < 3; ++i) n[std::string("t") + "xyz"[i]] = T.p[i];
  for (int i = 0; i < 3; ++i) n[std::string("r") + "xyz"[i]] = rv[i];
  return n;
}

}  // namespace

// ---------------------------------------------------------------------------

bool IsStaticProblemConfig(const std::string& config_path) {
  const std::string f = PeekFormat(config_path);
  return f == kCameraOnlyFormat || f == kHandEyeFormat;
}

StaticConfig LoadStaticConfig(const std::string& path) {
  StaticConfig c;
  c.file = path;
  const YamlMap root = YamlMap::LoadFile(path);
  const std::string format = root.GetString("format");
  if (format == kCameraOnlyFormat) {
    c.kind = StaticKind::kCameraOnly;
  } else if (format == kHandEyeFormat) {
    c.kind = StaticKind::kHandEye;
    c.estimate_intrinsics = root.GetEnum("intrinsics", {"estimate", "fixed"}, "estimate") == "estimate";
    c.robot_poses_estimated = root.GetEnum("robot_poses", {"exact", "estimated"}, "exact") == "estimated";
    if (auto rn = root.GetOptionalMap("robot_noise")) {
      for (const char* k : {"rotation_rad", "position_m"}) {
        if (!rn->Has(k)) {
          rn->Ignore(k);
          continue;
        }
        const double v = rn->GetDouble(k);
        if (!(v > 0)) rn->Fail(k, std::string("must be > 0 (") + (k[0] == 'r' ? "rad)" : "m)"));
        (k[0] == 'r' ? c.robot_rotation_rad : c.robot_position_m) = v;
      }
      c.estimate_robot_noise = rn->GetBool("estimate_from_residuals", c.estimate_robot_noise);
      c.max_variance_iterations = rn->GetInt("max_iterations", c.max_variance_iterations);
      if (c.max_variance_iterations < 1) rn->Fail("max_iterations", "must be >= 1");
    }
  } else {
    root.Fail("format", "expected '" + std::string(kCameraOnlyFormat) + "' or '" + kHandEyeFormat + "', got '" +
                            format + "'");
  }
  c.fixed_intrinsics = ReadFixedIntrinsics(root);
  if (auto nm = root.GetOptionalMap("nominal")) {
    if (nm->Has("camera.intrinsics")) c.nominal_intrinsics = nm->GetVector("camera.intrinsics", 9);
    else nm->Ignore("camera.intrinsics");
    if (c.nominal_intrinsics)
      for (int i = 0; i < 2; ++i)
        if (!((*c.nominal_intrinsics)[i] > 0)) nm->Fail("camera.intrinsics", "fx and fy must be > 0 (px)");
  }
  if (c.kind == StaticKind::kHandEye && !c.estimate_intrinsics && !c.nominal_intrinsics)
    root.Fail("intrinsics", "'fixed' needs nominal.camera.intrinsics (9 values: fx fy cx cy k1 k2 p1 p2 k3)");
  c.loss = ParseLoss(root);
  if (auto n = root.GetOptionalMap("noise")) {
    if (n->Has("corner_px")) {
      c.corner_px = n->GetDouble("corner_px");
      if (!(*c.corner_px > 0)) n->Fail("corner_px", "must be > 0 (px)");
    } else {
      n->Ignore("corner_px");
    }
    c.estimate_noise = n->GetBool("estimate_from_residuals", c.estimate_noise);
  }
  if (auto i = root.GetOptionalMap("init")) {
    c.init_max_images = i->GetInt("max_images", c.init_max_images);
    if (c.init_max_images < 3) i->Fail("max_images", "must be >= 3");
  }
  if (auto s = root.GetOptionalMap("solver")) {
    ReadSolverKeys(*s, &c);
  }
  if (auto pu = root.GetOptionalMap("projection_uncertainty")) {
    if (!pu->GetBool("enabled", true)) {
      c.projection_uncertainty.reset();
      pu->Ignore("range");
      pu->Ignore("grid");
    } else {
      ProjectionUncertaintyOptions o;
      if (pu->Has("range")) {
        const std::string rs = pu->GetString("range");
        if (rs == "inf" || rs == "infinity" || rs == ".inf") {
          o.range_m = std::numeric_limits<double>::infinity();
        } else {
          char* end = nullptr;
          o.range_m = std::strtod(rs.c_str(), &end);
          if (end == rs.c_str() || *end != 0 || !(o.range_m > 0) || !std::isfinite(o.range_m))
            pu->Fail("range", "must be a distance > 0 (m) or 'infinity', got '" + rs + "'");
        }
      }
      if (pu->Has("grid")) {
        const Eigen::VectorXd gr = pu->GetVector("grid", 2);
        if (gr[0] < 2 || gr[1] < 2 || gr[0] != std::floor(gr[0]) || gr[1] != std::floor(gr[1]) || gr[0] > 1000 ||
            gr[1] > 1000)
          pu->Fail("grid", "must be two integers in [2, 1000]: [columns, rows]");
        o.grid_width = static_cast<int>(gr[0]);
        o.grid_height = static_cast<int>(gr[1]);
      }
      c.projection_uncertainty = o;
    }
  }
  root.Finish();
  return c;
}

Result SolveStaticProblem(const Dataset& d, const std::string& config_path, bool quiet) {
  StaticConfig c = LoadStaticConfig(config_path);
  c.quiet = quiet;
  return SolveStatic(d, c);
}

Result SolveStatic(const Dataset& d, const StaticConfig& c) {
  const double t0 = WallSeconds();
  const std::string cfg = c.file.empty() ? std::string("static configuration") : c.file;
  const char* method = c.kind == StaticKind::kCameraOnly ? "camera_only" : "hand_eye";
  if (!d.has_camera()) throw InputError(d.problem_file, "key camera", std::string(method) + " needs camera corners");
  StaticState s;
  s.lens = LensModelFromString(d.camera.model);
  // Images with >= 4 corners; hand_eye pairs each with the robot station of the same stamp.
  std::vector<ImageData> ims;
  std::vector<Pose> stations;
  int skipped_few = 0;
  std::map<int64_t, Pose> robot_at;
  if (c.kind == StaticKind::kHandEye) {
    if (!d.has_robot()) throw InputError(d.problem_file, "key robot", "hand_eye needs robot poses");
    if (!d.robot_discrete)
      throw InputError(d.problem_file, "key robot.discrete",
                       "hand_eye needs robot poses at stations (robot.discrete: true); continuous recordings are "
                       "solved by the joint calibrator");
    for (const auto& rp : d.robot) robot_at[rp.stamp_ns] = rp.T_base_tool;
  }
  for (int i = 0; i < static_cast<int>(d.images.size()); ++i) {
    const ImageObs& o = d.images[i];
    if (o.ids.size() < 4) {
      ++skipped_few;
      continue;
    }
    ImageData im;
    im.index = i;
    for (size_t j = 0; j < o.ids.size(); ++j) {
      im.X.push_back(d.target.points[o.ids[j]]);
      im.uv.push_back(o.uv[j]);
    }
    if (c.kind == StaticKind::kHandEye) {
      auto it = robot_at.find(o.stamp_ns);
      if (it == robot_at.end())
        throw InputError(d.problem_file, "image at stamp " + std::to_string(o.stamp_ns) + " ns",
                         "hand_eye: no robot pose with the same stamp (each image is paired with the robot station "
                         "of the same stamp)");
      stations.push_back(it->second);
    }
    ims.push_back(std::move(im));
  }
  if (ims.size() < 3)
    throw InputError(d.dir + "/" + d.camera.detections_file, "",
                     std::string(method) + ": needs at least 3 images with >= 4 corners, has " + std::to_string(ims.size()));

  // Intrinsics: nominal, or Zhang's method; fixed entries without a nominal value are held at 0 (distortion).
  double zhang_rms = -1;
  int zhang_images = 0;
  const int n_intr = s.lens == LensModel::kEquidistant ? 8 : 9;
  if (c.nominal_intrinsics) {
    for (int k = 0; k < 9; ++k) s.intr[k] = (*c.nominal_intrinsics)[k];
  } else {
    for (const char* k : {"fx", "fy", "cx", "cy"})
      if (Has(c.fixed_intrinsics, k))
        throw InputError(cfg, "key fixed_intrinsics", std::string(k) + " is fixed but nominal.camera.intrinsics is not given");
    zhang_rms = ZhangInit(s.lens, ims, d.camera.width, d.camera.height, c, s.intr, &zhang_images);
    for (int k = 4; k < 9; ++k)
      if (k >= n_intr || Has(c.fixed_intrinsics, IntrinsicName(s.lens, k))) s.intr[k] = 0.0;
    if (!c.quiet)
      std::fprintf(stderr, "init: intrinsics by Zhang's method on %d images (RMS %.4f px): fx %.3f fy %.3f cx %.3f cy %.3f\n",
                   zhang_images, zhang_rms, s.intr[0], s.intr[1], s.intr[2], s.intr[3]);
  }
  // Per-image poses by solvePnP.
  std::vector<Pose> T_ct(ims.size());
  for (size_t i = 0; i < ims.size(); ++i)
    if (!PnP(s.lens, s.intr, ims[i], &T_ct[i]))
      throw SolveError("initialisation: solvePnP failed on the image at stamp " +
                       std::to_string(d.images[ims[i].index].stamp_ns) + " ns");
  s.q.resize(ims.size());
  s.p.resize(ims.size());
  for (size_t i = 0; i < ims.size(); ++i) SetPose(T_ct[i], s.q[i].data(), s.p[i].data());
  int hand_eye_frames = 0;
  if (c.kind == StaticKind::kHandEye) {
    Pose T_base_target, T_tool_cam;
    RobotWorldHandEye(stations, T_ct, &T_base_target, &T_tool_cam);
    SetPose(T_base_target, s.q_bg, s.p_bg);
    SetPose(T_tool_cam, s.q_tc, s.p_tc);
    hand_eye_frames = static_cast<int>(ims.size());
    if (c.robot_poses_estimated)
      for (size_t i = 0; i < ims.size(); ++i) SetPose(stations[i], s.q[i].data(), s.p[i].data());
    if (!c.quiet)
      std::fprintf(stderr, "init: hand-eye / robot-world (Shah) on %d stations: T_tool_cam t = (%.4f %.4f %.4f) m\n",
                   hand_eye_frames, s.p_tc[0], s.p_tc[1], s.p_tc[2]);
  }
  const double t_init = WallSeconds() - t0;

  // Solve; with a robust loss and the noise estimated, a second pass at the estimated sigma (the loss's
  // scale is in sigmas).
  const double sigma_cfg = c.corner_px ? *c.corner_px : d.noise.corner_px;
  double sigma = sigma_cfg;
  LeftQuaternionManifold qm;
  std::vector<std::unique_ptr<ceres::Manifold>> owned;
  Built b;
  ceres::Solver::Summary sum;
  int iterations = 0;
  const int passes = (c.estimate_noise && c.loss.type != LossType::kNone) ? 2 : 1;
  long n_params = 0;
  double sigma_hat = sigma_cfg;
  PixelStats px;
  double sigma_built = sigma;
  // Robot poses estimated: noise of the robot measurements from the configuration or the dataset.
  double sigma_rot = c.robot_rotation_rad ? *c.robot_rotation_rad : d.noise.robot_rotation_rad;
  double sigma_pos = c.robot_position_m ? *c.robot_position_m : d.noise.robot_position_m;
  const double sigma_rot_cfg = sigma_rot, sigma_pos_cfg = sigma_pos;
  int vce_iterations = 0;
  GroupStats vce;
  if (c.robot_poses_estimated && !(sigma_rot > 0 && sigma_pos > 0))
    throw InputError(cfg, "key robot_noise", "robot_poses: estimated needs robot noise > 0 (rotation_rad, position_m)");
  for (int pass = 0; pass < (c.robot_poses_estimated ? 0 : passes); ++pass) {
    owned.clear();
    sigma_built = sigma;
    b = BuildProblem(c, ims, stations, sigma, &s, &qm, &owned);
    sum = RunSolver(&b, c);
    iterations += static_cast<int>(sum.iterations.size()) - 1;
    if (!c.quiet)
      std::fprintf(stderr, "solve: %s pass %d: %d iterations, cost %.6e -> %.6e (%s)\n", method, pass + 1,
                   static_cast<int>(sum.iterations.size()) - 1, sum.initial_cost, sum.final_cost,
                   ceres::TerminationTypeToString(sum.termination_type));
    px = Pixels(b, ims, sigma, c.loss, c, s, stations);
    n_params = b.n_global + (c.kind == StaticKind::kCameraOnly ? 6L * static_cast<long>(ims.size()) : 0L);
    const long dof = 2 * px.corners - n_params;
    if (dof <= 0) throw SolveError(std::string(method) + ": not more residuals than parameters");
    sigma_hat = std::sqrt(px.ss / dof);
    if (c.estimate_noise) sigma = sigma_hat;
  }
  // Robot poses estimated: iterate solve + variance components to their fixed point (every group whose noise is
  // estimated: pixels with noise.estimate_from_residuals, the robot's two with robot_noise.estimate_from_residuals).
  if (c.robot_poses_estimated) {
    for (int it = 0; it < c.max_variance_iterations; ++it) {
      owned.clear();
      sigma_built = sigma;
      b = BuildProblem(c, ims, stations, sigma, &s, &qm, &owned, sigma_rot, sigma_pos);
      sum = RunSolver(&b, c);
      iterations += static_cast<int>(sum.iterations.size()) - 1;
      ++vce_iterations;
      std::vector<Eigen::Matrix<double, 6, 6>> hl;
      std::vector<Eigen::MatrixXd> hg;
      std::vector<RecordJacobian> rec;
      const Eigen::MatrixXd S0 = MarginalInformation(b, c, qm, &hl, &hg, &rec);
      vce = VarianceComponents(rec, hl, hg, S0.ldlt().solve(Eigen::MatrixXd::Identity(S0.rows(), S0.cols())));
      double f[3];
      for (int k = 0; k < 3; ++k) f[k] = vce.red[k] > 0.5 ? std::sqrt(vce.ss[k] / vce.red[k]) : 1.0;
      if (!c.estimate_noise) f[0] = 1.0;
      if (!c.estimate_robot_noise) f[1] = f[2] = 1.0;
      if (!c.quiet)
        std::fprintf(stderr,
                     "solve: hand_eye (robot poses estimated) iteration %d: %d LM iterations; sigma_px %.4f px, robot "
                     "%.4f deg %.3f mm; redundancy %.1f %.1f %.1f\n",
                     it + 1, static_cast<int>(sum.iterations.size()) - 1, sigma, sigma_rot * 180 / M_PI, sigma_pos * 1e3,
                     vce.red[0], vce.red[1], vce.red[2]);
      if (std::abs(f[0] - 1) < 1e-6 && std::abs(f[1] - 1) < 1e-6 && std::abs(f[2] - 1) < 1e-6) break;
      if (it + 1 == c.max_variance_iterations)
        throw SolveError("hand_eye: the variance components did not converge within " +
                         std::to_string(c.max_variance_iterations) + " iterations");
      sigma *= f[0];
      sigma_rot *= f[1];
      sigma_pos *= f[2];
    }
    px = Pixels(b, ims, sigma, c.loss, c, s, stations);
    n_params = b.n_global + 6L * static_cast<long>(ims.size());
    sigma_hat = sigma;
  }
  const long dof = 2 * px.corners + (c.robot_poses_estimated ? 6L * static_cast<long>(ims.size()) : 0L) - n_params;

  // Covariance: the last problem was built with weight 1 / sigma_built; rescaled to the noise stated.
  const double t_cov0 = WallSeconds();
  std::vector<Eigen::Matrix<double, 6, 6>> h_ll;
  std::vector<Eigen::MatrixXd> h_gl;
  const Eigen::MatrixXd S = MarginalInformation(b, c, qm, &h_ll, &h_gl);
  const double sigma_used = c.robot_poses_estimated ? sigma_built : c.estimate_noise ? sigma_hat : sigma_cfg;
  const double scale2 = (sigma_used / sigma_built) * (sigma_used / sigma_built);
  const int ng = b.n_global;
  Eigen::VectorXd dsc(ng);
  for (int k = 0; k < ng; ++k) dsc[k] = S(k, k) > 0 ? 1.0 / std::sqrt(S(k, k)) : 0.0;
  const Eigen::MatrixXd Sn = dsc.asDiagonal() * S * dsc.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Sn);
  const double emin = es.eigenvalues().minCoeff(), emax = es.eigenvalues().maxCoeff();
  std::vector<std::string> tnames;
  for (const auto& g : b.global)
    for (const auto& n : g.tangent_names) tnames.push_back(n);
  if (!(emin > 1e-12 * emax) || dsc.minCoeff() == 0.0) {
    std::string dir;
    for (int k = 0; k < ng; ++k)
      if (std::abs(es.eigenvectors()(k, 0)) > 0.3) dir += " " + tnames[k];
    throw SolveError(std::string(method) + ": the data cannot determine every parameter (weakest direction:" + dir +
                     "); fix some of them or add views");
  }
  const Eigen::MatrixXd cov =
      scale2 * (dsc.asDiagonal() * es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                es.eigenvectors().transpose() * dsc.asDiagonal());
  const double t_cov = WallSeconds() - t_cov0;

  // Result.
  Result r;
  r.method = method;
  r.dataset = d.problem_file;
  for (int k = 0; k < n_intr; ++k)
    AddEstimate(&r, std::string("camera.") + IntrinsicName(s.lens, k), s.intr[k], k < 4 ? "px" : "1");
  if (c.kind == StaticKind::kHandEye) {
    AddPoseEstimates(&r, "T_tool_cam", GetPose(s.q_tc, s.p_tc));
    AddPoseEstimates(&r, "T_base_target", GetPose(s.q_bg, s.p_bg));
  }
  for (auto& e : r.estimates) {
    auto it = std::find(tnames.begin(), tnames.end(), e.name);
    if (it == tnames.end()) {
      e.status = "fixed";
      continue;
    }
    const int k = static_cast<int>(it - tnames.begin());
    e.status = "estimated";
    e.sigma = std::sqrt(std::max(0.0, cov(k, k)));
  }
  r.covariance_names = tnames;
  r.covariance = cov;
  SensorResiduals cr;
  cr.count = px.corners;
  cr.rms = std::sqrt(px.ss / (2.0 * px.corners));
  cr.max = px.max;
  cr.outliers = px.outliers;
  cr.unit = "px";
  cr.normalized_rms = cr.rms / sigma_used;
  r.residuals["camera"] = cr;
  r.variance_factor = (sigma_hat / sigma_cfg) * (sigma_hat / sigma_cfg);

  YAML::Node noise;
  noise["corner_px"] = sigma_used;
  noise["source"] = c.robot_poses_estimated && c.estimate_noise
                        ? "variance component with the robot's (sigma^2 = ss / redundancy, iterated)"
                    : c.estimate_noise ? "estimated from the residuals: sqrt(sum |e|^2 / (2 N - n))"
                                     : (c.corner_px ? "configured (noise.corner_px of the configuration)"
                                                    : "configured (noise.corner_px of the dataset)");
  noise["corner_px_estimated"] = sigma_hat;
  noise["corner_px_configured"] = sigma_cfg;
  noise["corners"] = px.corners;
  noise["parameters"] = n_params;
  noise["degrees_of_freedom"] = dof;
  noise["note"] = "sigma of every estimate = sqrt(diag((J^T J)^-1)) * corner_px, per-image poses marginalised; "
                  "the toolbox's *_error values are about 3 of these";
  if (c.robot_poses_estimated) {
    YAML::Node rn;
    rn["rotation_rad"] = sigma_rot;
    rn["position_m"] = sigma_pos;
    rn["rotation_rad_configured"] = sigma_rot_cfg;
    rn["position_m_configured"] = sigma_pos_cfg;
    rn["source"] = c.estimate_robot_noise ? "variance components (Helmert): sigma_k^2 = ss_k / redundancy_k, iterated"
                                          : "configured";
    rn["redundancy"] = YAML::Node(YAML::NodeType::Sequence);
    for (double v : vce.red) rn["redundancy"].push_back(v);
    rn["redundancy"].SetStyle(YAML::EmitterStyle::Flow);
    rn["redundancy_groups"] = "[corner pixels, robot rotation, robot position]";
    rn["iterations"] = vce_iterations;
    noise["robot"] = rn;
    noise["note"] = "sigma of every estimate = sqrt(diag(H^-1)) of the residuals whitened by the noise figures above "
                    "(station poses marginalised)";
    // Robot residuals (estimated station pose against the measured one).
    SensorResiduals rr;
    double ssr = 0, ssp = 0, mx = 0;
    for (size_t i = 0; i < ims.size(); ++i) {
      const Pose Ti = GetPose(s.q[i].data(), s.p[i].data());
      const Eigen::Vector3d er = LogQ(Eigen::Quaterniond(stations[i].q.conjugate() * Ti.q));
      ssr += er.squaredNorm();
      ssp += (Ti.p - stations[i].p).squaredNorm();
      mx = std::max(mx, (Ti.p - stations[i].p).norm());
    }
    rr.count = static_cast<long>(ims.size());
    rr.rms = std::sqrt(ssp / (3.0 * ims.size()));
    rr.max = mx;
    rr.unit = "m";
    rr.normalized_rms = std::sqrt((ssp / (sigma_pos * sigma_pos) + ssr / (sigma_rot * sigma_rot)) / (6.0 * ims.size()));
    r.residuals["robot"] = rr;
    YAML::Node rot;
    rot["rms_rad"] = std::sqrt(ssr / (3.0 * ims.size()));
    r.extra["robot_rotation_residuals"] = rot;
  }
  r.extra["noise"] = noise;
  YAML::Node images;
  for (size_t i = 0; i < ims.size(); ++i) {
    YAML::Node n;
    n["stamp_ns"] = d.images[ims[i].index].stamp_ns;
    n["corners"] = static_cast<int>(ims[i].X.size());
    n["rms_px"] = px.image_rms[i];
    if (c.kind == StaticKind::kCameraOnly) n["T_cam_target"] = PoseNode(GetPose(s.q[i].data(), s.p[i].data()));
    images.push_back(n);
  }
  r.extra["images"] = images;
  // Projection uncertainty (camera_only): mrcal's mean-frames propagation, and beside it the intrinsics-only
  // figure of the same grid.
  if (c.kind == StaticKind::kCameraOnly && c.projection_uncertainty && !b.global.empty()) {
    const double t_pu0 = WallSeconds();
    std::vector<Eigen::Vector3d> p_ct;
    for (size_t i = 0; i < ims.size(); ++i) p_ct.emplace_back(s.p[i][0], s.p[i][1], s.p[i][2]);
    const Eigen::MatrixXd cov_g = cov.topLeftCorner(b.global[0].free.size(), b.global[0].free.size());
    const ProjectionUncertaintyGrid g = ComputeProjectionUncertainty(
        s.lens, s.intr, d.camera.width, d.camera.height, *c.projection_uncertainty,
        MeanFramesCovariance(s.lens, s.intr, b.global[0].free, cov_g, h_ll, h_gl, p_ct, scale2),
        "intrinsics and every board pose, sigma_px = noise.corner_px; the point mapped through the mean of the "
        "board-pose perturbations (mrcal 2.2's method)");
    const ProjectionUncertaintyGrid gi = ComputeProjectionUncertainty(
        s.lens, s.intr, d.camera.width, d.camera.height, *c.projection_uncertainty,
        IntrinsicsOnlyCovariance(s.lens, s.intr, tnames, cov), "intrinsics only");
    YAML::Node pu = ProjectionUncertaintySummary(g, "");
    YAML::Node io;
    io["centre"] = gi.centre;
    io["mean"] = gi.mean;
    io["worst"] = gi.max;
    io["note"] = "the point held fixed in the camera frame, intrinsics covariance alone (what a joint result gives)";
    pu["intrinsics_only"] = io;
    pu["time_s"] = WallSeconds() - t_pu0;
    pu["grid_rows"] = ProjectionUncertaintyGridNode(g);
    r.extra["projection_uncertainty"] = pu;
  }
  YAML::Node solver;
  solver["problem"] = method;
  solver["lens_model"] = LensModelName(s.lens);
  solver["images_used"] = static_cast<int>(ims.size());
  solver["images_skipped_fewer_than_4_corners"] = skipped_few;
  solver["iterations"] = iterations;
  solver["passes"] = passes;
  solver["termination"] = ceres::TerminationTypeToString(sum.termination_type);
  solver["message"] = sum.message;
  solver["final_cost"] = sum.final_cost;
  solver["loss"] = LossName(c.loss.type);
  solver["loss_scale_sigmas"] = c.loss.scale;
  solver["robot_poses"] = c.kind != StaticKind::kHandEye ? "not used"
                          : c.robot_poses_estimated ? "estimated per station (measurements with noise robot_noise)"
                                                    : "taken as exact (stations)";
  solver["init_intrinsics"] = c.nominal_intrinsics ? "nominal (configuration)" : "Zhang (cv::calibrateCamera)";
  solver["zhang_images"] = zhang_images;
  solver["zhang_rms_px"] = zhang_rms;
  solver["hand_eye_init_stations"] = hand_eye_frames;
  solver["covariance_method"] = HasLocalPoses(c) ? "dense Schur complement over the 6x6 per-image pose blocks"
                                                  : "dense inverse of the information";
  solver["information_condition_scaled"] = emax / emin;
  YAML::Node times;
  times["initialisation_s"] = t_init;
  times["covariance_s"] = t_cov;
  times["total_s"] = WallSeconds() - t0;
  solver["times"] = times;
  r.solver = solver;
  return r;
}

}  // namespace rigcal
