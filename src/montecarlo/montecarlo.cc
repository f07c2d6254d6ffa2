// Monte Carlo consistency of the joint solver's uncertainty (montecarlo.h).
#include "rigcal/montecarlo/montecarlo.h"

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/progress.h"
#include "rigcal/solver/joint_solver.h"

namespace rigcal {

namespace {

// log Gamma(a) without touching glibc's global `signgam` (lgamma_r), a > 0.
double LogGamma(double a) {
  int sign = 0;
  return lgamma_r(a, &sign);
}

// Series P(a, x) = e^-x x^a / Gamma(a) * sum_n x^n / (a (a+1) ... (a+n)), for x < a + 1.
double GammaPSeries(double a, double x) {
  double ap = a, term = 1.0 / a, sum = term;
  for (int n = 0; n < 100000; ++n) {
    ap += 1.0;
    term *= x / ap;
    sum += term;
    if (std::abs(term) < std::abs(sum) * 1e-16) break;
  }
  return sum * std::exp(-x + a * std::log(x) - LogGamma(a));
}

// Continued fraction Q(a, x) = e^-x x^a / Gamma(a) * 1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / ...)),
// evaluated with the modified Lentz method, for x >= a + 1.
double GammaQContinuedFraction(double a, double x) {
  const double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - LogGamma(a)) * h;
}

// Density of chi2(k) at x > 0: x^(k/2-1) e^(-x/2) / (2^(k/2) Gamma(k/2)).
double ChiSquarePdf(double x, double k) {
  return std::exp((0.5 * k - 1.0) * std::log(x) - 0.5 * x - 0.5 * k * std::log(2.0) - LogGamma(0.5 * k));
}

// "T_cam_imu.rx" -> ("T_cam_imu", "rx").
std::pair<std::string, std::string> SplitName(const std::string& name) {
  const size_t dot = name.rfind('.');
  if (dot == std::string::npos) return {name, ""};
  return {name.substr(0, dot), name.substr(dot + 1)};
}

bool IsRotationComponent(const std::string& comp) { return comp == "rx" || comp == "ry" || comp == "rz"; }

}  // namespace

double RegularizedGammaP(double a, double x) {
  if (!(a > 0.0) || !(x >= 0.0)) throw std::invalid_argument("RegularizedGammaP: needs a > 0, x >= 0");
  if (x == 0.0) return 0.0;
  if (x < a + 1.0) return GammaPSeries(a, x);
  return 1.0 - GammaQContinuedFraction(a, x);
}

// Acklam's rational approximation (relative error ~1e-9) followed by one Halley step on
// Phi(x) - p with Phi(x) = erfc(-x / sqrt(2)) / 2.
double NormalQuantile(double p) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("NormalQuantile: needs 0 < p < 1");
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double p_low = 0.02425;
  double x;
  if (p < p_low || p > 1.0 - p_low) {
    const double q = std::sqrt(-2.0 * std::log(p < p_low ? p : 1.0 - p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    if (p > 1.0 - p_low) x = -x;
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  }
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2.0 * M_PI) * std::exp(0.5 * x * x);
  return x - u / (1.0 + 0.5 * x * u);
}

double ChiSquareQuantile(double p, double k) {
  if (!(p > 0.0 && p < 1.0) || !(k > 0.0)) throw std::invalid_argument("ChiSquareQuantile: needs 0 < p < 1, k > 0");
  const double h = 2.0 / (9.0 * k);
  const double w = 1.0 - h + NormalQuantile(p) * std::sqrt(h);
  double x = k * w * w * w;
  if (!(x > 0.0)) x = 1e-3 * k;
  // Newton on F(x) = P(k/2, x/2) - p, safeguarded by the bracket [lo, hi] that F's sign maintains.
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 200; ++it) {
    const double f = RegularizedGammaP(0.5 * k, 0.5 * x) - p;
    if (f < 0.0) lo = x;
    else hi = x;
    const double density = ChiSquarePdf(x, k);
    double next = density > 0.0 ? x - f / density : std::numeric_limits<double>::quiet_NaN();
    if (!(next > lo && next < hi)) next = std::isinf(hi) ? 2.0 * std::max(x, 1e-300) : 0.5 * (lo + hi);
    const double step = std::abs(next - x);
    x = next;
    if (step <= 1e-14 * x) break;
  }
  return x;
}

// e = truth - estimate; rotations phi = Log(R_true R_est^T) per component (DESIGN.md), requiring all three
// components of the group in both the truth and the estimates.
std::map<std::string, double> EstimateErrors(const Result& result, const std::vector<TruthValue>& truth_list) {
  std::map<std::string, double> truth;
  for (const auto& t : truth_list) truth[t.name] = t.value;
  std::map<std::string, double> err;
  for (const auto& e : result.estimates) {
    if (!e.sigma || !truth.count(e.name)) continue;
    const auto [grp, comp] = SplitName(e.name);
    if (IsRotationComponent(comp)) {
      const Estimate* ex = result.Find(grp + ".rx");
      const Estimate* ey = result.Find(grp + ".ry");
      const Estimate* ez = result.Find(grp + ".rz");
      if (ex && ey && ez && truth.count(grp + ".rx") && truth.count(grp + ".ry") && truth.count(grp + ".rz")) {
        const Eigen::Quaterniond qt =
            ExpQ(Eigen::Vector3d(truth.at(grp + ".rx"), truth.at(grp + ".ry"), truth.at(grp + ".rz")));
        const Eigen::Quaterniond qe = ExpQ(Eigen::Vector3d(ex->value, ey->value, ez->value));
        err[e.name] = RotationErrorLeft(qt, qe)[comp[1] - 'x'];
        continue;
      }
    }
    err[e.name] = truth.at(e.name) - e.value;
  }
  return err;
}

// NEES = e^T C^-1 e over the covariance rows whose names have an error (gravity.z dropped), by LDLT.
double ComputeNees(const Result& result, const std::map<std::string, double>& errors, int* dim) {
  std::vector<int> idx;
  for (size_t i = 0; i < result.covariance_names.size(); ++i) {
    const std::string& n = result.covariance_names[i];
    if (errors.count(n) && n != "gravity.z") idx.push_back(static_cast<int>(i));
  }
  const int m = static_cast<int>(idx.size());
  *dim = m;
  if (m == 0 || result.covariance.rows() < static_cast<long>(result.covariance_names.size()))
    return std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd e(m);
  Eigen::MatrixXd C(m, m);
  for (int i = 0; i < m; ++i) {
    e[i] = errors.at(result.covariance_names[idx[i]]);
    for (int j = 0; j < m; ++j) C(i, j) = result.covariance(idx[i], idx[j]);
  }
  // Scale to unit diagonal first: the blocks span 12 orders of magnitude (px vs. s vs. 1e-4 rad).
  const Eigen::VectorXd s = C.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd Cs = s.asDiagonal() * C * s.asDiagonal();
  const Eigen::VectorXd es = s.cwiseProduct(e);
  return es.dot(Cs.ldlt().solve(es));
}

MonteCarloSummary RunMonteCarlo(const SimConfig& sim, const JointConfig& joint, const MonteCarloOptions& options) {
  if (options.runs < 1) throw InputError("command line", "--runs", "needs at least 1 run");
  const int jobs = std::max(1, std::min(options.jobs, options.runs));
  MonteCarloSummary summary;
  summary.runs.resize(options.runs);
  std::atomic<int> next{0};
  std::mutex mutex;
  std::exception_ptr input_error;
  long done = 0;
  Progress progress("montecarlo: " + std::to_string(options.runs) + " runs on " + std::to_string(jobs) + " jobs",
                    options.runs, options.quiet);
  std::map<std::string, std::string> unit_of;  // name -> unit
  std::vector<std::string> result_order;       // estimate names in the result's order (first solved run)

  auto worker = [&]() {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= options.runs || InterruptRequested()) return;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (input_error) return;
      }
      MonteCarloRun run;
      run.seed = options.first_seed + static_cast<uint64_t>(i);
      const double t0 = WallSeconds();
      try {
        SimConfig sc = sim;
        sc.seed = run.seed;
        sc.quiet = true;
        const SimOutput so = Simulate(sc);
        JointConfig jc = joint;
        jc.quiet = true;
        jc.threads = 1;
        const JointOutput jo = SolveJoint(so.dataset, jc);
        run.errors = EstimateErrors(jo.result, so.truth);
        for (const auto& e : jo.result.estimates)
          if (e.sigma && run.errors.count(e.name)) run.sigmas[e.name] = *e.sigma;
        run.nees = ComputeNees(jo.result, run.errors, &run.dim);
        run.ok = true;
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& e : jo.result.estimates) {
          if (!unit_of.count(e.name)) result_order.push_back(e.name);
          unit_of[e.name] = e.unit;
        }
        if (options.keep_results) run.result = jo.result;
      } catch (const InputError&) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!input_error) input_error = std::current_exception();
        return;
      } catch (const std::exception& e) {  // SolveError or a numerical failure inside Ceres / CHOLMOD
        run.ok = false;
        run.failure = e.what();
      }
      run.seconds = WallSeconds() - t0;
      std::lock_guard<std::mutex> lock(mutex);
      summary.runs[i] = std::move(run);
      progress.Update(++done);
      if (done % 50 == 0 && !options.quiet)
        std::fprintf(stderr, "montecarlo: %ld runs: %s\n", done, MemoryText().c_str());
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  ThrowIfInterrupted("Monte Carlo runs, " + std::to_string(done) + " of " + std::to_string(options.runs) + " done");
  if (input_error) std::rethrow_exception(input_error);
  progress.Done();

  // Statistics per scalar, over the successful runs that estimated it with a sigma.
  std::map<std::string, std::vector<std::pair<double, double>>> samples;  // name -> (error, sigma)
  std::vector<std::string> order;                                         // first-seen order (result order)
  int ok = 0;
  double nees_sum = 0.0;
  for (const auto& r : summary.runs) {
    if (!r.ok) {
      ++summary.failed;
      continue;
    }
    ++ok;
    nees_sum += r.nees;
    summary.total_dim += r.dim;
    for (const auto& [name, sigma] : r.sigmas) {
      if (!samples.count(name)) order.push_back(name);
      samples[name].push_back({r.errors.at(name), sigma});
    }
  }
  if (ok == 0) {
    std::string why = summary.runs.empty() ? "" : summary.runs[0].failure;
    throw SolveError("montecarlo: every run failed (first: " + why + ")");
  }
  // The result's order of estimates (the sigmas map is alphabetical).
  std::vector<std::string> names;
  {
    std::set<std::string> seen;
    for (const auto& n : result_order)
      if (samples.count(n) && seen.insert(n).second) names.push_back(n);
    for (const auto& n : order)
      if (seen.insert(n).second) names.push_back(n);
  }
  for (const auto& name : names) {
    const auto& v = samples.at(name);
    ParameterStats s;
    s.name = name;
    s.unit = unit_of.count(name) ? unit_of.at(name) : "";
    s.runs = static_cast<int>(v.size());
    double sum = 0, sum2 = 0, sig = 0;
    int cover[3] = {0, 0, 0};
    for (const auto& [e, sg] : v) {
      sum += e;
      sum2 += e * e;
      sig += sg;
      for (int k = 0; k < 3; ++k)
        if (std::abs(e) <= (k + 1) * sg) ++cover[k];
    }
    s.mean_error = sum / s.runs;
    s.rms_error = std::sqrt(sum2 / s.runs);
    s.mean_sigma = sig / s.runs;
    s.ratio = s.mean_sigma > 0 ? s.rms_error / s.mean_sigma : std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) s.cover[k] = static_cast<double>(cover[k]) / s.runs;
    summary.parameters.push_back(s);
  }
  summary.mean_nees = nees_sum / ok;
  if (summary.total_dim > 0) {
    summary.nees_lower = ChiSquareQuantile(0.025, static_cast<double>(summary.total_dim)) / ok;
    summary.nees_upper = ChiSquareQuantile(0.975, static_cast<double>(summary.total_dim)) / ok;
  }
  if (!options.keep_results)
    for (auto& r : summary.runs) r.result = Result();
  return summary;
}

// Group of a scalar for the verdicts: the block name; the T_* poses split into translation (tx, ty, tz; for
// T_cam_imu the lever arm) and rotation (rx, ry, rz).
std::string ParameterGroup(const std::string& name) {
  const size_t dot = name.find('.');
  const std::string block = dot == std::string::npos ? name : name.substr(0, dot);
  const std::string comp = SplitName(name).second;
  if (block.rfind("T_", 0) == 0) {
    if (comp == "tx" || comp == "ty" || comp == "tz") return block + " translation";
    if (IsRotationComponent(comp)) return block + " rotation";
  }
  return block;
}

std::vector<GroupVerdict> Verdicts(const MonteCarloSummary& summary) {
  std::vector<GroupVerdict> out;
  std::map<std::string, size_t> index;
  std::map<std::string, std::vector<const ParameterStats*>> members;
  for (const auto& p : summary.parameters) {
    const std::string g = ParameterGroup(p.name);
    if (!index.count(g)) {
      index[g] = out.size();
      out.push_back({g, true, ""});
    }
    members[g].push_back(&p);
  }
  for (auto& v : out) {
    double lo = 1e300, hi = -1e300, cov = 1.0;
    std::string bad;
    for (const ParameterStats* p : members[v.group]) {
      lo = std::min(lo, p->ratio);
      hi = std::max(hi, p->ratio);
      cov = std::min(cov, p->cover[2]);
      if (!(p->ratio >= 0.8 && p->ratio <= 1.25 && p->cover[2] >= 0.97)) {
        v.pass = false;
        bad += (bad.empty() ? "" : ", ") + p->name;
      }
    }
    char buf[200];
    std::snprintf(buf, sizeof buf, "ratio %.3f..%.3f, min cover3 %.3f", lo, hi, cov);
    v.detail = buf;
    if (!bad.empty()) v.detail += "; outside [0.8, 1.25] or cover3 < 0.97: " + bad;
  }
  return out;
}

namespace {
std::string G(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
}  // namespace

std::string MonteCarloCsv(const MonteCarloSummary& summary) {
  std::ostringstream os;
  os << "name,runs,mean_error,rms_error,mean_sigma,ratio,cover1,cover2,cover3\n";
  for (const auto& p : summary.parameters)
    os << p.name << ',' << p.runs << ',' << G(p.mean_error) << ',' << G(p.rms_error) << ',' << G(p.mean_sigma) << ','
       << G(p.ratio) << ',' << G(p.cover[0]) << ',' << G(p.cover[1]) << ',' << G(p.cover[2]) << '\n';
  return os.str();
}

std::string NeesCsv(const MonteCarloSummary& summary) {
  std::ostringstream os;
  os << "seed,nees,dim\n";
  for (const auto& r : summary.runs)
    if (r.ok) os << r.seed << ',' << G(r.nees) << ',' << r.dim << '\n';
  return os.str();
}

std::string NeesSummaryCsv(const MonteCarloSummary& summary) {
  int ok = 0;
  for (const auto& r : summary.runs) ok += r.ok;
  const bool inside = summary.mean_nees >= summary.nees_lower && summary.mean_nees <= summary.nees_upper;
  std::ostringstream os;
  os << "runs,failed,total_dim,mean_nees,lower_95,upper_95,inside\n";
  os << ok << ',' << summary.failed << ',' << summary.total_dim << ',' << G(summary.mean_nees) << ','
     << G(summary.nees_lower) << ',' << G(summary.nees_upper) << ',' << (inside ? 1 : 0) << '\n';
  return os.str();
}

}  // namespace rigcal
