#include "rigcal/problem/time_correlation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>

#include "rigcal/core/error.h"

namespace rigcal {

namespace {

// Per block of time: the calibration part of its information and gradient (H_cc,b, g_c,b), and per nuisance block
// (a board pose) the parts that its elimination needs (H_nn,j, H_cn,j, g_n,j) with the block it belongs to.
struct BlockSums {
  Eigen::MatrixXd Hcc;
  Eigen::VectorXd gc;
  long rows = 0;
};
struct PoseSums {
  Eigen::MatrixXd Hnn, Hcn;
  Eigen::VectorXd gn;
  int block = -1;
};

}  // namespace

void AddSigmaFactorsThatMoved(const Eigen::MatrixXd& C, const Eigen::VectorXd& before,
                              const std::vector<std::string>& names, YAML::Node* out) {
  for (Eigen::Index i = 0; i < C.rows(); ++i)
    if (before[i] > 0 && C(i, i) > before[i] * (1.0 + 1e-6)) (*out)[names[i]] = std::sqrt(C(i, i) / before[i]);
}

YAML::Node WidenForTimeCorrelation(const Problem& p, const InformationOptions& information,
                                   const std::function<int64_t(const ResidualRecord&)>& stamp_ns,
                                   const std::vector<std::string>& names_all, double reported_scale,
                                   const TimeCorrelationOptions& options, bool quiet, Eigen::MatrixXd* cov_all,
                                   const std::vector<bool>* profiled) {
  YAML::Node node;
  Eigen::MatrixXd* cov = cov_all;
  if (!options.enabled) return node;
  const int nc = p.num_calibration();
  if (cov->rows() != nc || static_cast<int>(names_all.size()) != nc || nc == 0) return node;
  int64_t first = std::numeric_limits<int64_t>::max(), last = std::numeric_limits<int64_t>::min();
  for (const ResidualRecord& r : p.records()) {
    const int64_t t = stamp_ns(r);
    if (t == kNoStamp) continue;
    first = std::min(first, t);
    last = std::max(last, t);
  }
  if (first > last) return node;
  // At most kMaxBlocks blocks (a long recording with short blocks): wider blocks keep the work bounded.
  constexpr double kMaxBlocks = 20000;
  double block_ns = std::max(options.block_s, 1e-3) * 1e9;
  const double span_ns = static_cast<double>(last - first);
  if (span_ns / block_ns + 1 > kMaxBlocks) block_ns = span_ns / (kMaxBlocks - 1);
  const auto block_of = [&](const ResidualRecord& r) {
    const int64_t t = stamp_ns(r);
    return t == kNoStamp ? -1 : static_cast<int>(std::floor(static_cast<double>(t - first) / block_ns));
  };
  const int width = information.elimination == Elimination::kBlockDiagonal ? information.block : 0;
  std::map<int, BlockSums> blocks;
  std::map<int, PoseSums> poses;  // by first nuisance column
  bool split = false;             // a pose observed in two blocks
  const bool profile = profiled && static_cast<int>(profiled->size()) == nc;
  Eigen::MatrixXd H0 = Eigen::MatrixXd::Zero(profile ? nc : 0, profile ? nc : 0);  // the records without a stamp
  InformationOptions io = information;
  io.keep_blocks = false;
  io.threads = 1;
  io.visit = [&](const RecordJacobian& rj) {
    const int b = block_of(p.records()[rj.record]);
    // J_c^T J_c, J_c^T r and J_c^T J_n over jc's nonzero blocks (a record touches a few of the calibration's
    // columns: with a target's refined points, 20 of 314), the same sums as the dense products.
    const auto add_jtj = [&](Eigen::MatrixXd* H) {
      for (const auto& [ca, Ja] : rj.jcb)
        for (const auto& [cb, Jb] : rj.jcb) H->block(ca, cb, Ja.cols(), Jb.cols()).noalias() += Ja.transpose() * Jb;
    };
    if (b < 0) {
      if (profile) add_jtj(&H0);
      return;
    }
    BlockSums& bs = blocks[b];
    if (bs.rows == 0) {
      bs.Hcc = Eigen::MatrixXd::Zero(nc, nc);
      bs.gc = Eigen::VectorXd::Zero(nc);
    }
    add_jtj(&bs.Hcc);
    for (const auto& [ca, Ja] : rj.jcb) bs.gc.segment(ca, Ja.cols()).noalias() += Ja.transpose() * rj.res;
    bs.rows += rj.res.size();
    for (const auto& [col, Jn] : rj.jn) {
      const int j0 = width > 0 ? col - col % width : col;
      PoseSums& ps = poses[j0];
      if (ps.block < 0) {
        ps.block = b;
        ps.Hnn = Eigen::MatrixXd::Zero(std::max(width, 1), std::max(width, 1));
        ps.Hcn = Eigen::MatrixXd::Zero(nc, std::max(width, 1));
        ps.gn = Eigen::VectorXd::Zero(std::max(width, 1));
      } else if (ps.block != b) {
        split = true;
      }
      const int off = col - j0;
      if (width == 0 || off + Jn.cols() > width) {
        split = true;
        continue;
      }
      for (const auto& [ca, Ja] : rj.jcb)
        ps.Hcn.block(ca, off, Ja.cols(), Jn.cols()).noalias() += Ja.transpose() * Jn;
      ps.gn.segment(off, Jn.cols()).noalias() += Jn.transpose() * rj.res;
      for (const auto& [col2, Jn2] : rj.jn) {
        const int off2 = col2 - j0;
        if (off2 < 0 || off2 + Jn2.cols() > width) continue;
        ps.Hnn.block(off, off2, Jn.cols(), Jn2.cols()).noalias() += Jn.transpose() * Jn2;
      }
    }
  };
  try {
    ComputeInformation(p, io);
  } catch (const SolveError& e) {
    std::fprintf(stderr, "warning: the time-correlation check failed (%s); the sigmas are the model's\n", e.what());
    return node;
  }
  if (split) {
    std::fprintf(stderr, "warning: the time-correlation check skipped: a pose is observed in two blocks of time\n");
    return node;
  }
  // Each block's reduced information S_b and score s_b (its poses eliminated), over the observable coordinates O.
  const int G = static_cast<int>(blocks.size());
  if (G < 3) return node;
  std::map<int, int> index;
  for (const auto& [b, bs] : blocks) index.emplace(b, static_cast<int>(index.size()));
  std::vector<Eigen::MatrixXd> Sb(G);
  std::vector<Eigen::VectorXd> sb(G);
  for (const auto& [b, bs] : blocks) {
    Sb[index[b]] = bs.Hcc;
    sb[index[b]] = bs.gc;
  }
  for (const auto& [j0, ps] : poses) {
    const Eigen::LDLT<Eigen::MatrixXd> l(ps.Hnn);
    const int k = index[ps.block];
    Sb[k].noalias() -= ps.Hcn * l.solve(ps.Hcn.transpose());
    sb[k].noalias() -= ps.Hcn * l.solve(ps.gn);
  }
  // Profiled coordinates P (global unknowns that every block sees, such as a target's refined points): the check
  // runs on the others, K, with P profiled out of each block's score and information, x_P = -S_PP^-1 S_PK x_K:
  //   s~_b = T^T s_b,  S~_b = T^T S_b T,  T = [I_K; -S_PP^-1 S_PK],  S = sum_b S_b + H_0 (the records without a
  // stamp: priors and constraints, information but no block's data). *cov's K block is widened; its P rows and
  // columns stay the model's.
  std::vector<std::string> names_k;
  std::vector<int> k_of;  // K coordinate -> its coordinate in names_all
  Eigen::MatrixXd cov_k;
  if (profile) {
    std::vector<int> P;
    for (int i = 0; i < nc; ++i) ((*profiled)[i] ? P : k_of).push_back(i);
    if (!P.empty() && !k_of.empty()) {
      Eigen::MatrixXd S_all = H0;
      for (const Eigen::MatrixXd& m : Sb) S_all += m;
      const int np = static_cast<int>(P.size()), nk = static_cast<int>(k_of.size());
      Eigen::MatrixXd Spp(np, np), Spk(np, nk);
      for (int a = 0; a < np; ++a) {
        for (int c = 0; c < np; ++c) Spp(a, c) = S_all(P[a], P[c]);
        for (int c = 0; c < nk; ++c) Spk(a, c) = S_all(P[a], k_of[c]);
      }
      const Eigen::MatrixXd X = -Eigen::LDLT<Eigen::MatrixXd>(Spp).solve(Spk);  // np x nk
      Eigen::MatrixXd T = Eigen::MatrixXd::Zero(nc, nk);
      for (int c = 0; c < nk; ++c) {
        T(k_of[c], c) = 1.0;
        for (int a = 0; a < np; ++a) T(P[a], c) = X(a, c);
      }
      for (int k = 0; k < G; ++k) {
        Sb[k] = T.transpose() * Sb[k] * T;
        sb[k] = T.transpose() * sb[k];
      }
      cov_k.resize(nk, nk);
      for (int a = 0; a < nk; ++a) {
        names_k.push_back(names_all[k_of[a]]);
        for (int c = 0; c < nk; ++c) cov_k(a, c) = (*cov_all)(k_of[a], k_of[c]);
      }
      cov = &cov_k;
    }
  }
  const std::vector<std::string>& names = names_k.empty() ? names_all : names_k;
  std::vector<int> obs;
  for (int i = 0; i < static_cast<int>(names.size()); ++i)
    if ((*cov)(i, i) > 0) obs.push_back(i);
  const int no = static_cast<int>(obs.size());
  if (no == 0) return node;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(no, no);
  std::vector<Eigen::MatrixXd> So(G);
  std::vector<Eigen::VectorXd> so(G);
  for (int k = 0; k < G; ++k) {
    So[k].resize(no, no);
    so[k].resize(no);
    for (int a = 0; a < no; ++a) {
      so[k][a] = sb[k][obs[a]];
      for (int c = 0; c < no; ++c) So[k](a, c) = Sb[k](obs[a], obs[c]);
    }
    S += So[k];
  }
  // The cluster-robust (sandwich) covariance over the blocks with the CR2 leverage correction (Bell and McCaffrey
  // 2002): with the symmetric leverage of block b, M_b = S^-1/2 S_b S^-1/2 (eigenvalues in [0, 1)),
  //   u_b = S^-1/2 (I - M_b)^-1/2 S^-1/2 s_b,    V = sum_b u_b u_b^T.
  // Under independent errors of equal variance V is unbiased; the uncorrected sandwich (u_b = S^-1 s_b) is too
  // small where a block carries much of a parameter's information, and the delete-one-block jackknife
  // ((S - S_b)^-1 s_b) too large (a 12-image set with 8 intrinsics: 2x in variance).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es_s(0.5 * (S + S.transpose()));
  if (es_s.info() != Eigen::Success || !(es_s.eigenvalues().minCoeff() > 0)) return node;
  const Eigen::MatrixXd S_mhalf =
      es_s.eigenvectors() * es_s.eigenvalues().cwiseInverse().cwiseSqrt().asDiagonal() * es_s.eigenvectors().transpose();
  Eigen::MatrixXd D(no, G);
  std::vector<int> col_block;  // D's column -> its block of time (for the lags)
  std::vector<int> block_index(G);
  {
    int k = 0;
    for (const auto& [b, bs] : blocks) block_index[k++] = b;
  }
  int used = 0;
  for (int k = 0; k < G; ++k) {
    const Eigen::MatrixXd Mb = S_mhalf * So[k] * S_mhalf;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (Mb + Mb.transpose()));
    // A block that alone determines a direction (leverage 1) has no residual there to learn from: left out.
    if (es.info() != Eigen::Success || es.eigenvalues().maxCoeff() > 0.99) continue;
    const Eigen::VectorXd a = (Eigen::VectorXd::Ones(no) - es.eigenvalues().cwiseMax(0.0)).cwiseInverse().cwiseSqrt();
    D.col(used++) = S_mhalf * (es.eigenvectors() * (a.asDiagonal() * (es.eigenvectors().transpose() * (S_mhalf * so[k]))));
    col_block.push_back(block_index[k]);
  }
  // A sandwich over G blocks has rank at most G, and its figures are noisy when G is small: with fewer than
  // max(10, parameters + 2) blocks the check says so and leaves the covariance as it is.
  const int min_blocks = std::max(10, no + 2);
  if (used < min_blocks) {
    node["skipped"] = "too few blocks (" + std::to_string(used) + ", at least " + std::to_string(min_blocks) +
                      " for " + std::to_string(no) + " parameters): the sigmas are the model's";
    node["block_s"] = block_ns * 1e-9;
    node["blocks"] = used;
    if (!quiet) std::fprintf(stderr, "time correlation: skipped, %s\n", node["skipped"].as<std::string>().c_str());
    return node;
  }
  D.conservativeResize(no, used);
  // Errors that persist beyond one block (a stretch of a recording): the Bartlett (Newey-West) weights over `lags`
  // blocks of time, as the joint problem's check, w_l = 1 - l / (lags + 1):
  //   V = sum_b u_b u_b^T + sum_{l=1..lags} w_l sum_{b' - b = l} (u_b u_b'^T + u_b' u_b^T),
  // positive semidefinite for any scores. lags = 0 is the plain cluster sandwich.
  const int lags = std::max(0, options.lags);
  Eigen::MatrixXd V;
  if (lags == 0) {
    V = D * D.transpose();
  } else {  // the scores in time order, a zero column for a block without one (NeweyWestMeat pairs columns)
    const int first_block = col_block.front();
    Eigen::MatrixXd T = Eigen::MatrixXd::Zero(no, col_block.back() - first_block + 1);
    for (int k = 0; k < used; ++k) T.col(col_block[k] - first_block) = D.col(k);
    V = NeweyWestMeat(T, lags);
  }
  // The null spread of each q_i: the relative standard error of a sum of `used` squared terms,
  // sqrt((kurtosis - 1) / (used - 1)), from the terms' own kurtosis (a few blocks that hold most of a parameter's
  // information make it heavy-tailed), and never below the Gaussian sqrt(2 / (used - 1)); the lag terms add
  // 4 sum_l w_l^2 / (used - 1) (a product of two independent scores has the variance of their squares' mean).
  const Eigen::VectorXd model_var = cov->diagonal();
  std::vector<std::pair<int, double>> flagged;  // (coordinate, q)
  double se_min = std::numeric_limits<double>::infinity();
  for (int a = 0; a < no; ++a) {
    const int i = obs[a];
    const Eigen::ArrayXd d2 = D.row(a).array().square();
    const double m2 = d2.mean(), m4 = d2.square().mean();
    const double kurtosis = m2 > 0 ? m4 / (m2 * m2) : 3.0;
    // (max(kurtosis - 1, 2) + 4 sum_l w_l^2) / (used - 1), the Gaussian part being NeweyWestNullSpread's.
    const double nw = NeweyWestNullSpread(lags, used - 1);
    const double se = std::sqrt((std::max(kurtosis - 1.0, 2.0) - 2.0) / (used - 1) + nw * nw);
    se_min = std::min(se_min, se);
    const double q = V(a, a) / (reported_scale * model_var[i]);
    if (q > 1.0 + 3.0 * se) flagged.push_back({i, q});
  }
  const double se = se_min;
  std::sort(flagged.begin(), flagged.end(), [](const auto& x, const auto& y) { return x.second > y.second; });
  // Where some parameter is beyond chance, the covariance becomes the larger of the reported one and the
  // sandwich in every direction: with R = reported_scale C_OO = L L^T and L^-1 V L^-T = U diag(lambda) U^T,
  //   C'_OO = L U diag(max(lambda_k, 1)) U^T L^T / reported_scale,
  // so no combination of parameters becomes more certain than the model says, and where the images disagree more
  // than the model allows the sandwich's variance holds, correlations with it (widening one coordinate after
  // another, as the joint problem does, overshot it for parameters correlated with several widened ones: the
  // Bouguet example's cy by 3.6x).
  YAML::Node widened(YAML::NodeType::Map), moved(YAML::NodeType::Map);
  int directions = 0;
  if (!flagged.empty()) {
    Eigen::MatrixXd R(no, no);
    for (int a = 0; a < no; ++a)
      for (int c = 0; c < no; ++c) R(a, c) = reported_scale * (*cov)(obs[a], obs[c]);
    const Eigen::LLT<Eigen::MatrixXd> llt(R);
    if (llt.info() == Eigen::Success) {
      const Eigen::MatrixXd L = llt.matrixL();
      const Eigen::MatrixXd W = L.triangularView<Eigen::Lower>().solve(
          L.triangularView<Eigen::Lower>().solve(V).transpose());
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (W + W.transpose()));
      Eigen::VectorXd lambda = es.eigenvalues();
      for (Eigen::Index k = 0; k < lambda.size(); ++k) {
        if (lambda[k] > 1.0) ++directions;
        lambda[k] = std::max(lambda[k], 1.0);
      }
      const Eigen::MatrixXd LU = L * es.eigenvectors();
      const Eigen::MatrixXd Rn = LU * lambda.asDiagonal() * LU.transpose();
      for (int a = 0; a < no; ++a)
        for (int c = 0; c < no; ++c) (*cov)(obs[a], obs[c]) = Rn(a, c) / reported_scale;
      for (const auto& [i, q] : flagged) widened[names[i]] = std::sqrt(q);
    } else {
      flagged.clear();
    }
  }
  AddSigmaFactorsThatMoved(*cov, model_var, names, &moved);
  if (cov != cov_all)
    for (size_t a = 0; a < k_of.size(); ++a)
      for (size_t c = 0; c < k_of.size(); ++c) (*cov_all)(k_of[a], k_of[c]) = (*cov)(a, c);
  node["method"] =
      "cluster-robust sandwich over blocks of block_s of the images' stamps (each block's score and information with "
      "its poses eliminated, CR2 leverage correction; Bartlett weights over `lags` neighbouring blocks); where a "
      "parameter's sandwich variance exceeds the reported one beyond 1 + 3 of its standard errors (from the terms' "
      "kurtosis and the lags; null_se: the smallest), the covariance becomes the larger of the two in every "
      "direction";
  node["block_s"] = block_ns * 1e-9;
  node["blocks"] = used;
  node["lags"] = lags;
  node["null_se"] = se;
  node["widened"] = static_cast<int>(flagged.size());
  node["directions_widened"] = directions;
  node["sigma_factors"] = widened;
  node["sigma_factors_with_correlated"] = moved;
  if (!quiet && !flagged.empty())
    std::fprintf(stderr,
                 "time correlation: the images disagree beyond their corners' noise for %zu parameters (largest "
                 "x%.2f, %s): %zu sigmas widened\n",
                 flagged.size(), std::sqrt(flagged.front().second), names[flagged.front().first].c_str(),
                 moved.size());
  return node;
}

}  // namespace rigcal
