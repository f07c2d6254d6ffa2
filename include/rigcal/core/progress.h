// Progress of long work: a bar on a terminal, plain periodic lines otherwise. The loops that report progress
// are the ones with interruption safe points, so this header brings ThrowIfInterrupted along (interrupt.h).
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include "rigcal/core/interrupt.h"

namespace rigcal {

class Progress {
 public:
  // total: number of steps; label: what is being done. Output goes to stderr.
  Progress(std::string label, long total, bool quiet = false);
  ~Progress();
  void Update(long done);
  void Done();

 private:
  std::string label_;
  long total_;
  bool quiet_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

// Seconds since an arbitrary start, for phase timings.
double WallSeconds();
// CPU seconds of the whole process (all threads) since it started: CPU / wall over a phase says how many cores
// worked through it.
double CpuSeconds();

// The process's memory from /proc/self/status: "VmRSS 123.4 MB, peak (VmHWM) 130.2 MB" ("" where unavailable).
std::string MemoryText();

}  // namespace rigcal
