// Outputs that appear whole or not at all (DESIGN.md: "output goes to a new
// file that is renamed into place, never over an input").
//
// OutputDir collects a command's files in a hidden sibling folder and renames
// it into place on Commit(); if the command fails first, the folder is removed
// and nothing is left behind. An existing output folder is replaced only on
// Commit(). Inputs are protected: the constructor refuses an output folder
// that contains one of the command's input files (it would be replaced).
#pragma once

#include <string>
#include <vector>

namespace rigcal {

class OutputDir {
 public:
  // inputs: files the command reads; throws InputError if `dir` would replace one.
  OutputDir(const std::string& dir, const std::vector<std::string>& inputs);
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  // Path of a file inside the (staging) folder.
  std::string Path(const std::string& name) const;
  // Renames the staged folder into place (replacing an older output folder).
  void Commit();
  const std::string& final_dir() const { return dir_; }

 private:
  std::string dir_;
  std::string staging_;
  bool committed_ = false;
  int cleanup_slot_ = -1;  // RegisterCleanupPath's slot of staging_
};

// Writes `text` to `path` through a temporary file renamed into place.
// Throws InputError if `path` is one of `inputs`.
void WriteFileAtomic(const std::string& path, const std::string& text, const std::vector<std::string>& inputs = {});

}  // namespace rigcal
