// Core helpers: strict YAML access, outputs that appear whole or not at all, SO(3).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "rigcal/core/error.h"
#include "rigcal/core/lie.h"
#include "rigcal/core/memory.h"
#include "rigcal/core/output.h"
#include "rigcal/core/yaml_reader.h"

namespace fs = std::filesystem;

namespace rigcal {
namespace {

TEST(YamlMap, UnknownKeyIsRejectedWithItsLineAndDottedKey) {
  const YamlMap m = YamlMap::LoadString("a: 1\nsub:\n  b: 2\n  typo: 3\n", "cfg.yaml");
  EXPECT_EQ(m.GetInt("a"), 1);
  EXPECT_EQ(m.GetMap("sub").GetInt("b"), 2);
  try {
    m.Finish();
    FAIL() << "unknown key accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "cfg.yaml");
    EXPECT_NE(std::string(e.what()).find("line 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sub.typo"), std::string::npos) << e.what();
  }
}

// Found by tests/fuzz (harness result): a mapping used as a key made Fail's line lookup throw a yaml-cpp exception
// (exit status 1, "internal error") instead of the InputError of bad input.
TEST(YamlMap, ANonScalarKeyIsBadInputWithItsLine) {
  for (const std::string text : {"a: 1\nb: {x: 1, {y: 2}: 3}\n", "a: 1\n? [p, q]\n: 2\n"}) {
    try {
      const YamlMap m = YamlMap::LoadString(text, "cfg.yaml");
      m.GetInt("a");
      m.Fail("zz", "probe");
      FAIL() << "accepted: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("not a name"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("line "), std::string::npos) << e.what();
    }
  }
}

TEST(YamlMap, NonFiniteAndWrongTypesAndMissingKeysAreRejected) {
  const YamlMap m = YamlMap::LoadString("x: .nan\ny: abc\nv: [1, 2]\n", "f.yaml");
  EXPECT_THROW(m.GetDouble("x"), InputError);
  EXPECT_THROW(m.GetDouble("y"), InputError);
  EXPECT_THROW(m.GetVector("v", 3), InputError);
  EXPECT_THROW(m.GetDouble("missing"), InputError);
  EXPECT_DOUBLE_EQ(m.GetDouble("missing", 2.5), 2.5);
  EXPECT_THROW(YamlMap::LoadString("a: [1, 2\n", "bad.yaml"), InputError);
  EXPECT_THROW(YamlMap::LoadFile("/nonexistent/rigcal.yaml"), InputError);
}

TEST(OutputDir, NothingAppearsUnlessCommitted) {
  const fs::path base = fs::temp_directory_path() / "rigcal_core_test_out";
  fs::remove_all(base);
  fs::create_directories(base);
  const std::string out = (base / "result").string();
  {
    OutputDir d(out, {});
    std::ofstream(d.Path("a.txt")) << "x";
  }  // not committed
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(base));
  {
    OutputDir d(out, {});
    std::ofstream(d.Path("a.txt")) << "y";
    d.Commit();
  }
  EXPECT_TRUE(fs::exists(fs::path(out) / "a.txt"));
  fs::remove_all(base);
}

TEST(OutputDir, RefusesAnOutputFolderThatHoldsAnInput) {
  const fs::path base = fs::temp_directory_path() / "rigcal_core_test_in";
  fs::remove_all(base);
  fs::create_directories(base / "data");
  std::ofstream(base / "data" / "problem.yaml") << "format: x\n";
  EXPECT_THROW(OutputDir((base / "data").string(), {(base / "data" / "problem.yaml").string()}), InputError);
  EXPECT_THROW(OutputDir(base.string(), {(base / "data" / "problem.yaml").string()}), InputError);
  EXPECT_TRUE(fs::exists(base / "data" / "problem.yaml"));
  fs::remove_all(base);
}

TEST(Lie, ExpAndLogAreInverseAndUseTheFullAngle) {
  const Eigen::Vector3d phi(0.3, -0.2, 0.9);
  const Eigen::Quaterniond q = ExpQ(phi);
  EXPECT_NEAR(Eigen::AngleAxisd(q).angle(), phi.norm(), 1e-12);
  EXPECT_LT((LogQ(q) - phi).norm(), 1e-12);
  EXPECT_LT((LogQ(ExpQ(Eigen::Vector3d(1e-9, 0, 0))) - Eigen::Vector3d(1e-9, 0, 0)).norm(), 1e-20);
}

}  // namespace
}  // namespace rigcal

namespace rigcal {
namespace {

// AdviseHugePages is advice only: a large buffer keeps every value it had (and takes writes after), and a null, small
// or unaligned buffer is left alone.
TEST(Memory, AdviseHugePagesKeepsTheContents) {
  std::vector<double> big(5 << 20);  // 40 MB, touched: the advice must not drop pages already there
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<double>(i) * 0.5;
  AdviseHugePages(big.data(), big.size() * sizeof(double));
  for (size_t i = 0; i < big.size(); i += 4099) ASSERT_EQ(big[i], static_cast<double>(i) * 0.5) << i;
  EXPECT_EQ(big.back(), static_cast<double>(big.size() - 1) * 0.5);
  std::unique_ptr<double[]> fresh(new double[3 << 20]);  // untouched before the advice
  AdviseHugePages(fresh.get() + 1, (3 << 20) * sizeof(double) - sizeof(double));
  for (size_t i = 0; i < (3u << 20); ++i) fresh[i] = static_cast<double>(i);
  double sum = 0;
  for (size_t i = 0; i < (3u << 20); ++i) sum += fresh[i];
  EXPECT_EQ(sum, 0.5 * static_cast<double>(3u << 20) * static_cast<double>((3u << 20) - 1));
  double small[4] = {1, 2, 3, 4};
  AdviseHugePages(small, sizeof small);
  AdviseHugePages(nullptr, 1 << 30);
  EXPECT_EQ(small[3], 4.0);
  // ReserveOnHugePages: room for n on fresh storage when short of it, else the vector as it was.
  std::vector<double> v = {1.0, 2.0};
  ReserveOnHugePages(&v, 3 << 20);
  EXPECT_GE(v.capacity(), 3u << 20);
  const double* at = v.data();
  v.resize(3 << 20, 7.0);
  ReserveOnHugePages(&v, 1000);
  EXPECT_EQ(v.data(), at);
  EXPECT_EQ(v.size(), 3u << 20);
  EXPECT_EQ(v.back(), 7.0);
}

}  // namespace
}  // namespace rigcal
