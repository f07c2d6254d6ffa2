#include "rigcal/core/interrupt.h"

#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <mutex>

namespace rigcal {

namespace {

constexpr int kSlots = 16;
constexpr int kPathMax = 4096;
constexpr int kMaxDepth = 16;

// Slot states: 0 free, 1 being written, 2 holds a path the handler removes.
std::atomic<int> g_slot_state[kSlots];
char g_slot_path[kSlots][kPathMax];
std::atomic<int> g_signal{0};         // the first signal received
std::atomic<int> g_commit_depth{0};   // CommitGuards alive
std::atomic<int> g_deferred{0};       // a second signal received during a CommitGuard
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");

std::mutex g_activity_mutex;
std::string g_activity;

// The kernel's getdents64 record (linux/dirent.h).
struct Dirent64 {
  uint64_t d_ino;
  int64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[1];
};

// Removes `name` (relative to `dirfd`): a file, or a folder and everything in it. Only async-signal-safe
// system calls (unlinkat, openat, getdents64, lseek, close); no allocation.
void RemoveTreeAt(int dirfd, const char* name, int depth) {
  if (unlinkat(dirfd, name, 0) == 0 || depth > kMaxDepth) return;
  const int fd = openat(dirfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return;
  char buf[2048];
  for (bool removed = true; removed;) {  // entries removed while listing: list again until none is left
    removed = false;
    lseek(fd, 0, SEEK_SET);
    for (;;) {
      const long n = syscall(SYS_getdents64, fd, buf, sizeof buf);
      if (n <= 0) break;
      for (long off = 0; off < n;) {
        const Dirent64* de = reinterpret_cast<const Dirent64*>(buf + off);
        off += de->d_reclen;
        if (std::strcmp(de->d_name, ".") == 0 || std::strcmp(de->d_name, "..") == 0) continue;
        RemoveTreeAt(fd, de->d_name, depth + 1);
        removed = true;
      }
    }
  }
  close(fd);
  unlinkat(dirfd, name, AT_REMOVEDIR);
}

void WriteStderr(const char* s) {
  const ssize_t r = write(STDERR_FILENO, s, std::strlen(s));
  (void)r;
}

// The second signal: remove every registered path, say so, exit 128 + signal.
[[noreturn]] void StopNow(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_slot_state[i].load() == 2) RemoveTreeAt(AT_FDCWD, g_slot_path[i], 0);
  WriteStderr(sig == SIGTERM ? "rigcal: second SIGTERM: stopped at once; the staging folder was removed\n"
                             : "rigcal: second SIGINT: stopped at once; the staging folder was removed\n");
  _exit(128 + sig);
}

void OnSignal(int sig) {
  int none = 0;
  if (g_signal.compare_exchange_strong(none, sig)) {
    WriteStderr("rigcal: interrupted; stopping at the next safe point (a second signal stops at once)\n");
    return;
  }
  if (g_commit_depth.load() > 0) {
    g_deferred.store(sig);
    return;
  }
  StopNow(sig);
}

const char* SignalName(int sig) { return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal"; }

}  // namespace

Interrupted::Interrupted(int signal, const std::string& doing)
    : std::runtime_error(std::string("interrupted by ") + SignalName(signal) + " while " + doing), signal_(signal) {}

void InstallInterruptHandlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int InterruptSignal() { return g_signal.load(std::memory_order_relaxed); }

void NoteActivity(const std::string& doing) {
  std::lock_guard<std::mutex> lock(g_activity_mutex);
  g_activity = doing;
}

std::string LastActivity() {
  std::lock_guard<std::mutex> lock(g_activity_mutex);
  return g_activity;
}

void ThrowIfInterrupted(const std::string& doing) {
  const int sig = InterruptSignal();
  if (sig == 0) return;
  const std::string at = LastActivity();
  throw Interrupted(sig, at.empty() || at == doing ? doing : doing + " (" + at + ")");
}

int RegisterCleanupPath(const std::string& path) {
  std::error_code ec;
  const std::string abs = std::filesystem::absolute(path, ec).lexically_normal().string();
  if (ec || abs.size() + 1 > static_cast<size_t>(kPathMax)) return -1;
  for (int i = 0; i < kSlots; ++i) {
    int free_state = 0;
    if (!g_slot_state[i].compare_exchange_strong(free_state, 1)) continue;
    std::memcpy(g_slot_path[i], abs.c_str(), abs.size() + 1);
    g_slot_state[i].store(2);
    return i;
  }
  return -1;
}

void UnregisterCleanupPath(int slot) {
  if (slot >= 0 && slot < kSlots) g_slot_state[slot].store(0);
}

CommitGuard::CommitGuard() { g_commit_depth.fetch_add(1); }

CommitGuard::~CommitGuard() {
  if (g_commit_depth.fetch_sub(1) == 1) {
    const int sig = g_deferred.exchange(0);
    if (sig != 0) StopNow(sig);  // the output is already complete in its place (or the previous one kept)
  }
}

void ResetInterruptForTest() {
  g_signal.store(0);
  g_deferred.store(0);
  NoteActivity("");
}

}  // namespace rigcal
