// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/distortion.h"

#include <cmath>

namespace wood3d::sim {
namespace {

void add_compression(const SectionDistortion& d, Point2 q, Point2& u, Jacobian2* j) {
  if (d.compression == 0) return;
  const double nx = std::cos(d.knife_angle_rad), ny = std::sin(d.knife_angle_rad);
  const double f = d.compression / (1.0 - d.compression);  // the block is 1/(1-c) as long
  const double s = f * (q.x * nx + q.y * ny);
  u.x += s * nx;
  u.y += s * ny;
  if (j != nullptr) {
    j->xx += f * nx * nx;
    j->xy += f * nx * ny;
    j->yx += f * ny * nx;
    j->yy += f * ny * ny;
  }
}

void add_wave(const Wave& w, Point2 q, Point2& u, Jacobian2* j) {
  const double arg = w.kx * q.x + w.ky * q.y + w.phase;
  const double s = std::sin(arg);
  u.x += w.ax_um * s;
  u.y += w.ay_um * s;
  if (j != nullptr) {
    const double c = std::cos(arg);
    j->xx += w.ax_um * w.kx * c;
    j->xy += w.ax_um * w.ky * c;
    j->yx += w.ay_um * w.kx * c;
    j->yy += w.ay_um * w.ky * c;
  }
}

void add_wrinkle(const Wrinkle& w, Point2 q, Point2& u, Jacobian2* j) {
  const double d = (q.x - w.cx_um) * w.nx + (q.y - w.cy_um) * w.ny;
  // Beyond 20 widths tanh is +-1 to double precision: no call needed.
  const double s = d / w.width_um;
  const double t = s > 20 ? 1.0 : s < -20 ? -1.0 : std::tanh(s);
  u.x += w.amp_um * t * w.nx;
  u.y += w.amp_um * t * w.ny;
  if (j != nullptr) {
    const double g = w.amp_um / w.width_um * (1.0 - t * t);
    j->xx += g * w.nx * w.nx;
    j->xy += g * w.nx * w.ny;
    j->yx += g * w.ny * w.nx;
    j->yy += g * w.ny * w.ny;
  }
}

void add_stretch(const Stretch& s, Point2 q, Point2& u, Jacobian2* j) {
  const double dx = q.x - s.cx_um, dy = q.y - s.cy_um;
  const double r2 = (dx * dx + dy * dy) / (s.radius_um * s.radius_um);
  if (r2 > 40) return;  // exp(-20): nothing left
  const double e = std::exp(-0.5 * r2), f = -s.amp_um / s.radius_um * e;
  u.x += f * dx;
  u.y += f * dy;
  if (j != nullptr) {
    // d/dq of f(q) (q - c): f I + (q - c) (df/dq)^T, df/dq = -f (q - c) / R^2.
    const double g = -f / (s.radius_um * s.radius_um);
    j->xx += f + g * dx * dx;
    j->xy += g * dx * dy;
    j->yx += g * dy * dx;
    j->yy += f + g * dy * dy;
  }
}

}  // namespace

Point2 SectionDistortion::displacement(Point2 q) const {
  Point2 u;
  add_compression(*this, q, u, nullptr);
  for (const Wave& w : waves) add_wave(w, q, u, nullptr);
  for (const Wrinkle& w : wrinkles) add_wrinkle(w, q, u, nullptr);
  for (const Stretch& s : stretches) add_stretch(s, q, u, nullptr);
  return u;
}

Jacobian2 SectionDistortion::jacobian(Point2 q) const {
  Jacobian2 j;
  Point2 u;
  add_compression(*this, q, u, &j);
  for (const Wave& w : waves) add_wave(w, q, u, &j);
  for (const Wrinkle& w : wrinkles) add_wrinkle(w, q, u, &j);
  for (const Stretch& s : stretches) add_stretch(s, q, u, &j);
  return j;
}

void SectionDistortion::to_block_row(Point2 q0, Point2 dq, int n, double* xs, double* ys) const {
  for (int i = 0; i < n; ++i) xs[i] = q0.x + i * dq.x, ys[i] = q0.y + i * dq.y;
  const Point2 zero{};
  Point2 u0 = zero, u1 = zero;  // compression is linear: its displacement at q0 and its step
  add_compression(*this, q0, u0, nullptr);
  add_compression(*this, {q0.x + dq.x, q0.y + dq.y}, u1, nullptr);
  for (int i = 0; i < n; ++i) xs[i] += u0.x + i * (u1.x - u0.x), ys[i] += u0.y + i * (u1.y - u0.y);
  // A wave's phase grows linearly along the row: its sine by rotation, set
  // exactly again every 64 pixels so that rounding cannot build up.
  for (const Wave& w : waves) {
    const double a0 = w.kx * q0.x + w.ky * q0.y + w.phase, step = w.kx * dq.x + w.ky * dq.y;
    const double cs = std::cos(step), sn = std::sin(step);
    double s = 0, c = 1;
    for (int i = 0; i < n; ++i) {
      if (i % 64 == 0) s = std::sin(a0 + i * step), c = std::cos(a0 + i * step);
      xs[i] += w.ax_um * s;
      ys[i] += w.ay_um * s;
      const double s1 = s * cs + c * sn;
      c = c * cs - s * sn;
      s = s1;
    }
  }
  for (const Wrinkle& w : wrinkles)
    for (int i = 0; i < n; ++i) {
      Point2 u;
      add_wrinkle(w, {q0.x + i * dq.x, q0.y + i * dq.y}, u, nullptr);
      xs[i] += u.x, ys[i] += u.y;
    }
  for (const Stretch& st : stretches)
    for (int i = 0; i < n; ++i) {
      Point2 u;
      add_stretch(st, {q0.x + i * dq.x, q0.y + i * dq.y}, u, nullptr);
      xs[i] += u.x, ys[i] += u.y;
    }
}

Point2 SectionDistortion::to_mounted(Point2 b) const {
  Point2 q = b;
  for (int i = 0; i < 50; ++i) {
    const Point2 f = to_block(q);
    const double rx = f.x - b.x, ry = f.y - b.y;
    if (rx * rx + ry * ry < 1e-20) break;
    const Jacobian2 j = jacobian(q);
    const double det = j.det();
    q.x -= (j.yy * rx - j.xy * ry) / det;
    q.y -= (-j.yx * rx + j.xx * ry) / det;
  }
  return q;
}

}  // namespace wood3d::sim
