// A renderer of AprilGrids and AprilTag boards for the tests (tests/import/aprilgrid_test.cc,
// images_aprilgrid_test.cc): the printed sheet from its definition (OpenCV's tag36h11 bitmaps placed by the
// AprilGrid geometry of rigcal/import/aprilgrid.h), seen through a known homography, every pixel integrated over
// 10 x 10 jittered sub-samples and blurred.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "rigcal/import/aprilgrid.h"

namespace rigcal {
namespace aprilgrid_render {

// The camera matrix of Homography's pinhole camera (752 x 480 px images).
inline Eigen::Matrix3d CameraMatrix() {
  Eigen::Matrix3d K;
  K << 460, 0, 376, 0, 460, 240, 0, 0, 1;
  return K;
}

// The printed sheet's brightness at target point (x, y) (m): 0 black, 1 white.
class Sheet {
 public:
  explicit Sheet(const AprilGridOptions& o) : o_(o) {
    const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
    for (int k = 0; k < o.tag_cols * o.tag_rows; ++k) {
      cv::Mat bits;
      cv::aruco::drawMarker(dict, k, 8, bits, 1);  // 8 x 8 px: one pixel per bit, the black border included
      bitmaps_.push_back(bits);
    }
  }

  double operator()(double x, double y) const {
    const double s = o_.tag_size, g = o_.tag_spacing * s, pitch = s + g;
    const double cx = std::floor(x / pitch), cy = std::floor(y / pitch);
    const double ux = x - cx * pitch, uy = y - cy * pitch;  // within one cell: tag [0, s), gap [s, pitch)
    const bool in_cols = cx >= 0 && cx < o_.tag_cols, in_rows = cy >= 0 && cy < o_.tag_rows;
    if (ux < s && uy < s) {
      if (!in_cols || !in_rows) return 1.0;
      const cv::Mat& b = bitmaps_[static_cast<int>(cy) * o_.tag_cols + static_cast<int>(cx)];
      const int col = std::min(7, static_cast<int>(ux / s * 8));
      const int row = std::min(7, static_cast<int>((s - uy) / s * 8));  // bitmap rows run down the sheet
      return b.at<uchar>(row, col) / 255.0;
    }
    if (o_.corner_squares && ux >= s && uy >= s) {
      // A crossing square: between or around tags (cell -1 holds the outer ones).
      const bool cols_ok = cx >= -1 && cx < o_.tag_cols, rows_ok = cy >= -1 && cy < o_.tag_rows;
      return cols_ok && rows_ok ? 0.0 : 1.0;
    }
    return 1.0;
  }

 private:
  AprilGridOptions o_;
  std::vector<cv::Mat> bitmaps_;
};

// The image of the sheet through H (target (x, y, 1) -> pixel, (0,0) = centre of the upper-left pixel).
inline cv::Mat Render(const Sheet& sheet, const Eigen::Matrix3d& H, int width, int height) {
  const Eigen::Matrix3d Hinv = H.inverse();
  // 10 x 10 stratified sub-samples per pixel, each jittered within its cell (a fresh draw for every pixel): a
  // regular grid, or one pattern for all pixels, would move an edge by up to half a sub-sample spacing.
  const int n = 10;
  std::minstd_rand rng(7);
  const double scale = 1.0 / (static_cast<double>(std::minstd_rand::max()) + 1.0);
  cv::Mat img(height, width, CV_32F);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      double sum = 0;
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const double su = u - 0.5 + (i + rng() * scale) / n, sv = v - 0.5 + (j + rng() * scale) / n;
          const Eigen::Vector3d q = Hinv * Eigen::Vector3d(su, sv, 1.0);
          sum += sheet(q.x() / q.z(), q.y() / q.z());
        }
      }
      img.at<float>(v, u) = static_cast<float>(sum / (n * n));
    }
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.6);
  cv::Mat out;
  img.convertTo(out, CV_8U, 200.0, 30.0);  // grey levels 30 (black) .. 230 (white)
  return out;
}

// H = K [r1 r2 t] for a camera looking at the sheet from `distance` m, turned by `tilt` rad about an axis in the
// sheet; the sheet's y axis points up in the image (as a camera sees a sheet held upright). The sheet's centre
// is `shift` m (camera x, y) off the optical axis. A pinhole camera without distortion: K = [460 0 376; 0 460 240;
// 0 0 1] (CameraMatrix), pixel (0,0) = centre of the upper-left pixel.
inline Eigen::Matrix3d Homography(const AprilGridOptions& o, double tilt, double roll, double distance,
                                  const Eigen::Vector2d& shift = Eigen::Vector2d::Zero()) {
  const Eigen::Matrix3d K = CameraMatrix();
  const double w = o.tag_cols * o.tag_size * (1 + o.tag_spacing), h = o.tag_rows * o.tag_size * (1 + o.tag_spacing);
  // Camera from target: x right, y down in the image, so target y maps to -y_cam.
  Eigen::Matrix3d flip;
  flip << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                            Eigen::AngleAxisd(tilt, Eigen::Vector3d(0.6, 0.8, 0).normalized()).toRotationMatrix() *
                            flip;
  const Eigen::Vector3d centre(w / 2, h / 2, 0);
  const Eigen::Vector3d t = Eigen::Vector3d(shift.x(), shift.y(), distance) - R * centre;
  Eigen::Matrix3d M;
  M.col(0) = R.col(0);
  M.col(1) = R.col(1);
  M.col(2) = t;
  return K * M;
}

}  // namespace aprilgrid_render
}  // namespace rigcal
