// Helpers of the importer tests: temporary folders, running the rigcal binary.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace rigcal_import_test {

inline std::string SharedData(const std::string& folder) { return std::string(RIGCAL_SHARED_DATA_DIR) + "/" + folder; }

// A path (not yet existing) under the test temp dir.
inline std::string FreshDir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(testing::TempDir()) / ("rigcal_import_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

inline void WriteText(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream(path) << text;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Exit status of `rigcal ARGS`; stdout + stderr into *output when given.
inline int RunRigcal(const std::string& args, std::string* output = nullptr) {
  // One file per process and test: ctest -j2 runs two of these tests at once.
  const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string log = std::filesystem::path(testing::TempDir()) /
                          ("rigcal_import_cmd_" + std::to_string(getpid()) + "_" +
                           (t ? std::string(t->test_suite_name()) + "." + t->name() : std::string("none")) + ".log");
  const std::string cmd = std::string(RIGCAL_BINARY) + " " + args + " > " + log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  if (output) *output = ReadText(log);
  std::filesystem::remove(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace rigcal_import_test
