// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Lumens of a segmented section: connected lumen regions, their boundaries
// (the paper's contours) and ids that stay with a lumen from section to
// section. A lumen keeps the id of the previous section's lumen under its
// centroid when that lumen is of comparable size; otherwise it gets a new id.
// Lumens touching the section edge are tracked like any other.
//
// Thread-safety: one thread; the tracker carries the previous labels.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::pipeline {

class LumenTracker {
 public:
  struct Outcome {
    cv::Mat labels;  // CV_32SC1, 0 = wall; empty unless asked for
    std::vector<LumenContour> contours;
    int kept = 0;    // lumens that kept an id from the previous section
    int born = 0;    // lumens with a new id
  };
  // mask: CV_8UC1, 255 wall / 0 lumen. The label image is a fresh 4-byte
  // image per section (the tracker itself keeps lumens as runs), so it is
  // drawn only on request.
  Outcome track(const cv::Mat& mask, bool with_contours = true, bool with_labels = true);

 private:
  // The 4-connected lumen components of a mask, found on horizontal runs of
  // lumen pixels: component 0 is the walls, 1..n the lumens in raster order
  // of their first pixel (the order cv::connectedComponents numbers them in).
  struct Run {
    int y, x0, x1;  // [x0, x1) in row y
  };
  struct Components {
    std::vector<Run> runs;                   // in raster order
    std::vector<int> row_start;              // runs of row y: [row_start[y], row_start[y + 1])
    std::vector<int> parent;                 // union-find over runs
    std::vector<int> run_component;          // by run
    std::vector<int> run_id;                 // by run: the tracked id
    std::vector<int> area;                   // by component, pixels
    std::vector<std::int64_t> sum_x, sum_y;  // by component: sums of pixel coordinates
  };
  static void label(const cv::Mat& mask, Components* out);
  // Tracked id of the lumen at (x, y) of a labelled section; 0 on a wall.
  static int id_at(const Components& c, int x, int y);

  // The current and the previous section, swapped after each: kept so that
  // labelling allocates nothing once warm (fresh pages cost more than the
  // labelling itself).
  Components current_, previous_;
  std::vector<int> previous_area_;  // by id
  int next_id_ = 1;
};

}  // namespace wood3d::pipeline
