#include "rigcal/solver/joint_solver.h"
#include "rigcal/problem/observability.h"

#include <ceres/ceres.h>

#include <Eigen/CholmodSupport>
#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <functional>
#include <map>
#include <thread>

#include "rigcal/core/error.h"
#include "rigcal/core/output.h"
#include "rigcal/core/progress.h"
#include "rigcal/models/imu_model.h"
#include "rigcal/residuals/image_residual.h"
#include "rigcal/residuals/imu_residual.h"
#include "rigcal/residuals/manifolds.h"
#include "rigcal/residuals/prior_residual.h"
#include "rigcal/residuals/robot_pose_residual.h"
#include "rigcal/solver/projection_uncertainty.h"
#include "rigcal/solver/solver_options.h"
#include "rigcal/residuals/split_costs.h"

namespace rigcal {

namespace {

// Median sampling interval of a stream, s.
double MedianPeriod(std::vector<double> dts) {
  if (dts.empty()) return 0.0;
  std::nth_element(dts.begin(), dts.begin() + dts.size() / 2, dts.end());
  return dts[dts.size() / 2];
}

double ImuRate(const Dataset& d) {
  std::vector<double> dts;
  for (size_t i = 1; i < d.imu.size(); ++i) dts.push_back((d.imu[i].stamp_ns - d.imu[i - 1].stamp_ns) * 1e-9);
  const double p = MedianPeriod(dts);
  return p > 0 ? 1.0 / p : 200.0;
}

// A calibration parameter block of the problem.
struct CalibBlock {
  std::string name;       // block name (joint.yaml)
  double* data;
  int size;               // ambient
  bool quaternion;        // LeftQuaternionManifold
  std::vector<int> fixed; // fixed entries (SubsetManifold); all -> constant
  const BlockChoice* choice;
  std::vector<std::string> tangent_names;  // one per tangent coordinate (free ones only)
  int tangent = 0;        // free tangent size
  int offset = -1;        // column in the calibration part of H, -1 if constant or unused
  bool used = false;
  std::vector<std::pair<int, double>> held_sigma;  // tangent index, prior sigma (degenerate-motion holds)
};

enum class Kind { kImage, kImu, kRobot, kPrior };

struct ResidualRecord {
  ceres::CostFunction* cost;  // owned by the problem
  std::vector<double*> params;
  Kind kind;
  int index;    // into the dataset stream
  int segment;  // spline segment (-1 for priors)
};

struct NoiseStd {
  double corner_px, gyro, accel, robot_pos, robot_rot;
};

NoiseStd Whitening(const Dataset& d, const NoiseSpec& n) {
  const double rate = d.has_imu() ? ImuRate(d) : 200.0;
  return {n.corner_px, n.gyro_noise_density * std::sqrt(rate), n.accel_noise_density * std::sqrt(rate),
          n.robot_position_m, n.robot_rotation_rad};
}

class JointProblem {
 public:
  // holds: tangent names held because the motion cannot determine them (degenerate.action): sigma 0 = fixed at
  // the current value (vector entries by a SubsetManifold, rotation axes by a stiff prior of 1e-9 rad), sigma > 0
  // = a Gaussian prior at the current value.
  JointProblem(const Dataset& d, const JointConfig& c, const NoiseStd& noise, CalibState* s,
               const std::map<std::string, double>& holds = {})
      : d_(d), c_(c), noise_(noise), s_(s), holds_(holds) {
    ceres::Problem::Options po;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    problem_ = std::make_unique<ceres::Problem>(po);
    DefineBlocks();
    Build();
  }

  ceres::Problem& problem() { return *problem_; }
  const std::vector<CalibBlock>& blocks() const { return blocks_; }
  const std::vector<ResidualRecord>& records() const { return records_; }
  int skipped_images() const { return skipped_images_; }
  int skipped_imu() const { return skipped_imu_; }
  int num_calib_tangent() const { return nc_; }

  // How many image/IMU residuals no longer lie in the spline segment they were built for.
  int SegmentChanges() const {
    int changed = 0;
    for (const auto& r : records_) {
      if (r.kind != Kind::kImage && r.kind != Kind::kImu) continue;
      const double t_pc = r.kind == Kind::kImage ? s_->PcTime(d_.images[r.index].stamp_ns)
                                                 : s_->PcTime(d_.imu[r.index].stamp_ns);
      const double t = RobotTime(s_->clock, t_pc, r.kind == Kind::kImage);
      int seg;
      double u;
      if (!s_->spline.Locate(t, &seg, &u) || seg != r.segment) ++changed;
    }
    return changed;
  }

 private:
  CalibBlock& Add(const std::string& name, double* data, int size, bool quat, const BlockChoice* choice,
                  std::vector<std::string> tangent_names) {
    CalibBlock b;
    b.name = name;
    b.data = data;
    b.size = size;
    b.quaternion = quat;
    b.choice = choice;
    b.tangent_names = std::move(tangent_names);
    if (choice && choice->mode == BlockMode::kFixed) {
      for (int i = 0; i < (quat ? 3 : size); ++i) b.fixed.push_back(i);
    }
    blocks_.push_back(b);
    return blocks_.back();
  }

  void DefineBlocks() {
    const BlockSelection& sel = c_.blocks;
    std::vector<std::string> in;
    for (int i = 0; i < kNumIntrinsics; ++i) in.push_back(std::string("camera.") + IntrinsicName(s_->lens, i));
    CalibBlock& intr = Add("camera.intrinsics", s_->intrinsics, 9, false, &sel.intrinsics, in);
    if (sel.intrinsics.mode != BlockMode::kFixed) {
      for (int i = 0; i < kNumIntrinsics; ++i) {
        const std::string n = IntrinsicName(s_->lens, i);
        const bool fixed = n == "unused" || std::find(sel.fixed_intrinsics.begin(), sel.fixed_intrinsics.end(), n) !=
                                                sel.fixed_intrinsics.end();
        if (fixed) intr.fixed.push_back(i);
      }
    }
    auto rot_names = [](const std::string& p) {
      return std::vector<std::string>{p + ".rx", p + ".ry", p + ".rz"};
    };
    auto tr_names = [](const std::string& p) {
      return std::vector<std::string>{p + ".tx", p + ".ty", p + ".tz"};
    };
    Add("T_tool_cam.rotation", s_->q_tool_cam, 4, true, &sel.tool_cam_rotation, rot_names("T_tool_cam"));
    Add("T_tool_cam.translation", s_->p_tool_cam, 3, false, &sel.tool_cam_translation, tr_names("T_tool_cam"));
    Add("T_base_target.rotation", s_->q_base_target, 4, true, &sel.base_target_rotation, rot_names("T_base_target"));
    Add("T_base_target.translation", s_->p_base_target, 3, false, &sel.base_target_translation,
        tr_names("T_base_target"));
    Add("T_cam_imu.rotation", s_->q_cam_imu, 4, true, &sel.cam_imu_rotation, rot_names("T_cam_imu"));
    Add("T_cam_imu.translation", s_->p_cam_imu, 3, false, &sel.cam_imu_translation, tr_names("T_cam_imu"));
    std::vector<std::string> gm, am{"imu.accel.M00", "imu.accel.M10", "imu.accel.M11", "imu.accel.M20",
                                    "imu.accel.M21", "imu.accel.M22"};
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) gm.push_back("imu.gyro.M" + std::to_string(r) + std::to_string(k));
    Add("imu.gyro.M", s_->gyro_M, 9, false, &sel.gyro_M, gm);
    Add("imu.gyro.bias", s_->gyro_bias, 3, false, &sel.gyro_bias,
        {"imu.gyro.bias.x", "imu.gyro.bias.y", "imu.gyro.bias.z"});
    Add("imu.accel.M", s_->accel_M, 6, false, &sel.accel_M, am);
    Add("imu.accel.bias", s_->accel_bias, 3, false, &sel.accel_bias,
        {"imu.accel.bias.x", "imu.accel.bias.y", "imu.accel.bias.z"});
    Add("gravity", s_->gravity_tilt, 2, false, &sel.gravity, {"gravity.tilt_x", "gravity.tilt_y"});
    CalibBlock& clk =
        Add("clock", s_->clock, 3, false, nullptr, {"clock.offset", "clock.drift", "clock.camera_latency"});
    if (sel.clock_offset.mode == BlockMode::kFixed) clk.fixed.push_back(0);
    if (sel.clock_drift.mode == BlockMode::kFixed) clk.fixed.push_back(1);
    if (sel.clock_camera_latency.mode == BlockMode::kFixed || !d_.has_camera() || !c_.use_camera)
      clk.fixed.push_back(2);
    if (!d_.has_robot() || !c_.use_robot) {
      // Without a robot clock the offset has no meaning: hold it.
      if (std::find(clk.fixed.begin(), clk.fixed.end(), 0) == clk.fixed.end()) clk.fixed.push_back(0);
    }
    // Degenerate-motion holds.
    for (auto& b : blocks_) {
      const int tangent_full = b.quaternion ? 3 : b.size;
      for (int i = 0; i < tangent_full && i < static_cast<int>(b.tangent_names.size()); ++i) {
        const auto it = holds_.find(b.tangent_names[i]);
        if (it == holds_.end()) continue;
        if (it->second == 0.0 && !b.quaternion) b.fixed.push_back(i);
        else b.held_sigma.push_back({i, it->second == 0.0 ? 1e-9 : it->second});
      }
      std::sort(b.fixed.begin(), b.fixed.end());
      b.fixed.erase(std::unique(b.fixed.begin(), b.fixed.end()), b.fixed.end());
    }
  }

  CalibBlock* Find(double* data) {
    for (auto& b : blocks_)
      if (b.data == data) return &b;
    return nullptr;
  }

  void Use(double* data) {
    CalibBlock* b = Find(data);
    if (b) b->used = true;
  }

  void AddRecord(ceres::CostFunction* cf, const std::vector<double*>& params, Kind kind, int index, int segment) {
    problem_->AddResidualBlock(cf, nullptr, params);
    records_.push_back({cf, params, kind, index, segment});
    for (double* p : params) Use(p);
  }

  std::vector<double*> Knots(int seg) {
    PoseSpline& sp = s_->spline;
    return {sp.q[seg].data(),     sp.q[seg + 1].data(), sp.q[seg + 2].data(), sp.q[seg + 3].data(),
            sp.p[seg].data(),     sp.p[seg + 1].data(), sp.p[seg + 2].data(), sp.p[seg + 3].data()};
  }

  void Build() {
    PoseSpline& sp = s_->spline;
    const double inv_dt = 1.0 / sp.dt;
    for (int k = 0; k < sp.num_knots(); ++k) {
      problem_->AddParameterBlock(sp.q[k].data(), 4, &quat_manifold_);
      problem_->AddParameterBlock(sp.p[k].data(), 3);
    }
    if (d_.has_robot() && c_.use_robot) {
      for (int i = 0; i < static_cast<int>(d_.robot.size()); ++i) {
        int seg;
        double u;
        if (!sp.Locate(s_->RobotTime(d_.robot[i].stamp_ns), &seg, &u)) continue;
        auto* cf = RobotPoseResidual::Create(d_.robot[i].T_base_tool, u, inv_dt, noise_.robot_rot, noise_.robot_pos);
        AddRecord(cf, Knots(seg), Kind::kRobot, i, seg);
      }
    }
    if (d_.has_camera() && c_.use_camera) {
      const LensModel lens = s_->lens;
      for (int i = 0; i < static_cast<int>(d_.images.size()); ++i) {
        const ImageObs& im = d_.images[i];
        const double t_pc = s_->PcTime(im.stamp_ns);
        int seg;
        double u;
        if (im.ids.empty() || !sp.Locate(RobotTime(s_->clock, t_pc, true), &seg, &u)) {
          ++skipped_images_;
          continue;
        }
        std::vector<Eigen::Vector3d> pts;
        for (int id : im.ids) pts.push_back(d_.target.points[id]);
        auto* f = new ImageResidual(lens, pts, im.uv, t_pc, sp.t0 + seg * sp.dt, inv_dt, noise_.corner_px,
                                    c_.camera_loss);
        std::vector<double*> params = Knots(seg);
        for (double* p : {s_->q_tool_cam, s_->p_tool_cam, s_->q_base_target, s_->p_base_target, s_->intrinsics,
                          s_->clock})
          params.push_back(p);
        AddRecord(new ImageCost(*f), params, Kind::kImage, i, seg);
        delete f;
      }
    }
    if (d_.has_imu() && c_.use_imu) {
      for (int i = 0; i < static_cast<int>(d_.imu.size()); ++i) {
        const ImuSample& m = d_.imu[i];
        const double t_pc = s_->PcTime(m.stamp_ns);
        int seg;
        double u;
        if (!sp.Locate(RobotTime(s_->clock, t_pc, false), &seg, &u)) {
          ++skipped_imu_;
          continue;
        }
        auto* f = new ImuResidual(m.gyro, m.accel, t_pc, sp.t0 + seg * sp.dt, inv_dt, noise_.gyro, noise_.accel,
                                  s_->gravity_magnitude, c_.gyro_loss, c_.accel_loss);
        std::vector<double*> params = Knots(seg);
        for (double* p : {s_->q_tool_cam, s_->p_tool_cam, s_->q_cam_imu, s_->p_cam_imu, s_->gyro_M, s_->gyro_bias,
                          s_->accel_M, s_->accel_bias, s_->gravity_tilt, s_->clock})
          params.push_back(p);
        AddRecord(new ImuCost(*f), params, Kind::kImu, i, seg);
        delete f;
      }
    }
    // Priors.
    for (auto& b : blocks_) {
      if (!b.used || !b.choice || b.choice->mode != BlockMode::kPrior) continue;
      const Eigen::VectorXd sigma = *b.choice->prior_sigma;
      Eigen::VectorXd mean;
      if (b.choice->prior_mean) mean = *b.choice->prior_mean;
      else if (b.choice->nominal) mean = *b.choice->nominal;
      else throw InputError(c_.file, "key priors." + b.name + ".mean", "a prior needs a mean (or a nominal value)");
      ceres::CostFunction* cf;
      if (b.quaternion) cf = RotationPrior::Create(ExpQ(Eigen::Vector3d(mean.head<3>())), sigma.head<3>());
      else cf = new VectorPrior(mean, sigma);
      AddRecord(cf, {b.data}, Kind::kPrior, -1, -1);
    }
    // Degenerate-motion holds as priors at the current value (free axes get no weight).
    for (auto& b : blocks_) {
      if (!b.used || b.held_sigma.empty()) continue;
      const int tangent_full = b.quaternion ? 3 : b.size;
      Eigen::VectorXd sigma = Eigen::VectorXd::Constant(tangent_full, 1e12);
      for (const auto& [i, sg] : b.held_sigma) sigma[i] = sg;
      ceres::CostFunction* cf;
      if (b.quaternion) cf = RotationPrior::Create(QuatFromArray(b.data), Eigen::Vector3d(sigma.head<3>()));
      else cf = new VectorPrior(Eigen::Map<const Eigen::VectorXd>(b.data, b.size), sigma);
      AddRecord(cf, {b.data}, Kind::kPrior, -1, -1);
    }
    // Clock priors for offset/drift/latency (scalars inside the clock block).
    {
      const BlockChoice* cc[3] = {&c_.blocks.clock_offset, &c_.blocks.clock_drift, &c_.blocks.clock_camera_latency};
      for (int k = 0; k < 3; ++k) {
        if (cc[k]->mode != BlockMode::kPrior) continue;
        Eigen::VectorXd mean = Eigen::VectorXd::Zero(3), sigma = Eigen::VectorXd::Constant(3, 1e12);
        double m = cc[k]->prior_mean ? (*cc[k]->prior_mean)[0] : cc[k]->nominal ? (*cc[k]->nominal)[0] : 0.0;
        if (k == 0) m -= s_->RefDifference();
        mean[k] = m;
        sigma[k] = (*cc[k]->prior_sigma)[0];
        AddRecord(new VectorPrior(mean, sigma), {s_->clock}, Kind::kPrior, -1, -1);
      }
    }
    // Manifolds, constant blocks and the calibration columns.
    nc_ = 0;
    for (auto& b : blocks_) {
      if (!b.used) continue;
      const int tangent_full = b.quaternion ? 3 : b.size;
      if (static_cast<int>(b.fixed.size()) >= tangent_full) {
        problem_->SetParameterBlockConstant(b.data);
        b.tangent = 0;
        continue;
      }
      if (b.quaternion) {
        problem_->SetManifold(b.data, &quat_manifold_);
      } else if (!b.fixed.empty()) {
        subsets_.push_back(std::make_unique<ceres::SubsetManifold>(b.size, b.fixed));
        problem_->SetManifold(b.data, subsets_.back().get());
      }
      b.tangent = tangent_full - static_cast<int>(b.fixed.size());
      b.offset = nc_;
      nc_ += b.tangent;
      std::vector<std::string> free_names;
      for (int i = 0; i < tangent_full; ++i)
        if (std::find(b.fixed.begin(), b.fixed.end(), i) == b.fixed.end()) free_names.push_back(b.tangent_names[i]);
      b.tangent_names = free_names;
    }
  }

  const Dataset& d_;
  const JointConfig& c_;
  NoiseStd noise_;
  CalibState* s_;
  std::unique_ptr<ceres::Problem> problem_;
  LeftQuaternionManifold quat_manifold_;
  std::vector<std::unique_ptr<ceres::SubsetManifold>> subsets_;
  std::vector<CalibBlock> blocks_;
  std::vector<ResidualRecord> records_;
  std::map<std::string, double> holds_;
  int skipped_images_ = 0, skipped_imu_ = 0;
  int nc_ = 0;
};

// Prints one line per iteration.
class ProgressCallback : public ceres::IterationCallback {
 public:
  explicit ProgressCallback(bool quiet) : quiet_(quiet) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (!quiet_) {
      const double rel = last_cost_ > 0 ? (last_cost_ - s.cost) / last_cost_ : 0.0;
      std::fprintf(stderr, "solve: iter %3d  cost %.6e  rel.decrease %+.3e  |step| %.2e  %s  %.1f s\n", s.iteration,
                   s.cost, rel, s.step_norm, s.step_is_successful ? "ok" : "rejected", s.cumulative_time_in_seconds);
    }
    if (s.step_is_successful || s.iteration == 0) last_cost_ = s.cost;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  bool quiet_;
  double last_cost_ = -1;
};

// ---------------------------------------------------------------------------
// Covariance by the Schur complement of the Gauss-Newton information over the
// trajectory: H = J^T J (whitened, robust-weighted residuals, tangent space),
// S = H_cc - H_ct H_tt^-1 H_tc, with H_tt banded (each block touches four
// consecutive knots) and factored by CHOLMOD. Accumulated block by block, so
// J is never stored.
struct Information {
  Eigen::MatrixXd S;  // nc x nc
  double chi2 = 0;    // sum of squared (robust) whitened residuals
  long num_residuals = 0;
};

Information ComputeSchurInformation(const JointProblem& jp, const CalibState& s, int threads) {
  const int nc = jp.num_calib_tangent();
  const int K = s.spline.num_knots();
  const int nt = 6 * K;
  constexpr int kBand = 24;  // knot tangent columns touched by one block
  LeftQuaternionManifold qm;
  const auto& recs = jp.records();
  const int nthreads = std::max(1, threads);
  struct Acc {
    Eigen::MatrixXd Hcc, Hct;
    std::vector<double> band;  // band[(col) * kBandW + (row - col)], lower, rows col..col+47
    double chi2 = 0;
    long m = 0;
  };
  constexpr int kBandW = 2 * kBand;
  std::vector<Acc> acc(nthreads);
  // Column map of each parameter pointer.
  std::map<const double*, std::pair<int, const CalibBlock*>> calib_col;
  for (const auto& b : jp.blocks())
    if (b.used && b.offset >= 0) calib_col[b.data] = {b.offset, &b};
  std::map<const double*, int> knot_col;
  for (int k = 0; k < K; ++k) {
    knot_col[s.spline.q[k].data()] = 6 * k;
    knot_col[s.spline.p[k].data()] = 6 * k + 3;
  }
  auto work = [&](int tid) {
    Acc& a = acc[tid];
    a.Hcc = Eigen::MatrixXd::Zero(nc, nc);
    a.Hct = Eigen::MatrixXd::Zero(nc, nt);
    a.band.assign(static_cast<size_t>(nt) * kBandW, 0.0);
    std::vector<double> res;
    std::vector<std::vector<double>> jac_amb;
    for (size_t ri = tid; ri < recs.size(); ri += nthreads) {
      const ResidualRecord& r = recs[ri];
      const int m = r.cost->num_residuals();
      res.resize(m);
      const auto& sizes = r.cost->parameter_block_sizes();
      jac_amb.resize(sizes.size());
      std::vector<double*> jp_ptrs(sizes.size());
      for (size_t b = 0; b < sizes.size(); ++b) {
        jac_amb[b].resize(static_cast<size_t>(m) * sizes[b]);
        jp_ptrs[b] = jac_amb[b].data();
      }
      if (!r.cost->Evaluate(r.params.data(), res.data(), jp_ptrs.data())) continue;
      for (int i = 0; i < m; ++i) a.chi2 += res[i] * res[i];
      a.m += m;
      // Tangent Jacobians: (global column, m x t block).
      std::vector<std::pair<int, Eigen::MatrixXd>> tj;  // column >= 0: calib; encoded knots as -(col+1)
      for (size_t b = 0; b < sizes.size(); ++b) {
        const double* p = r.params[b];
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Ja(
            jac_amb[b].data(), m, sizes[b]);
        auto kc = knot_col.find(p);
        if (kc != knot_col.end()) {
          if (sizes[b] == 4) {
            Eigen::Matrix<double, 4, 3, Eigen::RowMajor> P;
            qm.PlusJacobian(p, P.data());
            tj.push_back({-(kc->second + 1), Ja * P});
          } else {
            tj.push_back({-(kc->second + 1), Ja});
          }
          continue;
        }
        auto cc = calib_col.find(p);
        if (cc == calib_col.end()) continue;  // constant
        const CalibBlock& blk = *cc->second.second;
        Eigen::MatrixXd Jt;
        if (blk.quaternion) {
          Eigen::Matrix<double, 4, 3, Eigen::RowMajor> P;
          qm.PlusJacobian(p, P.data());
          Jt = Ja * P;
          if (!blk.fixed.empty()) {  // not expected: fixed rotations are constant
            Eigen::MatrixXd sel(m, blk.tangent);
            int k = 0;
            for (int i = 0; i < 3; ++i)
              if (std::find(blk.fixed.begin(), blk.fixed.end(), i) == blk.fixed.end()) sel.col(k++) = Jt.col(i);
            Jt = sel;
          }
        } else {
          Jt.resize(m, blk.tangent);
          int k = 0;
          for (int i = 0; i < blk.size; ++i)
            if (std::find(blk.fixed.begin(), blk.fixed.end(), i) == blk.fixed.end()) Jt.col(k++) = Ja.col(i);
        }
        tj.push_back({cc->second.first, Jt});
      }
      for (size_t x = 0; x < tj.size(); ++x) {
        for (size_t y = 0; y < tj.size(); ++y) {
          const int cx = tj[x].first, cy = tj[y].first;
          const Eigen::MatrixXd blockH = tj[x].second.transpose() * tj[y].second;
          if (cx >= 0 && cy >= 0) {
            a.Hcc.block(cx, cy, blockH.rows(), blockH.cols()) += blockH;
          } else if (cx >= 0 && cy < 0) {
            a.Hct.block(cx, -cy - 1, blockH.rows(), blockH.cols()) += blockH;
          } else if (cx < 0 && cy < 0) {
            const int rx = -cx - 1, ry = -cy - 1;
            for (int i = 0; i < blockH.rows(); ++i)
              for (int j = 0; j < blockH.cols(); ++j) {
                const int row = rx + i, col = ry + j;
                if (row >= col) a.band[static_cast<size_t>(col) * kBandW + (row - col)] += blockH(i, j);
              }
          }
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < nthreads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& t : pool) t.join();
  for (int t = 1; t < nthreads; ++t) {
    acc[0].Hcc += acc[t].Hcc;
    acc[0].Hct += acc[t].Hct;
    for (size_t i = 0; i < acc[0].band.size(); ++i) acc[0].band[i] += acc[t].band[i];
    acc[0].chi2 += acc[t].chi2;
    acc[0].m += acc[t].m;
  }
  Acc& A = acc[0];
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(nt) * kBandW);
  for (int col = 0; col < nt; ++col)
    for (int off = 0; off < kBandW && col + off < nt; ++off) {
      const double v = A.band[static_cast<size_t>(col) * kBandW + off];
      if (v != 0.0) trip.emplace_back(col + off, col, v);
    }
  Eigen::SparseMatrix<double> Htt(nt, nt);
  Htt.setFromTriplets(trip.begin(), trip.end());
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> chol;
  chol.compute(Htt);
  if (chol.info() != Eigen::Success)
    throw SolveError("covariance: the trajectory's information matrix is not positive definite "
                     "(a stretch of the trajectory without measurements?)");
  const Eigen::MatrixXd X = chol.solve(Eigen::MatrixXd(A.Hct.transpose()));  // nt x nc
  Information info;
  info.S = A.Hcc - A.Hct * X;
  info.S = 0.5 * (info.S + info.S.transpose());
  info.chi2 = A.chi2;
  info.num_residuals = A.m;
  return info;
}

// The reference: ceres::Covariance (SPARSE_QR, SuiteSparse) over the calibration blocks, inverted
// back to the information form so that the same marginalisation and observability code follows.
Information ComputeCeresInformation(JointProblem& jp) {
  std::vector<const double*> blocks;
  for (const auto& b : jp.blocks())
    if (b.used && b.offset >= 0) blocks.push_back(b.data);
  ceres::Covariance::Options o;
  o.algorithm_type = ceres::SPARSE_QR;
  o.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  o.apply_loss_function = true;
  ceres::Covariance cov(o);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < blocks.size(); ++i)
    for (size_t j = i; j < blocks.size(); ++j) pairs.push_back({blocks[i], blocks[j]});
  if (!cov.Compute(pairs, &jp.problem())) throw SolveError("ceres::Covariance failed (rank-deficient problem?)");
  const int n = jp.num_calib_tangent();
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(n, n);
  cov.GetCovarianceMatrixInTangentSpace(blocks, C.data());
  Information info;
  info.S = Eigen::MatrixXd(C).inverse();
  info.S = 0.5 * (info.S + info.S.transpose());
  double cost = 0;
  jp.problem().Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  info.chi2 = 2 * cost;
  info.num_residuals = jp.problem().NumResiduals();
  return info;
}

// Names of the free calibration coordinates, in the columns of the information.
std::vector<std::string> CalibTangentNames(const std::vector<CalibBlock>& blocks) {
  std::vector<std::string> names;
  for (const auto& b : blocks)
    if (b.used && b.offset >= 0)
      for (const auto& n : b.tangent_names) names.push_back(n);
  return names;
}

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
  const int step = std::max<int>(1, static_cast<int>(std::round(
      0.1 / std::max(1e-6, static_cast<double>(d.robot.back().stamp_ns - d.robot.front().stamp_ns) * 1e-9 / (n - 1)))));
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
    m.message = "the rig did not move: nothing that needs motion can be determined (clock offset, hand-eye, IMU "
                "extrinsics and misalignment)";
  } else if (rot_axes == 0) {
    m.kind = "pure_translation";
    m.message = "the tool only translated: the rotation parts of the hand-eye, the IMU lever arm and the gyro's "
                "misalignment need rotation";
  } else if (rot_axes == 1) {
    m.kind = "single_axis_rotation";
    m.message = "the tool rotated about one axis only: translations along that axis (hand-eye, lever arm) and "
                "the parameters that need rotation about a second axis cannot be determined";
  } else if (!moves || m.translation_rms[0] < 0.01) {
    m.kind = "no_translation";
    m.message = "the tool hardly translated: the accelerometer's scale and the lever arm rest on rotation and "
                "gravity alone";
  } else {
    m.kind = "full";
  }
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------

namespace {

// Calls back with the raw (unwhitened, no robust loss) residual of every measurement inside the
// spline's span: camera (image index, corner index, du, dv in px), IMU (sample index, predicted
// gyro and accel), robot (pose index, position error m, rotation error rad).
struct ResidualVisitor {
  std::function<void(int, int, double, double)> corner;
  std::function<void(int, const Eigen::Vector3d&, const Eigen::Vector3d&)> imu;
  std::function<void(int, const Eigen::Vector3d&, const Eigen::Vector3d&)> robot;
};

void VisitResiduals(const Dataset& d, const CalibState& s, const ResidualVisitor& v) {
  const PoseSpline& sp = s.spline;
  auto knots = [&](int seg, const double* q[4], const double* p[4]) {
    for (int k = 0; k < 4; ++k) {
      q[k] = sp.q[seg + k].data();
      p[k] = sp.p[seg + k].data();
    }
  };
  if (v.corner && d.has_camera()) {
    for (int i = 0; i < static_cast<int>(d.images.size()); ++i) {
      const ImageObs& im = d.images[i];
      const double t_pc = s.PcTime(im.stamp_ns);
      int seg;
      double u;
      if (im.ids.empty() || !sp.Locate(RobotTime(s.clock, t_pc, true), &seg, &u)) continue;
      std::vector<Eigen::Vector3d> pts;
      for (int id : im.ids) pts.push_back(d.target.points[id]);
      ImageResidual f(s.lens, pts, im.uv, t_pc, sp.t0 + seg * sp.dt, 1.0 / sp.dt, 1.0, RobustLoss{});
      const double *q[4], *p[4];
      knots(seg, q, p);
      std::vector<double> r(2 * pts.size());
      if (!f(q[0], q[1], q[2], q[3], p[0], p[1], p[2], p[3], s.q_tool_cam, s.p_tool_cam, s.q_base_target,
             s.p_base_target, s.intrinsics, s.clock, r.data()))
        continue;
      for (size_t j = 0; j < pts.size(); ++j) v.corner(i, static_cast<int>(j), r[2 * j], r[2 * j + 1]);
    }
  }
  if (v.imu && d.has_imu()) {
    for (int i = 0; i < static_cast<int>(d.imu.size()); ++i) {
      const ImuSample& m = d.imu[i];
      const double t_pc = s.PcTime(m.stamp_ns);
      int seg;
      double u;
      if (!sp.Locate(RobotTime(s.clock, t_pc, false), &seg, &u)) continue;
      ImuResidual f(m.gyro, m.accel, t_pc, sp.t0 + seg * sp.dt, 1.0 / sp.dt, 1.0, 1.0, s.gravity_magnitude,
                    RobustLoss{}, RobustLoss{});
      const double *q[4], *p[4];
      knots(seg, q, p);
      double r[6];
      f(q[0], q[1], q[2], q[3], p[0], p[1], p[2], p[3], s.q_tool_cam, s.p_tool_cam, s.q_cam_imu, s.p_cam_imu,
        s.gyro_M, s.gyro_bias, s.accel_M, s.accel_bias, s.gravity_tilt, s.clock, r);
      v.imu(i, m.gyro + Eigen::Vector3d(r[0], r[1], r[2]), m.accel + Eigen::Vector3d(r[3], r[4], r[5]));
    }
  }
  if (v.robot && d.has_robot()) {
    for (int i = 0; i < static_cast<int>(d.robot.size()); ++i) {
      const RobotPose& rp = d.robot[i];
      const double t = s.RobotTime(rp.stamp_ns);
      int seg;
      double u;
      if (!sp.Locate(t, &seg, &u)) continue;
      const Pose T = sp.PoseAt(t);
      v.robot(i, T.p - rp.T_base_tool.p, LogQ(Eigen::Quaterniond(rp.T_base_tool.q.conjugate() * T.q)));
    }
  }
}

// Accumulates one sensor's statistics.
struct StatAcc {
  double ss = 0, ssw = 0, mx = 0;
  long n = 0, comps = 0, outl = 0;
  void Add(double e2, int comps_in, double sigma, const RobustLoss* loss) {
    ss += e2;
    ssw += e2 / (sigma * sigma);
    comps += comps_in;
    n += 1;
    mx = std::max(mx, std::sqrt(e2));
    if (loss && loss->IsOutlier(e2 / (sigma * sigma))) ++outl;
  }
  void Finish(const std::string& name, const char* unit, std::map<std::string, SensorResiduals>* out) const {
    if (n == 0) return;
    SensorResiduals r;
    r.count = n;
    r.rms = std::sqrt(ss / comps);
    r.max = mx;
    r.outliers = outl;
    r.unit = unit;
    r.normalized_rms = std::sqrt(ssw / comps);
    (*out)[name] = r;
  }
};

}  // namespace

std::map<std::string, SensorResiduals> EvaluateResiduals(const Dataset& d, const CalibState& s,
                                                         const JointConfig& c) {
  const NoiseStd noise = Whitening(d, EffectiveNoise(d.noise, c));
  StatAcc cam, gyro, accel, rpos, rrot;
  ResidualVisitor v;
  v.corner = [&](int, int, double du, double dv) { cam.Add(du * du + dv * dv, 2, noise.corner_px, &c.camera_loss); };
  v.imu = [&](int i, const Eigen::Vector3d& w_pred, const Eigen::Vector3d& a_pred) {
    gyro.Add((w_pred - d.imu[i].gyro).squaredNorm(), 3, noise.gyro, &c.gyro_loss);
    accel.Add((a_pred - d.imu[i].accel).squaredNorm(), 3, noise.accel, &c.accel_loss);
  };
  v.robot = [&](int, const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) {
    rpos.Add(dp.squaredNorm(), 3, noise.robot_pos, nullptr);
    rrot.Add(dr.squaredNorm(), 3, noise.robot_rot, nullptr);
  };
  VisitResiduals(d, s, v);
  std::map<std::string, SensorResiduals> out;
  cam.Finish("camera", "px", &out);
  gyro.Finish("gyro", "rad/s", &out);
  accel.Finish("accel", "m/s^2", &out);
  rpos.Finish("robot_position", "m", &out);
  rrot.Finish("robot_rotation", "rad", &out);
  return out;
}

void WriteResidualFiles(const Dataset& d, const JointOutput& jo, const std::string& dir) {
  const CalibState& s = jo.state;
  std::string cam = "stamp_ns,corner_id,u,v,du,dv\n", imu;
  imu = "stamp_ns,gyro_meas_x,gyro_meas_y,gyro_meas_z,gyro_pred_x,gyro_pred_y,gyro_pred_z,"
        "accel_meas_x,accel_meas_y,accel_meas_z,accel_pred_x,accel_pred_y,accel_pred_z\n";
  char buf[512];
  ResidualVisitor v;
  v.corner = [&](int i, int j, double du, double dv) {
    const ImageObs& im = d.images[i];
    std::snprintf(buf, sizeof buf, "%lld,%d,%.4f,%.4f,%.5f,%.5f\n", static_cast<long long>(im.stamp_ns), im.ids[j],
                  im.uv[j].x(), im.uv[j].y(), du, dv);
    cam += buf;
  };
  v.imu = [&](int i, const Eigen::Vector3d& w, const Eigen::Vector3d& a) {
    const ImuSample& m = d.imu[i];
    std::snprintf(buf, sizeof buf, "%lld,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g\n",
                  static_cast<long long>(m.stamp_ns), m.gyro.x(), m.gyro.y(), m.gyro.z(), w.x(), w.y(), w.z(),
                  m.accel.x(), m.accel.y(), m.accel.z(), a.x(), a.y(), a.z());
    imu += buf;
  };
  std::string robot = "stamp_ns,dp_x,dp_y,dp_z,dr_x,dr_y,dr_z\n";
  v.robot = [&](int i, const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) {
    std::snprintf(buf, sizeof buf, "%lld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", static_cast<long long>(d.robot[i].stamp_ns),
                  dp.x(), dp.y(), dp.z(), dr.x(), dr.y(), dr.z());
    robot += buf;
  };
  VisitResiduals(d, s, v);
  if (d.has_camera()) WriteFileAtomic(dir + "/residuals_camera.csv", cam);
  if (d.has_robot()) WriteFileAtomic(dir + "/residuals_robot.csv", robot);
  if (d.has_imu()) WriteFileAtomic(dir + "/residuals_imu.csv", imu);
  if (!jo.init.clock.lags.empty()) {
    std::string cc = "offset_s,correlation\n";
    for (size_t k = 0; k < jo.init.clock.lags.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%.6f,%.6f\n", jo.init.clock.lags[k], jo.init.clock.corr[k]);
      cc += buf;
    }
    WriteFileAtomic(dir + "/clock_correlation.csv", cc);
  }
}

void RefitTrajectory(const Dataset& d, const JointConfig& c, CalibState* s) {
  InitReport r;
  FitSplineToRobot(d, c, EffectiveNoise(d.noise, c), s, &r);
}

JointOutput SolveJoint(const Dataset& d_in, const JointConfig& c_in) {
  JointOutput out;
  CalibState& s = out.state;
  const double t_start = WallSeconds();
  const bool camera_imu = c_in.rig == "camera_imu";
  JointConfig c = c_in;
  const bool use_camera = c.use_camera && d_in.has_camera();
  const bool use_imu = c.use_imu && d_in.has_imu();
  if (camera_imu) {
    if (!use_camera || !use_imu)
      throw InputError(d_in.problem_file, "", "rig camera_imu needs both camera detections and IMU samples");
    // base = target, tool = camera: the two robot transforms are the identity, held; no robot residuals and no
    // robot clock.
    c.use_robot = false;
    for (BlockChoice* b : {&c.blocks.tool_cam_rotation, &c.blocks.tool_cam_translation, &c.blocks.base_target_rotation,
                           &c.blocks.base_target_translation, &c.blocks.clock_offset}) {
      b->mode = BlockMode::kFixed;
      b->nominal.reset();
    }
  } else if (!d_in.has_robot() || !c.use_robot) {
    throw InputError(d_in.problem_file, "key robot",
                     "the joint solver (rig: robot) needs robot poses; for a camera and an IMU without a robot use "
                     "configs/camera_imu.yaml (rig: camera_imu)");
  }
  if (!use_camera && !use_imu) throw InputError(d_in.problem_file, "", "neither camera nor IMU data to calibrate");
  const NoiseSpec noise_spec = EffectiveNoise(d_in.noise, c);
  const NoiseStd noise = Whitening(d_in, noise_spec);
  s.gravity_magnitude = d_in.gravity_magnitude;
  s.pc_ref_ns = INT64_MAX;
  if (use_imu) s.pc_ref_ns = std::min(s.pc_ref_ns, d_in.imu.front().stamp_ns);
  if (use_camera) s.pc_ref_ns = std::min(s.pc_ref_ns, d_in.images.front().stamp_ns);
  s.robot_ref_ns = camera_imu ? s.pc_ref_ns : d_in.robot.front().stamp_ns;
  s.lens = LensModelFromString(d_in.camera.model);

  // Nominal values from the configuration.
  auto set_vec = [](const BlockChoice& b, double* dst, int n) {
    if (b.nominal)
      for (int i = 0; i < n; ++i) dst[i] = (*b.nominal)[i];
  };
  set_vec(c.blocks.accel_M, s.accel_M, 6);
  set_vec(c.blocks.accel_bias, s.accel_bias, 3);
  set_vec(c.blocks.gyro_M, s.gyro_M, 9);
  set_vec(c.blocks.gyro_bias, s.gyro_bias, 3);
  set_vec(c.blocks.gravity, s.gravity_tilt, 2);
  set_vec(c.blocks.cam_imu_translation, s.p_cam_imu, 3);
  if (c.blocks.cam_imu_rotation.nominal) {
    const Eigen::Quaterniond q = ExpQ(Eigen::Vector3d(c.blocks.cam_imu_rotation.nominal->head<3>()));
    s.q_cam_imu[0] = q.x(), s.q_cam_imu[1] = q.y(), s.q_cam_imu[2] = q.z(), s.q_cam_imu[3] = q.w();
  }
  if (c.blocks.clock_drift.nominal) s.clock[1] = (*c.blocks.clock_drift.nominal)[0];
  if (c.blocks.clock_camera_latency.nominal) s.clock[2] = (*c.blocks.clock_camera_latency.nominal)[0];

  // 1-5: initialisation.
  const double t_init0 = WallSeconds();
  // Without a robot, the camera's poses from the images (solvePnP) play the robot's part in the
  // initialisation: a pseudo-robot stream T_base_tool := T_target_cam on the PC clock.
  Dataset pseudo;
  if (camera_imu) {
    InitIntrinsics(d_in, c, &s, &out.init);
    if (!c.quiet)
      std::fprintf(stderr, "init: intrinsics %s: fx %.2f fy %.2f cx %.2f cy %.2f\n",
                   c.blocks.intrinsics.nominal ? "from the configuration" : "by Zhang's method", s.intrinsics[0],
                   s.intrinsics[1], s.intrinsics[2], s.intrinsics[3]);
    pseudo = CameraPoseDataset(d_in, s, &out.init);
    if (!c.quiet)
      std::fprintf(stderr, "init: %zu camera poses from the images (solvePnP) stand in for the robot's\n",
                   pseudo.robot.size());
    if (!c.blocks.clock_camera_latency.nominal && c.blocks.clock_camera_latency.mode != BlockMode::kFixed) {
      // The cross-correlation of gyro and camera angular speeds: its "offset" is the camera latency.
      JointConfig cc = c;
      cc.clock_window = std::min(c.clock_window, 1.0);
      out.init.clock = InitClockOffset(pseudo, cc, s);
      s.clock[2] = out.init.clock.offset;
      if (!c.quiet)
        std::fprintf(stderr, "init: camera latency %.3f ms from the angular-speed cross-correlation (peak %.3f)\n",
                     s.clock[2] * 1e3, out.init.clock.peak);
      out.init.clock.lags.clear();
      out.init.clock.corr.clear();
    }
    const int64_t shift = static_cast<int64_t>(std::llround(s.clock[2] * 1e9));
    for (auto& rp : pseudo.robot) rp.stamp_ns -= shift;
  }
  const Dataset& d = camera_imu ? pseudo : d_in;
  if (c.blocks.clock_offset.nominal) {
    s.SetAbsoluteOffset((*c.blocks.clock_offset.nominal)[0]);
  } else if (camera_imu) {
    s.clock[0] = 0.0;
  } else if (use_imu) {
    // Angular speed first; for motion without rotation the specific force; without either, the offset stays at
    // init.clock_center (the degenerate-motion check then holds it when the data cannot determine it).
    const char* source = "angular-speed";
    try {
      out.init.clock = InitClockOffset(d, c, s);
    } catch (const SolveError& e) {
      std::fprintf(stderr, "warning: %s; trying the specific force\n", e.what());
      source = "specific-force";
      try {
        out.init.clock = InitClockOffsetFromAccel(d, c, s);
      } catch (const SolveError& e2) {
        std::fprintf(stderr, "warning: %s; the clock offset starts at init.clock_center = %g s\n", e2.what(),
                     c.clock_center);
        source = nullptr;
        out.init.clock = ClockInit{};
        out.init.clock.offset = c.clock_center - s.RefDifference();
      }
    }
    s.clock[0] = out.init.clock.offset;
    if (!c.quiet && source)
      std::fprintf(stderr, "init: clock offset %.6f s from the %s cross-correlation (peak %.3f, next %.3f)\n",
                   s.AbsoluteOffset(), source, out.init.clock.peak, out.init.clock.second);
  } else {
    s.SetAbsoluteOffset(c.clock_center);
  }
  if (camera_imu) {
    // T_tool_cam = T_base_target = identity (the state's default).
  } else if (use_camera) {
    InitIntrinsics(d, c, &s, &out.init);
    if (!c.quiet)
      std::fprintf(stderr, "init: intrinsics by Zhang's method on %d images (RMS %.3f px): fx %.2f fy %.2f cx %.2f cy %.2f\n",
                   out.init.images_zhang, out.init.zhang_rms_px, s.intrinsics[0], s.intrinsics[1], s.intrinsics[2],
                   s.intrinsics[3]);
    InitHandEye(d, c, &s, &out.init);
    if (!c.quiet)
      std::fprintf(stderr, "init: hand-eye / robot-world (Shah) on %d frames: T_tool_cam t = (%.4f %.4f %.4f) m\n",
                   out.init.hand_eye_frames, s.p_tool_cam[0], s.p_tool_cam[1], s.p_tool_cam[2]);
  } else {
    // IMU without a camera: T_tool_cam must be given (it places the IMU).
    InitHandEye(d, c, &s, &out.init);
  }
  if (use_imu && !c.blocks.cam_imu_rotation.nominal) InitCamImuRotation(d, &s, &out.init);
  if (camera_imu) {
    // The image poses are noisy and sparser than the knots: fitted directly they would give the spline wild
    // angular rates between images. Fit a smooth spline first (knots at 0.1 s, or the configured spacing if
    // coarser), then the configured one to 200 Hz samples of it.
    JointConfig coarse = c;
    coarse.knot_spacing = std::max(0.1, c.knot_spacing);
    FitSplineToRobot(d, coarse, d.noise, &s, &out.init);
    if (coarse.knot_spacing > c.knot_spacing) {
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
  } else {
    FitSplineToRobot(d, c, noise_spec, &s, &out.init);
  }
  if (!c.quiet)
    std::fprintf(stderr, "init: spline with %d knots (%.3f s) fitted to %zu %s poses (RMS %.2e m, %.2e rad)\n",
                 s.spline.num_knots(), s.spline.dt, d.robot.size(), camera_imu ? "camera" : "robot",
                 out.init.spline_fit_rms_m, out.init.spline_fit_rms_rad);
  if (camera_imu && !c.blocks.gravity.nominal) {
    InitGravity(d_in, &s);
    if (!c.quiet) {
      const Eigen::Vector3d g = s.GravityBase();
      std::fprintf(stderr, "init: gravity in the target frame (%.3f %.3f %.3f) m/s^2 from the mean specific force\n",
                   g.x(), g.y(), g.z());
    }
  }
  const double t_init = WallSeconds() - t_init0;

  // Degenerate motion: what the robot excited, and the directions the information at the start leaves
  // undetermined; each is held (degenerate.action) and said so.
  MotionSummary motion;
  if (!camera_imu) {
    motion = SummariseMotion(d);
    if (!motion.message.empty())
      std::fprintf(stderr, "warning: motion %s: %s (tool rate RMS per principal axis %.3g %.3g %.3g rad/s, position "
                   "RMS %.3g %.3g %.3g m)\n", motion.kind.c_str(), motion.message.c_str(), motion.rotation_rms[0],
                   motion.rotation_rms[1], motion.rotation_rms[2], motion.translation_rms[0],
                   motion.translation_rms[1], motion.translation_rms[2]);
  }
  std::vector<Hold> hold_list;
  std::map<std::string, double> holds;
  // A hold enters `holds` (prior sigma, 0 = fixed) and is warned with its reason and the motion that would help.
  auto announce_hold = [&](const Hold& h) {
    const ParameterAdvice a = Advice(h.name);
    holds[h.name] = c.degenerate_action == "fix" ? 0.0 : c.degenerate_prior_scale * a.weak_sigma;
    std::string with;
    if (h.eigenvalue > 0) {
      for (const auto& n : h.direction) with += (with.empty() ? "; with: " : ", ") + n;
      char rel[64];
      std::snprintf(rel, sizeof rel, "; relative information %.1e", h.eigenvalue);
      with += rel;
    }
    std::fprintf(stderr, "warning: %s cannot be determined from this data (%s%s); %s; it needs %s\n", h.name.c_str(),
                 h.reason.c_str(), with.c_str(),
                 c.degenerate_action == "fix" ? "held at its start value (degenerate.action: fix)"
                                              : "held by a prior at its start value (degenerate.action: prior)",
                 a.motion);
  };
  if (c.degenerate_action != "none") {
    // Without motion the Gauss-Newton information about the clock offset comes only from the trajectory's fit to
    // robot noise (its velocity is noise): not information about the offset. Held whatever the eigenvalues say.
    std::vector<std::pair<std::string, std::string>> forced;
    if (motion.kind == "static" && c.blocks.clock_offset.mode != BlockMode::kFixed)
      forced.push_back({"clock.offset", "no motion: its apparent information is the trajectory fitting robot noise"});
    try {
      JointProblem probe(d, c, noise, &s);
      const Information info0 = ComputeSchurInformation(probe, s, c.threads);
      hold_list = ChooseHolds(info0.S, CalibTangentNames(probe.blocks()), c.degenerate_ratio, c.degenerate_weak_factor, forced, c.quiet);
    } catch (const SolveError& e) {
      std::fprintf(stderr, "warning: the observability check at the start failed (%s); nothing held\n", e.what());
    }
    for (const Hold& h : hold_list) announce_hold(h);
  }

  // Solve, rebuilding when a measurement's spline segment changed with the clock.
  const double t_solve0 = WallSeconds();
  std::unique_ptr<JointProblem> jp;
  ceres::Solver::Summary summary;
  int total_iterations = 0, rounds = 0;
  YAML::Node round_log;
  auto solve = [&] {
    for (rounds = 1; rounds <= c.max_segment_rounds; ++rounds) {
      jp = std::make_unique<JointProblem>(d, c, noise, &s, holds);
      ceres::Solver::Options so;
      so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
      ApplySolverKeys(c, &so);
      ProgressCallback cb(c.quiet);
      so.callbacks.push_back(&cb);
      if (!c.quiet)
        std::fprintf(stderr, "solve: round %d: %d residual blocks, %d calibration parameters, %d trajectory parameters\n",
                     rounds, jp->problem().NumResidualBlocks(), jp->num_calib_tangent(), 6 * s.spline.num_knots());
      ceres::Solve(so, &jp->problem(), &summary);
      ThrowIfInterrupted("the joint solve, round " + std::to_string(rounds));
      total_iterations += static_cast<int>(summary.iterations.size()) - 1;
      YAML::Node rl;
      rl["round"] = rounds;
      rl["iterations"] = static_cast<int>(summary.iterations.size()) - 1;
      rl["initial_cost"] = summary.initial_cost;
      rl["final_cost"] = summary.final_cost;
      rl["termination"] = ceres::TerminationTypeToString(summary.termination_type);
      round_log.push_back(rl);
      if (summary.termination_type == ceres::FAILURE || !std::isfinite(summary.final_cost))
        throw SolveError("the solver failed: " + summary.message);
      const int changed = jp->SegmentChanges();
      if (changed == 0) break;
      if (!c.quiet) std::fprintf(stderr, "solve: %d measurements moved to another spline segment; rebuilding\n", changed);
    }
    if (summary.termination_type == ceres::NO_CONVERGENCE) {
      // Stopped by the iteration limit: acceptable when the cost has settled (the last successful step changed it
      // by less than 1e-5 relative; a weakly determined direction may still be moving, which the observability
      // report names), an error otherwise.
      double last_rel = 1.0;
      for (auto it = summary.iterations.rbegin(); it != summary.iterations.rend(); ++it) {
        if (!it->step_is_successful || it->iteration == 0) continue;
        last_rel = std::abs(it->cost_change) / std::max(1e-300, it->cost + it->cost_change);
        break;
      }
      if (!(last_rel < 1e-5))
        throw SolveError("no convergence within " + std::to_string(c.max_iterations) +
                         " iterations (solver.max_iterations); final cost " + std::to_string(summary.final_cost));
      std::fprintf(stderr, "warning: stopped at solver.max_iterations = %d with the cost settled (last relative "
                   "decrease %.1e); weakly determined parameters may not have settled (see the observability "
                   "warnings)\n", c.max_iterations, last_rel);
    }
  };
  const CalibState s_start = s;
  solve();
  double t_solve = WallSeconds() - t_solve0;

  // Covariance.
  const double t_cov0 = WallSeconds();
  Information info =
      c.covariance_method == "ceres" ? ComputeCeresInformation(*jp) : ComputeSchurInformation(*jp, s, c.threads);
  Marginal marg = Marginalise(info.S, CalibTangentNames(jp->blocks()), c.unobservable_ratio);
  // The information at the solution with nothing held (the hold check and the tie analysis), computed once per
  // solution.
  struct FreeInformation {
    Eigen::MatrixXd S;
    std::vector<std::string> names;
  };
  std::optional<FreeInformation> free_info;
  auto free_information = [&]() -> const FreeInformation& {
    if (!free_info) {
      JointProblem probe(d, c, noise, &s);
      free_info = FreeInformation{ComputeSchurInformation(probe, s, c.threads).S, CalibTangentNames(probe.blocks())};
    }
    return *free_info;
  };
  // The check at the start used the information at the initial estimate, which a degenerate initialisation can
  // misrepresent. When the solution shows a parameter unobservable or weaker than degenerate.weak_factor x its weak
  // threshold, the hold choice is redone there (the first holds kept) and the problem solved again from the start.
  if (c.degenerate_action != "none" && c.degenerate_weak_factor > 0) {
    bool recheck = false;
    for (const auto& p : marg.observability["parameters"]) {
      const std::string st = p["status"].as<std::string>();
      if (st == "unobservable" ||
          (st == "weak" && p["sigma"].as<double>() > c.degenerate_weak_factor * Advice(p["name"].as<std::string>()).weak_sigma))
        recheck = true;
    }
    if (recheck) {
      std::vector<Hold> more;
      try {
        std::vector<std::pair<std::string, std::string>> forced;
        for (const Hold& h : hold_list) forced.push_back({h.name, h.reason});
        const FreeInformation& fi = free_information();
        more = ChooseHolds(fi.S, fi.names, c.degenerate_ratio, c.degenerate_weak_factor, forced, true);
      } catch (const SolveError& e) {
        std::fprintf(stderr, "warning: the observability check at the solution failed (%s)\n", e.what());
      }
      if (more.size() > hold_list.size()) {
        for (size_t k = hold_list.size(); k < more.size(); ++k) {
          Hold h = more[k];
          h.reason = "at the solution: " + h.reason;
          announce_hold(h);
          hold_list.push_back(h);
        }
        if (!c.quiet) std::fprintf(stderr, "solve: solving again from the start with %zu parameters held\n",
                                   hold_list.size());
        s = s_start;
        free_info.reset();
        const double t_resolve0 = WallSeconds();
        solve();
        t_solve += WallSeconds() - t_resolve0;
        info = c.covariance_method == "ceres" ? ComputeCeresInformation(*jp) : ComputeSchurInformation(*jp, s, c.threads);
        marg = Marginalise(info.S, CalibTangentNames(jp->blocks()), c.unobservable_ratio);
      }
    }
  }
  std::vector<Tie> ties;
  if (!hold_list.empty()) {
    // What the held values carry with them, from the information at the solution with nothing held.
    try {
      const FreeInformation& fi = free_information();
      ties = FindTies(fi.S, fi.names, c.degenerate_ratio, c.degenerate_weak_factor, hold_list);
    } catch (const SolveError& e) {
      std::fprintf(stderr, "warning: the tie analysis of the held parameters failed (%s)\n", e.what());
    }
    if (!ties.empty()) {
      std::string list;
      for (const Tie& t : ties) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "%s%s (sigma %.3g -> %.3g)", list.empty() ? "" : ", ", t.name.c_str(), t.sigma,
                      t.sigma_released);
        list += buf;
      }
      std::fprintf(stderr, "warning: these estimates rest on the held values (their sigmas are conditional on them; "
                   "with each held value free within %.3g x its weak threshold they grow as shown): %s\n",
                   std::max(1.0, c.degenerate_weak_factor), list.c_str());
    }
  }
  const double t_cov = WallSeconds() - t_cov0;
  for (const auto& p : marg.observability["parameters"]) {
    const std::string st = p["status"].as<std::string>();
    if (st != "ok")
      std::fprintf(stderr, "warning: %s is %s (%s); it needs %s\n", p["name"].as<std::string>().c_str(), st.c_str(),
                   p["reason"].as<std::string>().c_str(), p["motion"].as<std::string>().c_str());
  }

  // Result: the named scalars with sigma, and their joint covariance.
  Result& res = out.result;
  res.method = "joint";
  res.dataset = d_in.problem_file;
  res.estimates = StateEstimates(s, use_camera, use_imu, !camera_imu);
  if (camera_imu)
    res.estimates.erase(std::remove_if(res.estimates.begin(), res.estimates.end(),
                                       [](const Estimate& e) { return e.name == "clock.offset"; }),
                        res.estimates.end());
  std::map<std::string, int> tidx;
  for (size_t k = 0; k < marg.tangent_names.size(); ++k) tidx[marg.tangent_names[k]] = static_cast<int>(k);
  const int nt = static_cast<int>(marg.tangent_names.size());
  // G maps tangent coordinates to the named scalars.
  std::vector<std::string> names;
  std::vector<Eigen::VectorXd> rows;
  for (auto& e : res.estimates) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(nt);
    bool has = false, observable = true;
    if (holds.count(e.name) && c.degenerate_action == "fix") {
      e.status = "held";
      continue;
    }
    if (e.name.rfind("gravity.", 0) == 0) {
      const int axis = e.name.back() - 'x';
      for (int k = 0; k < 2; ++k) {
        const std::string tn = k == 0 ? "gravity.tilt_x" : "gravity.tilt_y";
        if (!tidx.count(tn)) continue;
        double tp[2] = {s.gravity_tilt[0], s.gravity_tilt[1]}, tm[2] = {tp[0], tp[1]};
        tp[k] += 1e-6;
        tm[k] -= 1e-6;
        g[tidx[tn]] = (GravityFromTilt(tp, s.gravity_magnitude)[axis] - GravityFromTilt(tm, s.gravity_magnitude)[axis]) / 2e-6;
        has = true;
        observable = observable && marg.observable[tidx[tn]];
      }
    } else if (tidx.count(e.name)) {
      g[tidx[e.name]] = 1.0;
      has = true;
      observable = marg.observable[tidx[e.name]];
    }
    if (!has) {
      e.status = "fixed";
      continue;
    }
    if (!observable) {
      e.status = "unobservable";
      continue;
    }
    e.status = "estimated";
    names.push_back(e.name);
    rows.push_back(g);
  }
  Eigen::MatrixXd G(rows.size(), nt);
  for (size_t i = 0; i < rows.size(); ++i) G.row(i) = rows[i].transpose();
  res.covariance = G * marg.cov * G.transpose();
  res.covariance_names = names;
  for (auto& e : res.estimates) {
    auto it = std::find(names.begin(), names.end(), e.name);
    if (it != names.end()) {
      const int i = static_cast<int>(it - names.begin());
      e.sigma = std::sqrt(std::max(0.0, res.covariance(i, i)));
    }
  }
  res.residuals = EvaluateResiduals(d_in, s, c);
  const long dof = info.num_residuals - nt - 6L * s.spline.num_knots();
  res.variance_factor = dof > 0 ? info.chi2 / dof : 0.0;
  YAML::Node solver;
  solver["iterations"] = total_iterations;
  solver["rounds"] = round_log;
  solver["termination"] = ceres::TerminationTypeToString(summary.termination_type);
  solver["message"] = summary.message;
  solver["final_cost"] = summary.final_cost;
  solver["residual_blocks"] = jp->problem().NumResidualBlocks();
  solver["residuals"] = jp->problem().NumResiduals();
  solver["calibration_parameters"] = nt;
  solver["trajectory_knots"] = s.spline.num_knots();
  solver["knot_spacing_s"] = s.spline.dt;
  solver["skipped_images_outside_trajectory"] = jp->skipped_images();
  solver["skipped_imu_outside_trajectory"] = jp->skipped_imu();
  YAML::Node times;
  times["initialisation_s"] = t_init;
  times["solve_s"] = t_solve;
  times["covariance_s"] = t_cov;
  times["total_s"] = WallSeconds() - t_start;
  solver["times"] = times;
  solver["covariance_method"] = c.covariance_method == "ceres"
                                    ? "ceres::Covariance SPARSE_QR (reference); sigma from the configured noise"
                                    : "Schur complement over the trajectory (CHOLMOD); sigma from the configured noise";
  YAML::Node ct;
  ct["jacobian_evaluation_s"] = summary.jacobian_evaluation_time_in_seconds;
  ct["residual_evaluation_s"] = summary.residual_evaluation_time_in_seconds;
  ct["linear_solver_s"] = summary.linear_solver_time_in_seconds;
  ct["minimizer_s"] = summary.minimizer_time_in_seconds;
  ct["preprocessor_s"] = summary.preprocessor_time_in_seconds;
  solver["last_round_breakdown"] = ct;
  res.solver = solver;
  YAML::Node init;
  init["clock_offset_s"] = out.init.clock.lags.empty() ? s.AbsoluteOffset() : out.init.clock.offset + s.RefDifference();
  init["clock_correlation_peak"] = out.init.clock.peak;
  init["clock_correlation_next_best"] = out.init.clock.second;
  init["zhang_images"] = out.init.images_zhang;
  init["zhang_rms_px"] = out.init.zhang_rms_px;
  init["hand_eye_frames"] = out.init.hand_eye_frames;
  init["cam_imu_rotation_samples"] = out.init.cam_imu_samples;
  init["spline_fit_rms_m"] = out.init.spline_fit_rms_m;
  init["spline_fit_rms_rad"] = out.init.spline_fit_rms_rad;
  res.extra["initialisation"] = init;
  res.extra["observability"] = marg.observability;
  {
    YAML::Node held(YAML::NodeType::Sequence);
    for (const Hold& h : hold_list) {
      YAML::Node n;
      n["name"] = h.name;
      n["action"] = c.degenerate_action == "fix" ? "held at its start value"
                                                 : "prior at its start value, sigma " + std::to_string(holds[h.name]);
      if (c.degenerate_action != "fix") n["prior_sigma"] = holds[h.name];
      YAML::Node dir(YAML::NodeType::Sequence);
      for (const auto& x : h.direction) dir.push_back(x);
      n["undetermined_direction"] = dir;
      n["reason"] = h.reason;
      n["relative_information"] = h.eigenvalue;
      n["motion"] = Advice(h.name).motion;
      held.push_back(n);
    }
    res.extra["observability"]["held"] = held;
    YAML::Node tied(YAML::NodeType::Sequence);
    for (const Tie& t : ties) {
      YAML::Node n;
      n["name"] = t.name;
      n["sigma"] = t.sigma;
      n["sigma_held_released"] = t.sigma_released;
      tied.push_back(n);
    }
    res.extra["observability"]["tied_to_held"] = tied;
    res.extra["observability"]["tied_to_held_note"] =
        "estimated parameters whose sigma (conditional on the held values) at least doubles in variance when each "
        "held value is free within degenerate.weak_factor x its weak threshold: they are only as right as the held "
        "values";
    if (!camera_imu) {
      YAML::Node m;
      m["kind"] = motion.kind;
      m["message"] = motion.message;
      m["tool_rate_rms_rad_s"] = std::vector<double>{motion.rotation_rms[0], motion.rotation_rms[1], motion.rotation_rms[2]};
      m["tool_position_rms_m"] =
          std::vector<double>{motion.translation_rms[0], motion.translation_rms[1], motion.translation_rms[2]};
      res.extra["observability"]["motion"] = m;
    }
  }
  YAML::Node refs;
  refs["robot_reference_ns"] = s.robot_ref_ns;
  refs["pc_reference_ns"] = s.pc_ref_ns;
  refs["note"] = "clock.drift scales PC time measured from pc_reference_ns";
  res.extra["time_references"] = refs;
  // Projection uncertainty (mrcal's definition, worst-direction stdev over a 16 x 12 grid, point at infinity)
  // from the marginal covariance of the intrinsics alone: the point is held in the camera frame.
  if (use_camera && res.Find("camera.fx") && res.Find("camera.fx")->sigma) {
    const ProjectionUncertaintyGrid g =
        ProjectionUncertaintyOfResult(res, s.lens, d_in.camera.width, d_in.camera.height, ProjectionUncertaintyOptions{});
    YAML::Node pu = ProjectionUncertaintySummary(g, kProjectionUncertaintyFile);
    pu["grid_rows"] = ProjectionUncertaintyGridNode(g);
    res.extra["projection_uncertainty"] = pu;
  }
  if (camera_imu) {
    YAML::Node rig;
    rig["rig"] = "camera_imu";
    rig["frames"] = "no robot: base = target, tool = camera; gravity.* is gravity in the target frame; the "
                    "trajectory is T_target_cam on the PC clock; clock.camera_latency: t_true = t_cam_stamp - latency";
    rig["camera_poses_for_init"] = out.init.hand_eye_frames;
    res.extra["rig"] = rig;
  }
  return out;
}

}  // namespace rigcal
