// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The segment stage of SectionPipeline: the section cut into wall and
// lumen in the reference frame, with its own threshold. Private to the
// pipeline library; SectionPipeline's members for it are in segment.cpp.

#include <opencv2/core/mat.hpp>

#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/pipeline/threshold.h"

namespace wood3d::pipeline::stages {

struct Segmentation {
  cv::Mat mask;         // CV_8UC1, 255 wall / 0 lumen, ROI of the reference frame
  double porosity = 0;  // lumen share of what the section shows (within coverage)
};

// warped8: the section's density x 100 (kDensityToByte) in the reference
// frame, full size; coverage: where its image lies there (ROI, 255);
// cut_in_bytes: Otsu's cut on that scale, `threshold` the same as a density
// for the other methods (thresholder.apply_fixed). A plain cut compares as
// well in hundredths: Otsu needs no float image. The void outside the
// section's image is not lumen: porosity counts only what it shows.
Segmentation segment_reference(const cv::Mat& warped8, const cv::Mat& coverage, cv::Rect roi, ThresholdMethod method,
                               double cut_in_bytes, double threshold, const Thresholder& thresholder);

}  // namespace wood3d::pipeline::stages
