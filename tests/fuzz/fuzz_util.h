// Shared by the libFuzzer harnesses (scripts/fuzz): a scratch folder on tmpfs, the input written as a file, and
// the oracle: a parser may answer bad input only with rigcal::InputError (exit status 2 in the commands); any
// other exception, a crash, a leak, a hang or undefined behaviour (ASan / UBSan) is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "rigcal/core/error.h"

namespace rigcal {
namespace fuzz {

// A folder of this process under /dev/shm (or the temporary folder), removed at exit.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    const std::string d = (base / ("rigcal_fuzz_" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(d);
    std::atexit([] { std::error_code ec; std::filesystem::remove_all(ScratchDir(), ec); });
    return d;
  }();
  return dir;
}

inline std::string ScratchPath(const std::string& name) { return ScratchDir() + "/" + name; }

inline void WriteBytes(const std::string& path, const uint8_t* data, size_t size) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

inline void WriteText(const std::string& path, const std::string& text) {
  WriteBytes(path, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

// Runs `f`; an InputError is the expected answer to bad input.
template <class F>
void InputErrorOnly(F&& f) {
  try {
    f();
  } catch (const InputError&) {
  }
}

// The first byte selects one of `n` files to fuzz (the others keep their valid seed content); returns the index
// and moves data / size past it. Empty input selects file 0 with no content.
inline size_t Select(const uint8_t** data, size_t* size, size_t n) {
  if (*size == 0) return 0;
  const size_t k = (*data)[0] % n;
  ++*data;
  --*size;
  return k;
}

// A folder of valid files; before each input the fuzzed one is written over its valid content and restored
// afterwards (so that every input differs from the valid folder in one file only).
class Folder {
 public:
  Folder(const std::string& name, std::vector<std::pair<std::string, std::string>> files)
      : dir_(ScratchPath(name)), files_(std::move(files)) {
    for (const auto& [n, text] : files_) WriteText(dir_ + "/" + n, text);
  }
  const std::string& dir() const { return dir_; }
  size_t size() const { return files_.size(); }
  // Writes `data` as file k, runs f, restores file k.
  template <class F>
  void With(size_t k, const uint8_t* data, size_t size, F&& f) {
    const std::string path = dir_ + "/" + files_[k].first;
    WriteBytes(path, data, size);
    InputErrorOnly(f);
    WriteText(path, files_[k].second);
  }

 private:
  std::string dir_;
  std::vector<std::pair<std::string, std::string>> files_;
};

}  // namespace fuzz
}  // namespace rigcal
