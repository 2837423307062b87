// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/stage.h"

#include <algorithm>

namespace wood3d::sim {

void Stage::schedule_step(hal::Nanos completes_at) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!completions_.empty()) completes_at = std::max(completes_at, completions_.back());
  completions_.push_back(completes_at);
}

int Stage::completed_steps() const {
  const hal::Nanos now = clock_.now();
  const std::lock_guard<std::mutex> lock(mutex_);
  return already_cut_ + static_cast<int>(std::upper_bound(completions_.begin(), completions_.end(), now) - completions_.begin());
}

bool Stage::is_stepping() const {
  const hal::Nanos now = clock_.now();
  const std::lock_guard<std::mutex> lock(mutex_);
  return !completions_.empty() && completions_.back() > now;
}

std::vector<hal::Nanos> Stage::completion_times() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return completions_;
}

}  // namespace wood3d::sim
