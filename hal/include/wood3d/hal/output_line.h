// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A digital output: the microtome's step input. The public methods do the
// bookkeeping (current level, pulse timing on the station's Clock); a backend
// only knows how to drive the line.
//
// Thread-safety: used from one thread at a time.

#include <string>

#include "wood3d/base/status.h"
#include "wood3d/hal/clock.h"

namespace wood3d::hal {

class OutputLine {
 public:
  virtual ~OutputLine() = default;
  OutputLine(const OutputLine&) = delete;
  OutputLine& operator=(const OutputLine&) = delete;

  // true = asserted (active level; an active-low line is the backend's concern).
  Status set_level(bool asserted);
  // Assert for `width`, then release. The line is released even when the
  // assert fails half-way, so a fault never leaves the microtome stepping.
  Status pulse(Nanos width);
  bool level() const { return level_; }

  virtual std::string name() const = 0;

 protected:
  explicit OutputLine(Clock& clock) : clock_(clock) {}
  virtual Status do_set_level(bool asserted) = 0;
  Clock& clock() { return clock_; }

 private:
  Clock& clock_;
  bool level_ = false;
};

}  // namespace wood3d::hal
