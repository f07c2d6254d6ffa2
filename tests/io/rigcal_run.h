// Running the real rigcal executable from a test, and checking that it wrote nothing: shared by the bad-input
// suites (tests/io) and the interruption tests (tests/app).
#pragma once

#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace rigcal {
namespace testing_run {

// The output (stdout and stderr) of a shell command and its exit status (-1 when it did not exit).
inline std::string RunCapture(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) {
    *status = -1;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = pclose(p);
  *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

inline std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A folder's content, hidden entries included: relative path -> bytes ("<dir>" for a folder, "<other>" for a
// FIFO or socket, "<link> target" for a symbolic link, which is not followed).
inline std::map<std::string, std::string> Snapshot(const std::string& dir) {
  namespace fs = std::filesystem;
  std::map<std::string, std::string> files;
  if (!fs::exists(fs::symlink_status(dir))) return files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_symlink()) files[rel] = "<link> " + fs::read_symlink(e.path()).string();
    else if (e.is_directory()) files[rel] = "<dir>";
    else if (e.is_regular_file()) files[rel] = ReadBytes(e.path().string());
    else files[rel] = "<other>";
  }
  return files;
}

// The entries of `dir` (not recursive) whose name starts with a dot: staging folders and temporary files.
inline std::vector<std::string> HiddenEntries(const std::string& dir) {
  std::vector<std::string> hidden;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (!n.empty() && n[0] == '.') hidden.push_back(n);
  }
  return hidden;
}

struct RunOutput {
  int status = -1;   // exit status; -1 when killed by a signal
  std::string err;   // stderr
};

// Starts `rigcal args...` with stdout to /dev/null and stderr to `err_file`; returns the child's pid.
inline pid_t SpawnRigcal(const std::vector<std::string>& args, const std::string& err_file) {
  std::vector<std::string> all = {RIGCAL_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  const pid_t pid = fork();
  if (pid != 0) return pid;
  const int devnull = open("/dev/null", O_RDWR);
  const int err = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(devnull, 0);
  dup2(devnull, 1);
  dup2(err, 2);
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  execv(argv[0], argv.data());
  _exit(127);
}

// Waits for the child at most `seconds` (then kills it and returns -2); the exit status, or -1 on a signal.
inline int WaitFor(pid_t pid, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    if (std::chrono::steady_clock::now() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// Runs `rigcal args...` to its end and returns its exit status and stderr.
inline RunOutput RunRigcal(const std::vector<std::string>& args, double timeout_s = 600) {
  char tmpl[] = "/tmp/rigcal_run_err_XXXXXX";
  const int fd = mkstemp(tmpl);
  if (fd >= 0) close(fd);
  RunOutput out;
  out.status = WaitFor(SpawnRigcal(args, tmpl), timeout_s);
  out.err = ReadBytes(tmpl);
  std::remove(tmpl);
  return out;
}

// Lines of a text file (1-based access through Line(i)).
struct TextFile {
  std::string path;
  std::vector<std::string> lines;
  explicit TextFile(std::string p) : path(std::move(p)) {
    std::stringstream ss(ReadBytes(path));
    for (std::string l; std::getline(ss, l);) lines.push_back(l);
  }
  std::string& Line(int i) { return lines.at(i - 1); }
  // The first line starting with `prefix` (1-based), or 0.
  int Find(const std::string& prefix) const {
    for (size_t i = 0; i < lines.size(); ++i)
      if (lines[i].rfind(prefix, 0) == 0) return static_cast<int>(i) + 1;
    return 0;
  }
  void Save() const {
    std::string s;
    for (const auto& l : lines) s += l + "\n";
    std::ofstream(path, std::ios::binary) << s;
  }
};

// Field `f` (0-based) of CSV line `i` replaced by `value`.
inline void SetField(TextFile* t, int i, int f, const std::string& value) {
  std::vector<std::string> fields;
  std::stringstream ss(t->Line(i));
  for (std::string x; std::getline(ss, x, ',');) fields.push_back(x);
  fields.at(f) = value;
  std::string line;
  for (size_t k = 0; k < fields.size(); ++k) line += (k ? "," : "") + fields[k];
  t->Line(i) = line;
}

// The line of `path` that starts with `prefix` replaced by `line` (a failed assertion when there is none).
inline void ReplaceLineStartingWith(const std::string& path, const std::string& prefix, const std::string& line) {
  TextFile y(path);
  const int i = y.Find(prefix);
  ASSERT_GT(i, 0) << prefix << " not in " << path;
  y.Line(i) = line;
  y.Save();
}

}  // namespace testing_run
}  // namespace rigcal
