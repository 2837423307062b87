// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The microtome's optional "step complete" output: a short high pulse each
// time a step completes, read from the shared sim::Stage. Lets the station
// wait for the real event instead of a fixed delay, and lets tests show that a
// step that never completes is noticed.
//
// Edges: rising at each completion time, falling `pulse_width` later; the line
// is active high and idle low. Completions closer together than pulse_width
// merge into one longer pulse (the output is still high). Completions before
// the sensor was built are not reported (a kernel does not queue events from
// before a line was requested).
//
// Because the microtome may schedule steps while someone waits here (on
// hal::SteadyClock with several threads), waits sleep in slices of at most
// `poll_interval` and look at the stage again after each slice. On
// sim::VirtualClock that is invisible: time still advances exactly to the
// edge or to the timeout.
//
// Thread-safety: one waiting thread at a time; the stage may be changed from
// other threads. Ownership: borrows the stage, which must outlive the sensor.

#include <string>
#include <vector>

#include "wood3d/hal/edge_input.h"
#include "wood3d/sim/stage.h"

namespace wood3d::sim {

struct StepSensorConfig {
  hal::Nanos pulse_width = std::chrono::milliseconds(5);
  hal::Nanos poll_interval = std::chrono::milliseconds(10);
};

class SimStepSensor final : public hal::EdgeInput {
 public:
  explicit SimStepSensor(Stage& stage, StepSensorConfig config = {});

  // Same contract as sim::SimPedal::wait_edge: past edges at once, a future
  // edge within `timeout` after sleeping until it, else kTimeout after
  // sleeping `timeout`.
  Result<hal::EdgeEvent> wait_edge(hal::Nanos timeout) override;
  Result<bool> read_level() override;
  std::string name() const override { return "sim:step-sensor"; }

  // For tests: the edges the stage implies at present.
  std::vector<hal::EdgeEvent> edges() const;

 private:
  Stage& stage_;
  StepSensorConfig config_;
  hal::Nanos origin_;
  std::size_t next_ = 0;  // first edge not yet returned
};

}  // namespace wood3d::sim
