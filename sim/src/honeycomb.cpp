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

// Pointy-top hexagons: flat sides left and right, centre spacing 2a along x;
// rows offset by a, spaced sqrt(3) a along y.
class HoneycombSlice final : public SpecimenSlice {
 public:
  explicit HoneycombSlice(const HoneycombParams& p) : a_(p.apothem_um), lumen_(p.apothem_um - 0.5 * p.wall_um) {}

  float wall_distance(double x, double y) const override {
    const double row_h = kSqrt3 * a_;
    const double fy = y / row_h;
    const double r0 = std::floor(fy);
    double best = 1e300, bx = 0, by = 0;
    for (double r = r0 - 1; r <= r0 + 2; r += 1) {
      const double offset = std::fmod(std::fabs(r), 2.0) == 1.0 ? a_ : 0.0;
      const double cy = r * row_h;
      const double c = std::round((x - offset) / (2 * a_));
      for (double k = c - 1; k <= c + 1; k += 1) {
        const double cx = k * 2 * a_ + offset;
        const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if (d2 < best) best = d2, bx = x - cx, by = y - cy;
      }
    }
    // Distance from the centre measured along the three face normals (0°, ±60°).
    const double h = std::max({std::fabs(bx), std::fabs(0.5 * bx + 0.5 * kSqrt3 * by),
                               std::fabs(0.5 * bx - 0.5 * kSqrt3 * by)});
    return static_cast<float>(h - lumen_);
  }

 private:
  double a_;
  double lumen_;  // apothem of the lumen hexagon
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
