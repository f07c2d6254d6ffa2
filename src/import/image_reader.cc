#include "image_reader.h"

#include <dlfcn.h>

#include <mutex>
#include <stdexcept>

#include "rigcal/core/error.h"

namespace rigcal {

namespace {

using ReadFn = int (*)(const char*, cv::Mat*, char*, int);

// The module's reader, loaded once (dlopen's handle is kept for the process's life); throws when it cannot be.
ReadFn Reader() {
  static std::once_flag once;
  static ReadFn fn = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    const std::string path = ImageReaderModulePath();
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* e = dlerror();
      failure = e ? e : "dlopen failed";
      return;
    }
    fn = reinterpret_cast<ReadFn>(dlsym(handle, "rigcal_read_gray_image"));
    if (!fn) failure = "no rigcal_read_gray_image in it";
  });
  if (!fn)
    throw InputError(ImageReaderModulePath(), "",
                     "cannot load rigcal's image reader module (" + failure + "); rebuild rigcal");
  return fn;
}

}  // namespace

std::string ImageReaderModulePath() { return RIGCAL_IMAGE_READER_MODULE; }

cv::Mat ReadGrayImage(const std::string& path) {
  cv::Mat out;
  char error[512] = "";
  if (Reader()(path.c_str(), &out, error, sizeof error) != 0) throw std::runtime_error(error);
  return out;
}

}  // namespace rigcal
