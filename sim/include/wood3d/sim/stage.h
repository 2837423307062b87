// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The simulated microtome's state that the camera and the step sensor share:
// how many sections have been cut and placed under the objective. The
// microtome schedules step completions; everyone else asks what is true at the
// clock's present time, so the stage needs no thread of its own and runs the
// same in virtual and in real time.
//
// Thread-safety: all methods are safe from several threads.

#include <mutex>
#include <vector>

#include "wood3d/hal/clock.h"

namespace wood3d::sim {

class Stage {
 public:
  // `already_cut`: steps made before this run (a resumed session: the block
  // has been cut that many times and the slide shows the last of them).
  explicit Stage(hal::Clock& clock, int already_cut = 0) : clock_(clock), already_cut_(already_cut) {}

  hal::Clock& clock() const { return clock_; }

  // A step that will be complete at `completes_at`. Steps complete in order:
  // a step scheduled while another is under way completes after it.
  void schedule_step(hal::Nanos completes_at);

  // Steps completed at the present time; section index on the slide is
  // completed_steps() - 1 (-1: nothing cut yet, an empty slide).
  int completed_steps() const;
  // True while a scheduled step has not completed yet.
  bool is_stepping() const;
  // Every completion time scheduled so far, in order.
  std::vector<hal::Nanos> completion_times() const;

 private:
  hal::Clock& clock_;
  const int already_cut_;
  mutable std::mutex mutex_;
  std::vector<hal::Nanos> completions_;  // guarded by mutex_; non-decreasing
};

}  // namespace wood3d::sim
