// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The elastic stage: after the affine map, a smooth displacement field
// (deformation.h) that brings a distorted section onto the reference.
//
// The reference is not the previous section: every section is distorted on
// its own, and a field fitted to the previous one would carry that
// section's distortion into this one, and so on down the stack. It is the
// mean of the last few good sections as registered (WindowReference), which
// holds the shape the stack has kept so far; a distortion of one section
// averages out of it.
//
// The fit: Gauss-Newton on a sparse set of the reference's strongest-gradient
// pixels (as the affine refinement, lk_refiner.h), with the reference's
// gradients standing in for the warped section's (they agree at the
// solution), coarse to fine over four levels (1/8, 1/4, 1/2, full), each
// with a control grid twice as fine as the last, so that a displacement of
// tens of pixels is caught by the blurred coarse images. Each
// Gauss-Newton step is solved with the data's 2 x 2 blocks lumped onto the
// control points and a bending penalty (second differences of the
// coefficients, which leave an affine field free), by conjugate gradients;
// Huber weights keep tears and folds from pulling the field.

#include <deque>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/pipeline/deformation.h"

namespace wood3d::pipeline {

struct ElasticParams {
  double spacing_px = 24;        // control point spacing of the finest level
  double regularisation = 0.1;   // bending weight, relative to the data's mean curvature per control point
};

// The mean of the last `sections` registered sections (registration images
// in the reference frame, 8-bit), each counted where its image reaches.
class WindowReference {
 public:
  explicit WindowReference(int sections) : capacity_(sections) {}
  void add(const cv::Mat& registered, const cv::Mat& coverage);
  bool empty() const { return images_.empty(); }
  int size() const { return static_cast<int>(images_.size()); }
  // The mean (CV_32F, 0..1) and where at least half of the window covers (CV_8U).
  void mean(cv::Mat* image, cv::Mat* valid) const;

 private:
  int capacity_;
  std::deque<std::pair<cv::Mat, cv::Mat>> images_;
  cv::Mat sum_, count_;  // CV_16U, CV_8U
  mutable cv::Mat scratch_sum_, scratch_count_, scratch_float_;  // mean()'s, kept: page faults cost
};

struct ElasticResult {
  DisplacementField field;
  double confidence = 0;  // NCC of reference and warped section on the full-resolution samples
  int samples = 0;
};

// Kept from one section to the next (reset() for each new reference): its
// image levels are reused, not allocated again.
class ElasticTemplate {
 public:
  explicit ElasticTemplate(const ElasticParams& params);
  // reference: CV_32F 0..1 (or CV_8U in 255ths), valid: CV_8U (non-zero where it may be sampled).
  ElasticTemplate(const cv::Mat& reference, const cv::Mat& valid, const ElasticParams& params);
  void reset(const cv::Mat& reference, const cv::Mat& valid);
  ~ElasticTemplate();
  ElasticTemplate(const ElasticTemplate&) = delete;
  ElasticTemplate& operator=(const ElasticTemplate&) = delete;

  // The field for a section (its registration image, CV_8U as registration_image
  // gives it, or CV_32F) already mapped by `to_reference` (affine).
  ElasticResult estimate(const cv::Mat& moving, const Affine2& to_reference);

 private:
  struct Level;
  void fit_level(const Level& level, const cv::Mat& image, const Affine2& back, std::vector<double>& cx,
                 std::vector<double>& cy) const;
  std::vector<Level> levels_;  // coarse to fine
  ElasticParams params_;
  cv::Size size_;
};

}  // namespace wood3d::pipeline
