// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_step_sensor.h"

#include <algorithm>
#include <chrono>

namespace wood3d::sim {

SimStepSensor::SimStepSensor(Stage& stage, StepSensorConfig config)
    : stage_(stage), config_(config), origin_(stage.clock().now()) {
  if (config_.pulse_width <= hal::Nanos::zero()) config_.pulse_width = hal::Nanos(1);
  if (config_.poll_interval <= hal::Nanos::zero()) config_.poll_interval = std::chrono::milliseconds(10);
}

std::vector<hal::EdgeEvent> SimStepSensor::edges() const {
  std::vector<hal::EdgeEvent> out;
  for (const hal::Nanos done : stage_.completion_times()) {
    if (done < origin_) continue;
    if (!out.empty() && done <= out.back().timestamp) {
      out.back().timestamp = done + config_.pulse_width;  // still high: the pulse lasts longer
      continue;
    }
    out.push_back({hal::Edge::kRising, done});
    out.push_back({hal::Edge::kFalling, done + config_.pulse_width});
  }
  return out;
}

Result<hal::EdgeEvent> SimStepSensor::wait_edge(hal::Nanos timeout) {
  if (timeout < hal::Nanos::zero()) return invalid_argument("sim:step-sensor: negative wait_edge timeout");
  hal::Clock& clock = stage_.clock();
  const hal::Nanos deadline = clock.now() + timeout;
  while (true) {
    const std::vector<hal::EdgeEvent> all = edges();
    const hal::Nanos now = clock.now();
    if (next_ < all.size() && all[next_].timestamp <= now) return all[next_++];
    if (now >= deadline) break;
    hal::Nanos target = deadline;
    if (next_ < all.size()) target = std::min(target, all[next_].timestamp);
    clock.sleep_until(std::min(target, now + config_.poll_interval));
  }
  return timeout_error("sim:step-sensor: no edge within " +
                       std::to_string(std::chrono::duration<double, std::milli>(timeout).count()) + " ms");
}

Result<bool> SimStepSensor::read_level() {
  const hal::Nanos now = stage_.clock().now();
  bool level = false;
  for (const hal::EdgeEvent& e : edges()) {
    if (e.timestamp > now) break;
    level = e.edge == hal::Edge::kRising;
  }
  return level;
}

}  // namespace wood3d::sim
