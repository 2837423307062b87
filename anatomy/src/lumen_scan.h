// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Lumen components as runs, and the run-length scans that measure them.
// Every image row and every column is held as its runs of lumen (id > 0)
// and of void (outside the coverage, id -1); what lies between is wall. The
// components are 4-connected (run overlap between rows); no label image is
// made. Along every line the scans see each lumen's chords and the wall runs
// between two lumens. A lumen's own measures use only the lines through its
// central half (a quarter of its extent either side of its centroid), where
// a chord is its diameter and a wall run crosses one wall, not a corner.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace wood3d::anatomy {

struct Run {
  int begin, end;  // [begin, end) along the line
  int id;          // > 0 lumen, -1 void
};

// The runs of every line: line k's are runs[first[k]] .. runs[first[k + 1] - 1], in order.
struct Lines {
  std::vector<Run> runs;
  std::vector<int> first;
};

struct LumenLabels {
  int width = 0, height = 0;
  Lines rows, columns;  // rows: runs along x per y; columns: runs along y per x
  int count = 0;        // ids are 1 .. count-1
  std::vector<int> area, left, top, right, bottom;  // px; bounding box inclusive
  std::vector<double> cx, cy;                        // centroids, px
  std::vector<std::uint8_t> cut;  // 1: touches the image border or the coverage edge
  // px: how long a cut lumen's cut is, the distance between the farthest-apart
  // of its pixels on the image border or beside the void (+ 1, so that a cut
  // along n pixels of a border is n long); 0 when not cut.
  std::vector<double> cut_length;
  std::uint64_t covered_px = 0, lumen_px = 0;
};

// Lumens are 4-connected zero pixels of `wall` inside `coverage` (empty: the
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
