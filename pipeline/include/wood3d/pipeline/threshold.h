// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Thresholding as the WOOD3D paper defines it, and better.
// - Otsu (paper Eq. 6): the threshold maximising the between-class variance
//   p1 p2 (mu1 - mu2)^2 of a histogram.
// - The binary filter (Eqs. 3, 7-9): structure where Th1 < w < Th2, on the
//   paper's intensity scale where walls are dark. Automatic limits: Th1 = 0,
//   Th2 = mean + k * sigma. The paper's Eq. 9 leaves the 1/N out from under
//   the root, which makes Th2 grow with the image size; we use the standard
//   deviation (1/N inside the root), which is what the paper's text ("mean
//   value and covariance") describes.
// - Sauvola: a local threshold m (1 + k (s / R - 1)) for uneven light.
// Thresholds are smoothed over consecutive sections so they do not flicker.
//
// Values are "wall density" images (CV_32FC1, walls high); the binary filter
// works on 1 - density, its intensity scale.

#include <deque>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::pipeline {

// Otsu's threshold of the values in [lo, hi] over `bins` equal bins: the
// upper edge of the last bin of the lower class.
double otsu_threshold(const std::vector<float>& values, double lo, double hi, int bins);
// The same from a histogram (counts per bin over [lo, hi]).
double otsu_threshold_from_histogram(const std::vector<double>& counts, double lo, double hi);
// Otsu over bins whose values are given (monotone in the bin index): the
// index of the last bin of the lower class.
int otsu_split(const std::vector<double>& counts, const std::vector<double>& values);

struct BinaryLimits {
  double th1 = 0, th2 = 0;  // on the intensity scale (1 - density)
};
// Paper Eqs. 7-9 with the 1/N choice above.
BinaryLimits binary_limits(const cv::Mat& density, std::optional<double> th1, std::optional<double> th2, double k);

// Thresholds each section of a stack (the paper's prefiltering when applied
// before registration). Thread-safety: one thread.
class Thresholder {
 public:
  explicit Thresholder(ThresholdConfig config) : config_(config) {}

  struct Outcome {
    cv::Mat mask;          // CV_8UC1, 255 = wall
    double raw = 0;        // this section's own threshold (Otsu / Th2 / Sauvola k)
    double smoothed = 0;   // after the running mean: the one applied
  };
  // Computes this section's threshold, smooths it with the previous ones (when
  // `remember` is true it joins the history) and applies it. With wall_od > 0
  // Otsu runs on the linear transmission exp(-density * wall_od), where a
  // pixel half covered by wall lies half way between wall and lumen; on the
  // density itself (a logarithm) the split would thin every wall.
  Outcome apply(const cv::Mat& density, double wall_od = 0, bool remember = true);
  // Applies a given threshold without touching the history.
  cv::Mat apply_fixed(const cv::Mat& density, double threshold) const;

 private:
  double own_threshold(const cv::Mat& density, double wall_od) const;
  ThresholdConfig config_;
  std::deque<double> history_;
};

// Morphological clean-up: opening then closing with a disc of `radius` px.
void clean_mask(cv::Mat& mask, int radius);

// Matching a clipped section's threshold to its neighbour's walls. With its
// lumens at the white point, a section's own threshold is off (colour.h):
// the cut c (density in 1/100) at which `density8 > c` covers, inside
// `where`, the share of pixels that `wall` (255 = wall) covers there. A cut
// per tile of a 4 x 4 grid, the quarter highest and lowest left out (a tear
// or a fold must not move the match), the match made on the rest together.
// Empty when fewer than 4 tiles lie mostly inside `where`.
std::optional<int> cut_for_wall_share(const cv::Mat& density8, const cv::Mat& where, const cv::Mat& wall);

}  // namespace wood3d::pipeline
