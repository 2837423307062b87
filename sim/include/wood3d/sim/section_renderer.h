// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Renders one slide as a brightfield image of a safranin-stained section, with
// its exact ground truth. The optics: Beer-Lambert absorption of the stain in
// cell walls (red/magenta) over clear lumens, partial pixel coverage and
// defocus from the specimen's signed distance (an edge blurred by a Gaussian
// is an erf of the distance), lamp gain, white balance and vignetting, then
// the sensor (see SensorModel) and the camera's settings.

#include <cstdint>
#include <memory>

#include "wood3d/base/affine2.h"
#include "wood3d/base/image.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::sim {

// Photon and read noise of the simulated sensor. At the reference exposure
// (Table I), gain 1 and an unobstructed field, the sensor collects
// full_well_electrons; exposure and gain scale signal and noise the way a real
// sensor's do.
struct SensorModel {
  double full_well_electrons = 9000;
  double read_noise_electrons = 6;
  double reference_exposure_us = 248640;
};

struct RenderedSection {
  ImageU8 rgb;          // what the camera delivers
  ImageU8 labels;       // 255 = cell wall, 0 = lumen: the specimen at the pixel centre
  ImageU8 defect_mask;  // 255 where a defect (tear, fold, dust, bubble) corrupts the image
  Affine2 specimen_to_image;
};

struct RenderOptions {
  bool tissue = true;            // false: an empty slide (nothing cut yet)
  bool noise = true;             // sensor noise (Disturbances::noise)
  std::uint64_t noise_seed = 0;  // a fresh seed per exposure
};

// Thread-safety: render() is const and may run on several threads at once.
class SectionRenderer {
 public:
  explicit SectionRenderer(const Specimen& specimen, SensorModel sensor = {});

  void render(const SectionConditions& conditions, const hal::CameraSettings& settings,
              const RenderOptions& options, RenderedSection* out) const;

 private:
  const Specimen& specimen_;
  SensorModel sensor_;
};

}  // namespace wood3d::sim
