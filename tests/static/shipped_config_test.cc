// The shipped configurations on real data, used as a new user would (issue 13): the commands a user types, no
// edits. ViSP's eye-in-hand stations with configs/hand_eye.yaml (robot poses estimated, the dataset's published
// intrinsics held) against ViSP's published eMc and rMo (../shared/data/visp_eye_in_hand/README.md).
#include <gtest/gtest.h>

#include <filesystem>

#include "rigcal/io/result.h"
#include "static_test_util.h"

namespace {

using rigcal_test::PoseOf;

TEST(ShippedConfig, VispHandEyeMatchesViSPsPublishedAnswer) {
  const std::string src = rigcal_test::SharedData("visp_eye_in_hand");
  if (!std::filesystem::exists(src)) GTEST_SKIP() << src << " is absent";
  const std::string data = rigcal_test::FreshDir("shipped_visp"), out = rigcal_test::FreshDir("shipped_visp_out");
  ASSERT_EQ(rigcal_test::RunRigcal("import visp " + src + " --out " + data + " --quiet"), 0);
  ASSERT_EQ(rigcal_test::RunRigcal("solve " + data + "/problem.yaml --config " + std::string(RIGCAL_SOURCE_DIR) +
                                   "/configs/hand_eye.yaml --out " + out + " --quiet"),
            0);
  const rigcal::Result r = rigcal::ReadResult(out + "/result.yaml");
  const rigcal::Pose eMc = rigcal::Pose::FromRotVec(Eigen::Vector3d(0.001783530191, 0.009173747947, 1.581782359),
                                                    Eigen::Vector3d(0.05771519632, -0.03392488515, -0.04227690244));
  const rigcal::Pose rMo = rigcal::Pose::FromRotVec(Eigen::Vector3d(2.22636085, -2.213916548, 0.02071766945),
                                                    Eigen::Vector3d(0.5364858483, 0.123945742, 0.09155742609));
  const rigcal::Pose tc = PoseOf(r, "T_tool_cam"), bt = PoseOf(r, "T_base_target");
  const double dt = (tc.p - eMc.p).norm(), dr = rigcal::RotationErrorLeft(eMc.q, tc.q).norm();
  const double dtarget = (bt.p - rMo.p).norm();
  std::printf("ViSP, shipped hand_eye.yaml: T_tool_cam %.2f mm / %.3f deg from eMc, T_base_target %.2f mm from rMo; "
              "intrinsics: %s\n",
              dt * 1e3, dr * 180 / M_PI, dtarget * 1e3, r.solver["intrinsics_source"].as<std::string>("?").c_str());
  EXPECT_LT(dt, 0.002);
  EXPECT_LT(dr, 0.2 * M_PI / 180);
  EXPECT_LT(dtarget, 0.003);
}

}  // namespace
