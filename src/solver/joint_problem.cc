#include "joint_problem.h"

#include <cmath>

#include "rigcal/problem/common.h"
#include "rigcal/residuals/bias_walk.h"
#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/imu_residual.h"
#include "rigcal/residuals/rig_image_residual.h"
#include "rigcal/residuals/robot_pose_residual.h"
#include "rigcal/residuals/split_costs.h"

namespace rigcal {

namespace {

double ImuRate(const Dataset& d) {
  std::vector<double> dts;
  for (size_t i = 1; i < d.imu.size(); ++i) dts.push_back((d.imu[i].stamp_ns - d.imu[i - 1].stamp_ns) * 1e-9);
  const double p = Median(dts);
  return p > 0 ? 1.0 / p : 200.0;
}

std::vector<std::string> Suffixed(const std::string& prefix, std::vector<std::string> suffixes) {
  for (auto& s : suffixes) s = prefix + s;
  return suffixes;
}

}  // namespace

NoiseStd Whitening(const Dataset& d, const NoiseSpec& n) {
  const double rate = d.has_imu() ? ImuRate(d) : 200.0;
  NoiseStd w;
  w.corner_px = n.corner_px;
  w.gyro = n.gyro_noise_density * std::sqrt(rate);
  w.accel = n.accel_noise_density * std::sqrt(rate);
  w.robot_pos = n.robot_position_m;
  w.robot_rot = n.robot_rotation_rad;
  w.gyro_walk = n.gyro_bias_random_walk;
  w.accel_walk = n.accel_bias_random_walk;
  w.cam_corner_px.assign(d.more_cameras.size(), n.corner_px);
  return w;
}

JointProblem::JointProblem(const Dataset& d,
                           const JointConfig& c,
                           const NoiseStd& noise,
                           CalibState* s,
                           const std::map<std::string, double>& holds)
    : d_(d), c_(c), noise_(noise), s_(s) {
  DefineBlocks(holds);
  PoseSpline& sp = s_->spline;
  for (int k = 0; k < sp.num_knots(); ++k) {
    problem_.AddNuisance("knot.rotation", sp.q[k].data(), 4, ManifoldKind::kQuaternion);
    problem_.AddNuisance("knot.translation", sp.p[k].data(), 3, ManifoldKind::kVector);
  }
  if (d_.has_robot() && c_.use_robot) AddRobotResiduals();
  if (d_.has_camera() && c_.use_camera) AddImageResiduals();
  if (d_.has_imu() && c_.use_imu) {
    AddImuResiduals();
    AddBiasWalkPriors();
  }
  problem_.AddSelectionPriors(c_.file);
  problem_.AddHoldPriors();
  AddClockPriors();
  problem_.Finalize();
}

void JointProblem::DefineBlocks(const std::map<std::string, double>& holds) {
  const BlockSelection& sel = c_.blocks;
  const ManifoldKind vec = ManifoldKind::kVector, quat = ManifoldKind::kQuaternion;
  BlockTable& table = problem_.table();
  std::vector<std::string> in;
  for (int i = 0; i < kNumIntrinsics; ++i) in.push_back(std::string("camera.") + IntrinsicName(s_->lens, i));
  ParamBlock& intr = problem_.AddCalibration("camera.intrinsics", s_->intrinsics, 9, vec, in, &sel.intrinsics);
  if (sel.intrinsics.mode != BlockMode::kFixed) {
    for (int i = 0; i < kNumIntrinsics; ++i) {
      const std::string n = IntrinsicName(s_->lens, i);
      if (n == "unused" || sel.IntrinsicFixed(n)) table.Fix(&intr, i);
    }
  }
  const std::vector<std::string> rot{".rx", ".ry", ".rz"}, tr{".tx", ".ty", ".tz"}, xyz{".x", ".y", ".z"};
  // The three pose slots under the rig's names (calib_state.h): T_tool_cam, T_base_target, T_cam_imu, or
  // T_base_cam, T_tool_target, T_target_imu for eye_to_hand. Block names keep the slots' configuration names.
  const std::string x = s_->SlotName(0), z = s_->SlotName(1), m = s_->SlotName(2);
  problem_.AddCalibration(x + ".rotation", s_->q_tool_cam, 4, quat, Suffixed(x, rot), &sel.tool_cam_rotation);
  problem_.AddCalibration(x + ".translation", s_->p_tool_cam, 3, vec, Suffixed(x, tr), &sel.tool_cam_translation);
  problem_.AddCalibration(z + ".rotation", s_->q_base_target, 4, quat, Suffixed(z, rot), &sel.base_target_rotation);
  problem_.AddCalibration(z + ".translation", s_->p_base_target, 3, vec, Suffixed(z, tr),
                          &sel.base_target_translation);
  problem_.AddCalibration(m + ".rotation", s_->q_cam_imu, 4, quat, Suffixed(m, rot), &sel.cam_imu_rotation);
  problem_.AddCalibration(m + ".translation", s_->p_cam_imu, 3, vec, Suffixed(m, tr), &sel.cam_imu_translation);
  std::vector<std::string> gm;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) gm.push_back("imu.gyro.M" + std::to_string(r) + std::to_string(k));
  problem_.AddCalibration("imu.gyro.M", s_->gyro_M, 9, vec, gm, &sel.gyro_M);
  problem_.AddCalibration("imu.gyro.bias", s_->gyro_bias, 3, vec, Suffixed("imu.gyro.bias", xyz), &sel.gyro_bias);
  problem_.AddCalibration("imu.accel.M", s_->accel_M, 6, vec,
                          Suffixed("imu.accel.", {"M00", "M10", "M11", "M20", "M21", "M22"}), &sel.accel_M);
  problem_.AddCalibration("imu.accel.bias", s_->accel_bias, 3, vec, Suffixed("imu.accel.bias", xyz), &sel.accel_bias);
  // The bias walks' knots after the first (that is imu.*.bias): calibration blocks, estimated.
  const std::pair<BiasWalk*, const char*> walks[2] = {{&s_->gyro_walk, "imu.gyro.bias_knot"},
                                                      {&s_->accel_walk, "imu.accel.bias_knot"}};
  for (const auto& [w, prefix] : walks)
    for (int k = 1; k < w->knots(); ++k) {
      const std::string name = prefix + std::to_string(k);
      problem_.AddCalibration(name, w->rest[k - 1].data(), 3, vec, Suffixed(name, xyz));
    }
  problem_.AddCalibration("gravity", s_->gravity_tilt, 2, vec, {"gravity.tilt_x", "gravity.tilt_y"}, &sel.gravity);
  // The clock block carries three scalars with their own choices (priors in AddClockPriors).
  ParamBlock& clk =
      problem_.AddCalibration("clock", s_->clock, 3, vec, {"clock.offset", "clock.drift", "clock.camera_latency"});
  if (sel.clock_offset.mode == BlockMode::kFixed) table.Fix(&clk, 0);
  if (sel.clock_drift.mode == BlockMode::kFixed) table.Fix(&clk, 1);
  if (sel.clock_camera_latency.mode == BlockMode::kFixed || !d_.has_camera() || !c_.use_camera) table.Fix(&clk, 2);
  // Without a robot clock the offset has no meaning: hold it.
  if (!d_.has_robot() || !c_.use_robot) table.Fix(&clk, 0);
  DefineCameraBlocks();
  table.ApplyHolds(holds);
}

// Cameras 1, 2, ... (problem.yaml more_cameras:): each camera's intrinsics (held when dataset_intrinsics: fixed holds
// its own nominal ones; the entries fixed_intrinsics names and the lens's unused ones held as camera 0's), its pose
// in camera 0 and its latency (held when camera 0's is: at its start, camera 0's latency).
void JointProblem::DefineCameraBlocks() {
  if (!d_.has_camera() || !c_.use_camera) return;
  const BlockSelection& sel = c_.blocks;
  BlockTable& table = problem_.table();
  const ManifoldKind vec = ManifoldKind::kVector, quat = ManifoldKind::kQuaternion;
  camera_choices_.assign(s_->cams.size(), BlockChoice{});
  for (size_t k = 1; k <= s_->cams.size(); ++k) {
    ExtraCamera& cam = s_->cams[k - 1];
    const std::string prefix = CameraPrefix(static_cast<int>(k));
    BlockChoice& choice = camera_choices_[k - 1];
    if (c_.dataset_intrinsics == "fixed" && d_.camera_spec(static_cast<int>(k)).nominal_intrinsics)
      choice.mode = BlockMode::kFixed;
    std::vector<std::string> names;
    for (int i = 0; i < kNumIntrinsics; ++i) names.push_back(prefix + "camera." + IntrinsicName(cam.lens, i));
    ParamBlock& intr =
        problem_.AddCalibration(prefix + "camera.intrinsics", cam.intrinsics, kNumIntrinsics, vec, names, &choice);
    if (choice.mode != BlockMode::kFixed)
      for (int i = 0; i < kNumIntrinsics; ++i) {
        const std::string n = IntrinsicName(cam.lens, i);
        if (n == "unused" || sel.IntrinsicFixed(n)) table.Fix(&intr, i);
      }
    const std::string pose = "T_cam0_cam" + std::to_string(k);
    problem_.AddCalibration(pose + ".rotation", cam.q_cam0_cam, 4, quat, Suffixed(pose, {".rx", ".ry", ".rz"}));
    problem_.AddCalibration(pose + ".translation", cam.p_cam0_cam, 3, vec, Suffixed(pose, {".tx", ".ty", ".tz"}));
    const std::string latency = prefix + "clock.camera_latency";
    ParamBlock& lat = problem_.AddCalibration(latency, cam.latency, 1, vec, {latency});
    if (sel.clock_camera_latency.mode == BlockMode::kFixed) table.Fix(&lat, 0);
  }
}

std::vector<double*> JointProblem::Knots(int seg) {
  PoseSpline& sp = s_->spline;
  return {sp.q[seg].data(), sp.q[seg + 1].data(), sp.q[seg + 2].data(), sp.q[seg + 3].data(),
          sp.p[seg].data(), sp.p[seg + 1].data(), sp.p[seg + 2].data(), sp.p[seg + 3].data()};
}

bool JointProblem::LocateRobot(int i, int* seg, double* u) const {
  return s_->spline.Locate(s_->RobotTime(d_.robot[i].stamp_ns), seg, u);
}

bool JointProblem::LocateImage(int camera, int i, int* seg, double* u) const {
  const ImageObs& im = d_.images_of(camera)[i];
  const std::array<double, 3> clock_k = s_->CameraClock(camera);
  return !im.ids.empty() && s_->spline.Locate(RobotTime(clock_k.data(), s_->PcTime(im.stamp_ns), true), seg, u);
}

bool JointProblem::LocateImu(int i, int* seg, double* u) const {
  return s_->spline.Locate(RobotTime(s_->clock, s_->PcTime(d_.imu[i].stamp_ns), false), seg, u);
}

std::vector<int> JointProblem::Locations() const {
  std::vector<int> out;
  int seg;
  double u;
  if (d_.has_robot() && c_.use_robot)
    for (int i = 0; i < static_cast<int>(d_.robot.size()); ++i) out.push_back(LocateRobot(i, &seg, &u) ? seg : -1);
  if (d_.has_camera() && c_.use_camera)
    for (int k = 0; k < 1 + static_cast<int>(s_->cams.size()); ++k)
      for (int i = 0; i < static_cast<int>(d_.images_of(k).size()); ++i)
        out.push_back(LocateImage(k, i, &seg, &u) ? seg : -1);
  if (d_.has_imu() && c_.use_imu)
    for (int i = 0; i < static_cast<int>(d_.imu.size()); ++i) out.push_back(LocateImu(i, &seg, &u) ? seg : -1);
  return out;
}

bool JointProblem::Renoise(const NoiseStd& noise) {
  if (Locations() != located_) return false;
  noise_ = noise;
  for (RobotPoseResidual* f : robot_residuals_) f->SetSigmas(noise_.robot_rot, noise_.robot_pos);
  for (const auto& [k, f] : image_residuals_) f->SetSigma(noise_.Corner(k));
  for (ImuResidual* f : imu_residuals_) f->SetSigmas(noise_.gyro, noise_.accel);
  for (const auto& [f, gyro] : walk_priors_)
    gyro ? f->SetDensity(noise_.gyro_walk, s_->gyro_walk.dt) : f->SetDensity(noise_.accel_walk, s_->accel_walk.dt);
  problem_.information_cache().reset();
  return true;
}

void JointProblem::AddRobotResiduals() {
  const PoseSpline& sp = s_->spline;
  for (int i = 0; i < static_cast<int>(d_.robot.size()); ++i) {
    int seg;
    double u;
    const bool on = LocateRobot(i, &seg, &u);
    located_.push_back(on ? seg : -1);
    if (!on) continue;
    auto* cf = new RobotPoseCost(RobotPoseResidual(d_.robot[i].T_base_tool, u, 1.0 / sp.dt, noise_.robot_rot,
                                                   noise_.robot_pos, c_.robot_loss));
    robot_residuals_.push_back(&cf->residual());
    problem_.AddResidual(cf, Knots(seg), Family::kRobotPose, i, seg);
  }
}

void JointProblem::AddImageResiduals() {
  const PoseSpline& sp = s_->spline;
  const int n_cam = 1 + static_cast<int>(s_->cams.size());
  for (int k = 0; k < n_cam; ++k) {
    const std::vector<ImageObs>& images = d_.images_of(k);
    ExtraCamera* cam = k == 0 ? nullptr : &s_->cams[k - 1];
    for (int i = 0; i < static_cast<int>(images.size()); ++i) {
      const ImageObs& im = images[i];
      const double t_pc = s_->PcTime(im.stamp_ns);
      int seg;
      double u;
      const bool on = LocateImage(k, i, &seg, &u);
      located_.push_back(on ? seg : -1);
      if (!on) {
        ++skipped_images_;
        continue;
      }
      std::vector<Eigen::Vector3d> pts;
      for (int id : im.ids) pts.push_back(d_.target.points[id]);
      const ImageResidual f(cam ? cam->lens : s_->lens, pts, im.uv, t_pc, sp.t0 + seg * sp.dt, 1.0 / sp.dt,
                            noise_.Corner(k), c_.camera_loss, s_->eye_to_hand);
      std::vector<double*> params = Knots(seg);
      if (!cam) {
        for (double* p :
             {s_->q_tool_cam, s_->p_tool_cam, s_->q_base_target, s_->p_base_target, s_->intrinsics, s_->clock})
          params.push_back(p);
        auto* cf = new ImageCost(f);
        image_residuals_.push_back({k, &cf->residual()});
        problem_.AddResidual(cf, params, Family::kCorners, i, seg);
        continue;
      }
      for (double* p : {s_->q_tool_cam, s_->p_tool_cam, cam->q_cam0_cam, cam->p_cam0_cam, s_->q_base_target,
                        s_->p_base_target, cam->intrinsics, s_->clock, cam->latency})
        params.push_back(p);
      auto* cf = new RigImageCost(f);
      image_residuals_.push_back({k, &cf->residual()});
      problem_.AddResidual(cf, params, Family::kCorners, i, seg, k);
    }
  }
}

void JointProblem::AddImuResiduals() {
  const PoseSpline& sp = s_->spline;
  for (int i = 0; i < static_cast<int>(d_.imu.size()); ++i) {
    const ImuSample& m = d_.imu[i];
    const double t_pc = s_->PcTime(m.stamp_ns);
    int seg;
    double u;
    const bool on = LocateImu(i, &seg, &u);
    located_.push_back(on ? seg : -1);
    if (!on) {
      ++skipped_imu_;
      continue;
    }
    auto* cf = new ImuCost(ImuResidual(m.gyro, m.accel, t_pc, sp.t0 + seg * sp.dt, 1.0 / sp.dt, noise_.gyro,
                                       noise_.accel, s_->gravity_magnitude, c_.gyro_loss, c_.accel_loss));
    imu_residuals_.push_back(&cf->residual());
    std::vector<double*> params = Knots(seg);
    // The IMU hangs from the tool's mount (T_tool_cam, or T_tool_target eye-to-hand) through slot 3.
    for (double* p : {s_->q_mount(), s_->p_mount(), s_->q_cam_imu, s_->p_cam_imu, s_->gyro_M, s_->gyro_bias,
                      s_->accel_M, s_->accel_bias, s_->gravity_tilt, s_->clock})
      params.push_back(p);
    const BiasWalk &gw = s_->gyro_walk, &aw = s_->accel_walk;
    if (!gw.on() && !aw.on()) {
      problem_.AddResidual(cf, params, Family::kImu, i, seg);
      continue;
    }
    // Biases interpolated between the two knots around the sample (residuals/bias_walk.h).
    int kg = 0, ka = 0;
    double lg = -1, la = -1;
    if (gw.on()) {
      gw.Locate(t_pc, &kg, &lg);
      params[WalkImuCost::kGyroBias] = s_->GyroKnot(kg);
    }
    if (aw.on()) {
      aw.Locate(t_pc, &ka, &la);
      params[WalkImuCost::kAccelBias] = s_->AccelKnot(ka);
    }
    if (gw.on()) params.push_back(s_->GyroKnot(kg + 1));
    if (aw.on()) params.push_back(s_->AccelKnot(ka + 1));
    problem_.AddResidual(new WalkImuCost(cf, lg, la), params, Family::kImu, i, seg);
  }
}

void JointProblem::AddBiasWalkPriors() {
  if (s_->gyro_walk.on())
    for (int k = 0; k + 1 < s_->gyro_walk.knots(); ++k) {
      auto* cf = new BiasWalkPrior(noise_.gyro_walk, s_->gyro_walk.dt);
      walk_priors_.push_back({cf, true});
      problem_.AddResidual(cf, {s_->GyroKnot(k), s_->GyroKnot(k + 1)}, Family::kGyroWalk, k);
    }
  if (s_->accel_walk.on())
    for (int k = 0; k + 1 < s_->accel_walk.knots(); ++k) {
      auto* cf = new BiasWalkPrior(noise_.accel_walk, s_->accel_walk.dt);
      walk_priors_.push_back({cf, false});
      problem_.AddResidual(cf, {s_->AccelKnot(k), s_->AccelKnot(k + 1)}, Family::kAccelWalk, k);
    }
}

// Priors on clock.offset / drift / camera_latency: scalars inside the clock block (no weight on the others).
void JointProblem::AddClockPriors() {
  const BlockChoice* cc[3] = {&c_.blocks.clock_offset, &c_.blocks.clock_drift, &c_.blocks.clock_camera_latency};
  for (int k = 0; k < 3; ++k) {
    if (cc[k]->mode != BlockMode::kPrior) continue;
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(3), sigma = Eigen::VectorXd::Constant(3, 1e12);
    const std::optional<Eigen::VectorXd> m = cc[k]->PriorMean();
    mean[k] = (m ? (*m)[0] : 0.0) - (k == 0 ? s_->RefDifference() : 0.0);
    sigma[k] = (*cc[k]->prior_sigma)[0];
    problem_.AddPrior(s_->clock, mean, sigma);
  }
}

int JointProblem::SegmentChanges() const {
  int changed = 0;
  for (const auto& r : problem_.records()) {
    if (r.family != Family::kCorners && r.family != Family::kImu) continue;
    int seg;
    double u;
    const bool on = r.family == Family::kCorners ? LocateImage(r.camera, r.index, &seg, &u) : LocateImu(r.index, &seg, &u);
    if (!on || seg != r.segment) ++changed;
  }
  return changed;
}

Information JointProblem::ComputeInformation(const std::string& method) {
  if (method == "ceres") return ComputeCeresInformation(problem_);
  InformationOptions o;
  o.elimination = Elimination::kBanded;
  o.band = kSplineBand;
  o.threads = c_.threads;
  return rigcal::ComputeInformation(problem_, o);
}

}  // namespace rigcal
