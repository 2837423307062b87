// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// SIGINT/SIGTERM as a flag a long command polls between units of work, so
// that it can return kCancelled and let its StagedDirectory remove the
// half-written output. The previous handlers come back when the guard goes.
// One guard at a time (the flag is process-wide).

#include <csignal>

namespace wood3d::cli {

class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

  bool interrupted() const;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

}  // namespace wood3d::cli
