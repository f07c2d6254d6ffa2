// Digital Butterworth low-pass filter as cascaded biquads, and zero-phase
// forward-backward filtering (the seed's "zero-phase filter", step 6).
//
// Design (bilinear transform with pre-warping):
//   analog prototype poles s_k = Wa exp(j pi (2k + N - 1) / (2N)), k = 1..N, with the
//   pre-warped cut-off Wa = 2 fs tan(pi fc / fs) (rad/s);
//   each conjugate pair gives H(s) = Wa^2 / (s^2 - 2 Re(p) s + |p|^2), the real pole of an odd
//   order H(s) = Wa / (s + Wa); s = K (1 - z^-1) / (1 + z^-1), K = 2 fs. For a pair:
//     b = Wa^2 [1, 2, 1] / a0,  a = [K^2 - 2 Re(p) K + |p|^2, 2 |p|^2 - 2 K^2, K^2 + 2 Re(p) K + |p|^2] / a0.
//   Every section has unit gain at DC. Same as scipy.signal.butter(N, fc / (fs / 2)).
//
// FiltFilt reproduces scipy.signal.filtfilt(b, a, x) with its defaults: odd extension of
// padlen = 3 (N + 1) samples at both ends, each pass started in the steady state of its first
// input sample (lfilter_zi), forward pass, then the same filter over the reversed output.
#pragma once

#include <vector>

namespace rigcal {
namespace stepwise {

// One second-order section, a0 = 1, direct form II transposed:
//   y = b0 x + z1;  z1 <- b1 x - a1 y + z2;  z2 <- b2 x - a2 y.
struct Biquad {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0;
  double a1 = 0.0, a2 = 0.0;
  double DcGain() const { return (b0 + b1 + b2) / (1.0 + a1 + a2); }
};

// order >= 1, 0 < cutoff_hz < sample_rate_hz / 2. Throws std::invalid_argument otherwise.
std::vector<Biquad> DesignButterworthLowPass(int order, double cutoff_hz, double sample_rate_hz);

// Transfer-function coefficients (b, a), a[0] = 1, of the cascade (product of the sections'
// polynomials in z^-1), trailing zeros of odd orders removed: size order + 1.
void SectionsToTransferFunction(const std::vector<Biquad>& sections, std::vector<double>* b, std::vector<double>* a);

// Causal filtering, started in the steady state of a constant input equal to x[0]
// (what scipy's lfilter does with zi = lfilter_zi(b, a) * x[0]).
std::vector<double> FilterSteadyStart(const std::vector<Biquad>& sections, const std::vector<double>& x);

// Zero-phase forward-backward filtering (see above). `order` sets padlen = 3 (order + 1).
// Throws std::invalid_argument if x.size() <= padlen.
std::vector<double> FiltFilt(const std::vector<Biquad>& sections, int order, const std::vector<double>& x);

}  // namespace stepwise
}  // namespace rigcal
