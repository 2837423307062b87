// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The resample stage: the whole map of a section into the reference frame
// (affine, then field), as resampling uses it, and where the section's
// image lies there. Its tables are kept from one section to the next: on a
// virtual machine a fresh 10 MB of page faults costs more than filling them.
// Private to the pipeline library.

#include <opencv2/core/mat.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::pipeline::stages {

struct Resampler {
  Affine2 affine;
  bool has_field = false;
  cv::Mat source, map1, map2;  // the field's backward map and its fixed-point remap tables
  cv::Mat coverage;            // CV_8U, full reference size: where the section's image lies

  // The map of r (to_reference, field) for images of `size`.
  void set(const SectionResult& r, cv::Size size);
  // `image` (the section's size) into the reference frame; `outside` where
  // the section's image does not reach.
  void warp(const cv::Mat& image, cv::Mat& out, const cv::Scalar& outside = cv::Scalar::all(0)) const;
};

}  // namespace wood3d::pipeline::stages
