// The importers' image codecs (image_reader.h): the one translation unit that links libopencv_imgcodecs, built as a
// module that ReadGrayImage loads at its first call.
#include <cstring>
#include <exception>

#include <opencv2/imgcodecs.hpp>

// The image at `path` in grey into *out (empty when it cannot be read); 0, or 1 with the exception's message in
// `error` (at most error_size bytes with its terminating zero) when OpenCV threw.
extern "C" __attribute__((visibility("default"))) int rigcal_read_gray_image(const char* path,
                                                                            cv::Mat* out,
                                                                            char* error,
                                                                            int error_size) {
  try {
    *out = cv::imread(path, cv::IMREAD_GRAYSCALE);
    return 0;
  } catch (const std::exception& e) {
    out->release();
    if (error_size > 0) {
      std::strncpy(error, e.what(), static_cast<size_t>(error_size) - 1);
      error[error_size - 1] = '\0';
    }
    return 1;
  }
}
