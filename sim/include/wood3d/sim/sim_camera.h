// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The simulated camera: a hal::Camera that images whatever slide the stage
// holds (an empty slide before the first cut) by rendering it from the
// specimen, with the slide's disturbances and the camera's settings. It
// applies every setting "in hardware", so nothing is left for software.
// Capturing takes the exposure time plus readout on the station's Clock.
//
// Thread-safety: as hal::Camera (one thread at a time).

#include <cstdint>
#include <optional>
#include <string>

#include "wood3d/hal/camera.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"
#include "wood3d/sim/stage.h"

namespace wood3d::sim {

struct SimCameraConfig {
  SensorModel sensor{};
  hal::Nanos readout{std::chrono::milliseconds(40)};
  bool noise = true;
};

// What was really under the objective for one delivered frame.
struct FrameTruth {
  std::uint64_t sequence = 0;
  bool tissue = false;              // false: empty slide, nothing cut yet
  SectionConditions conditions;     // meaningful when tissue
  Affine2 specimen_to_image;
  ImageU8 labels;                   // 255 wall, 0 lumen
  ImageU8 defect_mask;              // 255 where a defect corrupts the image
};

class SimCamera final : public hal::Camera {
 public:
  // Borrows everything; all must outlive the camera.
  SimCamera(const Specimen& specimen, SectionPlanner& planner, const Stage& stage, std::uint64_t seed,
            SimCameraConfig config = {});

  std::string name() const override;
  // Ground truth of the most recent frame delivered (nullopt before the first).
  const std::optional<FrameTruth>& last_truth() const { return truth_; }

 protected:
  Status do_configure(const hal::CameraSettings& settings) override;
  Status do_start() override;
  void do_stop() override;
  Result<hal::Frame> do_capture(hal::Nanos timeout) override;

 private:
  const Specimen& specimen_;
  SectionPlanner& planner_;
  const Stage& stage_;
  std::uint64_t seed_;
  SimCameraConfig config_;
  SectionRenderer renderer_;
  hal::CameraSettings settings_{};
  std::uint64_t sequence_ = 0;
  std::optional<FrameTruth> truth_;
};

}  // namespace wood3d::sim
