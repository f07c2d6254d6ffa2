// vnl: mrcal's corners.vnl, a small hand-written file; cross-checked with mrcal's own reader when python3-mrcal
// is installed.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "import_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::ReadText;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::WriteText;

namespace {

// 3x2 grid: a.png full but one '-' level; b.png no board; c.png only 3 valid corners; d.png full.
const char* kVnl =
    "# filename x y level\n"
    "a.png 10.5 20.25 0\na.png 30 20 0\na.png 50 20 -\na.png 10 40 1\na.png 30 40 0\na.png 50.125 40 0\n"
    "b.png - -\n"
    "c.png 1 1 0\nc.png - - -\nc.png 5 5 -1\nc.png 1 9 0\nc.png 5 9 0\nc.png -1 2 0\n"
    "d.png 11 21 0\nd.png 31 21 0\nd.png 51 21 0\nd.png 11 41 0\nd.png 31 41 0\nd.png 51 41 0\n";

rigcal::ImportOptions Options() {
  rigcal::ImportOptions o;
  o.board.cols = 3;
  o.board.rows = 2;
  o.board.square = 0.02;
  o.width = 640;
  o.height = 480;
  o.quiet = true;
  return o;
}

TEST(Vnl, RowMajorGridRowsBecomeCornerIdsAndDashesAreMissing) {
  const std::string dir = FreshDir("vnl");
  WriteText(dir + "/corners.vnl", kVnl);
  const rigcal::ImportOutput imp = rigcal::ImportVnl(dir + "/corners.vnl", Options());
  const rigcal::Dataset& d = imp.dataset;
  ASSERT_EQ(d.images.size(), 2u);
  EXPECT_EQ(d.images[0].ids, (std::vector<int>{0, 1, 3, 4, 5}));
  EXPECT_EQ(d.images[0].uv[0], Eigen::Vector2d(10.5, 20.25));
  EXPECT_EQ(d.images[0].uv[4], Eigen::Vector2d(50.125, 40));
  EXPECT_EQ(d.images[1].ids.size(), 6u);
  EXPECT_EQ(d.images[0].stamp_ns, 0);
  EXPECT_EQ(d.images[1].stamp_ns, 3000000000LL);  // d.png is the 4th image of the file
  // Corner id k at (k % cols, k / cols) * spacing.
  EXPECT_EQ(d.target.points[5], Eigen::Vector3d(0.04, 0.02, 0.0));
  ASSERT_EQ(imp.log.size(), 4u);
  EXPECT_EQ(imp.log[1].status, "skipped");
  EXPECT_NE(imp.log[1].reason.find("no board"), std::string::npos);
  EXPECT_EQ(imp.log[2].status, "skipped");
  EXPECT_NE(imp.log[2].reason.find("3 valid corners"), std::string::npos);
  // The command writes a valid dataset.
  const std::string out = FreshDir("vnl_out");
  std::string msg;
  ASSERT_EQ(RunRigcal("import vnl " + dir + "/corners.vnl --board 3x2 --spacing 0.02 --size 640x480 --quiet --out " + out,
                      &msg),
            0)
      << msg;
  EXPECT_EQ(RunRigcal("validate " + out + "/problem.yaml", &msg), 0) << msg;
}

TEST(Vnl, WrongRowCountIsAnInputErrorWithTheImagesFirstLine) {
  const std::string dir = FreshDir("vnl_bad");
  WriteText(dir + "/corners.vnl", "# filename x y level\na.png 1 1 0\na.png 2 2 0\nb.png - -\n");
  try {
    rigcal::ImportVnl(dir + "/corners.vnl", Options());
    FAIL() << "accepted 2 rows for a 3x2 grid";
  } catch (const rigcal::InputError& e) {
    EXPECT_EQ(e.where(), "line 2") << e.what();
  }
  const std::string out = FreshDir("vnl_bad_out");
  EXPECT_EQ(RunRigcal("import vnl " + dir + " --board 3x2 --spacing 0.02 --size 640x480 --out " + out), 2);
  EXPECT_FALSE(fs::exists(out));
}

TEST(Vnl, AgreesWithMrcalsOwnReader) {
  if (std::system("/usr/bin/python3 -c 'import mrcal' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-mrcal absent (scripts/setup installs it)";
  const std::string dir = FreshDir("vnl_mrcal");
  WriteText(dir + "/corners.vnl", kVnl);
  // mrcal's observations (N, H, W, 3) with weight < 0 for a missing point: "file k x y" for each valid point.
  const std::string script =
      "import mrcal, os\n"
      "obs, ifc, paths = mrcal.compute_chessboard_corners(3, 2, corners_cache_vnl='" + dir +
      "/corners.vnl', globs_per_camera=('*',))\n"
      "for i, p in enumerate(paths):\n"
      "  o = obs[i].reshape(-1, 3)\n"
      "  for k in range(o.shape[0]):\n"
      "    if o[k, 2] > 0: print(os.path.basename(p), k, repr(o[k, 0]), repr(o[k, 1]))\n";
  WriteText(dir + "/read.py", script);
  ASSERT_EQ(std::system(("/usr/bin/python3 " + dir + "/read.py > " + dir + "/mrcal.txt").c_str()), 0);
  std::map<std::string, std::map<int, Eigen::Vector2d>> mrcal;
  std::istringstream in(ReadText(dir + "/mrcal.txt"));
  std::string f;
  int k;
  double x, y;
  while (in >> f >> k >> x >> y) mrcal[f][k] = Eigen::Vector2d(x, y);
  const rigcal::ImportOutput imp = rigcal::ImportVnl(dir + "/corners.vnl", Options());
  std::map<std::string, std::map<int, Eigen::Vector2d>> ours;
  size_t im = 0;
  for (const auto& e : imp.log) {
    if (e.status != "used") continue;
    const auto& obs = imp.dataset.images[im++];
    for (size_t j = 0; j < obs.ids.size(); ++j) ours[e.file][obs.ids[j]] = obs.uv[j];
  }
  ASSERT_EQ(ours.size(), mrcal.size());
  for (const auto& [file, pts] : mrcal) {
    ASSERT_EQ(ours[file].size(), pts.size()) << file;
    for (const auto& [id, uv] : pts) EXPECT_EQ(ours[file][id], uv) << file << " corner " << id;
  }
}

}  // namespace
