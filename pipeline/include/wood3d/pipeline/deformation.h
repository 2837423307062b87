// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The non-rigid part of a section's map into the reference frame: a smooth
// displacement field on a uniform cubic B-spline grid, in reference pixels.
//
// The whole map of a section is written backward, as resampling needs it:
// reference pixel r shows the section's pixel
//
//     A^-1 (r + v(r)),      A = SectionResult::to_reference (the affine),
//
// so v = 0 is the affine map alone. Control point (i, j), 0 <= i < nx,
// 0 <= j < ny, sits at reference pixel ((i - 1) h, (j - 1) h): one point
// beyond each edge, as a cubic B-spline needs. Its file: docs/pipeline.md,
// "The displacement field's file", written and read by write_field /
// read_field.

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/base/status.h"

namespace wood3d::pipeline {

struct FieldStats {
  double mean_px = 0, max_px = 0;  // |v| over the image
  double min_jacobian = 1;         // det(I + dv/dr): <= 0 where the map folds
};

class DisplacementField {
 public:
  DisplacementField() = default;
  // A zero field covering a width x height reference frame.
  DisplacementField(int width, int height, double spacing_px);

  bool empty() const { return nx_ == 0; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double spacing() const { return spacing_; }
  int width() const { return width_; }
  int height() const { return height_; }
  // Coefficients, row-major (j * nx + i).
  std::vector<float>& cx() { return cx_; }
  std::vector<float>& cy() { return cy_; }
  const std::vector<float>& cx() const { return cx_; }
  const std::vector<float>& cy() const { return cy_; }

  Point2 at(Point2 r) const;  // v(r); zero when empty
  // The backward map of the section: CV_32FC2 of the reference size, each
  // pixel the source position A^-1 (r + v(r)) in the section's image.
  // Written into *map, whose memory is reused when it has that size already.
  void source_map(const Affine2& to_reference, cv::Mat* map) const;
  // |v| and det(I + dv/dr) over the image, on a grid of `step` pixels.
  FieldStats stats(int step = 8) const;
  // Moves the field's affine part (least squares over the frame) into the
  // affine map, leaving the same whole map: afterwards *to_reference is the
  // best affine of it and v what no affine holds. A B-spline holds affine
  // fields exactly, so nothing is approximated.
  void absorb_affine(Affine2* to_reference);

 private:
  int width_ = 0, height_ = 0, nx_ = 0, ny_ = 0;
  double spacing_ = 0;
  std::vector<float> cx_, cy_;
};

// Cubic B-spline weights of the four control points around fractional position u.
void bspline_weights(double u, double w[4]);
// ... and their derivatives with respect to u.
void bspline_derivatives(double u, double w[4]);

// A field as a small NRRD (float, 2 x nx x ny, with the spacing and the
// frame's size as key/value lines), written durably.
Status write_field(const std::string& path, const DisplacementField& field);
Result<DisplacementField> read_field(const std::string& path);

}  // namespace wood3d::pipeline
