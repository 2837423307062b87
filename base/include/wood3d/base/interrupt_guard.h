// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// SIGINT/SIGTERM as a flag that a long command polls between units of work
// (the daemon between cycles; a `wood3d` command between sections), so
// a command can return kCancelled and let its StagedDirectory remove the
// half-written output. The previous handlers come back when the guard goes.
// One guard at a time (the flag is process-wide).

#include <csignal>

namespace wood3d {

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

}  // namespace wood3d
