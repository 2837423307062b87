// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Fault injection by forwarding wrappers with switches (the leveldb way): a
// wrapper stands in front of any real or simulated device, forwards every call
// while its switches are off, and turns one kind of call into one kind of
// failure while a switch is on. Production code never asks "am I being
// tested?"; a test stacks a wrapper and flips a switch.
//
// Switches that take a count ("the next n calls") count down as they fire and
// are off at zero; setting 0 turns them off early. Counters of fired faults
// let a test check that the fault it meant to cause actually happened.
//
// Thread-safety: each wrapper is used from one thread at a time, like the
// interface it implements; switches are set from that same thread.
// Ownership: every wrapper borrows the device (and clock) it wraps, which
// must outlive it.

#include <cstdint>
#include <optional>
#include <string>

#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"
#include "wood3d/hal/output_line.h"

namespace wood3d::sim {

// Faults of a digital input: a frozen line, a pedal held down, GPIO errors.
class FaultyEdgeInput final : public hal::EdgeInput {
 public:
  // `active_low` says which edge is a release (rising for an active-low
  // pedal); the clock is what a stuck line's wait sleeps on.
  FaultyEdgeInput(hal::EdgeInput& inner, hal::Clock& clock, bool active_low = true);

  // While stuck the line is frozen: wait_edge() sleeps its whole timeout and
  // returns kTimeout, read_level() returns the level at the moment it got
  // stuck, and edges of the inner line that happen meanwhile are lost (they
  // are drained from the inner input, so un-sticking does not replay them).
  void stuck(bool on);
  // A pedal held down: release edges are swallowed, and once a press edge has
  // passed, read_level() reports the active level until the switch is off.
  // Turning it off while held and the inner line is idle lets the pedal go:
  // the next wait_edge() returns a release edge stamped at that moment, so
  // the edge sequence alternates again.
  void drop_releases(bool on);
  // The next `n` calls of wait_edge() or read_level() fail at once with
  // `code` (a GPIO error), without touching the inner line.
  void fail_next(int n, ErrorCode code = ErrorCode::kDevice);

  Result<hal::EdgeEvent> wait_edge(hal::Nanos timeout) override;
  Result<bool> read_level() override;
  std::string name() const override { return "faulty(" + inner_.name() + ")"; }

  int edges_lost_while_stuck() const { return lost_; }
  int releases_dropped() const { return dropped_; }
  int failures_fired() const { return failures_; }

 private:
  // Pulls edges the inner line has queued up to now and throws them away.
  void drain_inner();
  bool is_release(const hal::EdgeEvent& e) const {
    return (e.edge == hal::Edge::kRising) == active_low_;
  }

  hal::EdgeInput& inner_;
  hal::Clock& clock_;
  bool active_low_;
  bool stuck_ = false;
  std::optional<Result<bool>> frozen_level_;  // set while stuck_
  bool drop_releases_ = false;
  bool held_ = false;  // a press passed while drop_releases_
  std::optional<hal::EdgeEvent> let_go_;  // the release owed after drop_releases(false)
  int fail_next_ = 0;
  ErrorCode fail_code_ = ErrorCode::kDevice;
  int lost_ = 0;
  int dropped_ = 0;
  int failures_ = 0;
};

// Faults of the microtome's step line: a line that looks driven but reaches
// nothing (a step that never completes), and driver errors.
class FaultyOutputLine final : public hal::OutputLine {
 public:
  FaultyOutputLine(hal::OutputLine& inner, hal::Clock& clock);

  // While on, asserting does not reach the inner line although this line
  // reports success and level() true. Releases always pass, so turning the
  // switch on half-way through a pulse never leaves the microtome asserted.
  void swallow_pulses(bool on) { swallow_ = on; }
  // The next `n` set_level() calls fail with `code`; note that pulse() makes
  // two calls (assert, release).
  void fail_next(int n, ErrorCode code = ErrorCode::kDevice);

  std::string name() const override { return "faulty(" + inner_.name() + ")"; }

  int pulses_swallowed() const { return swallowed_; }
  int failures_fired() const { return failures_; }

 protected:
  Status do_set_level(bool asserted) override;

 private:
  hal::OutputLine& inner_;
  bool swallow_ = false;
  int fail_next_ = 0;
  ErrorCode fail_code_ = ErrorCode::kDevice;
  int swallowed_ = 0;
  int failures_ = 0;
};

// Faults of a camera: timeouts, dropped frames, frozen frames. The hooks
// forward to the inner camera's public methods, so its own checks and state
// still apply.
//
// When several switches are on, one capture fires at most one of them, in
// the order timeout, drop, freeze.
class FaultyCamera final : public hal::Camera {
 public:
  FaultyCamera(hal::Camera& inner, hal::Clock& clock);

  // The next `n` captures sleep their timeout and return kTimeout without a
  // frame; the inner camera is not asked. restart() does not reset the
  // count, so a test can show how many restarts a bounded retry needs.
  void timeout_next(int n) { timeout_next_ = n; }
  // In each of the next `n` captures the inner camera delivers one frame
  // that is thrown away, then the next one is delivered: its sequence number
  // jumps by one (a dropped frame).
  void drop_next(int n) { drop_next_ = n; }
  // The next `n` captures deliver the last delivered frame again, identical
  // pixels and metadata (a frozen frame), after sleeping the configured
  // exposure. The inner camera is not asked. Until a frame has been delivered
  // there is nothing to freeze and the switch waits.
  void freeze_next(int n) { freeze_next_ = n; }
  // All switches off.
  void clear() { timeout_next_ = drop_next_ = freeze_next_ = 0; }

  std::string name() const override { return "faulty(" + inner_.name() + ")"; }

  int timeouts_fired() const { return timeouts_; }
  int drops_fired() const { return drops_; }
  int freezes_fired() const { return freezes_; }

 protected:
  Status do_configure(const hal::CameraSettings& settings) override { return inner_.configure(settings); }
  Status do_start() override { return inner_.start(); }
  void do_stop() override { inner_.stop(); }
  Result<hal::Frame> do_capture(hal::Nanos timeout) override;

 private:
  hal::Camera& inner_;
  hal::Clock& clock_;
  int timeout_next_ = 0;
  int drop_next_ = 0;
  int freeze_next_ = 0;
  int timeouts_ = 0;
  int drops_ = 0;
  int freezes_ = 0;
  std::optional<hal::Frame> last_;  // the last frame delivered
};

}  // namespace wood3d::sim
