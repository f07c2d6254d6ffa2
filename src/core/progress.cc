#include "rigcal/core/progress.h"

#include <time.h>
#include <unistd.h>

namespace rigcal {

Progress::Progress(std::string label, long total, bool quiet)
    : label_(std::move(label)), total_(total > 0 ? total : 1), quiet_(quiet), tty_(isatty(fileno(stderr))) {
  start_ = last_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { Done(); }

void Progress::Update(long done) {
  if (quiet_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (since < (tty_ ? 0.1 : 5.0) && done < total_) return;
  last_ = now;
  const double frac = static_cast<double>(done) / total_;
  const double el = std::chrono::duration<double>(now - start_).count();
  if (tty_) {
    const int width = 30;
    const int fill = static_cast<int>(frac * width);
    std::fprintf(stderr, "\r%s [%.*s%*s] %5.1f%% %.1fs", label_.c_str(), fill, "==============================",
                 width - fill, "", 100.0 * frac, el);
  } else {
    std::fprintf(stderr, "%s: %ld/%ld (%.0f%%), %.1f s\n", label_.c_str(), done, total_, 100.0 * frac, el);
  }
  std::fflush(stderr);
}

void Progress::Done() {
  if (quiet_ || finished_) return;
  finished_ = true;
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_) std::fprintf(stderr, "\r%s done in %.1f s%40s\n", label_.c_str(), el, "");
  else std::fprintf(stderr, "%s: done in %.1f s\n", label_.c_str(), el);
}

std::string MemoryText() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return "";
  char line[256];
  long rss_kb = -1, hwm_kb = -1;
  while (std::fgets(line, sizeof line, f)) {
    std::sscanf(line, "VmRSS: %ld kB", &rss_kb);
    std::sscanf(line, "VmHWM: %ld kB", &hwm_kb);
  }
  std::fclose(f);
  if (rss_kb < 0 || hwm_kb < 0) return "";
  char buf[96];
  std::snprintf(buf, sizeof buf, "VmRSS %.1f MB, peak (VmHWM) %.1f MB", rss_kb / 1024.0, hwm_kb / 1024.0);
  return buf;
}

double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double CpuSeconds() {
  timespec ts{};
  if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts) != 0) return 0.0;
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace rigcal
