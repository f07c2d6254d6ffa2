// rigcal compare's conventions: error = truth - estimate, rotations as phi = Log(R_true R_est^T).
#include <gtest/gtest.h>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/stepwise/compare.h"

namespace rigcal {
namespace stepwise {
namespace {

void AddRot(Result* r, const std::string& g, const Eigen::Vector3d& rv, double sigma) {
  const char* kAx = "xyz";
  for (int i = 0; i < 3; ++i) r->estimates.push_back({g + ".r" + kAx[i], rv[i], sigma, "rad", ""});
}

TEST(Compare, RotationErrorIsTheLeftPerturbationNotTheRotationVectorDifference) {
  const Eigen::Vector3d rv_true(1.0, 0.5, -0.3), phi(0.01, -0.02, 0.03);
  // R_true = Exp(phi) R_est.
  const Eigen::Vector3d rv_est = LogQ(Eigen::Quaterniond(ExpQ<double>(Eigen::Vector3d(-phi)) * ExpQ<double>(rv_true)));
  Result a, b;
  a.method = "joint";
  b.method = "stepwise";
  AddRot(&a, "T_tool_cam", rv_est, 0.005);
  AddRot(&b, "T_tool_cam", rv_true, 0.001);
  std::vector<TruthValue> truth;
  for (int i = 0; i < 3; ++i) truth.push_back({std::string("T_tool_cam.r") + "xyz"[i], rv_true[i], "rad"});
  const Comparison c = Compare(a, b, truth, "joint", "stepwise");
  ASSERT_EQ(c.rows.size(), 3u);
  double naive_gap = 0;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(c.rows[i].a_error && c.rows[i].b_error);
    EXPECT_NEAR(*c.rows[i].a_error, phi[i], 1e-12);
    EXPECT_NEAR(*c.rows[i].b_error, 0.0, 1e-12);
    EXPECT_NEAR(*c.rows[i].a_nsigma, std::abs(phi[i]) / 0.005, 1e-9);
    naive_gap = std::max(naive_gap, std::abs((rv_true[i] - rv_est[i]) - phi[i]));
  }
  EXPECT_GT(naive_gap, 1e-3);  // the naive difference would be wrong here
  // Summary: the rotation angle of the hand-eye group, B (exact) closer.
  bool found = false;
  for (const auto& v : c.summary)
    if (v.group == "hand-eye" && v.measure.find("rotation") != std::string::npos) {
      found = true;
      EXPECT_NEAR(*v.a_error, phi.norm() * 180.0 / M_PI, 1e-9);
      EXPECT_EQ(v.verdict, "stepwise closer");
    }
  EXPECT_TRUE(found);
}

TEST(Compare, ScalarRowsUnitsAndMissingValues) {
  Result a, b;
  a.estimates.push_back({"clock.offset", 3.4170, 2e-5, "s", ""});
  a.estimates.push_back({"camera.fx", 600.5, 0.1, "px", ""});
  b.estimates.push_back({"clock.offset", 3.4270, std::nullopt, "s", ""});
  b.estimates.push_back({"T_cam_imu.tz", 0.0, std::nullopt, "m", ""});
  const std::vector<TruthValue> truth = {{"clock.offset", 3.4171, "s"}, {"T_cam_imu.tz", 0.12, "m"}};
  const Comparison c = Compare(a, b, truth, "A", "B");
  ASSERT_EQ(c.rows.size(), 3u);
  EXPECT_EQ(c.rows[0].name, "clock.offset");
  EXPECT_NEAR(*c.rows[0].a_error, 1e-4, 1e-12);
  EXPECT_NEAR(*c.rows[0].b_error, -9.9e-3, 1e-12);
  EXPECT_NEAR(*c.rows[0].a_nsigma, 5.0, 1e-6);
  EXPECT_FALSE(c.rows[1].truth.has_value());
  EXPECT_FALSE(c.rows[1].b.has_value());
  EXPECT_FALSE(c.rows[2].a.has_value());
  EXPECT_NEAR(*c.rows[2].b_error, 0.12, 1e-15);
  std::string du;
  EXPECT_DOUBLE_EQ(DisplayScale("s", &du), 1e3);
  EXPECT_EQ(du, "ms");
  const std::string text = ComparisonToText(c);
  EXPECT_NE(text.find("ms"), std::string::npos);
  EXPECT_NE(text.find("A closer"), std::string::npos);  // clock offset
  const std::string csv = ComparisonToCsv(c);
  EXPECT_NE(csv.find("clock.offset,s,3.4171"), std::string::npos);
  EXPECT_NE(ComparisonToMarkdown(c).find("| clock.offset | ms |"), std::string::npos);
}

// Without a truth the comparison says nothing of a truth: no truth or error columns, no "error = truth -
// estimate" note, no summary of errors; the two results side by side.
TEST(Compare, WithoutATruthNothingIsSaidOfATruth) {
  Result a, b;
  a.estimates.push_back({"camera.fx", 600.5, 0.1, "px", ""});
  b.estimates.push_back({"camera.fx", 601.0, 0.2, "px", ""});
  const Comparison c = Compare(a, b, {}, "A", "B");
  EXPECT_FALSE(c.has_truth);
  for (const std::string& text : {ComparisonToText(c), ComparisonToMarkdown(c)}) {
    EXPECT_EQ(text.find("truth -"), std::string::npos) << text;
    EXPECT_EQ(text.find("error"), std::string::npos) << text;
    EXPECT_NE(text.find("no truth given"), std::string::npos) << text;
    EXPECT_NE(text.find("600.5"), std::string::npos) << text;
  }
  const std::string with = ComparisonToText(Compare(a, b, {{"camera.fx", 600.0, "px"}}, "A", "B"));
  EXPECT_NE(with.find("error = truth - estimate"), std::string::npos) << with;
}

// The data result.yaml names is relative to where solve ran: compare from elsewhere leaves the residual section
// out with a note; a --problem file that is missing is bad input.
TEST(Compare, ResidualSectionWithTheDataNotFoundIsLeftOutUnlessAsked) {
  Result a, b;
  a.method = "joint";
  b.method = "stepwise";
  a.dataset = b.dataset = "no/such/folder/problem.yaml";
  const std::string s = ResidualSectionHook(a, b, "");
  EXPECT_NE(s.find("Not computed"), std::string::npos) << s;
  EXPECT_NE(s.find("--problem"), std::string::npos) << s;
  EXPECT_THROW(ResidualSectionHook(a, b, "no/such/folder/problem.yaml"), InputError);
}

}  // namespace

}  // namespace stepwise
}  // namespace rigcal
