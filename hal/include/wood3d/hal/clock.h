// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Time as the station sees it. Everything that waits or stamps goes through a
// Clock, so a simulated session can run in virtual time (sim::VirtualClock)
// and the real one on the monotonic clock (hal::SteadyClock).

#include <chrono>

namespace wood3d::hal {

// Nanoseconds since the clock's own epoch (boot for SteadyClock, zero for a
// virtual clock). Only differences are meaningful.
using Nanos = std::chrono::nanoseconds;

// Thread-safety: implementations are safe to call from several threads.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual Nanos now() const = 0;
  // Returns at or after `deadline`; a deadline in the past returns at once.
  virtual void sleep_until(Nanos deadline) = 0;
  void sleep_for(Nanos duration) { sleep_until(now() + duration); }
};

// CLOCK_MONOTONIC: the clock of a real station.
class SteadyClock final : public Clock {
 public:
  Nanos now() const override;
  void sleep_until(Nanos deadline) override;
};

}  // namespace wood3d::hal
