// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Phase correlation against a fixed image whose windowed spectrum is computed
// once; returns several peaks, not only the strongest, so that the caller can
// tell the true shift from a lattice-period alias.

#include <vector>

#include <opencv2/core/mat.hpp>

namespace wood3d::pipeline {

struct CorrelationPeak {
  double dx = 0, dy = 0;  // moving + (dx, dy) lands on fixed
  double response = 0;    // peak height of the normalised correlation surface
};

class PhaseCorrelator {
 public:
  explicit PhaseCorrelator(const cv::Mat& fixed);  // CV_32FC1
  // Up to `count` peaks, strongest first, at least 3 px apart; sub-pixel by
  // the centroid of the 3x3 neighbourhood.
  std::vector<CorrelationPeak> peaks(const cv::Mat& moving, int count) const;

 private:
  cv::Mat spectrum(const cv::Mat& image) const;
  cv::Mat window_;
  cv::Mat fixed_spectrum_;
};

}  // namespace wood3d::pipeline
