// The importers' image reader (src/import/image_reader.h): OpenCV's codecs in a module loaded at the first image, so
// that rigcal starts without libopencv_imgcodecs and the ~100 libraries it brings.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>

#include "image_reader.h"
#include "import_test_util.h"

namespace fs = std::filesystem;
using rigcal_import_test::FreshDir;
using rigcal_import_test::RunRigcal;
using rigcal_import_test::WriteText;

namespace {

// A colour image of noise (every pixel its own), so that a grey conversion or a reading of the wrong file shows.
cv::Mat NoiseImage(int rows, int cols, unsigned seed) {
  cv::Mat im(rows, cols, CV_8UC3);
  std::mt19937 rng(seed);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) im.at<cv::Vec3b>(r, c) = cv::Vec3b(rng() & 255, rng() & 255, rng() & 255);
  return im;
}

}  // namespace

TEST(ImageReader, ReadsEveryFormatInGreyAsImreadDoes) {
  const std::string dir = FreshDir("image_reader");
  fs::create_directories(dir);
  const cv::Mat colour = NoiseImage(37, 53, 7);
  for (const char* ext : {".png", ".ppm", ".tif", ".jpg"}) {
    const std::string path = dir + "/noise" + ext;
    ASSERT_TRUE(cv::imwrite(path, colour)) << path;
    const cv::Mat expected = cv::imread(path, cv::IMREAD_GRAYSCALE);
    const cv::Mat got = rigcal::ReadGrayImage(path);
    ASSERT_EQ(got.type(), CV_8UC1) << ext;
    ASSERT_EQ(got.rows, 37) << ext;
    ASSERT_EQ(got.cols, 53) << ext;
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0.0) << ext;
  }
  // Not the first image's pixels again: another image reads as itself.
  const cv::Mat other = NoiseImage(37, 53, 8);
  ASSERT_TRUE(cv::imwrite(dir + "/other.png", other));
  EXPECT_GT(cv::norm(rigcal::ReadGrayImage(dir + "/other.png"), rigcal::ReadGrayImage(dir + "/noise.png"),
                     cv::NORM_INF),
            0.0);
}

TEST(ImageReader, AMissingOrANonImageFileIsAnEmptyMatrix) {
  const std::string dir = FreshDir("image_reader_bad");
  WriteText(dir + "/not_an_image.png", "this is text, not a PNG\n");
  EXPECT_TRUE(rigcal::ReadGrayImage(dir + "/not_an_image.png").empty());
  EXPECT_TRUE(rigcal::ReadGrayImage(dir + "/missing.png").empty());
  EXPECT_TRUE(rigcal::ReadGrayImage(dir).empty());  // a folder
  EXPECT_TRUE(fs::is_regular_file(rigcal::ImageReaderModulePath())) << rigcal::ImageReaderModulePath();
}

// The dynamic loader's list of what `rigcal --help` loads: OpenCV's core, not its codecs.
TEST(ImageReader, RigcalStartsWithoutTheImageCodecs) {
  ASSERT_EQ(setenv("LD_DEBUG", "libs", 1), 0);
  std::string out;
  const int rc = RunRigcal("--help", &out);
  unsetenv("LD_DEBUG");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("libopencv_core"), std::string::npos) << "LD_DEBUG=libs listed nothing:\n" << out.substr(0, 2000);
  EXPECT_EQ(out.find("libopencv_imgcodecs"), std::string::npos);
  EXPECT_EQ(out.find("libgdal"), std::string::npos);
}
