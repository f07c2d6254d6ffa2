// Butterworth design and filtfilt against scipy.signal (run through /usr/bin/python3).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "rigcal/stepwise/filter.h"

namespace rigcal {
namespace stepwise {
namespace {

struct PythonRun {
  int status = -1;  // exit status of /usr/bin/python3
  std::string out;  // stdout + stderr
};

// Runs a python snippet through /usr/bin/python3.
PythonRun RunPython(const std::string& script) {
  PythonRun r;
  const std::string path = testing::TempDir() + "/rigcal_filter_test_" + std::to_string(getpid()) + ".py";
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return r;
  std::fputs(script.c_str(), f);
  std::fclose(f);
  FILE* p = popen(("/usr/bin/python3 " + path + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof(buf), p)) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::remove(path.c_str());
  return r;
}

// The only reason to skip: /usr/bin/python3 or its numpy / scipy.signal is missing. A script that fails once they
// are there is a test failure.
bool ScipyAvailable() { return std::system("/usr/bin/python3 -c 'import numpy, scipy.signal' >/dev/null 2>&1") == 0; }

std::vector<double> ParseNumbers(const std::string& s) {
  std::vector<double> v;
  std::istringstream in(s);
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

std::string Join(const std::vector<double>& x) {
  std::string s;
  char buf[40];
  for (double v : x) {
    std::snprintf(buf, sizeof(buf), "%.17g,", v);
    s += buf;
  }
  return s;
}

TEST(Butterworth, SectionsHaveUnitDcGainAndHalfPowerAtCutoff) {
  const double fs = 200.0, fc = 1.0;
  for (int order : {1, 2, 3, 4, 5}) {
    const auto sos = DesignButterworthLowPass(order, fc, fs);
    ASSERT_EQ(sos.size(), static_cast<size_t>((order + 1) / 2));
    for (const auto& s : sos) EXPECT_NEAR(s.DcGain(), 1.0, 1e-12);
    // |H(e^{j w})|^2 at the cut-off is 1/2 (bilinear with pre-warping keeps the -3 dB point).
    std::vector<double> b, a;
    SectionsToTransferFunction(sos, &b, &a);
    const double w = 2 * M_PI * fc / fs;
    std::complex<double> num = 0, den = 0;
    for (size_t k = 0; k < b.size(); ++k) num += b[k] * std::exp(std::complex<double>(0, -w * k));
    for (size_t k = 0; k < a.size(); ++k) den += a[k] * std::exp(std::complex<double>(0, -w * k));
    EXPECT_NEAR(std::norm(num / den), 0.5, 1e-7) << "order " << order;
  }
}

TEST(Butterworth, MatchesScipyButterAndFiltfilt) {
  const int order = 4;
  const double fs = 100.0, fc = 1.0;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<double> x(300);
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::sin(2 * M_PI * 0.4 * i / fs) + 0.5 + noise(rng);
  const auto sos = DesignButterworthLowPass(order, fc, fs);
  std::vector<double> b, a;
  SectionsToTransferFunction(sos, &b, &a);
  const std::vector<double> y = FiltFilt(sos, order, x);
  const std::string script =
      "import numpy as np\nfrom scipy import signal\n"
      "x = np.array([" + Join(x) + "])\n"
      "b, a = signal.butter(" + std::to_string(order) + ", " + std::to_string(fc / (fs / 2)) + ")\n"
      "y = signal.filtfilt(b, a, x)\n"
      "print(' '.join('%.17g' % v for v in np.concatenate([b, a, y])))\n";
  if (!ScipyAvailable()) GTEST_SKIP() << "/usr/bin/python3 with numpy and scipy.signal is not installed";
  const PythonRun py = RunPython(script);
  ASSERT_EQ(py.status, 0) << "the scipy reference script failed:\n" << py.out;
  const std::vector<double> ref = ParseNumbers(py.out);
  ASSERT_EQ(ref.size(), b.size() + a.size() + y.size()) << py.out;
  for (size_t k = 0; k < b.size(); ++k) EXPECT_NEAR(b[k], ref[k], 1e-12 * std::max(1.0, std::abs(ref[k])));
  for (size_t k = 0; k < a.size(); ++k)
    EXPECT_NEAR(a[k], ref[b.size() + k], 1e-12 * std::max(1.0, std::abs(ref[b.size() + k])));
  double worst = 0;
  for (size_t i = 0; i < y.size(); ++i) worst = std::max(worst, std::abs(y[i] - ref[b.size() + a.size() + i]));
  EXPECT_LT(worst, 1e-9);
}

TEST(Butterworth, FiltFiltKeepsAConstantAndRejectsBadDesigns) {
  const auto sos = DesignButterworthLowPass(4, 1.0, 200.0);
  const std::vector<double> y = FiltFilt(sos, 4, std::vector<double>(100, 9.81));
  for (double v : y) EXPECT_NEAR(v, 9.81, 1e-10);  // round-off of poles near z = 1
  EXPECT_THROW(DesignButterworthLowPass(4, 120.0, 200.0), std::invalid_argument);
  EXPECT_THROW(DesignButterworthLowPass(0, 1.0, 200.0), std::invalid_argument);
  EXPECT_THROW(FiltFilt(sos, 4, std::vector<double>(10, 1.0)), std::invalid_argument);
}

}  // namespace
}  // namespace stepwise
}  // namespace rigcal
