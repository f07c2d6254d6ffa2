// camera_only with several cameras (conventions and stages in rigcal/solver/camera_rig.h), on the problem layer:
// the block table, the block-diagonal Schur elimination of the per-instant board poses, the observability path and
// the result builder shared with the one-camera solve.
#include "rigcal/solver/camera_rig.h"

#include <ceres/ceres.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/pose.h"
#include "rigcal/core/progress.h"
#include "rigcal/models/camera.h"
#include "rigcal/problem/common.h"
#include "rigcal/problem/information.h"
#include "rigcal/problem/observability.h"
#include "rigcal/problem/problem.h"
#include "rigcal/problem/result_builder.h"
#include "rigcal/problem/time_correlation.h"
#include "rigcal/residuals/station_residual.h"
#include "rigcal/solver/calib_state.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "rigcal/solver/solver_options.h"

namespace rigcal {

namespace {

// As the one-camera solve: a direction of the scaled information below this fraction of the largest eigenvalue is
// one the data cannot determine.
constexpr double kUnobservableRatio = 1e-12;

std::string PoseName(int k) { return "T_cam0_cam" + std::to_string(k); }

struct RigState {
  std::vector<std::array<double, 9>> intr;              // per camera
  std::vector<std::array<double, 4>> q_0k;              // per camera (camera 0's unused)
  std::vector<std::array<double, 3>> p_0k;
  // Per instant: camera_only T_cam0_target; hand_eye with robot_poses: estimated the station T_base_tool_i.
  std::vector<std::array<double, 4>> q;
  std::vector<std::array<double, 3>> p;
  std::array<double, 4> q_x{0, 0, 0, 1}, q_z{0, 0, 0, 1};  // hand_eye: X, Z (HandEyeRig)
  std::array<double, 3> p_x{0, 0, 0}, p_z{0, 0, 0};
  std::array<double, 2> warp{0.0, 0.0};                 // target.warp_x, _y (m), with target_warp: estimate
  std::vector<std::array<double, 2>> dpt;               // per target point id: its offset in the plane (m)
};

// The rig's problem kind: camera_only (board poses per instant) or hand_eye (the robot's stations).
struct RigKind {
  bool hand_eye = false;
  bool stations_estimated = false;  // hand_eye with robot_poses: estimated
  HandEyeRig rig;
  std::vector<Pose> station;        // per instant: the measured T_base_tool (hand_eye)
};

// One image of camera k in the joint problem: its instant and its inlier corners.
struct RigImage {
  int camera = 0;
  int instant = 0;
  const CameraOnlyImage* image = nullptr;
  std::vector<int> ids;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> uv;
};

Pose CameraTargetOf(const RigKind& kind, const RigState& s, const RigImage& im) {
  Pose T_0t = GetPose(s.q[im.instant].data(), s.p[im.instant].data());
  if (kind.hand_eye) {
    const Pose T_bt = kind.stations_estimated ? T_0t : kind.station[im.instant];
    T_0t = CameraFromTarget(kind.rig.Station(T_bt), GetPose(s.q_x.data(), s.p_x.data()),
                            GetPose(s.q_z.data(), s.p_z.data()));
  }
  if (im.camera == 0) return T_0t;
  return GetPose(s.q_0k[im.camera].data(), s.p_0k[im.camera].data()).Inverse() * T_0t;
}

// u_pred - u_meas (px) of corner j of `im` (inliers and outliers alike); infinite when it does not project.
// With a warp (null: flat), the target point bent as the solve bends it; with an offset (null: none), moved by it in
// the target's plane (RefinedCorner).
Eigen::Vector2d CornerError(LensModel lens, const double* intr, const Pose& T_ct, const Eigen::Vector3d& X,
                            const Eigen::Vector2d& uv, const BoardWarp& extent, const double* warp,
                            const double* offset) {
  double u[2];
  Eigen::Vector3d Xb = warp ? extent.Bend(X, warp) : X;
  if (offset) {
    Xb.x() += offset[0];
    Xb.y() += offset[1];
  }
  if (!Project(lens, intr, Eigen::Vector3d(T_ct * Xb), u))
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  return Eigen::Vector2d(u[0] - uv.x(), u[1] - uv.y());
}

// target_points: a point gets an offset when its corners (inliers, all cameras) number at least this: about 40
// corners determine an offset to a tenth of the corner noise's footprint on the board.
constexpr int kMinPointCorners = 40;

std::string PointName(int id) { return "target.point" + std::to_string(id); }

// The ids of the target's points that target_points refines (those seen at least kMinPointCorners times), or none
// and *why: a planar target (z = 0) that spans its x and y axes, of camera_only, with at least 4 such points.
std::vector<int> RefinablePoints(const Dataset& d, bool hand_eye, const std::vector<RigImage>& ims, std::string* why) {
  const std::vector<Eigen::Vector3d>& pts = d.target.points;
  if (hand_eye) {
    *why = "hand_eye: the target's points as given";
    return {};
  }
  BoardWarp extent;
  if (FirstPointOffPlane(pts, 1e-12) >= 0 || !BoardWarp::Of(pts, &extent)) {  // as TargetWarpExtent
    *why = "refined points need a planar target that spans its x and y axes (z = 0 in its frame; " + d.problem_file +
           "); the points taken as given";
    return {};
  }
  std::vector<int> count(pts.size(), 0);
  for (const RigImage& im : ims)
    for (int id : im.ids) ++count[id];
  std::vector<int> ids;
  for (size_t id = 0; id < pts.size(); ++id)
    if (count[id] >= kMinPointCorners) ids.push_back(static_cast<int>(id));
  if (ids.size() < 4) {
    *why = "fewer than 4 of the target's points are seen " + std::to_string(kMinPointCorners) +
           " times or more; the points taken as given";
    return {};
  }
  return ids;
}

// result.yaml target_refinement: the choice and both candidates (BIC as warp_selection:).
YAML::Node RefinementNode(const ModelScore& nominal, const ModelScore& refined, bool selected, bool chose) {
  YAML::Node n;
  n["chosen"] = chose ? "refined (each point's offset in the target's plane estimated)" : "nominal";
  n["criterion"] = selected ? "BIC = chi2 / sigma^2 + parameters * ln(rows) of the joint solve on the same corners, "
                              "sigma^2 = chi2 / (rows - parameters) of the refined model; the lower wins"
                            : "target_points: estimate";
  n["nominal"] = CandidateNode(nominal, "rms_whitened");
  n["refined"] = CandidateNode(refined, "rms_whitened");
  n["bic_nominal_minus_refined"] = nominal.bic - refined.bic;
  return n;
}

// The refined target: target_points_refined.csv (the dataset's points file's columns, each refined point moved by
// its offset, the others as given), target_point_offsets.csv (each refined point's offset and its sigma) and their
// summary under *node.
void RefinedPointsOutput(const Dataset& d, const std::vector<bool>& refined, const RigState& s, const Marginal& m,
                         double scale2, YAML::Node* node, std::map<std::string, std::string>* files) {
  std::map<std::string, int> t;
  for (size_t k = 0; k < m.tangent_names.size(); ++k) t[m.tangent_names[k]] = static_cast<int>(k);
  const int n_refined = static_cast<int>(std::count(refined.begin(), refined.end(), true));
  std::string csv = "#id [],x [m],y [m],z [m]\n";
  std::string off = "#id [],dx [m],dy [m],sigma_dx [m],sigma_dy [m]\n";
  char buf[160];
  double ss = 0.0, worst = 0.0, sig = 0.0;
  for (size_t id = 0; id < d.target.points.size(); ++id) {
    Eigen::Vector3d X = d.target.points[id];
    if (refined[id]) {
      X.x() += s.dpt[id][0];
      X.y() += s.dpt[id][1];
      const double o2 = s.dpt[id][0] * s.dpt[id][0] + s.dpt[id][1] * s.dpt[id][1];
      ss += o2;
      worst = std::max(worst, std::sqrt(o2));
      double sd[2] = {0.0, 0.0};
      for (int e = 0; e < 2; ++e) {
        const auto it = t.find(PointName(static_cast<int>(id)) + (e == 0 ? ".dx" : ".dy"));
        if (it != t.end()) sd[e] = std::sqrt(std::max(0.0, m.cov(it->second, it->second) * scale2));
        sig += sd[e];
      }
      std::snprintf(buf, sizeof buf, "%zu,%.9f,%.9f,%.3e,%.3e\n", id, s.dpt[id][0], s.dpt[id][1], sd[0], sd[1]);
      off += buf;
    }
    std::snprintf(buf, sizeof buf, "%zu,%.9f,%.9f,%.9f\n", id, X.x(), X.y(), X.z());
    csv += buf;
  }
  (*files)["target_points_refined.csv"] = csv;
  (*files)["target_point_offsets.csv"] = off;
  const double n = n_refined;
  YAML::Node& o = *node;
  o["points_refined"] = n_refined;
  o["points_given"] = static_cast<int>(d.target.points.size()) - n_refined;
  o["min_corners_per_point"] = kMinPointCorners;
  o["offset_rms_m"] = std::sqrt(ss / n);
  o["offset_max_m"] = worst;
  o["offset_sigma_mean_m"] = sig / (2.0 * n);
  o["gauge"] = "the refined points' mean offset, turn and stretch held at 0 (the nominal target's position, "
               "orientation and mean scale: the board's printed size sets the rig's scale)";
  o["file"] = "target_points_refined.csv (the points file's columns: id, x, y, z in m, target frame)";
  o["offsets_file"] = "target_point_offsets.csv (id, dx, dy, sigma_dx, sigma_dy in m, target frame; the sigmas the "
                      "model's, not widened for time correlation)";
}

}  // namespace

Result SolveCameraRig(const Dataset& d, const StaticConfig& c, std::string* residuals_csv) {
  const double t0 = WallSeconds();
  const int n_cam = d.camera_count();
  RigKind kind;
  kind.hand_eye = c.kind == StaticKind::kHandEye;
  kind.stations_estimated = kind.hand_eye && c.robot_poses_estimated;
  kind.rig = HandEyeRigOf(d.rig);
  const char* method = kind.hand_eye ? "hand_eye" : "camera_only";
  // ---- stage 1: each camera alone ----
  std::vector<CameraOnlySolution> sol(n_cam);
  std::vector<Result> solo(n_cam);
  for (int k = 0; k < n_cam; ++k) {
    StaticConfig ck = c;
    if (n_cam > 1) {  // stage 1's sigmas are not reported: the rig's covariance has the check
      ck.projection_uncertainty.reset();
      ck.time_correlation.enabled = false;
    }  // one camera (target_points): its solve alone is the result when the points stay as given
    if (k > 0) {
      ck.nominal_intrinsics.reset();  // nominal.camera.intrinsics is camera 0's
      // hand_eye intrinsics: fixed holds given intrinsics: camera k's are its dataset's nominal ones, or none.
      if (!ck.estimate_intrinsics && !ck.intrinsics_from_dataset) {
        const auto& nk = d.camera_spec(k).nominal_intrinsics;
        if (!nk)
          throw InputError(c.file.empty() ? std::string("hand_eye configuration") : c.file, "key intrinsics",
                           "'fixed' holds nominal.camera.intrinsics, which are camera 0's; camera " +
                               std::to_string(k) + " has no intrinsics to hold (problem.yaml more_cameras[" +
                               std::to_string(k - 1) + "].nominal_intrinsics): give them there, or use intrinsics: "
                               "dataset (held where the dataset has them, estimated otherwise) or estimate");
        ck.nominal_intrinsics = Eigen::VectorXd(nk->values);
        ck.intrinsics_source = "held at the dataset's more_cameras[" + std::to_string(k - 1) +
                               "].nominal_intrinsics (" + nk->source + ")";
      }
    }
    if (!c.quiet) std::fprintf(stderr, "solve: %s, camera %d of %d alone (%s)\n", method, k, n_cam,
                               d.camera_spec(k).detections_file.c_str());
    Dataset dk = d.CameraAlone(k);
    if (kind.hand_eye) {  // the robot's stations with each camera
      dk.robot = d.robot;
      dk.robot_discrete = d.robot_discrete;
      dk.robot_file = d.robot_file;
    }
    solo[k] = SolveStatic(dk, ck, n_cam == 1 ? residuals_csv : nullptr, &sol[k]);
  }
  const double t_stage1 = WallSeconds() - t0;

  // ---- stage 2: instants, T_cam0_camk, board poses ----
  std::map<int64_t, int> instant_of;
  std::vector<int64_t> instant_stamp;
  std::vector<RigImage> ims;
  for (int k = 0; k < n_cam; ++k)
    for (const CameraOnlyImage& im : sol[k].images) {
      RigImage ri;
      ri.camera = k;
      ri.image = &im;
      for (size_t j = 0; j < im.points.size(); ++j)
        if (!im.outlier[j]) {
          ri.ids.push_back(im.ids[j]);
          ri.points.push_back(im.points[j]);
          ri.uv.push_back(im.uv[j]);
        }
      auto it = instant_of.find(im.stamp_ns);
      if (it == instant_of.end()) {
        it = instant_of.emplace(im.stamp_ns, static_cast<int>(instant_stamp.size())).first;
        instant_stamp.push_back(im.stamp_ns);
        kind.station.push_back(im.T_base_tool);
      }
      ri.instant = it->second;
      ims.push_back(std::move(ri));
    }
  const int n_inst = static_cast<int>(instant_stamp.size());
  RigState s;
  s.intr.resize(n_cam);
  s.q_0k.assign(n_cam, {0, 0, 0, 1});
  s.p_0k.assign(n_cam, {0, 0, 0});
  s.q.resize(n_inst);
  s.p.resize(n_inst);
  std::map<int64_t, Pose> cam0_at;
  for (const CameraOnlyImage& im : sol[0].images) cam0_at[im.stamp_ns] = im.T_cam_target;
  std::vector<int> shared(n_cam, 0);
  shared[0] = static_cast<int>(sol[0].images.size());
  for (int k = 0; k < n_cam; ++k) {
    for (int e = 0; e < 9; ++e) s.intr[k][e] = sol[k].intrinsics[e];
    if (k == 0) continue;
    std::vector<Pose> rel;
    for (const CameraOnlyImage& im : sol[k].images) {
      const auto it = cam0_at.find(im.stamp_ns);
      if (it != cam0_at.end()) rel.push_back(it->second * im.T_cam_target.Inverse());
    }
    shared[k] = static_cast<int>(rel.size());
    if (kind.hand_eye) {  // the robot ties the cameras together: T_cam0_camk = X_0^-1 X_k from their solves alone
      SetPose(sol[0].X.Inverse() * sol[k].X, s.q_0k[k].data(), s.p_0k[k].data());
      if (!c.quiet) {
        const Pose T = GetPose(s.q_0k[k].data(), s.p_0k[k].data());
        std::fprintf(stderr, "init: %s from the cameras' %s alone: t = (%.5f %.5f %.5f) m, |r| %.4f deg\n",
                     PoseName(k).c_str(), kind.rig.x_name.c_str(), T.p.x(), T.p.y(), T.p.z(),
                     T.RotVec().norm() * 180 / M_PI);
      }
      continue;
    }
    if (rel.empty())
      throw InputError(d.problem_file, "key more_cameras[" + std::to_string(k - 1) + "].detections",
                       "camera " + std::to_string(k) + " has no image (with >= 4 corners) at the stamp of one of "
                       "camera 0's: the cameras are tied together by the instants both see the target (images of "
                       "one instant share one stamp)");
    SetPose(MeanPose(rel), s.q_0k[k].data(), s.p_0k[k].data());
    if (!c.quiet) {
      const Pose T = GetPose(s.q_0k[k].data(), s.p_0k[k].data());
      std::fprintf(stderr, "init: %s from %d shared instants: t = (%.5f %.5f %.5f) m, |r| %.4f deg\n",
                   PoseName(k).c_str(), shared[k], T.p.x(), T.p.y(), T.p.z(), T.RotVec().norm() * 180 / M_PI);
    }
  }
  SetPose(sol[0].X, s.q_x.data(), s.p_x.data());
  SetPose(sol[0].Z, s.q_z.data(), s.p_z.data());
  if (kind.hand_eye) {  // each station (used when estimated) starts at the robot's measurement
    for (int i = 0; i < n_inst; ++i) SetPose(kind.station[i], s.q[i].data(), s.p[i].data());
  } else {  // each instant's board pose from the first camera that sees it
    std::vector<bool> has_pose(n_inst, false);
    for (const RigImage& im : ims) {
      if (has_pose[im.instant]) continue;
      const Pose T_0t = im.camera == 0 ? im.image->T_cam_target
                                       : GetPose(s.q_0k[im.camera].data(), s.p_0k[im.camera].data()) *
                                             im.image->T_cam_target;
      SetPose(T_0t, s.q[im.instant].data(), s.p[im.instant].data());
      has_pose[im.instant] = true;
    }
  }

  // The board's warp starts from the cameras' own (those whose solve alone chose it).
  int n_warped = 0;
  for (int k = 0; k < n_cam; ++k)
    if (sol[k].warped) {
      for (int e = 0; e < 2; ++e) s.warp[e] += sol[k].warp[e];
      ++n_warped;
    }
  for (int e = 0; e < 2 && n_warped > 0; ++e) s.warp[e] /= n_warped;

  // ---- stage 3: one problem (with target_warp: auto, flat and warped, chosen by BIC) ----
  std::vector<LensModel> lens(n_cam);
  for (int k = 0; k < n_cam; ++k) lens[k] = sol[k].lens;
  BoardWarp extent;
  std::string no_warp;  // target_warp: auto on a target the warp does not apply to: why
  // One camera: its solve alone made the warp's choice.
  const bool estimate_warp =
      c.estimate_warp && TargetWarpExtent(d, c, &extent, &no_warp) && (n_cam > 1 || sol[0].warped);
  // target_points: the points that get an offset (seen at least kMinPointCorners times), or why none does.
  std::vector<int> refine_ids;
  std::string no_refine;
  if (c.estimate_points) refine_ids = RefinablePoints(d, kind.hand_eye, ims, &no_refine);
  if (!refine_ids.empty() || !no_refine.empty()) s.dpt.assign(d.target.points.size(), {0.0, 0.0});
  std::vector<bool> point_refined(d.target.points.size(), false);  // by id: in refine_ids
  for (int id : refine_ids) point_refined[id] = true;
  if (c.estimate_points && !c.select_points && refine_ids.empty())
    throw InputError(c.file, "key target_points", "estimate: " + no_refine);
  if (n_cam == 1 && refine_ids.empty()) {  // one camera, its points as given: its own solve's result
    if (!no_refine.empty()) {
      solo[0].extra["target_refinement"]["chosen"] = "nominal";
      solo[0].extra["target_refinement"]["reason"] = no_refine;
    }
    return solo[0];
  }
  // The problem on state `st`, the target bent by st->warp when `warped`, its points moved by st->dpt when
  // `refined`, solved.
  const auto solve_rig = [&](RigState* st, bool warped, bool refined, ceres::Solver::Summary* summary) {
    auto pb = std::make_unique<Problem>();
    if (!kind.hand_eye || kind.stations_estimated)
      for (int i = 0; i < n_inst; ++i) {
        const char* what = kind.hand_eye ? "station_pose" : "image_pose";
        pb->AddNuisance(std::string(what) + ".rotation", st->q[i].data(), 4, ManifoldKind::kQuaternion);
        pb->AddNuisance(std::string(what) + ".translation", st->p[i].data(), 3, ManifoldKind::kVector);
      }
    if (kind.hand_eye)
      for (const std::string& pn : {kind.rig.x_name, kind.rig.z_name}) {
        const bool x = pn == kind.rig.x_name;
        pb->AddCalibration(pn + ".rotation", x ? st->q_x.data() : st->q_z.data(), 4, ManifoldKind::kQuaternion,
                           {pn + ".rx", pn + ".ry", pn + ".rz"});
        pb->AddCalibration(pn + ".translation", x ? st->p_x.data() : st->p_z.data(), 3, ManifoldKind::kVector,
                           {pn + ".tx", pn + ".ty", pn + ".tz"});
      }
    for (int k = 0; k < n_cam; ++k) {
      const std::string pre = CameraPrefix(k);
      std::vector<std::string> names;
      for (int e = 0; e < 9; ++e) names.push_back(pre + "camera." + IntrinsicName(lens[k], e));
      ParamBlock& b =
          pb->AddCalibration(pre + "camera.intrinsics", st->intr[k].data(), 9, ManifoldKind::kVector, names);
      for (int e = 0; e < 9; ++e)
        if (sol[k].held[e]) pb->table().Fix(&b, e);
      if (k == 0) continue;
      const std::string pn = PoseName(k);
      pb->AddCalibration(pn + ".rotation", st->q_0k[k].data(), 4, ManifoldKind::kQuaternion,
                         {pn + ".rx", pn + ".ry", pn + ".rz"});
      pb->AddCalibration(pn + ".translation", st->p_0k[k].data(), 3, ManifoldKind::kVector,
                         {pn + ".tx", pn + ".ty", pn + ".tz"});
    }
    if (warped)
      pb->AddCalibration("target.warp", st->warp.data(), 2, ManifoldKind::kVector, {"target.warp_x", "target.warp_y"});
    if (refined) {
      std::vector<Eigen::Vector3d> gauge_points;
      std::vector<double*> gauge_blocks;
      for (int id : refine_ids) {
        const std::string pn = PointName(id);
        pb->AddCalibration(pn, st->dpt[id].data(), 2, ManifoldKind::kVector, {pn + ".dx", pn + ".dy"});
        gauge_points.push_back(d.target.points[id]);
        gauge_blocks.push_back(st->dpt[id].data());
      }
      pb->AddResidual(new RefinedPointsGauge(gauge_points), gauge_blocks, Family::kPrior, 0);
    }
    for (size_t n = 0; n < ims.size(); ++n) {
      const RigImage& im = ims[n];
      const double sigma = sol[im.camera].corner_px;
      const int idx = static_cast<int>(n);
      double* q0t = st->q[im.instant].data();
      double* p0t = st->p[im.instant].data();
      double* intr = st->intr[im.camera].data();
      // The image's corners in one residual block; with refined points, those of each refined point in a block of
      // their own with its offset (RefinedCornerResidual), the others in the image's block.
      std::vector<Eigen::Vector3d> pts;
      std::vector<Eigen::Vector2d> uvs;
      for (size_t j = 0; j < im.points.size(); ++j) {
        if (!(refined && point_refined[im.ids[j]])) {
          pts.push_back(im.points[j]);
          uvs.push_back(im.uv[j]);
          continue;
        }
        RefinedCorner rc{lens[im.camera], im.points[j], im.uv[j], 1.0 / sigma, c.loss, extent};
        std::vector<double*> blocks = {q0t, p0t};
        if (im.camera > 0) {
          blocks.push_back(st->q_0k[im.camera].data());
          blocks.push_back(st->p_0k[im.camera].data());
        }
        blocks.push_back(intr);
        if (warped) blocks.push_back(st->warp.data());
        blocks.push_back(st->dpt[im.ids[j]].data());
        pb->AddResidual(RefinedCornerResidual::Create(rc, im.camera > 0, warped), blocks, Family::kCorners, idx);
      }
      if (pts.empty()) continue;
      if (kind.hand_eye) {
        TargetCorners tc = MakeTargetCorners(lens[im.camera], std::move(pts), std::move(uvs), sigma, c.loss);
        tc.extent = extent;
        RigStationResidual::Layout layout;
        layout.station_variable = kind.stations_estimated;
        layout.eye_to_hand = kind.rig.eye_to_hand;
        layout.camera_pose = im.camera > 0;
        layout.warped = warped;
        const std::vector<double*> blocks = RigStationResidual::InLayout<double*>(
            layout, {q0t, p0t, st->q_x.data(), st->p_x.data(), st->q_z.data(), st->p_z.data(),
                     st->q_0k[im.camera].data(), st->p_0k[im.camera].data(), intr, st->warp.data()});
        pb->AddResidual(
            RigStationResidual::Create(std::move(tc), kind.rig.Station(kind.station[im.instant]), layout), blocks,
            Family::kCorners, idx);
      } else if (warped) {
        TargetCorners tc = MakeTargetCorners(lens[im.camera], std::move(pts), std::move(uvs), sigma, c.loss);
        tc.extent = extent;
        if (im.camera == 0)
          pb->AddResidual(WarpedBoardPoseResidual::Create(std::move(tc)), {q0t, p0t, intr, st->warp.data()},
                          Family::kCorners, idx);
        else
          pb->AddResidual(WarpedRigBoardPoseResidual::Create(std::move(tc)),
                          {q0t, p0t, st->q_0k[im.camera].data(), st->p_0k[im.camera].data(), intr, st->warp.data()},
                          Family::kCorners, idx);
      } else if (im.camera == 0) {
        pb->AddResidual(BoardPoseResidual::Create(lens[0], std::move(pts), std::move(uvs), sigma, c.loss),
                        {q0t, p0t, intr}, Family::kCorners, idx);
      } else {
        pb->AddResidual(RigBoardPoseResidual::Create(lens[im.camera], std::move(pts), std::move(uvs), sigma, c.loss),
                        {q0t, p0t, st->q_0k[im.camera].data(), st->p_0k[im.camera].data(), intr},
                        Family::kCorners, idx);
      }
    }
    if (kind.stations_estimated)  // each station's robot rows once, whichever cameras see it
      for (int i = 0; i < n_inst; ++i)
        pb->AddResidual(StationMeasurementResidual::Create(kind.station[i], sol[0].robot_rotation_rad,
                                                           sol[0].robot_position_m),
                        {st->q[i].data(), st->p[i].data()}, Family::kRobotPose, i);
    pb->Finalize();
    // As static_problems.cc's RunSolver: Schur elimination of the per-instant poses, dense without them.
    *summary = SolveWithSolverKeys(c, pb->num_nuisance() > 0 ? ceres::SPARSE_SCHUR : ceres::DENSE_QR, &pb->ceres());
    if (!c.quiet)
      std::fprintf(stderr, "solve: %s, %d camera%s%s%s: %d %s, %zu images, %d iterations, cost "
                   "%.6e -> %.6e (%s)\n", method, n_cam, n_cam > 1 ? "s together" : "", warped ? " (target warped)" : "",
                   refined ? " (target points refined)" : "", n_inst,
                   kind.hand_eye ? "stations" : "instants", ims.size(),
                   static_cast<int>(summary->iterations.size()) - 1, summary->initial_cost, summary->final_cost,
                   ceres::TerminationTypeToString(summary->termination_type));
    if (summary->termination_type == ceres::FAILURE)
      throw SolveError(std::string(method) + " (several cameras): the solver failed: " + summary->message);
    return pb;
  };
  const bool select = estimate_warp && c.select_warp && n_cam > 1;
  RigState s_flat;
  if (select) s_flat = s;  // the flat candidate's start
  ceres::Solver::Summary sum;
  std::unique_ptr<Problem> pb = solve_rig(&s, estimate_warp, false, &sum);
  bool warped = estimate_warp;
  YAML::Node warp_selection;
  if (!no_warp.empty()) warp_selection = WarpNotApplicableNode(no_warp);
  if (select) {
    // BIC on the same corners, each camera's whitened by its own noise: ss = chi2 = 2 * final cost.
    ceres::Solver::Summary sum_flat;
    const std::unique_ptr<Problem> pb_flat = solve_rig(&s_flat, false, false, &sum_flat);
    ModelScore k[2];  // [flat, warped]
    k[0] = {pb_flat->num_calibration() + pb_flat->num_nuisance(), sum_flat.num_residuals, 2.0 * sum_flat.final_cost};
    k[1] = {pb->num_calibration() + pb->num_nuisance(), sum.num_residuals, 2.0 * sum.final_cost};
    ScoreByBic(k);
    warped = k[1].bic < k[0].bic;
    if (!c.quiet)
      std::fprintf(stderr, "solve: target: %s (BIC flat %.1f, warped %.1f; warp %.3f %.3f mm)\n",
                   warped ? "warped" : "flat", k[0].bic, k[1].bic, s.warp[0] * 1e3, s.warp[1] * 1e3);
    warp_selection = WarpSelectionNode(
        k[0], k[1], s.warp.data(),
        "BIC = chi2 / sigma^2 + parameters * ln(rows) of the joint solve on the same corners (each camera's "
        "whitened by its noise), sigma^2 = chi2 / (rows - parameters) of the warped model; the lower wins",
        "rms_whitened");
    if (!warped) {  // solved again on `s` (pb_flat points into s_flat), from the flat optimum
      s = s_flat;
      pb = solve_rig(&s, false, false, &sum);
    }
  }
  // target_points: the refined points (on the chosen warp) against the nominal ones, by BIC with auto.
  bool refined = false;
  YAML::Node refinement;
  if (!refine_ids.empty()) {
    RigState s_ref = s;
    ceres::Solver::Summary sum_ref;
    std::unique_ptr<Problem> pb_ref = solve_rig(&s_ref, warped, true, &sum_ref);
    // Parameters: the 2 offsets of each refined point less the gauge's 4 rows.
    ModelScore k[2];  // [nominal, refined]
    k[0] = {pb->num_calibration() + pb->num_nuisance(), sum.num_residuals, 2.0 * sum.final_cost};
    k[1] = {pb_ref->num_calibration() + pb_ref->num_nuisance() - 4, sum.num_residuals, 2.0 * sum_ref.final_cost};
    ScoreByBic(k);
    refined = !c.select_points || k[1].bic < k[0].bic;
    if (!c.quiet)
      std::fprintf(stderr, "solve: target points: %s (BIC nominal %.1f, refined %.1f; %zu points)\n",
                   refined ? "refined" : "nominal", k[0].bic, k[1].bic, refine_ids.size());
    refinement = RefinementNode(k[0], k[1], c.select_points, refined);
    if (refined) {  // solved again on `s` (pb_ref points into s_ref), from the refined optimum
      s = s_ref;
      pb = solve_rig(&s, warped, true, &sum);
    }
  } else if (!no_refine.empty()) {
    refinement["chosen"] = "nominal";
    refinement["reason"] = no_refine;
  }
  if (n_cam == 1 && !refined) {  // one camera with its points as given: its own solve's result
    if (refinement) solo[0].extra["target_refinement"] = refinement;
    return solo[0];
  }
  const int iterations = static_cast<int>(sum.iterations.size()) - 1;
  const double* warp = warped ? s.warp.data() : nullptr;
  // Point id's offset in the solution (null: the point as given).
  const auto offset_of = [&](int id) { return refined && point_refined[id] ? s.dpt[id].data() : nullptr; };

  // ---- covariance and result ----
  const double t_cov0 = WallSeconds();
  InformationOptions io;
  io.elimination = pb->num_nuisance() > 0 ? Elimination::kBlockDiagonal : Elimination::kNone;
  io.block = 6;
  io.threads = 1;
  io.throw_on_failed_evaluation = true;
  const Information info = ComputeInformation(*pb, io);
  Marginal m = Marginalise(info.S, pb->table().CalibrationNames(), kUnobservableRatio);
  if (!c.quiet) WarnObservability(m);
  const long n_params = pb->num_calibration() + pb->num_nuisance();
  // The refined points' gauge rows are a constraint, not data: out of the variance factor's rows, and the 4
  // directions they fix out of its parameters (their chi2 is nil at the solution: the board poses take up any mean
  // shift, turn or stretch of the offsets).
  const double vf =
      VarianceFactor(info.chi2, info.num_residuals - (refined ? 4 : 0), n_params - (refined ? 4 : 0));
  std::vector<bool> profiled(m.tangent_names.size(), false);
  for (size_t k = 0; k < m.tangent_names.size(); ++k)
    profiled[k] = m.tangent_names[k].rfind("target.point", 0) == 0;
  const double scale2 = c.estimate_noise ? vf : 1.0;
  const YAML::Node correlation = WidenForTimeCorrelation(
      *pb, io,
      [&](const ResidualRecord& rec) {
        if (rec.family == Family::kPrior) return kNoStamp;  // the refined points' gauge
        return rec.family == Family::kCorners ? ims[rec.index].image->stamp_ns : instant_stamp[rec.index];
      },
      m.tangent_names, scale2, c.time_correlation, c.quiet, &m.cov, refined ? &profiled : nullptr);
  const double t_cov = WallSeconds() - t_cov0;

  Result r;
  r.method = method;
  r.dataset = d.problem_file;
  for (int k = 0; k < n_cam; ++k) {
    const int n_intr = lens[k] == LensModel::kEquidistant ? 8 : 9;
    for (int e = 0; e < n_intr; ++e)
      AppendEstimate(&r.estimates, CameraPrefix(k) + "camera." + IntrinsicName(lens[k], e), s.intr[k][e],
                     e < 4 ? "px" : "1");
  }
  if (kind.hand_eye) {
    AppendPoseEstimates(&r.estimates, kind.rig.x_name, GetPose(s.q_x.data(), s.p_x.data()));
    AppendPoseEstimates(&r.estimates, kind.rig.z_name, GetPose(s.q_z.data(), s.p_z.data()));
  }
  for (int k = 1; k < n_cam; ++k)
    AppendPoseEstimates(&r.estimates, PoseName(k), GetPose(s.q_0k[k].data(), s.p_0k[k].data()));
  if (warp) {
    AppendEstimate(&r.estimates, "target.warp_x", s.warp[0], "m");
    AppendEstimate(&r.estimates, "target.warp_y", s.warp[1], "m");
  }
  FillEstimates(m, nullptr, nullptr, &r, scale2);
  if (kind.hand_eye) r.extra["rig"] = kind.rig.name();
  r.extra["observability"] = m.observability;
  if (correlation) r.extra["time_correlation"] = correlation;
  if (warp_selection) r.extra["warp_selection"] = warp_selection;
  if (refinement) {
    if (refined) RefinedPointsOutput(d, point_refined, s, m, scale2, &refinement, &r.files);
    r.extra["target_refinement"] = refinement;
  }
  r.variance_factor = vf;

  // Residuals per camera at the solution (inliers; the stage-1 outliers listed in the files).
  ResidualStats stats;
  std::vector<double> ss(n_cam, 0.0);
  std::vector<long> corners(n_cam, 0);
  std::vector<std::string> csv(n_cam, "stamp_ns,corner_id,u,v,du,dv,outlier\n");
  char buf[160];
  for (const RigImage& im : ims) {
    const int k = im.camera;
    const Pose T_ct = CameraTargetOf(kind, s, im);
    const CameraOnlyImage& src = *im.image;
    for (size_t j = 0; j < src.points.size(); ++j) {
      const Eigen::Vector2d e = CornerError(lens[k], s.intr[k].data(), T_ct, src.points[j], src.uv[j], extent, warp,
                                            offset_of(src.ids[j]));
      if (!std::isfinite(e.x())) continue;
      std::snprintf(buf, sizeof buf, "%lld,%d,%.4f,%.4f,%.5f,%.5f,%d\n", static_cast<long long>(src.stamp_ns),
                    src.ids[j], src.uv[j].x(), src.uv[j].y(), e.x(), e.y(), src.outlier[j] ? 1 : 0);
      csv[k] += buf;
      if (src.outlier[j]) continue;
      ss[k] += e.squaredNorm();
      ++corners[k];
      stats.Add(CameraPrefix(k) + sensor_key::kCamera, "px", e.squaredNorm(), 2, sol[k].corner_px, &c.loss);
    }
  }
  if (kind.stations_estimated)
    for (int i = 0; i < n_inst; ++i)
      AddStationRobotResiduals(kind.station[i], GetPose(s.q[i].data(), s.p[i].data()), sol[0].robot_rotation_rad,
                               sol[0].robot_position_m, &stats);
  r.residuals = stats.Finish();
  if (residuals_csv) *residuals_csv = csv[0];
  for (int k = 1; k < n_cam; ++k) r.files["residuals_cam" + std::to_string(k) + ".csv"] = csv[k];

  YAML::Node cams;
  for (int k = 0; k < n_cam; ++k) {
    YAML::Node n;
    n["camera"] = k;
    n["prefix"] = CameraPrefix(k);
    n["detections"] = d.camera_spec(k).detections_file;
    n["lens_model"] = LensModelName(lens[k]);
    n["width"] = d.camera_spec(k).width;
    n["height"] = d.camera_spec(k).height;
    n["images_used"] = static_cast<int>(sol[k].images.size());
    n["instants_shared_with_camera_0"] = shared[k];
    n["corners"] = corners[k];
    n["rms_px"] = corners[k] > 0 ? std::sqrt(ss[k] / (2.0 * corners[k])) : 0.0;
    n["corner_px"] = sol[k].corner_px;
    n["corner_px_source"] = c.estimate_noise ? "camera k alone (stage 1): sqrt(sum |e|^2 / (2 N - n))"
                                             : "configured";
    if (solo[k].extra["lens_selection"]) n["lens_selection"] = solo[k].extra["lens_selection"];
    n["outliers"] = solo[k].extra["outliers"];
    cams.push_back(n);
  }
  r.extra["cameras"] = cams;
  if (n_cam == 1) {  // the one-camera result's own sections, as its solve alone writes them
    for (const char* key : {"lens_selection", "outliers"})
      if (solo[0].extra[key]) r.extra[key] = solo[0].extra[key];
    YAML::Node images(YAML::NodeType::Sequence);
    for (const RigImage& im : ims) {
      const Pose T_ct = CameraTargetOf(kind, s, im);
      double ss_i = 0;
      for (size_t j = 0; j < im.points.size(); ++j)
        ss_i += CornerError(lens[0], s.intr[0].data(), T_ct, im.points[j], im.uv[j], extent, warp,
                            offset_of(im.ids[j])).squaredNorm();
      YAML::Node n;
      n["stamp_ns"] = im.image->stamp_ns;
      n["corners"] = static_cast<int>(im.points.size());
      n["rms_px"] = im.points.empty() ? 0.0 : std::sqrt(ss_i / (2.0 * im.points.size()));
      n["T_cam_target"] = PoseNode(T_ct);
      images.push_back(n);
    }
    r.extra["images"] = images;
  }
  YAML::Node noise;
  noise["variance_factor_joint"] = vf;
  noise["covariance_scaled_by"] = scale2;
  noise["note"] = c.estimate_noise
                      ? "each camera's corners weighted by its own pixel noise (cameras: corner_px, from its solve "
                        "alone); every sigma = sqrt(diag(S^-1) * variance_factor_joint), board poses marginalised"
                      : "each camera's corners weighted by the configured pixel noise; sigmas not rescaled";
  r.extra["noise"] = noise;
  YAML::Node instants;
  for (int i = 0; i < n_inst; ++i) {
    YAML::Node n;
    n["stamp_ns"] = instant_stamp[i];
    YAML::Node seen(YAML::NodeType::Sequence);
    for (const RigImage& im : ims)
      if (im.instant == i) seen.push_back(im.camera);
    seen.SetStyle(YAML::EmitterStyle::Flow);
    n["cameras"] = seen;
    if (!kind.hand_eye) {
      n["T_cam0_target"] = PoseNode(GetPose(s.q[i].data(), s.p[i].data()));
    } else {
      n["T_base_tool_measured"] = PoseNode(kind.station[i]);
      if (kind.stations_estimated) n["T_base_tool_estimated"] = PoseNode(GetPose(s.q[i].data(), s.p[i].data()));
    }
    instants.push_back(n);
  }
  r.extra[kind.hand_eye ? "stations" : "instants"] = instants;
  // Each camera's projection uncertainty from its intrinsics' covariance (the board poses' part, which camera_only
  // with one camera propagates as mrcal's mean frames, is left out here: the point is fixed in the camera frame).
  for (int k = 0; k < n_cam; ++k) {
    const std::string pre = CameraPrefix(k);
    if (!r.Find(pre + "camera.fx") || !r.Find(pre + "camera.fx")->sigma) continue;
    const ProjectionUncertaintyGrid g = ProjectionUncertaintyOfResult(
        r, lens[k], d.camera_spec(k).width, d.camera_spec(k).height, ProjectionUncertaintyOptions{}, pre);
    YAML::Node pu = ProjectionUncertaintySummary(g, ProjectionUncertaintyFile(k));
    pu["grid_rows"] = ProjectionUncertaintyGridNode(g);
    r.extra[ProjectionUncertaintySection(k)] = pu;
  }
  YAML::Node solver;
  solver["problem"] = method;
  solver["cameras"] = n_cam;
  solver["instants"] = n_inst;
  solver["images_used"] = static_cast<int>(ims.size());
  solver["iterations"] = iterations;
  solver["termination"] = ceres::TerminationTypeToString(sum.termination_type);
  solver["message"] = sum.message;
  solver["final_cost"] = sum.final_cost;
  solver["loss"] = LossName(c.loss.type);
  solver["loss_scale_sigmas"] = c.loss.scale;
  if (kind.hand_eye) {
    solver["init"] = std::string("each camera alone (hand_eye: Zhang, Shah's hand-eye, lens selection, outlier "
                                 "rounds, robot noise), ") + kind.rig.x_name + " and " + kind.rig.z_name +
                     " camera 0's, T_cam0_camk = X_0^-1 X_k";
    solver["rig"] = kind.rig.name();
    solver["robot_poses"] = kind.stations_estimated ? "estimated" : "exact";
    if (kind.stations_estimated) {
      solver["robot_noise_rotation_rad"] = sol[0].robot_rotation_rad;
      solver["robot_noise_position_m"] = sol[0].robot_position_m;
      solver["robot_noise_source"] = "camera 0's solve alone (its variance components)";
    }
    solver["covariance_method"] = kind.stations_estimated
                                      ? "Schur complement over the 6x6 station pose blocks (problem layer)"
                                      : "inverse of the information (no per-station unknowns: the robot poses exact)";
  } else {
    solver["init"] = "each camera alone (camera_only: Zhang, lens selection, outlier rounds), T_cam0_camk the mean "
                     "over shared instants";
    solver["covariance_method"] = "Schur complement over the 6x6 per-instant board pose blocks (problem layer)";
  }
  solver["projection_uncertainty"] = "per camera from its intrinsics' covariance (board poses left out)";
  YAML::Node times;
  times["cameras_alone_s"] = t_stage1;
  times["covariance_s"] = t_cov;
  times["total_s"] = WallSeconds() - t0;
  solver["times"] = times;
  r.solver = solver;
  return r;
}

Result SolveStaticCameras(const Dataset& d, const StaticConfig& c, std::string* residuals_csv) {
  // camera_only with target_points: one camera goes through the rig's stages too (its own solve, then the points).
  if (!d.more_cameras.empty() || (c.kind == StaticKind::kCameraOnly && c.estimate_points))
    return SolveCameraRig(d, c, residuals_csv);
  return SolveStatic(d, c, residuals_csv);
}

Result SolveStaticProblem(const Dataset& d, const std::string& config_path, bool quiet, std::string* residuals_csv) {
  StaticConfig c = LoadStaticConfig(config_path);
  c.quiet = quiet;
  return SolveStaticCameras(d, c, residuals_csv);
}

}  // namespace rigcal
