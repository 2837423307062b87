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

// Sums per lumen id along one direction of scanning.
struct AxisSums {
  std::vector<double> chord_sum;
  std::vector<int> chord_n;
  std::vector<double> wall_sum[2];  // [0]: the wall before the lumen along the scan, [1]: after
  std::vector<int> wall_n[2];
  double chord(int id) const;       // mean chord, px; NaN without a sample
  double double_wall(int id) const; // mean of the two sides' mean wall runs, px; NaN without a sample
};

// Runs along x (one line per row) and along y (one line per column).
AxisSums scan_along_x(const LumenLabels& lumens);
AxisSums scan_along_y(const LumenLabels& lumens);

}  // namespace wood3d::anatomy
