// Projection uncertainty (conventions in rigcal/solver/projection_uncertainty.h).
#include "rigcal/solver/projection_uncertainty.h"

#include <ceres/jet.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <Eigen/LU>

namespace rigcal {

double WorstDirectionStdev(const Eigen::Matrix2d& cov) {
  const double a = cov(0, 0), b = 0.5 * (cov(0, 1) + cov(1, 0)), c = cov(1, 1);
  return std::sqrt(std::max(0.0, 0.5 * (a + c) + std::sqrt(0.25 * (a - c) * (a - c) + b * b)));
}

bool ProjectionJacobians(LensModel lens, const double* intr, const Eigen::Vector3d& p_cam,
                         Eigen::Matrix<double, 2, 9>* dq_dintr, Eigen::Matrix<double, 2, 3>* dq_dp) {
  using J = ceres::Jet<double, 12>;
  J in[9];
  for (int k = 0; k < 9; ++k) in[k] = J(intr[k], k);
  const Vec3<J> p(J(p_cam.x(), 9), J(p_cam.y(), 10), J(p_cam.z(), 11));
  J uv[2];
  if (!Project(lens, in, p, uv)) return false;
  for (int r = 0; r < 2; ++r) {
    if (dq_dintr)
      for (int k = 0; k < 9; ++k) (*dq_dintr)(r, k) = uv[r].v[k];
    if (dq_dp)
      for (int k = 0; k < 3; ++k) (*dq_dp)(r, k) = uv[r].v[9 + k];
  }
  return true;
}

// Newton on m = (x, y): f(m) = Project(intr, [x, y, 1]) - q = 0, Jacobian by Jets; a step is halved while it
// does not reduce |f| (the distortion polynomial can fold far outside the image).
bool Unproject(LensModel lens, const double* intr, const Eigen::Vector2d& q, Eigen::Vector3d* ray) {
  using J = ceres::Jet<double, 2>;
  Eigen::Vector2d m((q.x() - intr[2]) / intr[0], (q.y() - intr[3]) / intr[1]);
  J in[9];
  for (int k = 0; k < 9; ++k) in[k] = J(intr[k]);
  auto eval = [&](const Eigen::Vector2d& mm, Eigen::Vector2d* f, Eigen::Matrix2d* jac) {
    J uv[2];
    if (!Project(lens, in, Vec3<J>(J(mm.x(), 0), J(mm.y(), 1), J(1.0)), uv)) return false;
    *f = Eigen::Vector2d(uv[0].a - q.x(), uv[1].a - q.y());
    if (jac) *jac << uv[0].v[0], uv[0].v[1], uv[1].v[0], uv[1].v[1];
    return true;
  };
  Eigen::Vector2d f;
  Eigen::Matrix2d jac;
  if (!eval(m, &f, &jac)) return false;
  for (int it = 0; it < 100 && f.norm() > 1e-12; ++it) {
    const Eigen::Vector2d step = jac.fullPivLu().solve(-f);
    double a = 1.0;
    Eigen::Vector2d fn;
    Eigen::Matrix2d jn;
    while (a > 1e-6) {
      if (eval(m + a * step, &fn, &jn) && fn.norm() < f.norm()) break;
      a *= 0.5;
    }
    if (a <= 1e-6) break;
    m += a * step;
    f = fn;
    jac = jn;
  }
  if (!(f.norm() <= 1e-10)) return false;
  *ray = Eigen::Vector3d(m.x(), m.y(), 1.0).normalized();
  return true;
}

ProjectionUncertaintyGrid ComputeProjectionUncertainty(LensModel lens, const double* intr, int width, int height,
                                                       const ProjectionUncertaintyOptions& o,
                                                       const PixelCovarianceFn& var_q, const std::string& covariance) {
  if (o.grid_width < 2 || o.grid_height < 2) throw std::invalid_argument("projection uncertainty: grid below 2x2");
  if (!(o.range_m > 0)) throw std::invalid_argument("projection uncertainty: range must be > 0 m (or infinity)");
  ProjectionUncertaintyGrid g;
  g.range_m = o.range_m;
  g.nx = o.grid_width;
  g.ny = o.grid_height;
  g.width = width;
  g.height = height;
  g.covariance = covariance;
  const bool inf = std::isinf(o.range_m);
  // Worst-direction and rms stdev at q; false when q cannot be unprojected.
  auto at = [&](const Eigen::Vector2d& q, double* worst, double* rms) {
    Eigen::Vector3d v;
    if (!Unproject(lens, intr, q, &v)) return false;
    const Eigen::Matrix2d V = var_q(inf ? v : Eigen::Vector3d(o.range_m * v), inf);
    *worst = WorstDirectionStdev(V);
    *rms = std::sqrt(std::max(0.0, 0.5 * V.trace()));
    return std::isfinite(*worst);
  };
  double sum = 0;
  int n = 0;
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const Eigen::Vector2d q((width - 1.0) * i / (g.nx - 1), (height - 1.0) * j / (g.ny - 1));
      double w = NAN, r = NAN;
      const bool ok = at(q, &w, &r);
      g.q.push_back(q);
      g.worst.push_back(ok ? w : NAN);
      g.rms.push_back(ok ? r : NAN);
      g.valid.push_back(ok);
      if (ok) {
        sum += w;
        ++n;
        g.max = std::max(g.max, w);
      }
    }
  }
  if (n == 0) throw std::invalid_argument("projection uncertainty: no grid pixel could be unprojected");
  g.mean = sum / n;
  double r;
  if (!at(Eigen::Vector2d(0.5 * (width - 1.0), 0.5 * (height - 1.0)), &g.centre, &r)) g.centre = NAN;
  return g;
}

PixelCovarianceFn IntrinsicsOnlyCovariance(LensModel lens, const double* intr, const std::vector<std::string>& names,
                                           const Eigen::MatrixXd& cov, const std::string& prefix) {
  // Rows of the covariance that are intrinsics, and their index in the 9-vector.
  std::vector<int> rows, idx;
  for (size_t r = 0; r < names.size(); ++r)
    for (int k = 0; k < kNumIntrinsics; ++k)
      if (names[r] == prefix + "camera." + IntrinsicName(lens, k)) {
        rows.push_back(static_cast<int>(r));
        idx.push_back(k);
      }
  Eigen::MatrixXd C(rows.size(), rows.size());
  for (size_t a = 0; a < rows.size(); ++a)
    for (size_t b = 0; b < rows.size(); ++b) C(a, b) = cov(rows[a], rows[b]);
  std::array<double, 9> in;
  std::copy(intr, intr + 9, in.begin());
  return [lens, in, idx, C](const Eigen::Vector3d& p, bool) -> Eigen::Matrix2d {
    Eigen::Matrix<double, 2, 9> Ji;
    if (!ProjectionJacobians(lens, in.data(), p, &Ji, nullptr)) return Eigen::Matrix2d::Constant(NAN).eval();
    Eigen::MatrixXd Jf(2, idx.size());
    for (size_t k = 0; k < idx.size(); ++k) Jf.col(k) = Ji.col(idx[k]);
    return Jf * C * Jf.transpose();
  };
}

ProjectionUncertaintyGrid ProjectionUncertaintyOfResult(const Result& r, LensModel lens, int width, int height,
                                                        const ProjectionUncertaintyOptions& o,
                                                        const std::string& prefix) {
  double in[9] = {0};
  for (int k = 0; k < kNumIntrinsics; ++k) {
    const Estimate* e = r.Find(prefix + "camera." + IntrinsicName(lens, k));
    if (e) in[k] = e->value;
    else if (k < 4)
      throw std::invalid_argument("projection uncertainty: the result has no " + prefix + "camera intrinsics");
  }
  return ComputeProjectionUncertainty(lens, in, width, height, o,
                                      IntrinsicsOnlyCovariance(lens, in, r.covariance_names, r.covariance, prefix),
                                      "intrinsics only (result covariance); the point fixed in the camera frame");
}

std::string ProjectionUncertaintyFile(int camera) {
  return camera == 0 ? kProjectionUncertaintyFile : "projection_uncertainty_cam" + std::to_string(camera) + ".csv";
}
std::string ProjectionUncertaintySection(int camera) {
  return camera == 0 ? "projection_uncertainty" : "projection_uncertainty_cam" + std::to_string(camera);
}

YAML::Node ProjectionUncertaintySummary(const ProjectionUncertaintyGrid& g, const std::string& grid_file) {
  YAML::Node n;
  if (std::isinf(g.range_m)) n["range"] = "infinity";
  else n["range"] = g.range_m;
  n["range_unit"] = "m (distance from the camera centre along the ray)";
  n["grid"] = YAML::Node(YAML::NodeType::Sequence);
  n["grid"].push_back(g.nx);
  n["grid"].push_back(g.ny);
  n["grid"].SetStyle(YAML::EmitterStyle::Flow);
  n["statistic"] = "worst-direction stdev = sqrt(largest eigenvalue of Var(q)) (mrcal's worstdirection-stdev)";
  n["centre"] = g.centre;
  n["mean"] = g.mean;
  n["worst"] = g.max;
  n["unit"] = "px";
  n["covariance"] = g.covariance;
  int invalid = 0;
  for (bool v : g.valid) invalid += v ? 0 : 1;
  n["pixels_not_unprojected"] = invalid;
  if (!grid_file.empty()) n["grid_file"] = grid_file;
  return n;
}

void WriteProjectionUncertaintyCsv(const ProjectionUncertaintyGrid& g, const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "#u [px],v [px],worst_stdev [px],rms_stdev [px]\n");
  for (size_t k = 0; k < g.q.size(); ++k)
    std::fprintf(f, "%.17g,%.17g,%.17g,%.17g\n", g.q[k].x(), g.q[k].y(), g.worst[k], g.rms[k]);
  std::fclose(f);
}

YAML::Node ProjectionUncertaintyGridNode(const ProjectionUncertaintyGrid& g) {
  YAML::Node list(YAML::NodeType::Sequence);
  for (size_t k = 0; k < g.q.size(); ++k) {
    YAML::Node row(YAML::NodeType::Sequence);
    row.push_back(g.q[k].x());
    row.push_back(g.q[k].y());
    row.push_back(g.worst[k]);
    row.push_back(g.rms[k]);
    row.SetStyle(YAML::EmitterStyle::Flow);
    list.push_back(row);
  }
  return list;
}

void MoveProjectionUncertaintyGridToFile(Result* r, const std::string& dir) {
  if (!r->extra || !r->extra.IsMap()) return;
  for (int cam = 0; cam < 16; ++cam) {  // camera 0 and at most 15 more (problem.yaml more_cameras:)
    const std::string section = ProjectionUncertaintySection(cam);
    if (!r->extra[section]) continue;
    YAML::Node pu = r->extra[section];
    if (!pu.IsMap() || !pu["grid_rows"]) continue;
    const std::string file = ProjectionUncertaintyFile(cam);
    const std::string path = dir + "/" + file;
    FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + path);
    std::fprintf(f, "#u [px],v [px],worst_stdev [px],rms_stdev [px]\n");
    for (const auto& row : pu["grid_rows"]) {
      std::string line;
      for (size_t k = 0; k < row.size(); ++k) {
        char b[40];
        std::snprintf(b, sizeof b, "%.17g", row[k].as<double>());
        line += (k ? "," : "") + std::string(b);
      }
      std::fprintf(f, "%s\n", line.c_str());
    }
    std::fclose(f);
    pu.remove("grid_rows");
    pu["grid_file"] = file;
  }
}

// Mean-frames propagation: see the header.
PixelCovarianceFn MeanFramesCovariance(LensModel lens, const double* intr, const std::vector<int>& free,
                                       const Eigen::MatrixXd& cov_g,
                                       const std::vector<Eigen::Matrix<double, 6, 6>>& h_ll,
                                       const std::vector<Eigen::MatrixXd>& h_gl,
                                       const std::vector<Eigen::Vector3d>& p_ct, double sigma2_scale) {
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
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(s_inv.rows(), 2);  // rows past the intrinsics: dq/dwarp = 0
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

}  // namespace rigcal
