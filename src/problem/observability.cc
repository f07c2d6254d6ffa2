#include "rigcal/problem/observability.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace rigcal {

ParameterAdvice Advice(const std::string& name) {
  auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
  const bool rot = name.size() > 3 && name[name.size() - 2] == 'r' && name[name.size() - 3] == '.';
  if (starts("camera.f") || starts("camera.c"))
    return {1.0, "px", "views of the target filling the whole image, tilted by 30 deg or more in several directions"};
  if (starts("camera.")) return {0.01, "1", "target corners near the image borders and corners"};
  if (starts("T_tool_cam"))
    return {rot ? 0.0087 : 0.005, rot ? "rad" : "m", "robot rotations about at least two non-parallel axes"};
  if (starts("T_base_cam"))  // eye-to-hand: the camera in the base
    return {rot ? 0.0087 : 0.005, rot ? "rad" : "m",
            "views of the target on the tool from robot poses spread in position and orientation"};
  if (starts("T_tool_target"))
    return {rot ? 0.0087 : 0.005, rot ? "rad" : "m", "robot rotations about at least two non-parallel axes"};
  if (starts("T_base_target"))
    return {rot ? 0.0087 : 0.005, rot ? "rad" : "m",
            "views of the target from robot poses spread in position and orientation"};
  const bool imu_pose = starts("T_cam_imu") || starts("T_target_imu");
  if (imu_pose && rot) return {0.0087, "rad", "rotation about at least two axes"};
  if (imu_pose)
    return {0.005, "m",
            "rotation about at least two axes with angular acceleration (the lever arm acts through "
            "alpha x r and w x (w x r))"};
  if (starts("imu.gyro.M")) return {0.01, "1", "rotation about all three axes, at different rates"};
  if (starts("imu.gyro.bias")) return {0.01, "rad/s", "a few seconds still, or rotation about all axes"};
  if (starts("imu.accel.M") || starts("imu.accel.bias"))
    return {starts("imu.accel.M") ? 0.01 : 0.1, starts("imu.accel.M") ? "1" : "m/s^2",
            "the IMU held in several orientations against gravity, and accelerations along all axes"};
  if (starts("gravity")) return {0.01, "rad", "the IMU in several orientations (tilts) while still"};
  if (name == "clock.offset") return {1e-3, "s", "changes of angular rate: starts and stops of rotations"};
  if (name == "clock.drift") return {1e-4, "1", "changes of angular rate at both ends of a long recording"};
  if (name == "clock.camera_latency")
    return {1e-3, "s", "fast motion of the camera against the target while the IMU sees it too"};
  return {1e300, "", ""};
}

ScaledInformation ScaleInformation(const Eigen::MatrixXd& S) {
  ScaledInformation si;
  const int n = static_cast<int>(S.rows());
  si.dscale.resize(n);
  for (int i = 0; i < n; ++i) si.dscale[i] = S(i, i) > 0 ? 1.0 / std::sqrt(S(i, i)) : 0.0;
  si.es.compute(si.dscale.asDiagonal() * S * si.dscale.asDiagonal());
  return si;
}

// Conditional covariance of the coordinates `keep` (the others held) from the information S, through the scaled
// eigen-decomposition; directions below ratio x the largest eigenvalue are left out (reported in *null, the
// eigenvectors as columns over `keep`).
namespace {

// The inverse eigenvalues of a scaled information, 0 for the directions below ratio x the largest (their
// eigenvectors appended to *null when given).
Eigen::VectorXd InverseEigenvalues(const ScaledInformation& si, double ratio, std::vector<Eigen::VectorXd>* null) {
  const Eigen::VectorXd ev = si.es.eigenvalues();
  const int m = static_cast<int>(ev.size());
  const double lmax = m ? ev.maxCoeff() : 1.0;
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(m);
  for (int i = 0; i < m; ++i) {
    if (ev[i] < ratio * lmax) {
      if (null) null->push_back(si.es.eigenvectors().col(i));
    } else {
      inv[i] = 1.0 / ev[i];
    }
  }
  return inv;
}

}  // namespace

Eigen::MatrixXd ConditionalCovariance(const Eigen::MatrixXd& S,
                                      const std::vector<int>& keep,
                                      double ratio,
                                      std::vector<Eigen::VectorXd>* null) {
  const ScaledInformation si = ScaleInformation(S(keep, keep));
  const Eigen::VectorXd inv = InverseEigenvalues(si, ratio, null);
  const Eigen::MatrixXd& V = si.es.eigenvectors();
  return si.dscale.asDiagonal() * (V * inv.asDiagonal() * V.transpose()) * si.dscale.asDiagonal();
}

// What the data at the start cannot determine (information scaled to unit diagonal):
//  1. each direction whose eigenvalue is below ratio x the largest, or a parameter without any information: the
//     parameter with the largest weight in it not yet held is held (one coordinate per null direction);
//  2. then, repeatedly, the free parameter whose conditional sigma is the largest multiple of its "weak" threshold,
//     while that multiple exceeds weak_factor: the data add nothing a prior would not give, and left free it
//     wanders along its weak direction and drags what is correlated with it (weak_factor <= 0: step skipped);
//  0. `forced` (name, reason) first: parameters whose apparent information is known not to be information.
std::vector<Hold> ChooseHolds(const Eigen::MatrixXd& S,
                              const std::vector<std::string>& names,
                              double ratio,
                              double weak_factor,
                              const std::vector<std::pair<std::string, std::string>>& forced,
                              bool quiet) {
  const int n = static_cast<int>(names.size());
  std::vector<Hold> holds;
  if (n == 0) return holds;
  std::vector<bool> held(n, false);
  for (const auto& [name, why] : forced) {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) continue;
    held[it - names.begin()] = true;
    holds.push_back({name, 0.0, {name}, why});
  }
  // 1. On the coordinates not forced (a forced hold already covers its direction).
  std::vector<int> keep;
  for (int k = 0; k < n; ++k)
    if (!held[k]) keep.push_back(k);
  const int m = static_cast<int>(keep.size());
  const ScaledInformation si = ScaleInformation(S(keep, keep));
  const Eigen::VectorXd& dscale = si.dscale;
  for (int i = 0; i < m; ++i) {
    if (dscale[i] != 0.0) continue;
    held[keep[i]] = true;
    holds.push_back({names[keep[i]], 0.0, {names[keep[i]]}, "undetermined (no information)"});
  }
  const auto& es = si.es;
  const Eigen::VectorXd ev = es.eigenvalues();
  const double lmax = m ? ev.maxCoeff() : 1.0;
  if (!quiet && m) {
    std::fprintf(stderr, "init: observability at the start: smallest eigenvalues of the scaled information / largest:");
    for (int i = 0; i < std::min(m, 6); ++i) std::fprintf(stderr, " %.1e", ev[i] / lmax);
    std::fprintf(stderr, " (held below %.0e)\n", ratio);
  }
  for (int i = 0; i < m; ++i) {
    if (!(ev[i] < ratio * lmax)) continue;
    const Eigen::VectorXd v = es.eigenvectors().col(i);
    int best = -1;
    for (int k = 0; k < m; ++k)
      if (!held[keep[k]] && dscale[k] != 0.0 && (best < 0 || std::abs(v[k]) > std::abs(v[best]))) best = k;
    if (best < 0 || std::abs(v[best]) < 1e-6) continue;
    Hold h{names[keep[best]], ev[i] / lmax, {}, "undetermined"};
    for (int k = 0; k < m; ++k)
      if (std::abs(v[k]) > 0.3) h.direction.push_back(names[keep[k]]);
    held[keep[best]] = true;
    holds.push_back(h);
  }
  auto free_list = [&] {
    std::vector<int> f;
    for (int k = 0; k < n; ++k)
      if (!held[k]) f.push_back(k);
    return f;
  };
  // 2. Weak parameters, the weakest first (each hold can make others determined).
  double worst_left = 0.0;
  std::string worst_name;
  while (weak_factor > 0) {
    const std::vector<int> f = free_list();
    if (f.empty()) break;
    // The conditional variances (the diagonal is all the loop reads), through the scaled eigen-decomposition of the
    // free coordinates' information: step 1's when nothing was held since (EuRoC imu_april: one 447 x 447
    // decomposition in place of two).
    std::vector<Eigen::VectorXd> null;
    ScaledInformation fresh;
    const ScaledInformation& sf = f == keep ? si : (fresh = ScaleInformation(S(f, f)));
    const Eigen::VectorXd var = sf.dscale.cwiseAbs2().cwiseProduct(
        sf.es.eigenvectors().cwiseAbs2() * InverseEigenvalues(sf, ratio, &null));
    int best = -1;
    double best_ratio = 0.0;
    if (!null.empty()) {
      // A direction that only became null once others were held: hold its largest part.
      for (size_t k = 0; k < f.size(); ++k)
        if (best < 0 || std::abs(null[0][k]) > std::abs(null[0][best])) best = static_cast<int>(k);
      best_ratio = std::numeric_limits<double>::infinity();
    } else {
      for (size_t k = 0; k < f.size(); ++k) {
        const double r = std::sqrt(std::max(0.0, var[k])) / Advice(names[f[k]]).weak_sigma;
        if (r > best_ratio) best_ratio = r, best = static_cast<int>(k);
      }
    }
    if (best < 0) break;
    if (!(best_ratio > weak_factor)) {
      worst_left = best_ratio;
      worst_name = names[f[best]];
      break;
    }
    const int k = f[best];
    const ParameterAdvice a = Advice(names[k]);
    char reason[160];
    if (std::isinf(best_ratio))
      std::snprintf(reason, sizeof reason, "undetermined once the others were held");
    else
      std::snprintf(reason, sizeof reason, "weak: sigma %.3g %s is %.1f x its weak threshold %.3g (weak_factor %.3g)",
                    std::sqrt(var[best]), a.unit, best_ratio, a.weak_sigma, weak_factor);
    held[k] = true;
    holds.push_back({names[k], 0.0, {names[k]}, reason});
  }
  if (!quiet && weak_factor > 0 && !worst_name.empty())
    std::fprintf(stderr,
                 "init: the largest sigma / weak threshold left free at the start: %.2f (%s; held above %.3g)\n",
                 worst_left, worst_name.c_str(), weak_factor);
  return holds;
}

// The free parameters tied to the held ones, from the information S at the solution with nothing held: released,
// each held coordinate h gets a prior of sigma weak_factor x its weak threshold (what a held value may well be off
// by: it was held because the data cannot pin it down to that), C = (S + P)^-1; free k is tied when sqrt(C_kk)
// exceeds sqrt(2) x its conditional sigma, i.e. the freedom of the held values moves it by more than its sigma.
std::vector<Tie> FindTies(const Eigen::MatrixXd& S,
                          const std::vector<std::string>& names,
                          double ratio,
                          double weak_factor,
                          const std::vector<Hold>& holds) {
  std::vector<Tie> ties;
  const int n = static_cast<int>(names.size());
  if (holds.empty() || n != S.rows()) return ties;
  std::vector<bool> held(n, false);
  Eigen::MatrixXd SP = S;
  for (const Hold& h : holds) {
    const auto it = std::find(names.begin(), names.end(), h.name);
    if (it == names.end()) continue;
    const int k = static_cast<int>(it - names.begin());
    held[k] = true;
    const double dh = std::max(1.0, weak_factor) * Advice(h.name).weak_sigma;
    SP(k, k) += 1.0 / (dh * dh);
  }
  std::vector<int> f, all(n);
  for (int k = 0; k < n; ++k) {
    all[k] = k;
    if (!held[k]) f.push_back(k);
  }
  const Eigen::MatrixXd cond = ConditionalCovariance(S, f, ratio, nullptr);
  // The released directions are null in S and determined by the priors alone: a far smaller cut (rounding only).
  const Eigen::MatrixXd released = ConditionalCovariance(SP, all, 1e-15, nullptr);
  for (size_t i = 0; i < f.size(); ++i) {
    const double sc = std::sqrt(std::max(0.0, cond(i, i))), sr = std::sqrt(std::max(0.0, released(f[i], f[i])));
    if (sc > 0 && sr > std::sqrt(2.0) * sc) ties.push_back({names[f[i]], sc, sr});
  }
  return ties;
}

namespace {

// The three weakest directions of the scaled information (observability.weakest_directions); marks the
// coordinates of an undetermined one (below ratio x the largest, or led by a coordinate without information).
YAML::Node WeakestDirections(const ScaledInformation& si,
                             const std::vector<std::string>& names,
                             double ratio,
                             std::vector<bool>* observable) {
  const int n = static_cast<int>(names.size());
  const auto& es = si.es;
  const Eigen::VectorXd ev = es.eigenvalues();
  const double lmax = ev.size() ? ev.maxCoeff() : 1.0;
  YAML::Node weak;
  for (int i = 0; i < std::min<int>(3, ev.size()); ++i) {
    YAML::Node dir;
    dir["eigenvalue"] = ev[i];
    std::vector<std::pair<double, int>> comp;
    for (int k = 0; k < n; ++k) comp.push_back({std::abs(es.eigenvectors()(k, i)), k});
    std::sort(comp.rbegin(), comp.rend());
    YAML::Node terms;
    for (int k = 0; k < std::min(4, n); ++k) {
      YAML::Node t;
      t["name"] = names[comp[k].second];
      t["weight"] = es.eigenvectors()(comp[k].second, i);
      terms.push_back(t);
    }
    dir["direction"] = terms;
    weak.push_back(dir);
    if (ev[i] < ratio * lmax || si.dscale[comp[0].second] == 0.0) {
      for (int k = 0; k < n; ++k)
        if (std::abs(es.eigenvectors()(k, i)) > 0.3) (*observable)[k] = false;
    }
  }
  return weak;
}

// observability.parameters: status ok / weak / unobservable per coordinate, with its sigma and the motion.
YAML::Node ParameterStatuses(const Marginal& m) {
  YAML::Node params;
  for (size_t k = 0; k < m.tangent_names.size(); ++k) {
    const ParameterAdvice a = Advice(m.tangent_names[k]);
    YAML::Node p;
    p["name"] = m.tangent_names[k];
    const double sigma = m.observable[k] ? std::sqrt(std::max(0.0, m.cov(k, k))) : 0.0;
    if (!m.observable[k]) {
      p["status"] = "unobservable";
      p["reason"] = "lies in a direction of the information the data do not determine";
    } else if (sigma > a.weak_sigma) {
      p["status"] = "weak";
      p["reason"] = "sigma " + std::to_string(sigma) + " above " + std::to_string(a.weak_sigma) + " (" + a.unit + ")";
    } else {
      p["status"] = "ok";
    }
    if (!m.observable[k])
      p["sigma"] = YAML::Node(YAML::NodeType::Null);
    else
      p["sigma"] = sigma;
    if (p["status"].as<std::string>() != "ok") p["motion"] = a.motion;
    params.push_back(p);
  }
  return params;
}

}  // namespace

Marginal Marginalise(const Eigen::MatrixXd& S, const std::vector<std::string>& names, double ratio) {
  Marginal m;
  m.tangent_names = names;
  const int n = static_cast<int>(names.size());
  m.observable.assign(n, true);
  const ScaledInformation si = ScaleInformation(S);
  YAML::Node obs;
  YAML::Node eig;
  for (int i = 0; i < si.es.eigenvalues().size(); ++i) eig.push_back(si.es.eigenvalues()[i]);
  obs["eigenvalues_scaled"] = eig;
  obs["eigenvalues_note"] =
      "eigenvalues of the marginal information with unit diagonal (correlation form); "
      "near 0 = a combination the data cannot determine";
  obs["weakest_directions"] = WeakestDirections(si, names, ratio, &m.observable);
  for (int k = 0; k < n; ++k)
    if (si.dscale[k] == 0.0) m.observable[k] = false;
  YAML::Node unobs;
  for (int k = 0; k < n; ++k)
    if (!m.observable[k]) unobs.push_back(names[k]);
  obs["unobservable"] = unobs.size() ? unobs : YAML::Node(YAML::NodeType::Sequence);
  m.observability = obs;
  // Covariance of the observable coordinates (the others held at their values).
  std::vector<int> keep;
  for (int k = 0; k < n; ++k)
    if (m.observable[k]) keep.push_back(k);
  const Eigen::MatrixXd Sk = S(keep, keep);
  m.cov = Eigen::MatrixXd::Zero(n, n);
  const Eigen::MatrixXd ck = Sk.ldlt().solve(Eigen::MatrixXd::Identity(keep.size(), keep.size()));
  m.cov(keep, keep) = ck;
  m.observability["parameters"] = ParameterStatuses(m);
  return m;
}

void WarnObservability(const Marginal& m) {
  for (const auto& p : m.observability["parameters"]) {
    const std::string st = p["status"].as<std::string>();
    if (st != "ok")
      std::fprintf(stderr, "warning: %s is %s (%s); it needs %s\n", p["name"].as<std::string>().c_str(), st.c_str(),
                   p["reason"].as<std::string>().c_str(), p["motion"].as<std::string>().c_str());
  }
}

bool NeedsHoldRecheck(const Marginal& m, double weak_factor) {
  for (const auto& p : m.observability["parameters"]) {
    const std::string st = p["status"].as<std::string>();
    if (st == "unobservable" ||
        (st == "weak" && p["sigma"].as<double>() > weak_factor * Advice(p["name"].as<std::string>()).weak_sigma))
      return true;
  }
  return false;
}

void HoldSet::Add(const Hold& h) {
  const ParameterAdvice a = Advice(h.name);
  sigmas_[h.name] = action_ == "fix" ? 0.0 : prior_scale_ * a.weak_sigma;
  list_.push_back(h);
  std::string with;
  if (h.eigenvalue > 0) {
    for (const auto& n : h.direction) with += (with.empty() ? "; with: " : ", ") + n;
    char rel[64];
    std::snprintf(rel, sizeof rel, "; relative information %.1e", h.eigenvalue);
    with += rel;
  }
  std::fprintf(stderr, "warning: %s cannot be determined from this data (%s%s); %s; it needs %s\n", h.name.c_str(),
               h.reason.c_str(), with.c_str(),
               action_ == "fix" ? "held at its start value (degenerate.action: fix)"
                                : "held by a prior at its start value (degenerate.action: prior)",
               a.motion);
}

YAML::Node HoldSet::ToYaml() const {
  YAML::Node held(YAML::NodeType::Sequence);
  for (const Hold& h : list_) {
    YAML::Node n;
    const double sigma = sigmas_.at(h.name);
    n["name"] = h.name;
    n["action"] =
        action_ == "fix" ? "held at its start value" : "prior at its start value, sigma " + std::to_string(sigma);
    if (action_ != "fix") n["prior_sigma"] = sigma;
    YAML::Node dir(YAML::NodeType::Sequence);
    for (const auto& x : h.direction) dir.push_back(x);
    n["undetermined_direction"] = dir;
    n["reason"] = h.reason;
    n["relative_information"] = h.eigenvalue;
    n["motion"] = Advice(h.name).motion;
    held.push_back(n);
  }
  return held;
}

void WarnTies(const std::vector<Tie>& ties, double weak_factor) {
  if (ties.empty()) return;
  std::string list;
  for (const Tie& t : ties) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s%s (sigma %.3g -> %.3g)", list.empty() ? "" : ", ", t.name.c_str(), t.sigma,
                  t.sigma_released);
    list += buf;
  }
  std::fprintf(stderr,
               "warning: these estimates rest on the held values (their sigmas are conditional on them; "
               "with each held value free within %.3g x its weak threshold they grow as shown): %s\n",
               std::max(1.0, weak_factor), list.c_str());
}

YAML::Node TiesToYaml(const std::vector<Tie>& ties) {
  YAML::Node tied(YAML::NodeType::Sequence);
  for (const Tie& t : ties) {
    YAML::Node n;
    n["name"] = t.name;
    n["sigma"] = t.sigma;
    n["sigma_held_released"] = t.sigma_released;
    tied.push_back(n);
  }
  return tied;
}

}  // namespace rigcal
