// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_microtome.h"

namespace wood3d::sim {

SimMicrotome::SimMicrotome(Stage& stage, MicrotomeConfig config)
    : hal::OutputLine(stage.clock()), stage_(stage), config_(config) {}

Status SimMicrotome::do_set_level(bool asserted) {
  const hal::Nanos now = clock().now();
  if (asserted && !asserted_) {
    asserted_ = true;
    asserted_at_ = now;
  } else if (!asserted && asserted_) {
    asserted_ = false;
    const hal::Nanos width = now - asserted_at_;
    widths_.push_back(width);
    if (width >= config_.min_pulse_width) {
      stage_.schedule_step(asserted_at_ + config_.min_pulse_width + config_.step_time);
    } else {
      ++rejected_;
    }
  }
  // Setting the level it already has changes nothing, as on a wire.
  return Status::ok();
}

}  // namespace wood3d::sim
