// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// One turn of the station: a pedal press -> a microtome step pulse -> wait for
// the step (its step-complete signal, or a settle time) -> a capture at the
// fixed settings, retried after a camera restart when it times out. Every
// piece is a hal interface, so the same cycle drives the simulated station and
// a real one. The session state machine (storage, verification, recovery) is
// built on top of it.
//
// Thread-safety: one thread at a time. Ownership: borrows everything.

#include <functional>
#include <optional>

#include "wood3d/acquisition/press_detector.h"
#include "wood3d/base/status.h"
#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"
#include "wood3d/hal/frame.h"
#include "wood3d/hal/output_line.h"

namespace wood3d::acquisition {

struct CaptureCycleConfig {
  hal::Nanos step_pulse = std::chrono::milliseconds(20);
  // Without a step-complete input: how long after the pulse the section is
  // cut, placed and still. With one: how long to wait for it at most.
  hal::Nanos settle = std::chrono::milliseconds(600);
  hal::Nanos capture_timeout = std::chrono::seconds(2);
  int capture_attempts = 3;  // a timeout restarts the camera and tries again
};

struct CycleOutcome {
  Press press;
  hal::Nanos step_at{0};        // when the step pulse started
  hal::Nanos step_done_at{0};   // step-complete edge, or end of the settle time
  hal::Frame frame;
  int attempts = 1;             // captures it took
};

class CaptureCycle {
 public:
  // `step_complete` may be null: then the cycle waits `settle` after the pulse.
  CaptureCycle(PressDetector& pedal, hal::OutputLine& microtome, hal::Camera& camera, hal::Clock& clock,
               hal::EdgeInput* step_complete, CaptureCycleConfig config = {});

  // Waits up to `press_timeout` for a press, then steps and captures.
  // kTimeout: no press. Any other error names the stage that failed.
  // `before_step`, when given, runs between the press and the step pulse
  // (the session records the cut there); its error ends the cycle before
  // anything moves.
  using BeforeStep = std::function<Status(const Press&)>;
  Result<CycleOutcome> run_once(hal::Nanos press_timeout, const BeforeStep& before_step = {});

  // The capture part alone, with the same timeout, restart and retry: for
  // taking a section again when its first frame failed verification.
  Result<hal::Frame> capture_again(int* attempts) { return capture_with_retries(attempts); }

  // Camera restarts after timeouts, over the cycle's life.
  int restarts() const { return restarts_; }

  // Where the last run_once stopped: kDone when it succeeded. The session
  // tells a microtome fault (it ends the session) from a camera fault (the
  // section is recorded as cut, not imaged) by this, not by the message.
  enum class Stage { kPress, kBeforeStep, kStep, kStepComplete, kCapture, kDone };
  Stage last_stage() const { return stage_; }

 private:
  Result<hal::Nanos> wait_for_step(hal::Nanos pulse_start);
  Result<hal::Frame> capture_with_retries(int* attempts);

  PressDetector& pedal_;
  hal::OutputLine& microtome_;
  hal::Camera& camera_;
  hal::Clock& clock_;
  hal::EdgeInput* step_complete_;
  CaptureCycleConfig config_;
  int restarts_ = 0;
  Stage stage_ = Stage::kDone;
};

}  // namespace wood3d::acquisition
