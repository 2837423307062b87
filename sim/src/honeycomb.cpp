// SPDX-License-Identifier: AGPL-3.0-or-later
// A regular hexagonal honeycomb, prismatic along z: the specimen whose
// mechanics are known in closed form (axial modulus = solid fraction times the
// wall modulus; in-plane per Gibson and Ashby). No drift, no taper, no noise
// in the geometry: exact by construction.

#include <algorithm>
#include <cmath>
#include <sstream>

#include "wood3d/sim/specimen.h"

namespace wood3d::sim {

double honeycomb_solid_fraction(const HoneycombParams& p) {
  const double ratio = (p.apothem_um - 0.5 * p.wall_um) / p.apothem_um;
  return 1.0 - ratio * ratio;
}

namespace {

constexpr double kSqrt3 = 1.7320508075688772;

// floor() for the baseline x86-64 target, which has no rounding instruction
// and makes std::floor a library call: this runs twice per pixel.
inline long long floor_to_int(double v) {
  const auto i = static_cast<long long>(v);
  return i - (v < static_cast<double>(i) ? 1 : 0);
}

// Pointy-top hexagons: flat sides left and right, centre spacing 2a along x;
// rows offset by a, spaced sqrt(3) a along y.
class HoneycombSlice final : public SpecimenSlice {
 public:
  explicit HoneycombSlice(const HoneycombParams& p)
      : a_(p.apothem_um), lumen_(p.apothem_um - 0.5 * p.wall_um), row_h_(kSqrt3 * p.apothem_um),
        inv_row_h_(1.0 / (kSqrt3 * p.apothem_um)), inv_2a_(0.5 / p.apothem_um) {}

  float wall_distance(double x, double y) const override {
    // The nearest centre lies in one of the two rows around y (a row is
    // sqrt(3) a high, and within a row the nearest centre is at most a away).
    const long long row = floor_to_int(y * inv_row_h_);
    double best = 1e300, bx = 0, by = 0;
    for (long long r = row; r <= row + 1; ++r) {
      const double offset = (r & 1) != 0 ? a_ : 0.0;
      const double cx = static_cast<double>(floor_to_int((x - offset) * inv_2a_ + 0.5)) * 2 * a_ + offset;
      const double cy = static_cast<double>(r) * row_h_;
      const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
      if (d2 < best) best = d2, bx = x - cx, by = y - cy;
    }
    // Distance from the centre measured along the three face normals (0°, ±60°).
    const double u = 0.5 * bx, v = 0.5 * kSqrt3 * by;
    const double h = std::max(std::fabs(bx), std::max(std::fabs(u + v), std::fabs(u - v)));
    return static_cast<float>(h - lumen_);
  }
  void wall_distance_row(double x0, double y0, double dx, double dy, int n, float* out) const override {
    for (int i = 0; i < n; ++i) out[i] = wall_distance(x0 + i * dx, y0 + i * dy);
  }

 private:
  double a_;
  double lumen_;  // apothem of the lumen hexagon
  double row_h_, inv_row_h_, inv_2a_;
};

class Honeycomb final : public Specimen {
 public:
  explicit Honeycomb(const HoneycombParams& p) : params_(p) {}
  Species species() const override { return Species::kHoneycomb; }
  std::unique_ptr<SpecimenSlice> slice(double) const override { return std::make_unique<HoneycombSlice>(params_); }
  std::optional<double> exact_solid_fraction() const override { return honeycomb_solid_fraction(params_); }
  std::string describe() const override {
    std::ostringstream s;
    s << "honeycomb apothem_um=" << params_.apothem_um << " wall_um=" << params_.wall_um
      << " solid_fraction=" << honeycomb_solid_fraction(params_);
    return s.str();
  }

 private:
  HoneycombParams params_;
};

}  // namespace

std::unique_ptr<Specimen> make_honeycomb(const HoneycombParams& params) {
  return std::make_unique<Honeycomb>(params);
}

}  // namespace wood3d::sim
