// Butterworth design and zero-phase filtering (formulas in filter.h).
#include "rigcal/stepwise/filter.h"

#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

namespace rigcal {
namespace stepwise {

std::vector<Biquad> DesignButterworthLowPass(int order, double cutoff_hz, double sample_rate_hz) {
  if (order < 1) throw std::invalid_argument("Butterworth order must be >= 1, got " + std::to_string(order));
  if (!(sample_rate_hz > 0.0) || !(cutoff_hz > 0.0) || !(cutoff_hz < 0.5 * sample_rate_hz))
    throw std::invalid_argument("Butterworth cut-off " + std::to_string(cutoff_hz) +
                                " Hz must be in (0, fs/2), fs = " + std::to_string(sample_rate_hz) + " Hz");
  const double kPi = std::acos(-1.0);
  const double K = 2.0 * sample_rate_hz;
  const double wa = K * std::tan(kPi * cutoff_hz / sample_rate_hz);  // pre-warped, rad/s
  std::vector<Biquad> sections;
  // Poles in the upper half plane of the prototype, k = 1..floor(N/2); the real pole last.
  for (int k = 1; k <= order / 2; ++k) {
    const std::complex<double> p = wa * std::exp(std::complex<double>(0.0, kPi * (2.0 * k + order - 1) / (2.0 * order)));
    const double re = p.real(), m2 = std::norm(p);
    const double a0 = K * K - 2.0 * re * K + m2;
    Biquad s;
    s.b0 = wa * wa / a0;
    s.b1 = 2.0 * wa * wa / a0;
    s.b2 = wa * wa / a0;
    s.a1 = (2.0 * m2 - 2.0 * K * K) / a0;
    s.a2 = (K * K + 2.0 * re * K + m2) / a0;
    sections.push_back(s);
  }
  if (order % 2 == 1) {
    // H(s) = wa / (s + wa) -> (wa (1 + z^-1)) / ((K + wa) + (wa - K) z^-1)
    Biquad s;
    s.b0 = wa / (K + wa);
    s.b1 = wa / (K + wa);
    s.a1 = (wa - K) / (K + wa);
    sections.push_back(s);
  }
  return sections;
}

namespace {
std::vector<double> PolyMul(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> r(x.size() + y.size() - 1, 0.0);
  for (size_t i = 0; i < x.size(); ++i)
    for (size_t j = 0; j < y.size(); ++j) r[i + j] += x[i] * y[j];
  return r;
}
}  // namespace

void SectionsToTransferFunction(const std::vector<Biquad>& sections, std::vector<double>* b, std::vector<double>* a) {
  std::vector<double> bb = {1.0}, aa = {1.0};
  for (const auto& s : sections) {
    const bool first_order = s.b2 == 0.0 && s.a2 == 0.0;
    bb = PolyMul(bb, first_order ? std::vector<double>{s.b0, s.b1} : std::vector<double>{s.b0, s.b1, s.b2});
    aa = PolyMul(aa, first_order ? std::vector<double>{1.0, s.a1} : std::vector<double>{1.0, s.a1, s.a2});
  }
  *b = bb;
  *a = aa;
}

// Steady state of one DF2T section for a constant input x0: output G x0, with
//   z1 = (G - b0) x0,  z2 = (b2 - a2 G) x0.
std::vector<double> FilterSteadyStart(const std::vector<Biquad>& sections, const std::vector<double>& x) {
  std::vector<double> y = x;
  if (x.empty()) return y;
  for (const auto& s : sections) {
    const double x0 = y[0];
    const double g = s.DcGain();
    double z1 = (g - s.b0) * x0, z2 = (s.b2 - s.a2 * g) * x0;
    for (double& v : y) {
      const double in = v;
      const double out = s.b0 * in + z1;
      z1 = s.b1 * in - s.a1 * out + z2;
      z2 = s.b2 * in - s.a2 * out;
      v = out;
    }
  }
  return y;
}

std::vector<double> FiltFilt(const std::vector<Biquad>& sections, int order, const std::vector<double>& x) {
  const size_t pad = 3 * static_cast<size_t>(order + 1);
  const size_t n = x.size();
  if (n <= pad)
    throw std::invalid_argument("filtfilt needs more than " + std::to_string(pad) + " samples, got " +
                                std::to_string(n));
  // Odd extension: ext = [2 x0 - x[pad..1], x, 2 x_{n-1} - x[n-2..n-1-pad]].
  std::vector<double> ext;
  ext.reserve(n + 2 * pad);
  for (size_t i = pad; i >= 1; --i) ext.push_back(2.0 * x[0] - x[i]);
  ext.insert(ext.end(), x.begin(), x.end());
  for (size_t i = 1; i <= pad; ++i) ext.push_back(2.0 * x[n - 1] - x[n - 1 - i]);
  std::vector<double> y = FilterSteadyStart(sections, ext);
  std::vector<double> r(y.rbegin(), y.rend());
  r = FilterSteadyStart(sections, r);
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = r[r.size() - 1 - (pad + i)];
  return out;
}

}  // namespace stepwise
}  // namespace rigcal
