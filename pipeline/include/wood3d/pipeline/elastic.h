// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The elastic stage: after the affine map, a smooth displacement field
// (deformation.h) that brings a distorted section onto the reference.
//
// The reference is not the previous section: every section is distorted on
// its own, and a field fitted to the previous one would carry that
// section's distortion into this one, and so on down the stack. It is the
// mean of the last few good sections as registered (WindowReference); a
// distortion of one section averages out of it. Nor is the window's shape
// the stack's: fitted to it alone, the stack would keep section 0's
// distortion and random-walk with every fit's error and the anatomy's
// change. The field a section is given is its fitted one less the mean
// distortion of the stack's sections (StackShape).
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

// The stack's shape. Each section is distorted on its own, so the shape
// the stack should keep is the mean of its sections' distortions, not the
// first section's (whose waves every section fitted to it would carry) nor
// whatever the window has drifted into (which a window of n sections knows
// only to sigma / sqrt(n)). A field fitted against the window is written
// relative to section 0 (the window's own shape, tracked from the fields
// its sections were given, added back), and the mean of that over the last
// `shape_sections` good sections is taken out: the field the section is
// given is its distortion less the stack's mean one. Memory: two fields per
// window section, one per shape section (a few MB at most).
class StackShape {
 public:
  StackShape(int window_sections, int shape_sections) : window_(window_sections), capacity_(shape_sections) {}
  // The fitted field relative to section 0's shape.
  DisplacementField relative(const DisplacementField& fitted) const;
  // The field to give a section: relative less the mean of the shape
  // sections' and this one's.
  DisplacementField centred(const DisplacementField& relative) const;
  // A good section joins the window and the shape (empty fields: section 0).
  void add(const DisplacementField& relative, const DisplacementField& given);

 private:
  struct Sum {
    std::vector<double> x, y;
    int n = 0;
  };
  static void accumulate(Sum& sum, const DisplacementField& f, double sign);
  bool same_grid(const DisplacementField& f) const { return f.nx() == nx_ && f.ny() == ny_; }
  int window_, capacity_;
  int nx_ = 0, ny_ = 0;
  std::deque<DisplacementField> window_shapes_, relatives_;  // window: relative - given, per section
  Sum window_sum_, shape_sum_;
};

// The offline pass over the whole stack (process --elastic global): with
// every section's field relative to section 0 known (SectionResult::
// relative_field), the stack's shape is their mean over all good sections
// (section 0 counted as a zero field), not over those before each one. Each
// section with a relative field, and section 0 (index 0), is given its
// relative field less that mean; the others (left affine) get none.
// relatives[k] may be null or empty.
std::vector<DisplacementField> global_fields(const std::vector<const DisplacementField*>& relatives,
                                             const std::vector<bool>& good);

// How much better a field's match (NCC with_field) is than its affine
// part's (without_field): ln((1 - without^2) / (1 - with^2)), the log ratio
// of the variances the two maps leave unexplained (the model selection of
// ElasticConfig::min_field_gain).
double field_gain(double with_field, double without_field);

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
  // The NCC of the reference and the section of the last estimate() under
  // another map (an empty field: the affine alone), on the same samples.
  double confidence(const Affine2& to_reference, const DisplacementField& field, int* samples = nullptr) const;

 private:
  struct Level;
  void fit_level(const Level& level, const cv::Mat& image, const Affine2& back, std::vector<double>& cx,
                 std::vector<double>& cy) const;
  std::vector<Level> levels_;  // coarse to fine
  ElasticParams params_;
  cv::Size size_;
};

}  // namespace wood3d::pipeline
