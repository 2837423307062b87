// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What goes wrong between sections on a real bench, each switchable, with the
// ranges the pipeline must survive (issue: "up to 100 px and 3°, scale
// 0.98-1.02, illumination ±20 %"). Defaults are all on.

namespace wood3d::sim {

struct Disturbances {
  // Placement of the section on the slide. Each section's pose stays within
  // these limits, and so does the change from one section to the next.
  bool motion = true;
  double max_shift_px = 100.0;
  double max_rotation_deg = 3.0;
  double min_scale = 0.98, max_scale = 1.02;  // swelling / shrinkage

  bool illumination = true;       // lamp gain per section, ±range
  double illumination_range = 0.20;
  bool stain = true;              // safranin uptake per section, ±range
  double stain_range = 0.20;
  bool white_balance = true;      // colour shift per channel, ±range
  double white_balance_range = 0.08;
  bool vignetting = true;         // light fall-off to the corners (fixed optics)
  double vignetting_corner_loss = 0.20;
  bool noise = true;              // shot and read noise of the sensor
  bool defocus = true;            // Gaussian blur per section, sigma in pixels
  double min_defocus_px = 0.4, max_defocus_px = 1.3;

  // The section as cut and mounted is not the block face moved rigidly
  // (distortion.h): compression across the cut, waviness, wrinkles and
  // stretching around tears, drawn per section.
  bool distortion = true;
  double max_compression = 0.08;        // fraction lost along the knife's travel, uniform 0..max
  double max_wave_amplitude_px = 10.0;  // the largest wave's amplitude (long waves)
  double wave_amplitude_per_wavelength = 0.016;  // caps short waves: strain <= 2 pi x this
  double min_wavelength_px = 100.0, max_wavelength_px = 1000.0;
  int waves = 3;
  double wrinkle_rate = 0.3;            // probability of a wrinkle per section
  double max_wrinkle_amplitude_px = 4.0;

  // Rare defects, probability per section.
  bool defects = true;
  double torn_rate = 0.015;
  double fold_rate = 0.01;
  double dust_rate = 0.05;
  double bubble_rate = 0.015;
  double missing_rate = 0.01;   // a section lost: the next image skips one z
  double repeated_rate = 0.01;  // the same section imaged again

  // Everything off: a perfectly placed, evenly lit, noise-free stack.
  static Disturbances none() {
    Disturbances d;
    d.motion = d.illumination = d.stain = d.white_balance = false;
    d.vignetting = d.noise = d.defocus = d.defects = d.distortion = false;
    return d;
  }
};

}  // namespace wood3d::sim
