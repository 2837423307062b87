// SPDX-License-Identifier: AGPL-3.0-or-later
// The rare defects of a real slide, painted into the optical image:
// - torn: an irregular hole where the tissue is missing (bare glass);
// - fold: a band where a flap of the section lies over itself (two layers);
// - dust: small opaque grey specks;
// - bubble: an air bubble's dark refracting rim.
// Every pixel a defect touches is marked in the defect mask, so ground-truth
// comparisons can leave it out.

#include <algorithm>
#include <cmath>

#include "optics.h"
#include "wood3d/sim/random.h"

namespace wood3d::sim {
namespace {

// An irregular blob: radius modulated by a few low harmonics.
struct Blob {
  double cx, cy, radius;
  double amp[4], phase[4];
  Blob(const Defect& d) : cx(d.cx), cy(d.cy), radius(d.radius) {
    Rng rng(d.shape_seed);
    for (int k = 0; k < 4; ++k) {
      amp[k] = rng.uniform(0.03, 0.12);
      phase[k] = rng.uniform(0, 6.283185307179586);
    }
  }
  double max_radius() const { return radius * 1.5; }
  // > 0 inside, in pixels from the rim.
  double inside(double x, double y) const {
    const double dx = x - cx, dy = y - cy;
    const double theta = std::atan2(dy, dx);
    double r = radius;
    for (int k = 0; k < 4; ++k) r *= 1.0 + amp[k] * std::cos((k + 2) * theta + phase[k]);
    return r - std::hypot(dx, dy);
  }
};

struct Box {
  int x0, y0, x1, y1;
};

Box clip_box(double cx, double cy, double r, int w, int h) {
  return {std::max(0, static_cast<int>(cx - r) - 1), std::max(0, static_cast<int>(cy - r) - 1),
          std::min(w - 1, static_cast<int>(cx + r) + 1), std::min(h - 1, static_cast<int>(cy + r) + 1)};
}

std::size_t index(const OpticalImage& o, int x, int y) {
  return static_cast<std::size_t>(y) * static_cast<std::size_t>(o.width) + static_cast<std::size_t>(x);
}

void paint_torn(const Defect& d, OpticalImage& o, ImageU8& mask) {
  const Blob blob(d);
  const Box b = clip_box(d.cx, d.cy, blob.max_radius(), o.width, o.height);
  for (int y = b.y0; y <= b.y1; ++y)
    for (int x = b.x0; x <= b.x1; ++x)
      if (blob.inside(x, y) > 0) {
        o.tissue[index(o, x, y)] = 0;
        mask.at(x, y) = 255;
      }
}

void paint_dust(const Defect& d, OpticalImage& o, ImageU8& mask) {
  const Blob blob(d);
  o.ensure_factor();
  const Box b = clip_box(d.cx, d.cy, blob.max_radius() + 2, o.width, o.height);
  for (int y = b.y0; y <= b.y1; ++y)
    for (int x = b.x0; x <= b.x1; ++x) {
      const double in = blob.inside(x, y);
      if (in < -1.5) continue;
      const float opacity = static_cast<float>(0.85 * std::clamp((in + 1.5) / 3.0, 0.0, 1.0));
      float* f = &o.factor[index(o, x, y) * 3];
      for (int c = 0; c < 3; ++c) f[c] *= 1.0f - opacity;
      mask.at(x, y) = 255;
    }
}

void paint_bubble(const Defect& d, OpticalImage& o, ImageU8& mask) {
  o.ensure_factor();
  const double rim = std::max(3.0, 0.08 * d.radius);
  const Box b = clip_box(d.cx, d.cy, d.radius + rim, o.width, o.height);
  for (int y = b.y0; y <= b.y1; ++y)
    for (int x = b.x0; x <= b.x1; ++x) {
      const double r = std::hypot(x - d.cx, y - d.cy);
      if (r > d.radius + rim) continue;
      // Dark where light is refracted away (the rim), slightly bright inside.
      const double t = (r - (d.radius - rim)) / rim;  // -.. inside, 0..2 across the rim
      const float k = (t >= 0 && t <= 2) ? static_cast<float>(1.0 - 0.7 * std::sin(0.5 * 3.14159265 * t))
                                         : 1.04f;
      float* f = &o.factor[index(o, x, y) * 3];
      for (int c = 0; c < 3; ++c) f[c] *= k;
      mask.at(x, y) = 255;
    }
}

// The band within `radius` of the crease line carries a second layer: the
// flap from the far side of the band, mirrored across the crease.
void paint_fold(const Defect& d, const SpecimenSlice& slice, const Affine2& to_specimen,
                const SectionDistortion& distortion, double px_per_um,
                double sigma_px, OpticalImage& o, ImageU8& mask) {
  o.ensure_factor();
  const CoverageTable coverage(sigma_px);
  const double nx = -std::sin(d.angle_rad), ny = std::cos(d.angle_rad);  // normal to the crease
  const double half = d.radius;
  float tw[3], tl[3];
  for (int c = 0; c < 3; ++c) {
    tw[c] = std::exp(-kWallAbsorbance[c]);
    tl[c] = std::exp(-kLumenAbsorbance[c]);
  }
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      const double s = (x - d.cx) * nx + (y - d.cy) * ny;  // signed distance from the band's centre line
      if (s < -half || s > half) continue;
      // The crease is at s = +half; the flap came from s' = 2*half - s beyond it.
      const double mx = x + (2 * half - 2 * s) * nx, my = y + (2 * half - 2 * s) * ny;
      const Point2 p = distortion.to_block(to_specimen.apply({mx, my}));
      const float cov = coverage(slice.wall_distance(p.x, p.y) * static_cast<float>(px_per_um));
      float* f = &o.factor[index(o, x, y) * 3];
      for (int c = 0; c < 3; ++c) f[c] *= tl[c] + cov * (tw[c] - tl[c]);
      mask.at(x, y) = 255;
    }
}

}  // namespace

void paint_defects(const std::vector<Defect>& defects, const SpecimenSlice& slice, const Affine2& to_specimen,
                   const SectionDistortion& distortion, double px_per_um, double sigma_px, OpticalImage& optical, ImageU8& defect_mask) {
  for (const Defect& d : defects) {
    switch (d.kind) {
      case DefectKind::kTorn: paint_torn(d, optical, defect_mask); break;
      case DefectKind::kFold: paint_fold(d, slice, to_specimen, distortion, px_per_um, sigma_px, optical, defect_mask); break;
      case DefectKind::kDust: paint_dust(d, optical, defect_mask); break;
      case DefectKind::kBubble: paint_bubble(d, optical, defect_mask); break;
    }
  }
}

}  // namespace wood3d::sim
