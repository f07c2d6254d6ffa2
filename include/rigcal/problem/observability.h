// The one observability and hold path of every problem: what the information S of the calibration coordinates
// (information.h, nuisance blocks eliminated) cannot determine, the covariance of what it can, the statuses
// (ok / weak / unobservable / held) and the observability section of result.yaml; under degenerate motion which
// parameters to hold, and which estimates then rest on the held values (degenerate: in the configurations).
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace rigcal {

// What "weak" means per parameter (sigma in SI units) and the motion that determines it.
struct ParameterAdvice {
  double weak_sigma;
  const char* unit;
  const char* motion;
};

ParameterAdvice Advice(const std::string& name);

// The information scaled to unit diagonal (correlation form), D S D with D = diag(1 / sqrt(S_ii)) (0 for a
// coordinate without information), and its eigen-decomposition: near-null directions are what the data leave
// undetermined.
struct ScaledInformation {
  Eigen::VectorXd dscale;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es;
};

ScaledInformation ScaleInformation(const Eigen::MatrixXd& S);

// A parameter the motion cannot determine, held before the solve (degenerate.action).
struct Hold {
  std::string name;                    // tangent name
  double eigenvalue = 0.0;             // of the scaled information, relative to the largest (null directions)
  std::vector<std::string> direction;  // the parameters of the undetermined direction (|weight| > 0.3)
  std::string reason;                  // "undetermined" (a null direction) or "weak: sigma ..." (weak_factor)
};

// Conditional covariance of the coordinates `keep` (the others held) from the information S, through the scaled
// eigen-decomposition; directions below ratio x the largest eigenvalue are left out (reported in *null, the
// eigenvectors as columns over `keep`).
Eigen::MatrixXd ConditionalCovariance(const Eigen::MatrixXd& S,
                                      const std::vector<int>& keep,
                                      double ratio,
                                      std::vector<Eigen::VectorXd>* null);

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
                              bool quiet);

// A free parameter whose estimate rests on held values.
struct Tie {
  std::string name;
  double sigma = 0.0;           // conditional on the held values (what the result reports)
  double sigma_released = 0.0;  // with each held value free within weak_factor x its weak threshold
};

// The free parameters tied to the held ones, from the information S at the solution with nothing held: released,
// each held coordinate h gets a prior of sigma weak_factor x its weak threshold (what a held value may well be off
// by: it was held because the data cannot pin it down to that), C = (S + P)^-1; free k is tied when sqrt(C_kk)
// exceeds sqrt(2) x its conditional sigma, i.e. the freedom of the held values moves it by more than its sigma.
std::vector<Tie> FindTies(const Eigen::MatrixXd& S,
                          const std::vector<std::string>& names,
                          double ratio,
                          double weak_factor,
                          const std::vector<Hold>& holds);

// The covariance of the observable coordinates and the observability report, from the information S over the
// coordinates `names`: scaled to unit diagonal; the three weakest directions are reported, and every coordinate
// with |weight| > 0.3 in a direction below ratio x the largest eigenvalue (or without information) is
// unobservable; cov = S_kk^-1 over the observable coordinates k (LDLT), zero elsewhere. Per coordinate: status
// ok, weak (sigma above its Advice threshold) or unobservable, with the motion that helps.
struct Marginal {
  std::vector<std::string> tangent_names;
  Eigen::MatrixXd cov;           // over all coordinates, zero rows / columns for the unobservable ones
  std::vector<bool> observable;  // per coordinate
  YAML::Node observability;      // eigenvalues_scaled, weakest_directions, unobservable, parameters
};

Marginal Marginalise(const Eigen::MatrixXd& S, const std::vector<std::string>& names, double ratio);

// A warning line per parameter whose status is not ok.
void WarnObservability(const Marginal& m);

// True when the solution shows a parameter unobservable, or weak beyond weak_factor x its weak threshold: the hold
// choice at the start is then made again at the solution.
bool NeedsHoldRecheck(const Marginal& m, double weak_factor);

// The parameters held under degenerate motion (degenerate.action "fix": held at the start value, sigma 0;
// "prior": a prior at the start value, sigma prior_scale x the weak threshold).
class HoldSet {
 public:
  HoldSet(std::string action, double prior_scale) : action_(std::move(action)), prior_scale_(prior_scale) {}
  // Records the hold and prints its warning (reason, the undetermined direction, the motion that would help).
  void Add(const Hold& h);
  // tangent name -> prior sigma (0 = fixed): what BlockTable::ApplyHolds takes.
  const std::map<std::string, double>& sigmas() const { return sigmas_; }
  const std::vector<Hold>& list() const { return list_; }
  // True when `name` is held at its value (action "fix"): the estimate's status is "held".
  bool Fixes(const std::string& name) const { return action_ == "fix" && sigmas_.count(name) > 0; }
  // observability.held of result.yaml.
  YAML::Node ToYaml() const;

 private:
  std::string action_;
  double prior_scale_;
  std::map<std::string, double> sigmas_;
  std::vector<Hold> list_;
};

// Prints the ties (one warning line) and gives observability.tied_to_held.
void WarnTies(const std::vector<Tie>& ties, double weak_factor);
YAML::Node TiesToYaml(const std::vector<Tie>& ties);

}  // namespace rigcal
