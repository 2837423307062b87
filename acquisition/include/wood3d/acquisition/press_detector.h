// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Clean foot-pedal presses out of a bouncy hal::EdgeInput. libgpiod v1 has no
// debounce and a pedal's contacts bounce for a few milliseconds at each press
// and release, so one press is several edges. A press here is:
//   1. an edge to the active level while the line is known released,
//   2. confirmed: the line is still active `confirm` after that first edge
//      (judged from the edges that follow it and, when the window ends at the
//      present, from read_level() as well),
// after which every edge within `hold_off` of the first edge is bounce. The
// next press can only come after a release has been seen and confirmed the
// same way. A line held active for longer than `max_hold` is reported once as
// stuck (kUnavailable) instead of ever counting as another press.
//
// hold_off must be shorter than the shortest real press, or a quick tap's
// release is taken for bounce (and the next press is spent finding it).
//
// Edges are judged by their timestamps, not by when they are read, so presses
// that were queued while the station was busy (capturing, stepping) are still
// found and stamped correctly.
//
// Thread-safety: one thread at a time. Ownership: borrows the input and the
// clock, which must outlive the detector. It does not log; the caller, who
// knows what a stuck pedal means for the session, does.

#include <chrono>
#include <cstdint>
#include <optional>

#include "wood3d/base/status.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"

namespace wood3d::acquisition {

struct PressDetectorConfig {
  bool active_low = true;                                // pressed = low
  hal::Nanos confirm = std::chrono::milliseconds(20);    // level still active this long after the edge
  hal::Nanos hold_off = std::chrono::milliseconds(50);   // edges this soon after a press are bounce
  hal::Nanos max_hold = std::chrono::seconds(5);         // held longer: stuck, not a press
};

struct Press {
  hal::Nanos timestamp{0};     // the first edge of the press
  hal::Nanos confirmed_at{0};  // when the detector knew (>= timestamp + confirm)
};

class PressDetector {
 public:
  // Reads the input's level once, to know whether the pedal is already held.
  PressDetector(hal::EdgeInput& input, hal::Clock& clock, PressDetectorConfig config = {});

  // The next confirmed press, waiting at most `timeout`. Errors: kTimeout
  // (no press in time), kUnavailable (the line has been active longer than
  // max_hold; reported once per hold, stuck() stays true until a release), or
  // the input's own error.
  Result<Press> wait_press(hal::Nanos timeout);

  // True from the stuck report until the line is seen released.
  bool stuck() const { return state_ == State::kStuck; }
  // True while the line is held after a press (or since before the first call).
  bool held() const { return state_ == State::kPressed || state_ == State::kStuck; }

  // For tests: edges that neither started nor ended a press (bounce, glitches,
  // edges while held).
  std::uint64_t discarded_edges() const { return discarded_; }
  std::uint64_t presses() const { return presses_; }
  const PressDetectorConfig& config() const { return config_; }

 private:
  enum class State { kUnknown, kReleased, kPressed, kStuck };

  bool is_active(const hal::EdgeEvent& e) const { return (e.edge == hal::Edge::kFalling) == config_.active_low; }
  // The next edge stamped at or before `deadline`; kTimeout otherwise (a
  // later edge is kept for the next call).
  Result<hal::EdgeEvent> next_edge(hal::Nanos deadline);
  // Whether the line is at the level `first` went to when `first` is
  // `confirm` old. Consumes (and discards) the edges in that window.
  Result<bool> settles(const hal::EdgeEvent& first);
  Status learn_initial_level();
  Result<bool> wait_release(hal::Nanos deadline);

  hal::EdgeInput& input_;
  hal::Clock& clock_;
  PressDetectorConfig config_;
  State state_ = State::kUnknown;
  hal::Nanos press_start_{0};               // first edge of the press being held
  std::optional<hal::EdgeEvent> pending_;   // read but later than a deadline
  std::uint64_t discarded_ = 0;
  std::uint64_t presses_ = 0;
};

}  // namespace wood3d::acquisition
