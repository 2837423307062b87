// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_station.h"

#include "wood3d/sim/random.h"

namespace wood3d::sim {

SimStation::SimStation(const SimStationConfig& config, hal::Clock& clock)
    : config_(config),
      clock_(clock),
      specimen_(make_specimen(config.species, config.seed)),
      planner_(stream_seed(config.seed, 0x534C49444553ull), config.disturbances, config.width, config.height),
      stage_(clock, config.already_cut),
      microtome_(stage_, config.microtome),
      step_sensor_(stage_, config.step_sensor),
      pedal_(config.pedal, clock),
      camera_(*specimen_, planner_, stage_, config.seed, config.camera) {}

}  // namespace wood3d::sim
