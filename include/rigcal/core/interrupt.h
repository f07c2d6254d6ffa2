// Interruption by SIGINT / SIGTERM (README "Interruption").
//
// main installs the handlers once (InstallInterruptHandlers). The first signal only sets a flag: the command
// goes on to its next safe point (a solver iteration, an image of an import, a Monte Carlo run), where
// ThrowIfInterrupted throws Interrupted; the stack unwinds (OutputDir removes its staging folder, a previous
// output is untouched) and main prints what the command was doing and exits 128 + signal (130 SIGINT,
// 143 SIGTERM). A second signal stops at once: the handler removes every registered staging path itself
// (async-signal-safe system calls only, from paths saved beforehand), writes one line and calls _exit.
// While an output is being renamed into place (CommitGuard) the handler defers, so that the output folder is
// either the previous one or the new one, never half of each.
#pragma once

#include <stdexcept>
#include <string>

namespace rigcal {

// Thrown at a safe point after SIGINT / SIGTERM. Derived from std::runtime_error so that code which catches
// std::exception to record a failure (a Monte Carlo run) still lets the command stop at its next check.
class Interrupted : public std::runtime_error {
 public:
  Interrupted(int signal, const std::string& doing);
  int signal() const { return signal_; }
  int exit_code() const { return 128 + signal_; }

 private:
  int signal_;
};

// Installs the SIGINT / SIGTERM handlers (idempotent).
void InstallInterruptHandlers();
// The signal received (SIGINT, SIGTERM) or 0; safe to call anywhere.
int InterruptSignal();
inline bool InterruptRequested() { return InterruptSignal() != 0; }
// Throws Interrupted naming `doing` (what the command was doing) when a signal was received.
void ThrowIfInterrupted(const std::string& doing);
// What a long loop is doing, for the message when the stop comes from inside a library (a Ceres iteration).
void NoteActivity(const std::string& doing);
std::string LastActivity();

// A path the second signal's handler removes (recursively) before exiting. Returns a slot, or -1 when all
// slots are taken (then only the normal unwinding removes it).
int RegisterCleanupPath(const std::string& path);
void UnregisterCleanupPath(int slot);

// While alive, a second signal does not exit: it is acted on when the guard ends (the output rename is a few
// system calls). A first signal during the guard is seen at the next ThrowIfInterrupted.
class CommitGuard {
 public:
  CommitGuard();
  ~CommitGuard();
  CommitGuard(const CommitGuard&) = delete;
  CommitGuard& operator=(const CommitGuard&) = delete;
};

// For tests: forget a received signal.
void ResetInterruptForTest();

}  // namespace rigcal
