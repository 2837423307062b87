// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::sim {

hal::Nanos VirtualClock::now() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return now_;
}

void VirtualClock::sleep_until(hal::Nanos deadline) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (deadline > now_) now_ = deadline;
}

void VirtualClock::advance(hal::Nanos duration) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (duration > hal::Nanos::zero()) now_ += duration;
}

}  // namespace wood3d::sim
