// The degenerate: block of the joint configuration: defaults, values read, and bad values or keys stopped with the
// file, the line and the key named (exit status 2 in the command).
#include <gtest/gtest.h>

#include "../io/test_dataset.h"
#include "rigcal/core/error.h"
#include "rigcal/solver/joint_config.h"

namespace rigcal {
namespace {

std::string Write(const std::string& body) {
  const std::string dir = testing_io::MakeTempDir();
  const std::string path = dir + "/joint.yaml";
  testing_io::WriteText(path, "format: rigcal-joint-1\n" + body);
  return path;
}

// The message of the InputError that loading `body` raises ("" if none).
std::string Error(const std::string& body) {
  try {
    LoadJointConfig(Write(body));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JointConfigDegenerate, DefaultsAndValues) {
  const JointConfig d = LoadJointConfig("");
  EXPECT_EQ(d.degenerate_action, "fix");
  EXPECT_DOUBLE_EQ(d.degenerate_ratio, 1e-6);
  EXPECT_DOUBLE_EQ(d.degenerate_weak_factor, 3.0);
  const JointConfig c =
      LoadJointConfig(Write("degenerate:\n  action: prior\n  prior_scale: 2.0\n  ratio: 1.0e-7\n  weak_factor: 0\n"));
  EXPECT_EQ(c.degenerate_action, "prior");
  EXPECT_DOUBLE_EQ(c.degenerate_prior_scale, 2.0);
  EXPECT_DOUBLE_EQ(c.degenerate_ratio, 1e-7);
  EXPECT_DOUBLE_EQ(c.degenerate_weak_factor, 0.0);
}

TEST(JointConfigDegenerate, BadValuesNameTheFileLineAndKey) {
  const std::string neg = Error("degenerate:\n  weak_factor: -1\n");
  EXPECT_NE(neg.find("joint.yaml"), std::string::npos) << neg;
  EXPECT_NE(neg.find("weak_factor"), std::string::npos) << neg;
  EXPECT_NE(neg.find("line 3"), std::string::npos) << neg;
  EXPECT_NE(Error("degenerate:\n  weak_factor: .nan\n").find("weak_factor"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  weak_factor: lots\n").find("weak_factor"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  action: maybe\n").find("action"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  ratio: 2\n").find("ratio"), std::string::npos);
  EXPECT_NE(Error("degenerate:\n  wek_factor: 3\n").find("wek_factor"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
