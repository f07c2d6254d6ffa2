// `rigcal montecarlo`: a 4-run Monte Carlo of the tiny seed experiment, and bad input.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace rigcal {
namespace {

namespace fs = std::filesystem;
const std::string kSrc = RIGCAL_SOURCE_DIR;
const std::string kTiny = kSrc + "/configs/sim/seed_protocol_tiny.yaml";
const std::string kJoint = kSrc + "/configs/joint.yaml";

int RunMc(const std::string& args) {
  const std::string cmd = std::string(RIGCAL_BINARY) + " montecarlo " + args + " > /dev/null 2>&1";
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::vector<std::string> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("rigcal_mc_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Nothing in `parent` but the entries listed in `keep` (no output, no staging folder).
void ExpectOnly(const fs::path& parent, const std::vector<std::string>& keep) {
  for (const auto& e : fs::directory_iterator(parent)) {
    const std::string n = e.path().filename().string();
    EXPECT_TRUE(std::find(keep.begin(), keep.end(), n) != keep.end()) << "left behind: " << n;
  }
}

// The chi-square quantile for the standard normal quantile z and k degrees of freedom, by Wilson and Hilferty
// (1931): k (1 - 2 / (9k) + z sqrt(2 / (9k)))^3.
double WilsonHilfertyChi2(double z, double k) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

TEST(Montecarlo, FourRunsOfTheTinyExperimentWriteConsistentTables) {
  const fs::path tmp = TempDir("four");
  const fs::path out = tmp / "mc";
  ASSERT_EQ(RunMc(kTiny + " --runs 4 --jobs 2 --first-seed 21 --config " + kJoint + " --keep-results --quiet --out " +
                out.string()),
            0);
  const auto mc = ReadCsv((out / "montecarlo.csv").string());
  ASSERT_GE(mc.size(), 50u);
  EXPECT_EQ(mc[0], (std::vector<std::string>{"name", "runs", "mean_error", "rms_error", "mean_sigma", "ratio",
                                             "cover1", "cover2", "cover3"}));
  std::map<std::string, std::vector<double>> rows;
  for (size_t i = 1; i < mc.size(); ++i) {
    ASSERT_EQ(mc[i].size(), 9u) << i;
    std::vector<double> v;
    for (size_t j = 1; j < 9; ++j) v.push_back(std::stod(mc[i][j]));
    EXPECT_EQ(v[0], 4) << mc[i][0];
    EXPECT_GT(v[3], 0) << mc[i][0] << ": mean sigma";
    EXPECT_NEAR(v[4], v[2] / v[3], 1e-6 * v[4]) << mc[i][0] << ": ratio = rms / mean sigma";
    EXPECT_LE(v[5], v[6]);  // cover1 <= cover2 <= cover3 <= 1
    EXPECT_LE(v[6], v[7]);
    EXPECT_LE(v[7], 1.0);
    EXPECT_GE(v[2], std::abs(v[1]) - 1e-15) << mc[i][0] << ": rms >= |mean|";
    rows[mc[i][0]] = v;
  }
  ASSERT_TRUE(rows.count("clock.offset"));
  EXPECT_GT(rows["clock.offset"][4], 0.3);
  EXPECT_LT(rows["clock.offset"][4], 3.0);
  ASSERT_TRUE(rows.count("T_cam_imu.tz"));
  ASSERT_TRUE(rows.count("camera.fx"));
  EXPECT_FALSE(rows.count("gravity.z") && rows["gravity.z"][3] == 0);

  const auto nees = ReadCsv((out / "nees.csv").string());
  ASSERT_EQ(nees.size(), 5u);
  EXPECT_EQ(nees[0], (std::vector<std::string>{"seed", "nees", "dim"}));
  double sum = 0;
  for (size_t i = 1; i < nees.size(); ++i) {
    EXPECT_EQ(std::stoi(nees[i][0]), 20 + static_cast<int>(i));
    const double n = std::stod(nees[i][1]);
    const int dim = std::stoi(nees[i][2]);
    EXPECT_TRUE(std::isfinite(n) && n > 0) << nees[i][1];
    EXPECT_GT(dim, 45);
    // With consistent covariances a run's NEES is chi2(dim): inside its central 99.9 % interval (about [26, 99]
    // for 55 dof; the old bounds 0.2 and 4 x dim let a covariance 2.5 times too small or too large pass).
    EXPECT_GT(n, WilsonHilfertyChi2(-3.290527, dim)) << "seed " << nees[i][0] << ": covariances too large";
    EXPECT_LT(n, WilsonHilfertyChi2(3.290527, dim)) << "seed " << nees[i][0] << ": covariances too small";
    sum += n;
  }
  const auto summary = ReadCsv((out / "nees_summary.csv").string());
  ASSERT_EQ(summary.size(), 2u);
  EXPECT_EQ(summary[0], (std::vector<std::string>{"runs", "failed", "total_dim", "mean_nees", "lower_95", "upper_95",
                                                  "inside"}));
  EXPECT_EQ(summary[1][0], "4");
  EXPECT_NEAR(std::stod(summary[1][3]), sum / 4, 1e-6 * sum);
  // The interval is chi2inv(0.025 / 0.975, D) / N for D = total_dim (an independent computation: the
  // Wilson-Hilferty approximation, within 0.2 % for D > 100), and `inside` says whether the mean lies in it.
  const double lo = std::stod(summary[1][4]), hi = std::stod(summary[1][5]), total = std::stod(summary[1][2]);
  EXPECT_NEAR(lo, WilsonHilfertyChi2(-1.959964, total) / 4, 2e-3 * lo);
  EXPECT_NEAR(hi, WilsonHilfertyChi2(1.959964, total) / 4, 2e-3 * hi);
  const double mean = std::stod(summary[1][3]);
  EXPECT_EQ(summary[1][6], mean >= lo && mean <= hi ? "1" : "0");
  EXPECT_TRUE(fs::exists(out / "montecarlo.png"));
  for (int s = 21; s <= 24; ++s) EXPECT_TRUE(fs::exists(out / "runs" / std::to_string(s) / "result.yaml")) << s;
  fs::remove_all(tmp);
}

TEST(Montecarlo, BadInputExitsTwoAndWritesNothing) {
  const fs::path tmp = TempDir("bad");
  const std::string bad_sim = (tmp / "bad_sim.yaml").string();
  {
    std::ifstream in(kTiny);
    std::ofstream o(bad_sim);
    o << in.rdbuf() << "\nnot_a_key: 3\n";
  }
  const std::string out = (tmp / "mc").string();
  EXPECT_EQ(RunMc(bad_sim + " --runs 2 --config " + kJoint + " --out " + out), 2);
  EXPECT_EQ(RunMc(kTiny + " --runs 0 --config " + kJoint + " --out " + out), 2);
  EXPECT_EQ(RunMc(kTiny + " --runs 2 --jobs 0 --config " + kJoint + " --out " + out), 2);
  EXPECT_EQ(RunMc(kTiny + " --runs two --config " + kJoint + " --out " + out), 2);
  EXPECT_EQ(RunMc(kTiny + " --runs 2 --config " + (tmp / "missing.yaml").string() + " --out " + out), 2);
  EXPECT_EQ(RunMc((tmp / "missing_sim.yaml").string() + " --runs 2 --config " + kJoint + " --out " + out), 2);
  EXPECT_EQ(RunMc(kTiny + " --runs 2 --config " + kJoint), 2);  // --out missing
  ExpectOnly(tmp, {"bad_sim.yaml"});
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace rigcal
