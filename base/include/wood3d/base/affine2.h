// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A 2-D affine map as a 2x3 matrix [[a, b, tx], [c, d, ty]]: (x, y) ->
// (a x + b y + tx, c x + d y + ty). Used for ground truth (specimen µm to image
// pixels) and for registration (image k pixels to reference pixels). Pixel
// coordinates: x right, y down, pixel centres at integer coordinates.

#include <array>
#include <cmath>

namespace wood3d {

struct Point2 {
  double x = 0;
  double y = 0;
};

struct Affine2 {
  std::array<std::array<double, 3>, 2> m{{{1, 0, 0}, {0, 1, 0}}};

  static Affine2 identity() { return {}; }
  static Affine2 translation(double tx, double ty) { return {{{{1, 0, tx}, {0, 1, ty}}}}; }
  // Rotation by `radians` (counter-clockwise in a y-up frame, i.e. clockwise
  // on screen with y down) and uniform scale about the origin.
  static Affine2 similarity(double scale, double radians, double tx, double ty) {
    const double c = scale * std::cos(radians);
    const double s = scale * std::sin(radians);
    return {{{{c, -s, tx}, {s, c, ty}}}};
  }

  Point2 apply(Point2 p) const {
    return {m[0][0] * p.x + m[0][1] * p.y + m[0][2], m[1][0] * p.x + m[1][1] * p.y + m[1][2]};
  }
  double determinant() const { return m[0][0] * m[1][1] - m[0][1] * m[1][0]; }

  // Precondition: determinant() != 0.
  Affine2 inverse() const {
    const double det = determinant();
    const double a = m[1][1] / det, b = -m[0][1] / det;
    const double c = -m[1][0] / det, d = m[0][0] / det;
    return {{{{a, b, -(a * m[0][2] + b * m[1][2])}, {c, d, -(c * m[0][2] + d * m[1][2])}}}};
  }

  // (this * other)(p) = this(other(p)).
  Affine2 operator*(const Affine2& o) const {
    Affine2 r;
    for (int i = 0; i < 2; ++i) {
      r.m[i][0] = m[i][0] * o.m[0][0] + m[i][1] * o.m[1][0];
      r.m[i][1] = m[i][0] * o.m[0][1] + m[i][1] * o.m[1][1];
      r.m[i][2] = m[i][0] * o.m[0][2] + m[i][1] * o.m[1][2] + m[i][2];
    }
    return r;
  }
};

// Mean distance between where two maps send the four corners of a w x h
// image: the registration error measure (pixels).
inline double mean_corner_distance(const Affine2& a, const Affine2& b, int width, int height) {
  const double w = width - 1.0, h = height - 1.0;
  double sum = 0;
  for (const Point2 c : {Point2{0, 0}, Point2{w, 0}, Point2{0, h}, Point2{w, h}}) {
    const Point2 p = a.apply(c), q = b.apply(c);
    sum += std::hypot(p.x - q.x, p.y - q.y);
  }
  return sum / 4;
}

}  // namespace wood3d
