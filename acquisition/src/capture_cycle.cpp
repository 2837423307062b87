// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/acquisition/capture_cycle.h"

#include <string>

#include "wood3d/base/log.h"

namespace wood3d::acquisition {

CaptureCycle::CaptureCycle(PressDetector& pedal, hal::OutputLine& microtome, hal::Camera& camera,
                           hal::Clock& clock, hal::EdgeInput* step_complete, CaptureCycleConfig config)
    : pedal_(pedal), microtome_(microtome), camera_(camera), clock_(clock), step_complete_(step_complete),
      config_(config) {}

Result<hal::Nanos> CaptureCycle::wait_for_step(hal::Nanos pulse_start) {
  const hal::Nanos deadline = pulse_start + config_.settle;
  if (step_complete_ == nullptr) {
    clock_.sleep_until(deadline);
    return clock_.now();
  }
  while (true) {
    const hal::Nanos left = deadline - clock_.now();
    if (left <= hal::Nanos::zero()) return timeout_error("microtome gave no step-complete signal");
    Result<hal::EdgeEvent> edge = step_complete_->wait_edge(left);
    if (!edge.is_ok()) {
      if (edge.status().code() == ErrorCode::kTimeout)
        return timeout_error("microtome gave no step-complete signal within " +
                             std::to_string(config_.settle.count() / 1000000) + " ms");
      return edge.status().with_context("step-complete input");
    }
    // An edge left over from before this step says nothing about this one.
    if (edge->edge == hal::Edge::kRising && edge->timestamp >= pulse_start) return edge->timestamp;
  }
}

Result<hal::Frame> CaptureCycle::capture_with_retries(int* attempts) {
  Status last;
  for (*attempts = 1; *attempts <= config_.capture_attempts; ++*attempts) {
    Result<hal::Frame> frame = camera_.capture(config_.capture_timeout);
    if (frame.is_ok()) return frame;
    last = frame.status();
    if (last.code() != ErrorCode::kTimeout) return last;
    log_warning("capture", last.message() + "; restarting the camera (attempt " + std::to_string(*attempts) + " of " +
                               std::to_string(config_.capture_attempts) + ")");
    ++restarts_;
    WOOD3D_RETURN_IF_ERROR(camera_.restart());
  }
  *attempts = config_.capture_attempts;
  return Status(last.code(), last.message() + " (timed out " + std::to_string(config_.capture_attempts) +
                                 " times, the camera restarted after each)");
}

Result<CycleOutcome> CaptureCycle::run_once(hal::Nanos press_timeout, const BeforeStep& before_step) {
  CycleOutcome out;
  stage_ = Stage::kPress;
  Result<Press> press = pedal_.wait_press(press_timeout);
  if (!press.is_ok()) return press.status();
  out.press = *press;
  stage_ = Stage::kBeforeStep;
  if (before_step) WOOD3D_RETURN_IF_ERROR(before_step(out.press));

  stage_ = Stage::kStep;
  out.step_at = clock_.now();
  WOOD3D_RETURN_IF_ERROR(microtome_.pulse(config_.step_pulse).with_context("microtome step"));
  stage_ = Stage::kStepComplete;
  Result<hal::Nanos> done = wait_for_step(out.step_at);
  if (!done.is_ok()) return done.status();
  out.step_done_at = *done;

  stage_ = Stage::kCapture;
  Result<hal::Frame> frame = capture_with_retries(&out.attempts);
  if (!frame.is_ok()) return frame.status().with_context("capture");
  out.frame = std::move(*frame);
  stage_ = Stage::kDone;
  return out;
}

}  // namespace wood3d::acquisition
