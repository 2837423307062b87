// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Registration of a section to a template section. Two steps:
//  1. Coarse, safe against the near-periodic cell lattice: at 1/8 and 1/4
//     resolution, a sweep over rotations with phase correlation, keeping
//     several correlation peaks per angle and choosing by normalised cross
//     correlation of the overlap. A local optimiser started at identity would
//     lock onto the neighbouring cell (cells repeat about every 85 px); the
//     whole-image correlation does not, because the lattice is only nearly
//     periodic (ring, rays, vessels, cell-size scatter).
//  2. Fine: inverse-compositional Gauss-Newton (Lucas-Kanade) on a sparse set
//     of the template's strongest-gradient pixels, at 1/4 and then full
//     resolution, with robust (Huber) weights so that a tear or a fold does
//     not pull the fit.
// The template's part of the work (gradients, sample points, Hessian, spectra)
// is done once, when a section becomes a template.
//
// Images are single-channel "registration images", all the size of the
// first: the blurred prefiltered mask (8-bit, read as 255ths) or the blurred
// density (float).

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::pipeline {

struct RegistrationLimits {
  double max_rotation_deg = 3.5;   // the coarse sweep covers +- this
  double rotation_step_deg = 1.5;  // +-0.75 deg left for the refinement
  int peaks_per_angle = 3;
  // Scales tried at each angle (about the image centre). 1 alone by
  // default; a section compressed by the knife differently from its
  // neighbour by several per cent may need a few.
  std::vector<double> scales = {1.0};
};

struct Registration {
  Affine2 moving_to_fixed;  // moving pixels -> template pixels
  double confidence = 0;    // NCC of template and warped moving image on the samples, clamped to [0, 1]
  int iterations = 0;
  bool converged = false;
};

class RegistrationTemplate {
 public:
  RegistrationTemplate(const cv::Mat& image, MotionModel model);
  ~RegistrationTemplate();
  RegistrationTemplate(const RegistrationTemplate&) = delete;
  RegistrationTemplate& operator=(const RegistrationTemplate&) = delete;

  // Full registration: coarse search, then refinement.
  Registration align(const cv::Mat& moving, const RegistrationLimits& limits = {}) const;
  // The same with the moving section already a template (it becomes the
  // next one's when it is good): its image levels are not built again.
  Registration align(const RegistrationTemplate& moving, const RegistrationLimits& limits = {}) const;
  // Refinement only, from an initial moving->template estimate (good to a
  // few pixels): what keyframe matching uses.
  Registration refine(const cv::Mat& moving, const Affine2& initial) const;
  Registration refine(const RegistrationTemplate& moving, const Affine2& initial) const;

  cv::Size size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The image registration works on, blurred: CV_8U from a mask, CV_32F from a density.
cv::Mat registration_image(const cv::Mat& density_or_mask, bool is_mask);

}  // namespace wood3d::pipeline
