// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Lumens of a segmented section: connected lumen regions, their boundaries
// (the paper's contours) and ids that stay with a lumen from section to
// section. A lumen keeps the id of the previous section's lumen under its
// centroid when that lumen is of comparable size; otherwise it gets a new id.
// Lumens touching the section edge are tracked like any other.
//
// Thread-safety: one thread; the tracker carries the previous labels.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::pipeline {

class LumenTracker {
 public:
  struct Outcome {
    cv::Mat labels;  // CV_32SC1, 0 = wall
    std::vector<LumenContour> contours;
    int kept = 0;    // lumens that kept an id from the previous section
    int born = 0;    // lumens with a new id
  };
  // mask: CV_8UC1, 255 wall / 0 lumen.
  Outcome track(const cv::Mat& mask, bool with_contours = true);

 private:
  cv::Mat previous_;
  std::vector<int> previous_area_;  // by id
  int next_id_ = 1;
};

}  // namespace wood3d::pipeline
