// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A digital input that reports edges: the foot pedal, the microtome's
// step-complete signal. Raw edges include contact bounce; debouncing is the
// caller's business (acquisition::PressDetector), because only the caller
// knows how long a real press lasts.
//
// Thread-safety: one waiting thread at a time.

#include <cstdint>
#include <string>

#include "wood3d/base/status.h"
#include "wood3d/hal/clock.h"

namespace wood3d::hal {

enum class Edge : std::uint8_t { kRising, kFalling };

inline const char* edge_name(Edge e) { return e == Edge::kRising ? "rising" : "falling"; }

struct EdgeEvent {
  Edge edge = Edge::kRising;
  Nanos timestamp{0};  // when the line changed, on the station's Clock
  friend bool operator==(const EdgeEvent&, const EdgeEvent&) = default;
};

class EdgeInput {
 public:
  virtual ~EdgeInput() = default;
  // The next edge not yet returned, waiting at most `timeout`; kTimeout if none.
  virtual Result<EdgeEvent> wait_edge(Nanos timeout) = 0;
  // The line's present physical level (true = high).
  virtual Result<bool> read_level() = 0;
  virtual std::string name() const = 0;
};

}  // namespace wood3d::hal
