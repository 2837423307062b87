// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Colour to one channel that survives illumination and stain drift — the
// WOOD3D paper's main difficulty. The default is the stain density: per
// section, the light that reached the camera where there is no stain is
// estimated as a smooth field per channel (flat field: lamp gain, white
// balance and vignetting all divide out), each pixel's optical density is
// -log(I / I0) per channel, projected on the safranin stain vector (estimated
// on the first section and then tracked), and scaled so that a typical wall
// reads 1. The paper's plain grey conversion is kept as an option.
//
// Thread-safety: one thread; the normaliser carries the tracked stain vector.

#include <array>

#include <opencv2/core/mat.hpp>

#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::pipeline {

struct DensityImage {
  cv::Mat density;        // CV_32FC1: 0 = clear lumen, about 1 = a typical wall
  double wall_level = 0;  // the raw density that was scaled to 1 (stain intensity of this section)
  // Optical density of that typical wall in linear light (wall_level / gamma);
  // 0 when the density is not an optical density (grey mode).
  double wall_od = 0;
  // log of the unstained light per channel (CV_32FC3, 1/4 resolution), the
  // flat field the density was computed against; empty in grey mode.
  cv::Mat log_background;
  // Share of the pixels at the camera's white point in all three channels:
  // lumens brighter than the sensor can record. Their light is cut off, so
  // the flat field reads too dark and thin wall edges pass for lumen; the
  // pipeline then cannot place the half-covered level from this section
  // alone (section_pipeline.cpp).
  double saturated_share = 0;
};

class ColourNormaliser {
 public:
  ColourNormaliser(ColourMode mode, double input_gamma) : mode_(mode), gamma_(input_gamma) {}

  // rgb: CV_8UC3, R G B.
  DensityImage apply(const cv::Mat& rgb);

  // Unit optical-density direction of the stain (R, G, B), once known.
  const std::array<float, 3>& stain_vector() const { return stain_; }

 private:
  void flat_field(const cv::Mat& rgb, cv::Mat* log_background) const;
  ColourMode mode_;
  double gamma_;
  bool have_stain_ = false;
  std::array<float, 3> stain_{0.2f, 0.8f, 0.57f};
};

}  // namespace wood3d::pipeline
