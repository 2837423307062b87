// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Inverse-compositional Gauss-Newton image alignment (Baker and Matthews) on
// a sparse set of template pixels: the strongest gradients, spread over the
// image in blocks. Everything that depends only on the template (positions,
// values, steepest-descent vectors) is computed once; an iteration only
// samples the moving image at the warped sample positions, so a full-resolution
// refinement costs a few milliseconds. Huber weights (re-estimated each
// iteration from the median residual) keep tears, folds and dust from
// pulling the fit.

#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/pipeline/registration.h"

namespace wood3d::pipeline {

class LkRefiner {
 public:
  LkRefiner(const cv::Mat& fixed, MotionModel model, int max_samples);

  // moving->fixed from an estimate good to a few pixels.
  Registration refine(const cv::Mat& moving, const Affine2& initial, int max_iterations) const;

  std::size_t samples() const { return xs_.size(); }

 private:
  MotionModel model_;
  int params_ = 0;
  double cx_ = 0, cy_ = 0;              // centre: parameters are about it, for conditioning
  std::vector<float> xs_, ys_, values_;
  std::vector<float> sd_;               // params_ floats per sample
};

}  // namespace wood3d::pipeline
