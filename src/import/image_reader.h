// Reading an image file in grey for the importers (private to src/import).
//
// OpenCV's image codecs (libopencv_imgcodecs) bring GDAL and about a hundred more shared libraries, whose loading
// and start-up cost every process that links them 0.1 s (of EuRoC imu_april's 5 s solve). Only the importers read
// images, so the codecs live in a module of their own (image_reader_module.cc, librigcal_image_reader.so) that the
// first image read loads; every other command starts without them.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace rigcal {

// The image at `path` in grey (cv::imread with cv::IMREAD_GRAYSCALE); an empty matrix when it cannot be read.
// Throws InputError when the image reader module cannot be loaded (an incomplete build or install), naming it.
cv::Mat ReadGrayImage(const std::string& path);

// The module's file: the build's own, compiled in (rigcal runs from its build tree; there is no install step).
std::string ImageReaderModulePath();

}  // namespace rigcal
