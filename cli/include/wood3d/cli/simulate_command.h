// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d simulate`: runs the simulated station through the same hal
// interfaces a real bench uses — a scripted foot pedal with contact bounce,
// the microtome's step pulse, a camera at fixed settings — in virtual time,
// and writes the session with its exact ground truth:
//   DIR/NNNN.png                  the captured sections
//   DIR/truth/NNNN_labels.png     255 = cell wall, 0 = lumen
//   DIR/truth/NNNN_defects.png    255 where a defect corrupts the image (only when there is one)
//   DIR/manifest.json             specimen, settings, disturbances, and per
//                                 section the transforms and conditions
// The same arguments give byte-identical files. DIR appears complete or not
// at all.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/sim/disturbances.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::cli {

struct SimulateOptions {
  sim::Species species = sim::Species::kSpruce;
  int sections = 0;
  std::uint64_t seed = 1;
  std::filesystem::path output;
  bool force = false;
  int width = 1280, height = 1024;
  sim::Disturbances disturbances{};
  int press_interval_ms = 2000;  // virtual time between pedal presses
  bool progress = false;         // a progress line on stderr
};

// Names of the switches in sim::Disturbances accepted by --disable.
const std::vector<std::string>& disturbance_switch_names();
// Turns off the named switches ("noise,defects"); an unknown name is an error
// that lists the valid ones.
Status disable_disturbances(const std::string& list, sim::Disturbances* d);

// The command line as typed, before it is checked.
struct SimulateArgs {
  SimulateOptions options;  // species and disturbances come from the text below
  std::string specimen;     // spruce | walnut | honeycomb
  std::string disable;      // a comma list of disturbance_switch_names()
  bool clean = false;       // every disturbance off
};

// The options the arguments give, or the error that names the argument.
Result<SimulateOptions> simulate_options(const SimulateArgs& args);

Status run_simulate(const SimulateOptions& options);

}  // namespace wood3d::cli
