// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// SectionPipeline's state between sections, shared by its stages' files
// (pipeline/src/stages/). Private to the pipeline library.

#include <algorithm>
#include <memory>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "stages/resample.h"
#include "wood3d/pipeline/anomalies.h"
#include "wood3d/pipeline/colour.h"
#include "wood3d/pipeline/elastic.h"
#include "wood3d/pipeline/lumens.h"
#include "wood3d/pipeline/registration.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/pipeline/threshold.h"

namespace wood3d::pipeline {

struct SectionPipeline::State {
  explicit State(const PipelineConfig& c)
      : colour(c.colour, c.input_gamma),
        thresholder(c.threshold),
        window(std::max(1, c.elastic.window_sections)),
        shape(std::max(1, c.elastic.window_sections), std::max(1, c.elastic.shape_sections)) {}
  ColourNormaliser colour;
  AnomalyDetector anomalies;
  Thresholder thresholder;
  LumenTracker lumens;
  cv::Size size;
  cv::Rect roi;
  int pushed = 0;
  // Registration: the last good section and the keyframe, with their maps
  // into the reference frame.
  std::shared_ptr<RegistrationTemplate> previous, keyframe;
  std::shared_ptr<RegistrationTemplate> candidate;  // this section's, until it is judged
  Affine2 previous_to_ref, keyframe_to_ref;
  DisplacementField previous_field;  // the last good section's field as given (the tear test's whole map)
  int keyframe_index = 0;
  WindowReference window;      // the last good sections as registered: the elastic stage's reference
  cv::Mat window_mean, window_valid;  // its mean, kept between sections (as the buffers below)
  std::unique_ptr<ElasticTemplate> elastic;  // its buffers are reused
  StackShape shape;                          // the stack's shape: fields are given relative to its mean
  stages::Resampler resample;
  cv::Mat density8, warped8, registered_reg;
  cv::Mat previous_raw_mask;   // as captured, for the unregistered continuity
  cv::Mat previous_good_wall;  // the last good section as captured, quarter_wall() (the tear test)
  cv::Mat previous_ref_mask;   // last good section in the reference frame (ROI)
  cv::Mat previous_coverage;   // where that section's image lies in the reference frame (ROI)
  std::optional<Volume> volume;
};

}  // namespace wood3d::pipeline
