// Regression tests of the importers' fuzz findings (scripts/fuzz, tests/fuzz/fuzz_import_*.cc): each feeds the
// reproducer that libFuzzer wrote and expects a clean answer, an InputError in the library and exit status 2
// from the command. Under scripts/sanitize the library call also checks that no sanitizer reports.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "import_test_util.h"
#include "rigcal/core/error.h"
#include "rigcal/import/import.h"

namespace rigcal {
namespace {

using rigcal_import_test::FreshDir;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::WriteText;

// fuzz_import_bouguet, crash-e9ce0b9a: two board points 0.000003 mm apart and others 30 mm away made the grid
// test form cols * rows = 10000001 * 10000001 in int (signed overflow, UBSan). The image "Ima##\xff.tif" has no
// number, which is the InputError.
const char kBouguetTinySpacing[] =
    "# i\x93\x9ege,point,X_mm,mage1.tif,2,0.000000,0.000000,0.000000,949.9,355.1\n"
    "Image1.tif,3,30.000000,0.000000,0.000000,471.2,355.3\n"
    "Image2.tif,0,0.0000030,0.000000,0.000000,489.4,375.7\n"
    "Image2.tif,1,30.000000,30.000000,0.000000,461.4,375.7\n"
    "Ima##\xff.tif,2,0.000000,0.000000,0.000000,489.9,345.1\n"
    "Image2.tif,3,30.000000,0.000000,0.000000,461.2,345.3\n";

ImportOptions BouguetOptions() {
  ImportOptions o;
  o.width = 640;
  o.height = 480;
  o.quiet = true;
  return o;
}

TEST(FuzzFindings, BouguetTinySpacingIsAnInputError) {
  const std::string src = FreshDir("fuzz_bouguet_tiny");
  WriteText(src + "/corners.csv", kBouguetTinySpacing);
  EXPECT_THROW(ImportBouguet(src, BouguetOptions()), InputError);
  std::string out;
  EXPECT_EQ(RunRigcal("import bouguet " + src + " --size 640x480 --out " + src + "/out --quiet", &out), 2) << out;
}

// The same spacing in an otherwise valid file: not a grid (no overflow on the way), so a list of points.
TEST(FuzzFindings, BouguetTinySpacingIsAPointTarget) {
  const std::string src = FreshDir("fuzz_bouguet_tiny_valid");
  std::string csv = "# image,point,X_mm,Y_mm,Z_mm,u_px,v_px\n";
  const char* xy[] = {"0,0", "0.000003,0", "30,30", "30,0"};
  for (int img = 1; img <= 2; ++img)
    for (int k = 0; k < 4; ++k)
      csv += "Image" + std::to_string(img) + ".tif," + std::to_string(k) + "," + xy[k] + ",0," +
             std::to_string(100 + 40 * k + img) + "," + std::to_string(80 + 30 * k) + "\n";
  WriteText(src + "/corners.csv", csv);
  const ImportOutput out = ImportBouguet(src, BouguetOptions());
  EXPECT_EQ(out.dataset.target.type, "points");
  EXPECT_EQ(out.dataset.target.points.size(), 4u);
}

// A point index beyond int (the cast was undefined behaviour).
TEST(FuzzFindings, BouguetPointIndexBeyondIntIsAnInputError) {
  const std::string src = FreshDir("fuzz_bouguet_big_index");
  WriteText(src + "/corners.csv", "Image1.tif,1e300,0,0,0,100,100\n");
  EXPECT_THROW(ImportBouguet(src, BouguetOptions()), InputError);
}

// fuzz_import_bouguet (second pass): image names with long digit runs: the natural sort converted every run with
// std::stoll and the stamp (the image number * 1 s) too, which threw std::out_of_range (exit 1).
TEST(FuzzFindings, BouguetImageNumberBeyondInt64IsAnInputError) {
  const std::string src = FreshDir("fuzz_bouguet_long_number");
  // Two names whose first digit runs are beyond int64 and equal: the sort compares them, then the trailing
  // numbers (1 and 1) are two images with one number.
  WriteText(src + "/corners.csv",
            "Image99999999999999999999999a1.tif,0,0,0,0,100,100\n"
            "Image99999999999999999999999b1.tif,0,0,0,0,101,100\n");
  try {
    ImportBouguet(src, BouguetOptions());
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("two images with the number"), std::string::npos) << e.what();
  }
  // A stamp that does not fit: the image number 10^20.
  WriteText(src + "/corners.csv", "Image100000000000000000000.tif,0,0,0,0,100,100\n");
  try {
    ImportBouguet(src, BouguetOptions());
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("beyond"), std::string::npos) << e.what();
  }
  std::string out;
  EXPECT_EQ(RunRigcal("import bouguet " + src + " --size 640x480 --out " + src + "/out --quiet", &out), 2) << out;
}

// ViSP's chessboard-data.txt with a board size beyond int (std::stoi threw std::out_of_range).
TEST(FuzzFindings, VispBoardSizeBeyondIntIsAnInputError) {
  const std::string src = FreshDir("fuzz_visp_big_board");
  WriteText(src + "/chessboard-data.txt", "Chessboard\n99999999999 x 6\nsquare size: 0.0236 m\n");
  ImportOptions o;
  o.quiet = true;
  EXPECT_THROW(ImportVisp(src, o), InputError);
}

// fuzz_import_visp (second pass): a 2 x 6 board passed the check (>= 2) and OpenCV's findChessboardCorners threw
// a cv::Exception (it needs at least 3 inner corners each way).
TEST(FuzzFindings, VispTwoByNBoardIsAnInputError) {
  const std::string src = FreshDir("fuzz_visp_2xn");
  WriteText(src + "/chessboard-data.txt", "Chessboard\n2 x 6\nsquare size: 0.0236 m\n");
  WriteText(src + "/franka_pose_rPe_1.yaml",
            "rows: 6\ncols: 1\ndata:\n  - [0.45]\n  - [-0.1]\n  - [0.6]\n  - [3.1]\n  - [0.02]\n  - [-0.01]\n");
  ASSERT_TRUE(cv::imwrite(src + "/franka_image-1.png", cv::Mat(24, 32, CV_8UC1, cv::Scalar(128))));
  ImportOptions o;
  o.quiet = true;
  EXPECT_THROW(ImportVisp(src, o), InputError);
  std::string log;
  EXPECT_EQ(RunRigcal("import visp " + src + " --out " + src + "/out --quiet", &log), 2) << log;
}

// fuzz_import_vnl, crash-7059c2d1: an image name of 288 bytes; asking whether it is a file beside corners.vnl
// threw std::filesystem::filesystem_error (File name too long) out of ImportVnl. Such a name is just not an
// image that can be read: the size comes from the options (here a 3x2 board seen in one image: imported).
std::string VnlWithLongImageName() {
  const std::string name = "c=g" + std::string(285, '\xff');
  std::string vnl = "# filename x y level\n";
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c)
      vnl += name + " " + std::to_string(100 + 50 * c) + " " + std::to_string(100 + 50 * r) + " 0\n";
  return vnl;
}

TEST(FuzzFindings, VnlImageNameTooLongForTheFileSystem) {
  const std::string src = FreshDir("fuzz_vnl_long_name");
  WriteText(src + "/corners.vnl", VnlWithLongImageName());
  ImportOptions o;
  o.board.cols = 3;
  o.board.rows = 2;
  o.board.square = 0.1;
  o.width = 640;
  o.height = 480;
  o.quiet = true;
  const ImportOutput out = ImportVnl(src + "/corners.vnl", o);  // no filesystem_error
  EXPECT_EQ(out.dataset.camera.width, 640);
  std::string log;
  EXPECT_EQ(RunRigcal("import vnl " + src + "/corners.vnl --board 3x2 --spacing 0.1 --size 640x480 --out " + src +
                          "/out --quiet",
                      &log),
            0)
      << log;
}

// fuzz_import_visp, crash-19ce2038: a pose file without the key `data` ("data[3.1X" is no key): the invalid node
// of the missing key threw YAML::InvalidNode from IsSequence() instead of an InputError naming the key.
TEST(FuzzFindings, VispPoseWithoutDataIsAnInputError) {
  const std::string src = FreshDir("fuzz_visp_no_data");
  WriteText(src + "/franka_pose_rPe_1.yaml", std::string("\0rows: 6\ncols: 1\ndata[3.1X\n  -/usr/liXb/x86[%\xee\xff" "01]\n", 51));
  WriteText(src + "/chessboard-data.txt", "Chessboard\n9 x 6\nsquare size: 0.0236 m\n");
  ASSERT_TRUE(cv::imwrite(src + "/franka_image-1.png", cv::Mat(24, 32, CV_8UC1, cv::Scalar(128))));
  ImportOptions o;
  o.quiet = true;
  EXPECT_THROW(ImportVisp(src, o), InputError);
  WriteText(src + "/franka_pose_rPe_1.yaml", "rows: 6\ncols: 1\n");
  try {
    ImportVisp(src, o);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("data"), std::string::npos) << e.what();
  }
  std::string log;
  EXPECT_EQ(RunRigcal("import visp " + src + " --out " + src + "/out --quiet", &log), 2) << log;
}

}  // namespace
}  // namespace rigcal
