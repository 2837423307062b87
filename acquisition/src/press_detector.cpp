// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/acquisition/press_detector.h"

#include <algorithm>
#include <string>
#include <utility>

namespace wood3d::acquisition {

namespace {

std::string ms(hal::Nanos t) {
  return std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(t).count()) + " ms";
}

}  // namespace

PressDetector::PressDetector(hal::EdgeInput& input, hal::Clock& clock, PressDetectorConfig config)
    : input_(input), clock_(clock), config_(config) {
  // Negative windows mean nothing; zero is allowed (no debounce at all).
  config_.confirm = std::max(config_.confirm, hal::Nanos::zero());
  config_.hold_off = std::max(config_.hold_off, hal::Nanos::zero());
  // Learn the level before any edge is queued behind our back, so that queued
  // edges are judged against the level they started from. On failure the
  // first wait_press() tries again and reports the error.
  (void)learn_initial_level();
}

Result<hal::EdgeEvent> PressDetector::next_edge(hal::Nanos deadline) {
  if (pending_.has_value()) {
    if (pending_->timestamp <= deadline) return *std::exchange(pending_, std::nullopt);
    return timeout_error("no edge before the deadline");  // deadline already past
  }
  const hal::Nanos left = deadline - clock_.now();
  Result<hal::EdgeEvent> e = input_.wait_edge(std::max(left, hal::Nanos::zero()));
  if (!e.is_ok()) {
    // An input that gives up early must not make us spin or decide early.
    if (e.status().code() == ErrorCode::kTimeout) clock_.sleep_until(deadline);
    return e.status();
  }
  if (e->timestamp > deadline) {
    pending_ = *e;
    return timeout_error("no edge before the deadline");
  }
  return e;
}

Result<bool> PressDetector::settles(const hal::EdgeEvent& first) {
  const bool target = is_active(first);
  const hal::Nanos window_end = first.timestamp + config_.confirm;
  bool active = target;
  while (true) {
    Result<hal::EdgeEvent> e = next_edge(window_end);
    if (!e.is_ok()) {
      if (e.status().code() == ErrorCode::kTimeout) break;
      return e.status();
    }
    ++discarded_;
    active = is_active(*e);
  }
  if (active != target) return false;
  // No later edge has been seen, so the present level must still be the one
  // the edges imply; reading it catches an edge the input lost.
  if (!pending_.has_value()) {
    clock_.sleep_until(window_end);
    Result<bool> level = input_.read_level();
    if (!level.is_ok()) return level.status();
    const bool active_now = *level != config_.active_low;
    if (active_now != target) return false;
  }
  return true;
}

Status PressDetector::learn_initial_level() {
  Result<bool> level = input_.read_level();
  if (!level.is_ok()) return level.status();
  if (*level != config_.active_low) {
    // Held before we looked: not a press we saw start. Wait for its release.
    state_ = State::kPressed;
    press_start_ = clock_.now();
  } else {
    state_ = State::kReleased;
  }
  return Status::ok();
}

Result<bool> PressDetector::wait_release(hal::Nanos deadline) {
  while (true) {
    const hal::Nanos stuck_at = press_start_ + config_.max_hold;
    const hal::Nanos limit = state_ == State::kPressed ? std::min(deadline, stuck_at) : deadline;
    Result<hal::EdgeEvent> e = next_edge(limit);
    if (!e.is_ok()) {
      if (e.status().code() != ErrorCode::kTimeout) return e.status();
      if (state_ == State::kPressed && clock_.now() >= stuck_at) {
        state_ = State::kStuck;
        return Status(ErrorCode::kUnavailable, "pedal " + input_.name() + " held down for more than " +
                                                   ms(config_.max_hold) + ": stuck or held");
      }
      return timeout_error("pedal " + input_.name() + " not released within the wait");
    }
    if (e->timestamp < press_start_ + config_.hold_off || is_active(*e)) {
      ++discarded_;
      continue;
    }
    Result<bool> released = settles(*e);
    if (!released.is_ok()) return released.status();
    if (*released) {
      state_ = State::kReleased;
      return true;
    }
    ++discarded_;
  }
}

Result<Press> PressDetector::wait_press(hal::Nanos timeout) {
  const hal::Nanos deadline = clock_.now() + std::max(timeout, hal::Nanos::zero());
  if (state_ == State::kUnknown) WOOD3D_RETURN_IF_ERROR(learn_initial_level());
  while (true) {
    if (held()) {
      Result<bool> released = wait_release(deadline);
      if (!released.is_ok()) {
        if (released.status().code() == ErrorCode::kTimeout)
          return timeout_error("no pedal press within " + ms(timeout) + " (pedal still held)");
        return released.status();
      }
    }
    Result<hal::EdgeEvent> e = next_edge(deadline);
    if (!e.is_ok()) {
      if (e.status().code() == ErrorCode::kTimeout) return timeout_error("no pedal press within " + ms(timeout));
      return e.status();
    }
    if (!is_active(*e)) {
      ++discarded_;
      continue;
    }
    Result<bool> confirmed = settles(*e);
    if (!confirmed.is_ok()) return confirmed.status();
    if (!*confirmed) {
      ++discarded_;
      continue;
    }
    state_ = State::kPressed;
    press_start_ = e->timestamp;
    ++presses_;
    return Press{e->timestamp, clock_.now()};
  }
}

}  // namespace wood3d::acquisition
