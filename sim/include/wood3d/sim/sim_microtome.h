// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The simulated microtome's step input: a pulse on this line cuts one section
// and moves it under the objective, which takes `step_time`. The microtome
// ignores pulses shorter than `min_pulse_width` (its input filter), so a
// glitch on the wire does not cut.
//
// When the step starts: a real microtome acts on the asserting edge it sees,
// once its input filter has accepted the pulse, not on the release. So a
// step starts at assert + min_pulse_width and completes step_time later,
// whatever the pulse's total width. The stage is told at release, when the
// pulse is known to have been long enough; with pulses of milliseconds and
// steps of hundreds of milliseconds nobody can observe the difference, except
// that a pulse held longer than step_time shows its step only at release.
//
// Thread-safety: one thread at a time (hal::OutputLine's contract).
// Ownership: borrows the stage (and through it the clock), which must outlive
// the microtome.

#include <cstdint>
#include <string>
#include <vector>

#include "wood3d/hal/output_line.h"
#include "wood3d/sim/stage.h"

namespace wood3d::sim {

struct MicrotomeConfig {
  hal::Nanos step_time = std::chrono::milliseconds(400);
  hal::Nanos min_pulse_width = std::chrono::milliseconds(1);
};

class SimMicrotome final : public hal::OutputLine {
 public:
  SimMicrotome(Stage& stage, MicrotomeConfig config = {});

  std::string name() const override { return "sim:microtome"; }

  // For tests: every complete pulse (assert then release) seen, accepted or
  // not, and the widths in the same order.
  int pulse_count() const { return static_cast<int>(widths_.size()); }
  const std::vector<hal::Nanos>& pulse_widths() const { return widths_; }
  // Pulses that were too short to step.
  int rejected_pulses() const { return rejected_; }
  const MicrotomeConfig& config() const { return config_; }

 protected:
  Status do_set_level(bool asserted) override;

 private:
  Stage& stage_;
  MicrotomeConfig config_;
  bool asserted_ = false;
  hal::Nanos asserted_at_{0};
  std::vector<hal::Nanos> widths_;
  int rejected_ = 0;
};

}  // namespace wood3d::sim
