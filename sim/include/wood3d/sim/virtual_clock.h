// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Virtual time for simulated sessions: sleeping advances the clock at once, so
// a session of hundreds of sections with a 250 ms exposure each runs as fast
// as the computer can render. Deterministic: time only moves when someone
// sleeps or calls advance().
//
// Thread-safety: safe to call from several threads, but virtual time is only
// meaningful when one thread drives the session (a sleeper advances time for
// everyone). Multi-threaded simulations run on hal::SteadyClock instead.

#include <mutex>

#include "wood3d/hal/clock.h"

namespace wood3d::sim {

class VirtualClock final : public hal::Clock {
 public:
  explicit VirtualClock(hal::Nanos start = hal::Nanos::zero()) : now_(start) {}
  hal::Nanos now() const override;
  void sleep_until(hal::Nanos deadline) override;
  void advance(hal::Nanos duration);

 private:
  mutable std::mutex mutex_;
  hal::Nanos now_;  // guarded by mutex_
};

}  // namespace wood3d::sim
