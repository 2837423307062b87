// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The whole simulated bench in one object: specimen, slide plan, stage,
// microtome, step sensor, foot pedal and camera, wired together and handed
// out as hal interfaces. What the daemon's "sim" backend and the
// `wood3d simulate` command build.
//
// Thread-safety: as its parts. Ownership: owns its parts; borrows the clock.

#include <cstdint>
#include <memory>

#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"
#include "wood3d/hal/output_line.h"
#include "wood3d/sim/disturbances.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/sim_camera.h"
#include "wood3d/sim/sim_microtome.h"
#include "wood3d/sim/sim_pedal.h"
#include "wood3d/sim/sim_step_sensor.h"
#include "wood3d/sim/specimen.h"
#include "wood3d/sim/stage.h"

namespace wood3d::sim {

struct SimStationConfig {
  Species species = Species::kSpruce;
  std::uint64_t seed = 1;  // the specimen, the slides and the sensor noise all derive from it
  int width = 1280, height = 1024;
  int already_cut = 0;     // sections cut before this run (resuming a session)
  Disturbances disturbances{};
  PedalScript pedal{};
  MicrotomeConfig microtome{};
  StepSensorConfig step_sensor{};
  SimCameraConfig camera{};
};

class SimStation {
 public:
  SimStation(const SimStationConfig& config, hal::Clock& clock);

  hal::Clock& clock() { return clock_; }
  const Specimen& specimen() const { return *specimen_; }
  SectionPlanner& planner() { return planner_; }
  Stage& stage() { return stage_; }
  SimCamera& camera() { return camera_; }
  SimPedal& pedal() { return pedal_; }
  SimMicrotome& microtome() { return microtome_; }
  SimStepSensor& step_sensor() { return step_sensor_; }
  const SimStationConfig& config() const { return config_; }

 private:
  SimStationConfig config_;
  hal::Clock& clock_;
  std::unique_ptr<Specimen> specimen_;
  SectionPlanner planner_;
  Stage stage_;
  SimMicrotome microtome_;
  SimStepSensor step_sensor_;
  SimPedal pedal_;
  SimCamera camera_;
};

}  // namespace wood3d::sim
