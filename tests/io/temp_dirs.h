// Test folders removed when the test executable ends (header only, no library: any test may include it).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace rigcal {
namespace testing_io {

// The folders MakeTempDir made, removed when the test executable ends (a developer's machine kept every one of
// them, hundreds per full run); RIGCAL_KEEP_TEST_DIRS=1 keeps them for a look at a failure. The children the tests
// fork for rigcal end by execv or _exit, so no child removes its parent's folders.
struct TempDirRegistry {
  std::vector<std::string> dirs;
  ~TempDirRegistry() {
    const char* keep = std::getenv("RIGCAL_KEEP_TEST_DIRS");
    if (keep && *keep && std::string(keep) != "0") return;
    std::error_code ec;
    for (const std::string& d : dirs) std::filesystem::remove_all(d, ec);
  }
};
inline TempDirRegistry& TempDirs() {
  static TempDirRegistry registry;
  return registry;
}

}  // namespace testing_io
}  // namespace rigcal
