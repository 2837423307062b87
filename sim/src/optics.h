// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Internal pieces of the renderer: the stain's optics, the defects painter and
// the sensor response, each in its own file.

#include <cstdint>
#include <vector>

#include "wood3d/base/image.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::sim {

// Optical densities (log10 would be customary; these are natural-log
// absorbances) of a safranin-stained lignified wall, of the lumen (mountant,
// out-of-focus material) and of bare glass, per R, G, B.
inline constexpr float kWallAbsorbance[3] = {0.45f, 1.80f, 1.35f};
inline constexpr float kLumenAbsorbance[3] = {0.03f, 0.03f, 0.03f};
inline constexpr float kGlassAbsorbance[3] = {0.01f, 0.01f, 0.01f};

// The image before the sensor, one plane per quantity, row-major.
struct OpticalImage {
  int width = 0, height = 0;
  std::vector<float> coverage;   // wall fraction of each pixel after defocus, 0..1
  std::vector<std::uint8_t> tissue;  // 0 where the tissue is torn away
  std::vector<float> factor;     // extra transmission per pixel and channel (defects); empty = 1
  void ensure_factor() {
    if (factor.empty()) factor.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3, 1.0f);
  }
};

// Paints the section's defects into the optical image and the defect mask.
// `slice` and `image_to_specimen` serve the fold, which shows a flap of the
// section laid over itself.
void paint_defects(const std::vector<Defect>& defects, const SpecimenSlice& slice,
                   const Affine2& image_to_specimen, const SectionDistortion& distortion, double px_per_um, double sigma_px, OpticalImage& optical,
                   ImageU8& defect_mask);

// Coverage of a pixel whose centre lies d pixels inside the wall, for an edge
// blurred with `sigma_px`: a table of the normal CDF.
class CoverageTable {
 public:
  explicit CoverageTable(double sigma_px);
  float operator()(float d_px) const {
    const float i = (d_px + kRange) * kStepsPerPx;
    if (i <= 0) return 0.0f;
    if (i >= static_cast<float>(table_.size() - 1)) return 1.0f;
    return table_[static_cast<std::size_t>(static_cast<int>(i + 0.5f))];  // float to int is one instruction; to size_t it is not
  }

 private:
  static constexpr float kRange = 8.0f;
  static constexpr float kStepsPerPx = 32.0f;
  std::vector<float> table_;
};

// Turns transmitted light into the camera's 8-bit RGB under `settings`.
void expose(const OpticalImage& optical, const SectionConditions& conditions, const hal::CameraSettings& settings,
            const SensorModel& sensor, bool noise, std::uint64_t noise_seed, ImageU8& rgb);

}  // namespace wood3d::sim
