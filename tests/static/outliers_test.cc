// Corner outliers and the lens model chosen by the data, with the shipped configs/camera_only.yaml through the
// commands a user types:
//  - the robust scale (problem/outliers.h) on known values, the reader's keys;
//  - real corners (Bouguet's clicked corners, the OpenCV left*.jpg detections) with 3 % of them moved by 20-50 px
//    in a random direction (as a bad detection does): fx, fy, cx, cy within 1 sigma of the clean solve's, at least
//    90 % of the moved corners among the rejected and fewer than 1 % of the clean ones;
//  - scale: image (problem/outliers.h) on known values, and on simulated views of which every third scatters three
//    times as widely (a blurred frame): with the shipped scale: image the moved corners are rejected and almost no
//    clean one, where one scale for all rejects a fifth of the blurred images' clean corners;
//  - fixed_intrinsics: auto on simulated corners: k3 freed when the lens has one, held when it has none, and the
//    evidence in result.yaml.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/yaml_reader.h"
#include "rigcal/io/dataset.h"
#include "rigcal/io/result.h"
#include "rigcal/models/camera.h"
#include "rigcal/problem/outliers.h"
#include "static_test_util.h"

namespace {

namespace fs = std::filesystem;
using rigcal_test::FreshDir;
using rigcal_test::RunRigcal;

const std::string kShipped = std::string(RIGCAL_SOURCE_DIR) + "/configs/camera_only.yaml";
const char kOpenCvData[] = "/usr/share/doc/opencv-doc/examples/data";

TEST(Outliers, RobustSigmaOfRayleighNormsIsThePerCoordinateSigma) {
  // median(|e|) = sigma sqrt(2 ln 2) for a 2-D Gaussian: norms with that median give sigma back.
  const double s = std::sqrt(2.0 * std::log(2.0));
  EXPECT_NEAR(rigcal::RobustSigma2d({0.1, s, 100.0}), 1.0, 1e-12);
  EXPECT_EQ(rigcal::RobustSigma2d({}), 0.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 0.4);
  std::vector<double> norms;
  for (int i = 0; i < 200000; ++i) norms.push_back(std::hypot(N(rng), N(rng)));
  for (int i = 0; i < 6000; ++i) norms.push_back(35.0);  // 3 % gross outliers hardly move it
  EXPECT_NEAR(rigcal::RobustSigma2d(norms), 0.4, 0.02);
}

TEST(Outliers, ReaderKeysAndTheirErrors) {
  const auto read = [](const std::string& text) {
    const rigcal::YamlMap m = rigcal::YamlMap::LoadString(text, "cfg.yaml");
    const rigcal::OutlierOptions o = rigcal::ReadOutlierOptions(m, rigcal::OutlierOptions{});
    m.Finish();
    return o;
  };
  const rigcal::OutlierOptions o = read("outliers: {reject: false, threshold_sigmas: 5, max_rounds: 3}\n");
  EXPECT_FALSE(o.enabled);
  EXPECT_EQ(o.threshold_sigmas, 5.0);
  EXPECT_EQ(o.max_rounds, 3);
  EXPECT_TRUE(read("{}\n").enabled);
  EXPECT_TRUE(read("{}\n").per_image);
  EXPECT_FALSE(read("outliers: {scale: all}\n").per_image);
  EXPECT_TRUE(read("outliers: {scale: image}\n").per_image);
  for (const char* bad : {"outliers: {threshold_sigmas: 0.5}\n", "outliers: {max_rounds: 0}\n",
                          "outliers: {rejct: true}\n", "outliers: {threshold_sigmas: .nan}\n",
                          "outliers: {scale: images}\n"}) {
    try {
      read(bad);
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const rigcal::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("cfg.yaml"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("outliers"), std::string::npos) << e.what();
    }
  }
}

TEST(Outliers, ImageScaleOnKnownValues) {
  const double s = std::sqrt(2.0 * std::log(2.0));  // norms of median s: an image of sigma_robust 1
  const std::vector<double> unit(9, s), twice(9, 2.0 * s), far(9, 10.0 * s), small(9, 0.5 * s), few(7, 3.0 * s);
  rigcal::OutlierOptions o;
  EXPECT_TRUE(o.per_image);  // the default
  EXPECT_NEAR(rigcal::ImageOutlierScale(o, 1.0, unit), 1.0, 1e-12);
  EXPECT_NEAR(rigcal::ImageOutlierScale(o, 1.0, twice), 2.0, 1e-12);
  EXPECT_NEAR(rigcal::ImageOutlierScale(o, 1.0, far), rigcal::kMaxImageScale, 1e-12);  // capped
  EXPECT_NEAR(rigcal::ImageOutlierScale(o, 1.0, small), 1.0, 1e-12);  // never stricter than one scale
  EXPECT_NEAR(rigcal::ImageOutlierScale(o, 1.0, few), 1.0, 1e-12);    // 7 corners: too few for its own
  o.per_image = false;
  EXPECT_NEAR(rigcal::ImageOutlierScale(o, 1.0, twice), 1.0, 1e-12);
}

// cam0_corners.csv rows: stamp, id, u, v (the header kept as it is).
struct CornerFile {
  std::vector<std::string> header;
  std::vector<std::tuple<long long, int, double, double>> rows;
};

CornerFile ReadCorners(const std::string& path) {
  CornerFile f;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      f.header.push_back(line);
      continue;
    }
    std::stringstream ss(line);
    std::string a, b, c, d;
    std::getline(ss, a, ',');
    std::getline(ss, b, ',');
    std::getline(ss, c, ',');
    std::getline(ss, d, ',');
    f.rows.emplace_back(std::stoll(a), std::stoi(b), std::stod(c), std::stod(d));
  }
  return f;
}

void WriteCorners(const std::string& path, const CornerFile& f) {
  std::ofstream out(path);
  for (const auto& h : f.header) out << h << "\n";
  char buf[128];
  for (const auto& [t, id, u, v] : f.rows) {
    std::snprintf(buf, sizeof buf, "%lld,%d,%.6f,%.6f\n", t, id, u, v);
    out << buf;
  }
}

// A copy of the dataset `src` (its folder) with 3 % of the corners moved by 20-50 px in a random direction, kept
// inside the image; returns the moved (stamp, id) pairs.
std::set<std::pair<long long, int>> MakeOutliers(const std::string& src, const std::string& dst, unsigned seed) {
  fs::create_directories(dst);
  for (const auto& e : fs::directory_iterator(src))
    if (e.is_regular_file()) fs::copy_file(e.path(), dst + "/" + e.path().filename().string());
  const rigcal::Dataset d = rigcal::LoadDataset(dst + "/problem.yaml");
  CornerFile f = ReadCorners(dst + "/cam0_corners.csv");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::set<std::pair<long long, int>> moved;
  const size_t n = static_cast<size_t>(std::lround(0.03 * static_cast<double>(f.rows.size())));
  while (moved.size() < n) {
    auto& [t, id, u, v] = f.rows[static_cast<size_t>(U(rng) * static_cast<double>(f.rows.size())) % f.rows.size()];
    if (moved.count({t, id})) continue;
    const double r = 20.0 + 30.0 * U(rng), a = 2.0 * M_PI * U(rng);
    const double nu = u + r * std::cos(a), nv = v + r * std::sin(a);
    if (nu < 0 || nv < 0 || nu > d.camera.width - 1 || nv > d.camera.height - 1) continue;
    u = nu;
    v = nv;
    moved.insert({t, id});
  }
  WriteCorners(dst + "/cam0_corners.csv", f);
  return moved;
}

// Solves `dataset` with the shipped camera_only.yaml through the command; the result and its rejected corners.
rigcal::Result SolveShipped(const std::string& dataset, const std::string& out,
                            std::set<std::pair<long long, int>>* rejected) {
  const int rc = RunRigcal("solve " + dataset + "/problem.yaml --config " + kShipped + " --out " + out + " --quiet");
  EXPECT_EQ(rc, 0) << dataset;
  const YAML::Node y = YAML::LoadFile(out + "/result.yaml");
  EXPECT_TRUE(y["outliers"]["reject"].as<bool>());
  for (const auto& row : y["outliers"]["rejected"])
    rejected->insert({row[0].as<long long>(), row[1].as<int>()});
  EXPECT_EQ(y["outliers"]["rejected_count"].as<size_t>(), rejected->size());
  return rigcal::ReadResult(out + "/result.yaml");
}

void ExpectOutliersRejected(const std::string& clean_dataset, const std::string& tag) {
  std::set<std::pair<long long, int>> rejected_clean, rejected;
  const rigcal::Result clean = SolveShipped(clean_dataset, FreshDir(tag + "_clean_out"), &rejected_clean);
  const std::string bad_dataset = FreshDir(tag + "_bad");
  const auto moved = MakeOutliers(clean_dataset, bad_dataset, 11);
  const std::string bad_out = FreshDir(tag + "_bad_out");
  const rigcal::Result bad = SolveShipped(bad_dataset, bad_out, &rejected);
  // residuals_camera.csv marks them, and the report draws them.
  long marked = 0;
  {
    std::ifstream f(bad_out + "/residuals_camera.csv");
    std::string line;
    std::getline(f, line);
    EXPECT_EQ(line, "stamp_ns,corner_id,u,v,du,dv,outlier");
    while (std::getline(f, line)) marked += line.back() == '1';
  }
  EXPECT_EQ(marked, static_cast<long>(rejected.size()));
  ASSERT_EQ(RunRigcal("report " + bad_out), 0);
  std::ifstream html(bad_out + "/report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find(std::to_string(rejected.size()) + " corner(s) rejected as outliers"), std::string::npos);
  EXPECT_TRUE(fs::exists(bad_out + "/report/reprojection_scatter.png"));
  const long total = static_cast<long>(ReadCorners(clean_dataset + "/cam0_corners.csv").rows.size());
  long moved_rejected = 0, clean_rejected = 0;
  for (const auto& k : rejected) (moved.count(k) ? moved_rejected : clean_rejected)++;
  const double clean_total = static_cast<double>(total - static_cast<long>(moved.size()));
  std::printf("%s: %ld corners, %zu moved; rejected %ld of the moved (%.1f %%), %ld of the clean (%.3f %%); "
              "clean solve rejected %zu\n",
              tag.c_str(), total, moved.size(), moved_rejected, 100.0 * moved_rejected / moved.size(), clean_rejected,
              100.0 * clean_rejected / clean_total, rejected_clean.size());
  EXPECT_GE(moved_rejected, static_cast<long>(std::ceil(0.9 * static_cast<double>(moved.size()))));
  EXPECT_LT(static_cast<double>(clean_rejected), 0.01 * clean_total);
  for (const char* n : {"fx", "fy", "cx", "cy"}) {
    const rigcal::Estimate& c = rigcal_test::Get(clean, std::string("camera.") + n);
    const rigcal::Estimate& b = rigcal_test::Get(bad, std::string("camera.") + n);
    ASSERT_TRUE(c.sigma) << n;
    std::printf("  %s: clean %.4f +- %.4f, with outliers %.4f (%+.2f sigma)\n", n, c.value, *c.sigma, b.value,
                (b.value - c.value) / *c.sigma);
    EXPECT_LT(std::abs(b.value - c.value), *c.sigma) << n;
  }
}

TEST(Outliers, BouguetCornersWithThreePercentMovedAreRejectedAndTheIntrinsicsHold) {
  const std::string src = rigcal_test::SharedData("bouguet_calib_example");
  if (!fs::exists(src + "/corners.csv")) GTEST_SKIP() << src << " absent (../shared/data not beside the checkout)";
  const std::string ds = FreshDir("outliers_bouguet");
  ASSERT_EQ(RunRigcal("import bouguet " + src + " --quiet --out " + ds), 0);
  ExpectOutliersRejected(ds, "outliers_bouguet");
}

TEST(Outliers, OpenCvLeftImagesWithThreePercentMovedAreRejectedAndTheIntrinsicsHold) {
  if (!fs::exists(std::string(kOpenCvData) + "/left01.jpg")) GTEST_SKIP() << kOpenCvData << " absent (opencv-doc)";
  const std::string ds = FreshDir("outliers_left");
  ASSERT_EQ(RunRigcal(std::string("import images ") + kOpenCvData +
                      " --glob 'left*.jpg' --chessboard 9x6 --square 0.025 --quiet --out " + ds),
            0);
  ExpectOutliersRejected(ds, "outliers_left");
}

// Views of a 10x8 board close enough (distance +- 0.15 m) that it reaches the image corners.
rigcal_test::BoardViews CloseViews(int n, double sigma_px, unsigned seed, double distance) {
  rigcal_test::BoardViews o;
  o.n = n;
  o.sigma_px = sigma_px;
  o.seed = seed;
  o.spread_x = 0.25;
  o.spread_y = 0.18;
  o.distance = distance;
  o.distance_spread = 0.15;
  o.first_stamp_ns = 1700000000000000000LL;
  return o;
}

// ---- scale: image on views of unequal noise ----

// 30 simulated views (10x8 board): every third with 0.6 px noise (a blurred frame), the others 0.2 px; 1 % of the
// corners moved by 4-8 px (20-40 sharp sigmas). Solved with the shipped configuration (scale: image) and with it
// changed to scale: all.
TEST(Outliers, ImageScaleKeepsTheBlurredImagesCornersAndStillRejectsTheMovedOnes) {
  const double intr[9] = {800, 805, 640, 480, -0.25, 0.08, 1e-3, -5e-4, 0.0};
  rigcal::Dataset d = rigcal_test::SimulateBoardViews(intr, CloseViews(30, 0.0, 21, 0.6));
  d.name = "sim_blurred";
  d.noise.corner_px = 0.2;
  std::mt19937 rng(22);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::set<std::pair<long long, int>> moved, blurred;
  for (size_t i = 0; i < d.images.size(); ++i) {
    rigcal::ImageObs& im = d.images[i];
    const double sigma = i % 3 == 0 ? 0.6 : 0.2;
    for (size_t k = 0; k < im.uv.size(); ++k) {
      im.uv[k] += sigma * Eigen::Vector2d(N(rng), N(rng));
      if (sigma > 0.3) blurred.insert({im.stamp_ns, im.ids[k]});
      if (U(rng) < 0.01) {
        const double r = 4.0 + 4.0 * U(rng), a = 2.0 * M_PI * U(rng);
        im.uv[k] += r * Eigen::Vector2d(std::cos(a), std::sin(a));
        moved.insert({im.stamp_ns, im.ids[k]});
      }
    }
  }
  const std::string ds = FreshDir("outliers_blurred");
  fs::create_directories(ds);
  rigcal::WriteDataset(d, ds);
  std::string shipped;
  {
    std::ifstream f(kShipped);
    shipped.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  const std::string key = "scale: image}";
  ASSERT_NE(shipped.find(key), std::string::npos) << "the shipped camera_only.yaml no longer says " << key;
  const std::string all_cfg = ds + "_all.yaml";
  {
    std::string t = shipped;
    t.replace(t.find(key), key.size(), "scale: all}");
    std::ofstream(all_cfg) << t;
  }
  long total = 0;
  for (const auto& im : d.images) total += static_cast<long>(im.uv.size());
  struct Count {
    long moved = 0, blurred_clean = 0, sharp_clean = 0;
  };
  const auto solve = [&](const std::string& cfg, const std::string& tag, rigcal::Result* r) {
    const std::string out = FreshDir(tag);
    EXPECT_EQ(RunRigcal("solve " + ds + "/problem.yaml --config " + cfg + " --out " + out + " --quiet"), 0);
    const YAML::Node y = YAML::LoadFile(out + "/result.yaml");
    Count c;
    for (const auto& row : y["outliers"]["rejected"]) {
      const std::pair<long long, int> k{row[0].as<long long>(), row[1].as<int>()};
      if (moved.count(k))
        ++c.moved;
      else
        ++(blurred.count(k) ? c.blurred_clean : c.sharp_clean);
    }
    *r = rigcal::ReadResult(out + "/result.yaml");
    return c;
  };
  rigcal::Result img, all;
  const Count ci = solve(kShipped, "outliers_blurred_image", &img);
  const Count ca = solve(all_cfg, "outliers_blurred_all", &all);
  const double nb = static_cast<double>(blurred.size()), ns = static_cast<double>(total) - nb;
  std::printf("%ld corners, %zu moved, %zu in blurred images\n", total, moved.size(), blurred.size());
  for (const auto& [name, c] : {std::make_pair("image", ci), std::make_pair("all", ca)})
    std::printf("  scale: %-5s rejected %ld of the moved, %ld clean blurred (%.2f %%), %ld clean sharp (%.3f %%)\n",
                name, c.moved, c.blurred_clean, 100.0 * c.blurred_clean / nb, c.sharp_clean,
                100.0 * c.sharp_clean / ns);
  EXPECT_GE(ci.moved, static_cast<long>(std::ceil(0.9 * static_cast<double>(moved.size()))));
  EXPECT_LT(static_cast<double>(ci.blurred_clean), 0.005 * nb);
  EXPECT_LT(static_cast<double>(ci.sharp_clean), 0.005 * ns);
  EXPECT_GT(static_cast<double>(ca.blurred_clean), 0.05 * nb);  // what the single scale does to them
  for (int k = 0; k < 4; ++k) {
    const std::string n = std::string("camera.") + rigcal::IntrinsicName(rigcal::LensModel::kPinholeRadTan, k);
    const rigcal::Estimate& e = rigcal_test::Get(img, n);
    ASSERT_TRUE(e.sigma) << n;
    std::printf("  %s: true %.3f, scale image %.3f +- %.3f (%+.2f sigma), scale all %.3f\n", n.c_str(), intr[k],
                e.value, *e.sigma, (e.value - intr[k]) / *e.sigma, rigcal_test::Get(all, n).value);
    EXPECT_LT(std::abs(e.value - intr[k]), 4.5 * *e.sigma) << n;
  }
}

// ---- fixed_intrinsics: auto on simulated corners (a 10x8 board, 25 views, 0.2 px noise) ----

// Writes a camera-only dataset of the lens `intr` (pinhole-radtan) into `dir`: 25 views, 0.2 px, close enough
// (0.55 +- 0.15 m) that the board reaches the image corners, where k3 shows.
void WriteSimulated(const std::string& dir, const double* intr, unsigned seed) {
  rigcal::Dataset d = rigcal_test::SimulateBoardViews(intr, CloseViews(25, 0.2, seed, 0.55));
  d.name = "sim_lens";
  rigcal::WriteDataset(d, dir);
}

TEST(LensSelection, KThreeIsFreedWhenTheLensHasOneAndHeldWhenItHasNone) {
  const double with_k3[9] = {800, 805, 640, 480, -0.25, 0.08, 1e-3, -5e-4, -0.04};
  const double without_k3[9] = {800, 805, 640, 480, -0.25, 0.08, 1e-3, -5e-4, 0.0};
  for (int has = 1; has >= 0; --has) {
    const std::string ds = FreshDir(has ? "lens_k3" : "lens_no_k3");
    fs::create_directories(ds);
    WriteSimulated(ds, has ? with_k3 : without_k3, 5);
    const std::string out = ds + "_out";
    fs::remove_all(out);
    ASSERT_EQ(RunRigcal("solve " + ds + "/problem.yaml --config " + kShipped + " --out " + out + " --quiet"), 0);
    const YAML::Node y = YAML::LoadFile(out + "/result.yaml");
    const YAML::Node ls = y["lens_selection"];
    ASSERT_TRUE(ls) << "no lens_selection in result.yaml";
    const double delta = ls["bic_held_minus_free"].as<double>();
    std::printf("lens %s k3: chosen '%s', BIC held - free %.1f, RMS held %.4f free %.4f px\n", has ? "with" : "without",
                ls["chosen"].as<std::string>().c_str(), delta, ls["held"]["rms_px"].as<double>(),
                ls["free"]["rms_px"].as<double>());
    EXPECT_EQ(ls["free"]["parameters"].as<long>(), ls["held"]["parameters"].as<long>() + 1);
    const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
    const rigcal::Estimate& k3 = rigcal_test::Get(r, "camera.k3");
    if (has) {
      EXPECT_EQ(ls["chosen"].as<std::string>(), "k3 free");
      EXPECT_GT(delta, 0);
      ASSERT_TRUE(k3.sigma);
      EXPECT_LT(std::abs(k3.value - with_k3[8]), 4.5 * *k3.sigma) << k3.value << " +- " << *k3.sigma;
    } else {
      EXPECT_EQ(ls["chosen"].as<std::string>(), "k3 held at 0");
      EXPECT_LT(delta, 0);
      EXPECT_EQ(k3.value, 0.0);
      EXPECT_FALSE(k3.sigma);
    }
    // Clean simulated corners: the rejection rounds take (almost) nothing.
    EXPECT_LE(y["outliers"]["rejected_count"].as<long>(), 3);
  }
}

}  // namespace
