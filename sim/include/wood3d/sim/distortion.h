// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// How the knife and the mounting deform a section before it lies on the
// slide: a smooth, invertible map from the section as mounted to the block
// face it was cut from. Coordinates are the specimen's, in µm (x radial, y
// tangential; the block's centre at the origin), so the distortion belongs to
// the section and moves with it when the slide is placed.
//
// The map is written backward, as a displacement: the mounted point q shows
// the block point q + u(q). Four parts, added:
//  - compression across the cut: the section is shortened by `compression`
//    (0-8 %) along the knife's direction of travel, a property of the
//    session (the block is clamped once). Affine: u = c/(1-c) (q.n) n.
//  - waviness: a few plane waves u = a sin(k.q + phase), wavelengths
//    100-1000 px, amplitudes growing with the wavelength up to ~10 px, so
//    that the strain stays a few per cent.
//  - wrinkles: a band where the section rucked up under the cover slip, the
//    tissue on both sides pulled towards a line: u = a tanh(d / w) m.
//  - stretching around a tear: the tissue pulled away from the hole,
//    u = -b exp(-r^2 / 2R^2) (q - c) / R.
// Every part has a positive Jacobian on its own, and the planner scales the
// waves and wrinkles down until det(I + du/dq) >= kMinJacobian over the
// field of view, so the map is invertible and its inverse (mounted point of
// a block point) is found by a fixed-point iteration.

#include <vector>

#include "wood3d/base/affine2.h"

namespace wood3d::sim {

struct Wave {
  double ax_um = 0, ay_um = 0;  // displacement amplitude vector
  double kx = 0, ky = 0;        // wave vector, radians per µm
  double phase = 0;
};

struct Wrinkle {
  double cx_um = 0, cy_um = 0;  // a point on the line
  double nx = 1, ny = 0;        // unit normal of the line
  double width_um = 20, amp_um = 1;
};

struct Stretch {
  double cx_um = 0, cy_um = 0, radius_um = 50, amp_um = 1;
};

struct Jacobian2 {
  double xx = 1, xy = 0, yx = 0, yy = 1;  // d(q + u)/dq
  double det() const { return xx * yy - xy * yx; }
};

struct SectionDistortion {
  double compression = 0;  // fraction of the length lost across the cut
  double knife_angle_rad = 0;  // the knife's direction of travel, from the x axis
  std::vector<Wave> waves;
  std::vector<Wrinkle> wrinkles;
  std::vector<Stretch> stretches;

  bool active() const { return compression != 0 || !waves.empty() || !wrinkles.empty() || !stretches.empty(); }
  // The backward displacement u(q), µm, and the Jacobian of q -> q + u(q).
  Point2 displacement(Point2 q) const;
  Jacobian2 jacobian(Point2 q) const;
  // Mounted point -> block point: q + u(q).
  Point2 to_block(Point2 q) const {
    const Point2 u = displacement(q);
    return {q.x + u.x, q.y + u.y};
  }
  // to_block along a line of mounted points q0 + i dq, i < n (what the
  // renderer asks for, one image row at a time): block points in xs, ys.
  void to_block_row(Point2 q0, Point2 dq, int n, double* xs, double* ys) const;
  // Block point -> mounted point: the inverse, by Newton's method (the map is
  // smooth with a positive Jacobian; converges to 1e-9 µm in a few steps).
  Point2 to_mounted(Point2 b) const;
};

inline constexpr double kMinJacobian = 0.6;

}  // namespace wood3d::sim
