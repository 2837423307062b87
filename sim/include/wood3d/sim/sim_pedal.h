// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A simulated foot pedal: a scripted series of presses with contact bounce,
// replayed on a hal::Clock. The whole edge list is generated at construction
// from the script's seed, so a session is the same edge for edge on every run
// and tests can compare what a detector saw with what was pressed.
//
// Script times are relative to the clock's time when the pedal is built (its
// origin), so the same script works on sim::VirtualClock (origin usually 0)
// and on hal::SteadyClock (origin = now since boot). Everything returned
// (edges(), press_times(), EdgeEvent::timestamp) is on the clock's timeline.
//
// Thread-safety: one thread at a time (hal::EdgeInput's contract: one waiter).
// Ownership: borrows the clock, which must outlive the pedal.

#include <cstdint>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"

namespace wood3d::sim {

struct PedalPress {
  hal::Nanos start{0};  // clean contact instant, relative to the pedal's origin
  hal::Nanos hold{0};   // until the clean release instant
};

struct PedalScript {
  // Explicit presses. When non-empty they are used as given and the
  // generator fields below (count .. hold) are ignored.
  std::vector<PedalPress> presses;

  // Generated presses: press i starts at first_press + i * interval, moved
  // by a uniform jitter in [-interval_jitter, +interval_jitter].
  int count = 0;
  hal::Nanos first_press = std::chrono::milliseconds(500);
  hal::Nanos interval = std::chrono::seconds(2);
  hal::Nanos interval_jitter{0};
  hal::Nanos hold = std::chrono::milliseconds(150);

  // Contact bounce. After every clean transition the contact toggles away and
  // back an even number of extra times (it must end at the settled level), at
  // distinct instants within (0, bounce_window] after the transition. The
  // count is drawn among the even numbers in [bounce_min, bounce_max]: 2..5
  // gives 2 or 4. 0..0 gives a bounce-free pedal.
  int bounce_min = 2;
  int bounce_max = 5;
  hal::Nanos bounce_window = std::chrono::milliseconds(3);

  // Idle level high and pressed low (a press starts with a falling edge):
  // the usual switch to ground with a pull-up.
  bool active_low = true;
  std::uint64_t seed = 1;

  // `count` presses every `interval` starting at 500 ms, held 150 ms,
  // 2..5 bounce toggles within 3 ms, no jitter.
  static PedalScript regular(int count, hal::Nanos interval, std::uint64_t seed = 1);
};

// Why a script cannot be replayed (overlapping presses, bounce window longer
// than a hold, ...), or OK. Applied to the explicit or generated presses.
Status validate(const PedalScript& script);

class SimPedal final : public hal::EdgeInput {
 public:
  // An invalid script leaves the pedal without edges; status() says why and
  // wait_edge()/read_level() return that error.
  SimPedal(const PedalScript& script, hal::Clock& clock);

  const Status& status() const { return status_; }

  // The next edge not returned yet. Edges already past are returned at once
  // (a kernel queues them); an edge within `timeout` is waited for, sleeping
  // the clock until its time; otherwise the clock sleeps `timeout` and the
  // result is kTimeout. A negative timeout is invalid.
  Result<hal::EdgeEvent> wait_edge(hal::Nanos timeout) override;
  // The level at clock.now() according to the edge list.
  Result<bool> read_level() override;
  std::string name() const override { return "sim:pedal"; }

  // For tests: every edge, strictly increasing in time and alternating.
  const std::vector<hal::EdgeEvent>& edges() const { return edges_; }
  // For tests: the clean press instants (first edge of each press).
  std::vector<hal::Nanos> press_times() const;
  // For tests: the clean release instants.
  std::vector<hal::Nanos> release_times() const;
  bool idle_level() const { return active_low_; }

  // One more press, clean (no bounce), starting at `at` on the clock's
  // timeline and held `hold`: the console's "press the pedal" on the
  // simulated station. kFailedPrecondition when `at` is not after the last
  // edge (a press is under way or scripted later), kInvalidArgument for a
  // hold that is not positive.
  Status add_press(hal::Nanos at, hal::Nanos hold);

 private:
  hal::Clock& clock_;
  Status status_;
  bool active_low_;
  hal::Nanos origin_;
  std::vector<PedalPress> presses_;       // relative to origin_
  std::vector<hal::EdgeEvent> edges_;     // absolute
  std::size_t next_ = 0;                  // first edge not yet returned
};

}  // namespace wood3d::sim
