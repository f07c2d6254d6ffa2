#include "rigcal/core/output.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "rigcal/core/error.h"
#include "rigcal/core/interrupt.h"

namespace fs = std::filesystem;

namespace rigcal {

namespace {

fs::path Canonical(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  return ec ? fs::absolute(p).lexically_normal() : c;
}

bool IsInside(const fs::path& child, const fs::path& parent) {
  auto c = child.begin();
  for (auto p = parent.begin(); p != parent.end(); ++p, ++c) {
    if (p->empty()) continue;
    if (c == child.end() || *c != *p) return false;
  }
  return true;
}

std::string UniqueSuffix() {
  std::random_device rd;
  return std::to_string(getpid()) + "-" + std::to_string(rd() % 1000000);
}

}  // namespace

OutputDir::OutputDir(const std::string& dir, const std::vector<std::string>& inputs) : dir_(dir) {
  if (dir.empty()) throw InputError("--out", "", "no output folder given");
  const fs::path out = Canonical(dir);
  for (const auto& in : inputs) {
    if (in.empty()) continue;
    const fs::path ip = Canonical(in);
    if (IsInside(ip, out))
      throw InputError(in, "", "is an input of this command and lies inside the output folder " + dir +
                                   ", which would be replaced; choose another --out");
  }
  if (fs::exists(out) && !fs::is_directory(out)) throw InputError(dir, "", "output path exists and is not a folder");
  const fs::path parent = out.parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw InputError(dir, "", "cannot create the parent folder: " + ec.message());
  staging_ = (parent / ("." + out.filename().string() + ".partial-" + UniqueSuffix())).string();
  // Registered before it exists: a second SIGINT / SIGTERM removes it from the signal handler.
  cleanup_slot_ = RegisterCleanupPath(staging_);
  fs::create_directory(staging_, ec);
  if (ec) {
    UnregisterCleanupPath(cleanup_slot_);
    throw InputError(dir, "", "cannot create a staging folder: " + ec.message());
  }
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
  UnregisterCleanupPath(cleanup_slot_);
}

std::string OutputDir::Path(const std::string& name) const { return (fs::path(staging_) / name).string(); }

void OutputDir::Commit() {
  ThrowIfInterrupted("moving the output into place");
  const CommitGuard guard;  // a second signal waits for the renames (a few system calls)
  const fs::path out = Canonical(dir_);
  std::error_code ec;
  fs::path old;
  if (fs::exists(out)) {
    old = out.parent_path() / ("." + out.filename().string() + ".old-" + UniqueSuffix());
    fs::rename(out, old, ec);
    if (ec) throw InputError(dir_, "", "cannot move the previous output aside: " + ec.message());
  }
  fs::rename(staging_, out, ec);
  if (ec) {
    if (!old.empty()) fs::rename(old, out);
    throw InputError(dir_, "", "cannot move the output into place: " + ec.message());
  }
  committed_ = true;
  UnregisterCleanupPath(cleanup_slot_);
  cleanup_slot_ = -1;
  if (!old.empty()) fs::remove_all(old, ec);
}

void WriteFileAtomic(const std::string& path, const std::string& text, const std::vector<std::string>& inputs) {
  const fs::path target = Canonical(path);
  for (const auto& in : inputs)
    if (!in.empty() && Canonical(in) == target) throw InputError(path, "", "refusing to write over an input file");
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp-" + UniqueSuffix());
  // The temporary file is removed on every way out but the rename, and by a second signal's handler.
  struct Temporary {
    fs::path path;
    int slot;
    bool renamed = false;
    ~Temporary() {
      std::error_code ec;
      if (!renamed) fs::remove(path, ec);
      UnregisterCleanupPath(slot);
    }
  } temporary{tmp, RegisterCleanupPath(tmp.string())};
  {
    std::ofstream out(tmp);
    if (!out) throw InputError(path, "", "cannot write (folder missing or not writable)");
    out << text;
    if (!out) throw InputError(path, "", "write failed");
  }
  ThrowIfInterrupted("writing " + path);
  const CommitGuard guard;
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) throw InputError(path, "", "cannot move the file into place");
  temporary.renamed = true;
}

}  // namespace rigcal
