// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Lumen components and the run-length scans that measure them: along every
// image line, the chords of each lumen and the wall runs between two
// lumens. A lumen's own measures use only the lines through its central half
// (a quarter of its extent either side of its centroid), where a chord is its
// diameter and a wall run crosses one wall, not a corner.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace wood3d::anatomy {

struct LumenLabels {
  cv::Mat labels;      // CV_32S: -1 outside the coverage, 0 wall, >0 lumen id
  int count = 0;       // ids are 1 .. count-1
  cv::Mat stats;       // cv::connectedComponentsWithStats' rows (CC_STAT_*), by id
  cv::Mat centroids;   // CV_64F, x y per id
  std::vector<std::uint8_t> cut;   // 1: touches the image border or the coverage edge
  std::uint64_t covered_px = 0, lumen_px = 0;
};

// Lumens are 4-connected runs of zero `wall` inside `coverage` (empty: the
// whole image); components below `min_area_px` are made wall.
LumenLabels label_lumens(const cv::Mat& wall, const cv::Mat& coverage, int min_area_px);

// What one direction of scanning found per lumen id. A lumen's diameter is
// the mean of its central chords within a pixel of the longest (a rounded
// lumen's chords shorten away from its widest line); each side's wall is the
// mean of the runs within a pixel of the shortest (off the flat part of the
// wall, or where a neighbour's corner lies across it, a line crosses the
// wall obliquely or runs into a junction, and only lengthens).
struct AxisMeasures {
  std::vector<double> chord;        // px; NaN without a sample
  std::vector<double> double_wall;  // px: the mean of the two sides' walls; NaN without a sample
};

// Runs along x (one line per row) and along y (one line per column).
AxisMeasures scan_along_x(const LumenLabels& lumens);
AxisMeasures scan_along_y(const LumenLabels& lumens);

}  // namespace wood3d::anatomy
