// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/registration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "lk_refiner.h"
#include "phase_correlation.h"

namespace wood3d::pipeline {
namespace {

constexpr double kPi = 3.141592653589793;

// Pixel-centre coordinates of a pyramid level that shrank the image by
// `factor` (INTER_AREA): x_level = (x_full + 0.5) / factor - 0.5.
Affine2 full_to_level(double factor) {
  const double b = 0.5 / factor - 0.5;
  return {{{{1 / factor, 0, b}, {0, 1 / factor, b}}}};
}

// A moving->fixed map on one level expressed on another.
Affine2 change_level(const Affine2& a, double from_factor, double to_factor) {
  const Affine2 from = full_to_level(from_factor), to = full_to_level(to_factor);
  return to * from.inverse() * a * from * to.inverse();
}

Affine2 rotation_about(double radians, double cx, double cy) {
  const double c = std::cos(radians), s = std::sin(radians);
  return {{{{c, -s, cx - c * cx + s * cy}, {s, c, cy - s * cx - c * cy}}}};
}

Affine2 scaling_about(double scale, double cx, double cy) {
  return {{{{scale, 0, cx - scale * cx}, {0, scale, cy - scale * cy}}}};
}

}  // namespace

cv::Mat registration_image(const cv::Mat& density_or_mask, bool is_mask) {
  if (is_mask) {
    // The blurred mask stays 8-bit (fixed point, vectorised): 1/255 steps
    // are plenty, and a float copy would be four times the memory traffic.
    cv::Mat blurred;
    cv::GaussianBlur(density_or_mask, blurred, cv::Size(0, 0), 1.5);
    return blurred;
  }
  cv::Mat f;
  cv::min(density_or_mask, 1.5, f);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.5);
  return f;
}

// An image and its 1/4 and 1/8 levels (area averages, as float in the units
// of registration_image; the 1/8 level from the 1/4 one, which reads a
// sixteenth of the pixels).
struct Levels {
  explicit Levels(const cv::Mat& image) : full(image), quarter(shrunk(image, 4)), eighth(shrunk(quarter, 2)) {}
  static cv::Mat shrunk(const cv::Mat& image, int factor) {
    cv::Mat r, f;
    cv::resize(image, r, cv::Size(image.cols / factor, image.rows / factor), 0, 0, cv::INTER_AREA);
    r.convertTo(f, CV_32F, image.depth() == CV_8U ? 1.0 / 255.0 : 1.0);
    return f;
  }
  cv::Mat full, quarter, eighth;
};

struct RegistrationTemplate::Impl {
  MotionModel model;
  Levels levels;                    // also the moving side when this section is matched
  PhaseCorrelator correlator;       // on the 1/8 level
  LkRefiner quarter_lk, full_lk;    // sparse inverse-compositional Gauss-Newton

  Impl(const cv::Mat& image, MotionModel m)
      : model(m), levels(image), correlator(levels.eighth), quarter_lk(levels.quarter, m, 2000),
        full_lk(image, m, 8000) {}

  Registration align(const Levels& moving, const RegistrationLimits& limits) const;
};

RegistrationTemplate::RegistrationTemplate(const cv::Mat& image, MotionModel model)
    : impl_(std::make_unique<Impl>(image, model)) {}
RegistrationTemplate::~RegistrationTemplate() = default;

cv::Size RegistrationTemplate::size() const { return impl_->levels.full.size(); }

Registration RegistrationTemplate::align(const cv::Mat& moving, const RegistrationLimits& limits) const {
  return impl_->align(Levels(moving), limits);
}

Registration RegistrationTemplate::align(const RegistrationTemplate& moving, const RegistrationLimits& limits) const {
  return impl_->align(moving.impl_->levels, limits);
}

Registration RegistrationTemplate::Impl::align(const Levels& moving, const RegistrationLimits& limits) const {
  const Impl& t = *this;
  const cv::Mat& m8 = moving.eighth;
  const cv::Mat& m4 = moving.quarter;
  const double cx8 = 0.5 * (m8.cols - 1), cy8 = 0.5 * (m8.rows - 1);

  // Rotation (and scale) sweep at 1/8: for each the strongest correlation peaks.
  struct Candidate {
    Affine2 moving_to_fixed;  // at 1/8
    double response;
  };
  std::vector<Candidate> candidates;
  const bool rotates = t.model != MotionModel::kTranslation;
  const int steps = rotates ? static_cast<int>(std::floor(limits.max_rotation_deg / limits.rotation_step_deg)) : 0;
  for (int k = -steps; k <= steps; ++k) {
    for (const double scale : limits.scales) {
      const double angle = k * limits.rotation_step_deg * kPi / 180.0;
      const Affine2 rot = rotation_about(angle, cx8, cy8) * scaling_about(scale, cx8, cy8);
      cv::Mat rotated;
      const cv::Matx23d mr(rot.m[0][0], rot.m[0][1], rot.m[0][2], rot.m[1][0], rot.m[1][1], rot.m[1][2]);
      cv::warpAffine(m8, rotated, mr, m8.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
      for (const CorrelationPeak& p : t.correlator.peaks(rotated, limits.peaks_per_angle))
        candidates.push_back({Affine2::translation(p.dx, p.dy) * rot, p.response});
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.response > b.response; });
  if (candidates.size() > 4) candidates.resize(4);

  // Each surviving candidate refined at 1/4; the best fit wins. Refining
  // every candidate rather than trusting the strongest peak is what keeps
  // a lattice-period alias from winning on a section where it happens to
  // correlate a little better at low resolution.
  Registration best;
  best.confidence = -1;
  for (const Candidate& c : candidates) {
    Registration r = t.quarter_lk.refine(m4, change_level(c.moving_to_fixed, 8, 4), 15);
    if (r.confidence > best.confidence) best = r;
  }
  if (best.confidence < 0) return best;
  Registration fine = t.full_lk.refine(moving.full, change_level(best.moving_to_fixed, 4, 1), 30);
  return fine;
}

Registration RegistrationTemplate::refine(const cv::Mat& moving, const Affine2& initial) const {
  return impl_->full_lk.refine(moving, initial, 30);
}

Registration RegistrationTemplate::refine(const RegistrationTemplate& moving, const Affine2& initial) const {
  return refine(moving.impl_->levels.full, initial);
}

}  // namespace wood3d::pipeline
