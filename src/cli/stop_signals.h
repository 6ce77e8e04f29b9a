// SIGINT and SIGTERM while a long command works (run, compare, sweep, train). Ctrl-C and a
// scheduler's cancel (Slurm sends SIGTERM) are the same request: stop, keep what is consistent,
// and exit with 128 + the signal's number as shells do.
#pragma once

#include <signal.h>

#include <atomic>

namespace foresight::cli {

/// Installs `handler` for SIGINT and SIGTERM for its lifetime and restores the previous handlers
/// when destroyed (a second command in the same process, as in compare, starts clean).
class ScopedStopSignals {
 public:
  explicit ScopedStopSignals(void (*handler)(int)) {
    struct sigaction action {};
    action.sa_handler = handler;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~ScopedStopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  ScopedStopSignals(const ScopedStopSignals&) = delete;
  ScopedStopSignals& operator=(const ScopedStopSignals&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

/// The exit code of a command stopped by `signal` (130 for SIGINT, 143 for SIGTERM).
inline int StopExitCode(int signal) { return 128 + (signal > 0 ? signal : SIGINT); }

}  // namespace foresight::cli
