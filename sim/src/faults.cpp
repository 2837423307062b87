// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/faults.h"

#include <chrono>
#include <utility>

namespace wood3d::sim {

namespace {

Status injected(ErrorCode code, const std::string& who) { return {code, who + ": injected fault"}; }

std::string ms(hal::Nanos t) {
  return std::to_string(std::chrono::duration<double, std::milli>(t).count()) + " ms";
}

// A broken inner line that never stops reporting queued edges must not hang a
// drain; no real queue is this long (the kernel keeps 16 events per line).
constexpr int kMaxDrain = 100000;

}  // namespace

// ---- FaultyEdgeInput -------------------------------------------------------

FaultyEdgeInput::FaultyEdgeInput(hal::EdgeInput& inner, hal::Clock& clock, bool active_low)
    : inner_(inner), clock_(clock), active_low_(active_low) {}

void FaultyEdgeInput::stuck(bool on) {
  if (on == stuck_) return;
  if (on) {
    frozen_level_.emplace(inner_.read_level());
  } else {
    drain_inner();  // what happened while frozen is gone
    frozen_level_.reset();
  }
  stuck_ = on;
}

void FaultyEdgeInput::drop_releases(bool on) {
  if (!on && held_) {
    const Result<bool> level = inner_.read_level();
    if (level.is_ok() && *level == active_low_)
      let_go_ = hal::EdgeEvent{active_low_ ? hal::Edge::kRising : hal::Edge::kFalling, clock_.now()};
    held_ = false;
  }
  drop_releases_ = on;
}

void FaultyEdgeInput::fail_next(int n, ErrorCode code) {
  fail_next_ = n > 0 ? n : 0;
  fail_code_ = code;
}

void FaultyEdgeInput::drain_inner() {
  for (int i = 0; i < kMaxDrain; ++i) {
    if (!inner_.wait_edge(hal::Nanos::zero()).is_ok()) return;
    ++lost_;
  }
}

Result<hal::EdgeEvent> FaultyEdgeInput::wait_edge(hal::Nanos timeout) {
  if (fail_next_ > 0) {
    --fail_next_;
    ++failures_;
    return injected(fail_code_, name());
  }
  if (timeout < hal::Nanos::zero()) return invalid_argument(name() + ": negative wait_edge timeout");
  const hal::Nanos deadline = clock_.now() + timeout;
  if (stuck_) {
    clock_.sleep_until(deadline);
    drain_inner();
    return timeout_error(name() + ": line stuck, no edge within " + ms(timeout));
  }
  if (let_go_.has_value()) return *std::exchange(let_go_, std::nullopt);
  while (true) {
    const hal::Nanos left = deadline - clock_.now();
    Result<hal::EdgeEvent> e = inner_.wait_edge(left > hal::Nanos::zero() ? left : hal::Nanos::zero());
    if (!e.is_ok() || !drop_releases_) return e;
    if (!is_release(*e)) {
      held_ = true;
      return e;
    }
    ++dropped_;
    if (clock_.now() >= deadline) return timeout_error(name() + ": no edge within " + ms(timeout));
  }
}

Result<bool> FaultyEdgeInput::read_level() {
  if (fail_next_ > 0) {
    --fail_next_;
    ++failures_;
    return injected(fail_code_, name());
  }
  if (stuck_) return *frozen_level_;
  if (drop_releases_ && held_) return !active_low_;  // the pedal is down
  return inner_.read_level();
}

// ---- FaultyOutputLine ------------------------------------------------------

FaultyOutputLine::FaultyOutputLine(hal::OutputLine& inner, hal::Clock& clock)
    : hal::OutputLine(clock), inner_(inner) {}

void FaultyOutputLine::fail_next(int n, ErrorCode code) {
  fail_next_ = n > 0 ? n : 0;
  fail_code_ = code;
}

Status FaultyOutputLine::do_set_level(bool asserted) {
  if (fail_next_ > 0) {
    --fail_next_;
    ++failures_;
    return injected(fail_code_, name());
  }
  if (asserted && swallow_) {
    if (!level()) ++swallowed_;  // level() is still the level before this call
    return Status::ok();
  }
  return inner_.set_level(asserted);
}

// ---- FaultyCamera ----------------------------------------------------------

FaultyCamera::FaultyCamera(hal::Camera& inner, hal::Clock& clock) : inner_(inner), clock_(clock) {}

Result<hal::Frame> FaultyCamera::do_capture(hal::Nanos timeout) {
  if (timeout_next_ > 0) {
    --timeout_next_;
    ++timeouts_;
    clock_.sleep_for(timeout);
    return timeout_error("injected: no frame within " + ms(timeout));
  }
  if (drop_next_ > 0) {
    Result<hal::Frame> lost = inner_.capture(timeout);
    if (!lost.is_ok()) return lost.status();
    --drop_next_;
    ++drops_;
  } else if (freeze_next_ > 0 && last_.has_value()) {
    --freeze_next_;
    ++freezes_;
    clock_.sleep_for(std::chrono::microseconds(requested_settings().exposure_us));
    return *last_;
  }
  Result<hal::Frame> frame = inner_.capture(timeout);
  if (frame.is_ok()) last_ = *frame;
  return frame;
}

}  // namespace wood3d::sim
