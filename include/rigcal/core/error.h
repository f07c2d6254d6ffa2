// Errors that end a command. InputError: bad input (exit status 2), always
// naming the file and, where known, the line or key. SolveError: a failure to
// converge or a numerical failure (exit status 1).
#pragma once

#include <stdexcept>
#include <string>

namespace rigcal {

class InputError : public std::runtime_error {
 public:
  // where: "line 12", "key camera.width", "" when the whole file is meant.
  InputError(const std::string& file, const std::string& where, const std::string& what)
      : std::runtime_error(Format(file, where, what)), file_(file), where_(where) {}

  const std::string& file() const { return file_; }
  const std::string& where() const { return where_; }

 private:
  static std::string Format(const std::string& file, const std::string& where, const std::string& what) {
    std::string s = file;
    if (!where.empty()) s += ": " + where;
    return s + ": " + what;
  }
  std::string file_;
  std::string where_;
};

class SolveError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Exit codes of every command (DESIGN.md).
constexpr int kExitOk = 0;
constexpr int kExitSolveFailure = 1;
constexpr int kExitBadInput = 2;

}  // namespace rigcal
