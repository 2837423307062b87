// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/clock.h"

#include <thread>

namespace wood3d::hal {

Nanos SteadyClock::now() const {
  return std::chrono::duration_cast<Nanos>(std::chrono::steady_clock::now().time_since_epoch());
}

void SteadyClock::sleep_until(Nanos deadline) {
  std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(deadline)));
}

}  // namespace wood3d::hal
