// ChArUco detection: a board rendered by OpenCV, warped by a known homography, detected; an image without a
// board is listed with its reason.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "import_test_util.h"
#include "rigcal/import/import.h"
#include "rigcal/io/dataset.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::RunRigcal;

namespace {

constexpr int kSquaresX = 7, kSquaresY = 5, kPx = 80;  // squares; px per square in the rendering

rigcal::ChessboardOptions Board() {
  rigcal::ChessboardOptions o;
  o.type = "charuco";
  o.cols = kSquaresX - 1;
  o.rows = kSquaresY - 1;
  o.square = 0.04;
  o.marker = 0.03;
  o.dictionary = "DICT_4X4_50";
  return o;
}

// The board drawn at kPx px per square; the homography H (rendering -> image, pixel centres) applied,
// anti-aliased: warped at 4x the resolution (a hi-res pixel centre X is image coordinate (X - 1.5) / 4, so
// H_hi = A H with A = [4 0 1.5; 0 4 1.5; 0 0 1]), then averaged over 4x4 blocks (INTER_AREA).
cv::Mat Rendered(const cv::Matx33d& H, cv::Size size) {
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const auto board = cv::aruco::CharucoBoard::create(kSquaresX, kSquaresY, 0.04f, 0.03f, dict);
  cv::Mat flat;
  board->draw(cv::Size(kSquaresX * kPx, kSquaresY * kPx), flat, 0, 1);
  const cv::Matx33d A(4, 0, 1.5, 0, 4, 1.5, 0, 0, 1);
  cv::Mat hi, out;
  cv::warpPerspective(flat, hi, cv::Mat(A * H), cv::Size(4 * size.width, 4 * size.height), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::resize(hi, out, size, 0, 0, cv::INTER_AREA);
  return out;
}

// Chessboard corner (x, y) (OpenCV id y * (kSquaresX - 1) + x) lies, in the rendering, at the boundary between
// pixel columns (x + 1) * kPx - 1 and (x + 1) * kPx: ((x + 1) * kPx - 0.5, (y + 1) * kPx - 0.5) in the
// pixel-centre convention that warpPerspective and rigcal share.
Eigen::Vector2d Expected(const cv::Matx33d& H, int id) {
  const int x = id % (kSquaresX - 1), y = id / (kSquaresX - 1);
  const cv::Vec3d p = H * cv::Vec3d((x + 1) * kPx - 0.5, (y + 1) * kPx - 0.5, 1.0);
  return Eigen::Vector2d(p[0] / p[2], p[1] / p[2]);
}

TEST(Charuco, WarpedRenderedBoardCornersWithinATenthPixelAndIdsCorrect) {
  const cv::Matx33d H(0.9, 0.12, 60.0, -0.08, 0.95, 80.0, 1.2e-4, -0.8e-4, 1.0);
  const cv::Mat img = Rendered(H, cv::Size(800, 600));
  const rigcal::ChessboardDetection det = rigcal::DetectCharuco(img, Board());
  ASSERT_TRUE(det.found) << det.reason;
  EXPECT_EQ(det.ids.size(), static_cast<size_t>((kSquaresX - 1) * (kSquaresY - 1)));
  double worst = 0;
  for (size_t i = 0; i < det.ids.size(); ++i) {
    const double e = (det.corners[i] - Expected(H, det.ids[i])).norm();
    worst = std::max(worst, e);
    EXPECT_LT(e, 0.1) << "corner id " << det.ids[i];
  }
  std::printf("ChArUco %dx%d warped: %zu corners, worst error %.4f px\n", kSquaresX, kSquaresY, det.ids.size(), worst);
}

TEST(Charuco, ImagesImporterUsesBoardIdsAndListsAnImageWithoutBoard) {
  const std::string dir = FreshDir("charuco_images");
  fs::create_directories(dir);
  const cv::Matx33d H1(1.0, 0.0, 40.0, 0.0, 1.0, 50.0, 0.0, 0.0, 1.0);
  const cv::Matx33d H2(0.8, -0.1, 120.0, 0.1, 0.85, 90.0, -1e-4, 1e-4, 1.0);
  cv::imwrite(dir + "/img0.png", Rendered(H1, cv::Size(800, 600)));
  cv::imwrite(dir + "/img1.png", cv::Mat(600, 800, CV_8UC1, cv::Scalar(128)));
  cv::imwrite(dir + "/img2.png", Rendered(H2, cv::Size(800, 600)));
  rigcal::ImportOptions o;
  o.glob = "*.png";
  o.board = Board();
  o.quiet = true;
  const rigcal::ImportOutput imp = rigcal::ImportImages(dir, o);
  ASSERT_EQ(imp.dataset.images.size(), 2u);
  ASSERT_EQ(imp.log.size(), 3u);
  EXPECT_EQ(imp.log[1].status, "skipped");
  EXPECT_NE(imp.log[1].reason.find("no ArUco marker"), std::string::npos) << imp.log[1].reason;
  const auto& im = imp.dataset.images[1];
  EXPECT_EQ(im.stamp_ns, 2000000000LL);
  for (size_t j = 0; j < im.ids.size(); ++j) EXPECT_LT((im.uv[j] - Expected(H2, im.ids[j])).norm(), 0.1);
  // Target: (cols x rows) inner corners at the square size; id = row * cols + col.
  EXPECT_EQ(imp.dataset.target.cols, kSquaresX - 1);
  EXPECT_EQ(imp.dataset.target.points[kSquaresX - 1], Eigen::Vector3d(0.0, 0.04, 0.0));
  // The command line: --charuco squares, written and valid.
  const std::string out = FreshDir("charuco_out");
  std::string msg;
  ASSERT_EQ(RunRigcal("import images " + dir + " --glob '*.png' --charuco 7x5 --square 0.04 --marker 0.03 --quiet --out " +
                          out,
                      &msg),
            0)
      << msg;
  EXPECT_EQ(RunRigcal("validate " + out + "/problem.yaml", &msg), 0) << msg;
  EXPECT_EQ(RunRigcal("import images " + dir + " --charuco 7x5 --square 0.04 --out " + out + "_nomarker"), 2);
}

}  // namespace
