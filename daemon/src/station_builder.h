// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The station a session runs on, built from the config: the simulated
// bench, real GPIO (libgpiod) and a real camera (V4L2), or a mix (a real
// camera with the simulated pedal, to try a camera on the bench). The parts
// are owned here and handed out as hal interfaces.
#include <memory>
#include <vector>

#include "daemon_config.h"
#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"
#include "wood3d/hal/output_line.h"
#include "wood3d/sim/faults.h"
#include "wood3d/sim/sim_station.h"

namespace wood3d::daemon {

struct Station {
  std::unique_ptr<hal::Clock> clock;
  std::unique_ptr<sim::SimStation> sim;            // when anything is simulated
  std::unique_ptr<sim::FaultyCamera> faulty;       // around the simulated camera, when faults are configured
  std::vector<std::shared_ptr<void>> owned;        // real backends' objects
  hal::Camera* camera = nullptr;
  hal::EdgeInput* pedal = nullptr;
  hal::OutputLine* microtome = nullptr;
  hal::EdgeInput* step_complete = nullptr;         // may stay null
  bool scripted = false;                           // the pedal is the simulated script
  int microtome_steps() const;                     // this run's pulses (simulated microtome), -1 if unknown
};

// `already_cut`: sections the block has given so far (a resumed session).
// `species`: what the simulated specimen is.
Result<std::unique_ptr<Station>> build_station(const DaemonConfig& config, int already_cut, sim::Species species);

}  // namespace wood3d::daemon
