// The chi-square quantile and the regularised gamma function against scipy (run with /usr/bin/python3).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "rigcal/montecarlo/montecarlo.h"

namespace rigcal {
namespace {

// Runs a Python snippet and returns its stdout (empty on failure).
std::string RunPython(const std::string& code) {
  const std::string cmd = "/usr/bin/python3 -c \"" + code + "\"";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return "";
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, f)) out.append(buf, n);
  if (pclose(f) != 0) return "";
  return out;
}

struct Case {
  double p, k;
};
const std::vector<Case> kCases = {{0.025, 1},    {0.975, 1},    {0.5, 2},      {0.001, 3},    {0.999, 3},
                                  {0.025, 55},   {0.975, 55},   {0.1, 7.5},    {0.9, 0.5},    {0.025, 2750},
                                  {0.975, 2750}, {0.025, 4000}, {0.975, 4000}, {0.3, 120},    {1e-6, 10},
                                  {0.999999, 10}};

TEST(ChiSquare, QuantileMatchesScipyChi2Ppf) {
  std::ostringstream code;
  code << "from scipy.stats import chi2\n";
  for (const auto& c : kCases) code << "print(repr(float(chi2.ppf(" << c.p << ", " << c.k << "))))\n";
  std::istringstream out(RunPython(code.str()));
  for (const auto& c : kCases) {
    double ref = NAN;
    ASSERT_TRUE(out >> ref) << "scipy gave no value for p " << c.p << " k " << c.k;
    const double x = ChiSquareQuantile(c.p, c.k);
    EXPECT_NEAR(x, ref, 1e-9 * std::max(1.0, ref)) << "p " << c.p << " k " << c.k;
  }
}

TEST(ChiSquare, RegularizedGammaMatchesScipyGammainc) {
  const std::vector<std::pair<double, double>> ax = {{0.5, 0.1}, {0.5, 3.0}, {3.5, 2.0}, {27.5, 20.0},
                                                     {27.5, 40.0}, {1375.0, 1300.0}, {1375.0, 1450.0}, {2.0, 1e-8}};
  std::ostringstream code;
  code << "from scipy.special import gammainc\n";
  for (const auto& [a, x] : ax) code << "print(repr(float(gammainc(" << a << ", " << x << "))))\n";
  std::istringstream out(RunPython(code.str()));
  for (const auto& [a, x] : ax) {
    double ref = NAN;
    ASSERT_TRUE(out >> ref) << "a " << a << " x " << x;
    EXPECT_NEAR(RegularizedGammaP(a, x), ref, 1e-12 + 1e-10 * ref) << "a " << a << " x " << x;
  }
}

TEST(ChiSquare, NormalQuantileInvertsErfc) {
  for (double p : {1e-9, 0.001, 0.025, 0.2, 0.5, 0.8, 0.975, 0.999, 1 - 1e-9}) {
    const double z = NormalQuantile(p);
    EXPECT_NEAR(0.5 * std::erfc(-z / std::sqrt(2.0)), p, 1e-12 * std::max(p, 1e-3)) << p;
  }
  EXPECT_THROW(ChiSquareQuantile(0.0, 3), std::invalid_argument);
  EXPECT_THROW(ChiSquareQuantile(0.5, 0), std::invalid_argument);
}

}  // namespace
}  // namespace rigcal
