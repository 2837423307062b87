// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The box-counting (Minkowski-Bouligand) dimension of a set of pixels or
// voxels: N(s), the number of boxes of s x s (x s) on a grid anchored at the
// origin that hold a pixel/voxel of the set, for s = 1, 2, 4, ... until one
// box covers everything; D = the slope of log N against log(1/s), fitted by
// least squares over the fit range. The default fit range runs from 2 to the
// largest power of two below the smallest extent (at least two boxes along
// every axis); boxes are square/cubic in pixels/voxels, not in µm.
//
// Thread-safety: pure functions.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace wood3d::anatomy {

struct BoxCountOptions {
  int fit_min = 2;  // smallest box size fitted (a power of two)
  int fit_max = 0;  // largest; 0: the largest power of two below the smallest extent
};

struct BoxCounting {
  std::vector<int> sizes;             // 1, 2, 4, ... (pixels/voxels)
  std::vector<std::uint64_t> counts;  // N(s)
  int fit_min = 0, fit_max = 0;       // the fit range used
  double dimension = 0;               // NaN: fewer than two sizes in the range, or an empty set
  double r2 = 0;                      // of the log-log fit
};

// `set`: CV_8UC1, nonzero = in the set.
BoxCounting box_counting_2d(const cv::Mat& set, const BoxCountOptions& options = {});
// `voxels`: width x height x depth, x fastest; voxels equal to `label` are the set.
BoxCounting box_counting_3d(const std::uint8_t* voxels, int width, int height, int depth, std::uint8_t label,
                            const BoxCountOptions& options = {});

}  // namespace wood3d::anatomy
