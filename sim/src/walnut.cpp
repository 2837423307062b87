// SPDX-License-Identifier: AGPL-3.0-or-later
// English walnut (Juglans regia) in cross-section: large vessels (50-200 µm),
// solitary or in short radial multiples, scattered in a matrix of small
// thick-walled fibres, crossed by 1-3 seriate rays. The fibre matrix is a
// FileLattice; vessels are ellipses laid over it, and fibre lumens keep a
// fibre wall's distance from every vessel.

#include <algorithm>
#include <cmath>
#include <sstream>

#include "file_lattice.h"
#include "lattice_builder.h"
#include "species.h"

namespace wood3d::sim {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kGridUm = 40.0;
constexpr double kFibreWallMax = 5.0;  // margin a fibre lumen keeps from a vessel

struct Vessel {
  double cx, cy;      // centre at z = 0
  double ax, ay;      // lumen semi-axes (x radial)
  double wall;
  double drift_amp, drift_k, drift_phase_x, drift_phase_y;
};

// Approximate signed distance to an ellipse (good near its boundary, which is
// all that rendering needs), positive outside.
float ellipse_distance(double px, double py, double ax, double ay) {
  const double k0 = std::sqrt((px * px) / (ax * ax) + (py * py) / (ay * ay));
  const double k1 = std::sqrt((px * px) / (ax * ax * ax * ax) + (py * py) / (ay * ay * ay * ay));
  if (k1 < 1e-12) return static_cast<float>(-std::min(ax, ay));
  return static_cast<float>(k0 * (k0 - 1.0) / k1);
}

struct PlacedVessel {
  float cx, cy, ax, ay, wall;
};

class WalnutSlice final : public SpecimenSlice {
 public:
  WalnutSlice(const FileLattice& fibres, const std::vector<Vessel>& vessels, double z)
      : fibres_(fibres, z) {
    cells_ = static_cast<int>(std::ceil(2 * kSpecimenHalfExtentUm / kGridUm)) + 1;
    grid_.assign(static_cast<std::size_t>(cells_ * cells_), {});
    for (const Vessel& v : vessels) {
      PlacedVessel p;
      p.cx = static_cast<float>(v.cx + v.drift_amp * std::sin(v.drift_k * z + v.drift_phase_x));
      p.cy = static_cast<float>(v.cy + v.drift_amp * std::sin(v.drift_k * z + v.drift_phase_y));
      p.ax = static_cast<float>(v.ax);
      p.ay = static_cast<float>(v.ay);
      p.wall = static_cast<float>(v.wall);
      const auto index = static_cast<std::uint32_t>(placed_.size());
      placed_.push_back(p);
      const double reach_x = v.ax + v.wall + kFibreWallMax + 1;
      const double reach_y = v.ay + v.wall + kFibreWallMax + 1;
      const int gx0 = bin(p.cx - reach_x), gx1 = bin(p.cx + reach_x);
      const int gy0 = bin(p.cy - reach_y), gy1 = bin(p.cy + reach_y);
      for (int gy = gy0; gy <= gy1; ++gy)
        for (int gx = gx0; gx <= gx1; ++gx) grid_[static_cast<std::size_t>(gy * cells_ + gx)].push_back(index);
    }
  }

  float wall_distance(double x, double y) const override {
    return combine(fibres_.distance(x, y), x, y);
  }
  void wall_distance_row(double x0, double y0, double dx, double dy, int n, float* out) const override {
    fibres_.distance_row(x0, y0, dx, dy, n, out);
    for (int i = 0; i < n; ++i) out[i] = combine(out[i], x0 + i * dx, y0 + i * dy);
  }

 private:
  int bin(double v) const {
    return std::clamp(static_cast<int>((v + kSpecimenHalfExtentUm) / kGridUm), 0, cells_ - 1);
  }

  // Lumen = vessel lumens, plus fibre lumens that keep a fibre wall's
  // distance from every vessel's outer surface.
  float combine(float fibre, double x, double y) const {
    const auto& near = grid_[static_cast<std::size_t>(bin(y) * cells_ + bin(x))];
    if (near.empty()) return fibre;
    float lumen = 1e9f, outer = 1e9f;
    for (std::uint32_t k : near) {
      const PlacedVessel& v = placed_[k];
      const float d = ellipse_distance(x - v.cx, y - v.cy, v.ax, v.ay);
      lumen = std::min(lumen, d);
      outer = std::min(outer, d - v.wall);
    }
    const float fibre_kept = std::max(fibre, static_cast<float>(kFibreWallMax * 0.7) - outer);
    return std::min(lumen, fibre_kept);
  }

  LatticeSlice fibres_;
  std::vector<PlacedVessel> placed_;
  int cells_ = 0;
  std::vector<std::vector<std::uint32_t>> grid_;  // kGridUm bins -> vessels that reach them
};

class Walnut final : public Specimen {
 public:
  explicit Walnut(std::uint64_t seed) : seed_(seed) {
    Rng rng(stream_seed(seed, 0x57414C4E55ull));  // "WALNU"
    LatticeRecipe r;
    r.file_width_mean = 16, r.file_width_sd = 2.0, r.file_width_min = 11, r.file_width_max = 22;
    r.ray_every_min = 6, r.ray_every_max = 14;
    r.ray_group_min = 1, r.ray_group_max = 3;
    r.ray_width_min = 9, r.ray_width_max = 12;
    r.ray_cell_min = 20, r.ray_cell_max = 50;
    r.ray_wall = 1.5;
    r.cell_at = [](double) { return CellShape{15.0, 3.5}; };
    r.size_jitter = 0.15;
    r.min_radial_um = 9;
    r.taper_probability = 0.25;
    fibres_ = build_file_lattice(r, rng);
    place_vessels(rng);
  }

  Species species() const override { return Species::kWalnut; }
  std::unique_ptr<SpecimenSlice> slice(double z) const override {
    return std::make_unique<WalnutSlice>(fibres_, vessels_, z);
  }
  std::string describe() const override {
    std::ostringstream s;
    s << "walnut seed=" << seed_ << " vessels=" << vessels_.size() << " fibre_files=" << fibres_.files.size();
    return s.str();
  }

 private:
  bool fits(const Vessel& c) const {
    const double reach = kSpecimenHalfExtentUm + 60;
    if (std::fabs(c.cx) > reach || std::fabs(c.cy) > reach) return false;
    for (const Vessel& v : vessels_) {
      const double need = std::max(c.ax, c.ay) + std::max(v.ax, v.ay) + c.wall + v.wall + 12.0;
      if (std::hypot(c.cx - v.cx, c.cy - v.cy) < need) return false;
    }
    return true;
  }

  Vessel random_vessel(Rng& rng, double cx, double cy) const {
    Vessel v;
    // Diameter of the circle of equal area, 50-200 µm, more small than large;
    // radially oval by up to 25 %.
    const double diameter = 50.0 + 150.0 * std::pow(rng.uniform(), 1.6);
    const double elongation = std::sqrt(rng.uniform(1.0, 1.25));
    v.ax = 0.5 * diameter * elongation;
    v.ay = 0.5 * diameter / elongation;
    v.cx = cx, v.cy = cy;
    v.wall = rng.uniform(3.0, 4.0);
    v.drift_amp = rng.uniform(0.5, 1.5);
    v.drift_k = kTwoPi / rng.uniform(800, 3000);
    v.drift_phase_x = rng.uniform(0, kTwoPi);
    v.drift_phase_y = rng.uniform(0, kTwoPi);
    return v;
  }

  // Dart throwing for ~28 vessels per mm²; a quarter get a radial partner
  // whose outer wall touches theirs (a radial multiple).
  void place_vessels(Rng& rng) {
    const double span = 2 * (kSpecimenHalfExtentUm + 60);
    const int target = static_cast<int>(28e-6 * span * span);
    for (int attempt = 0; attempt < 4000 && static_cast<int>(vessels_.size()) < target; ++attempt) {
      Vessel v = random_vessel(rng, rng.uniform(-span / 2, span / 2), rng.uniform(-span / 2, span / 2));
      if (!fits(v)) continue;
      vessels_.push_back(v);
      if (rng.chance(0.25)) {
        Vessel p = random_vessel(rng, 0, 0);
        const double side = rng.chance(0.5) ? 1.0 : -1.0;
        p.cx = v.cx + side * (v.ax + v.wall + p.ax + p.wall);
        p.cy = v.cy;
        p.drift_amp = v.drift_amp, p.drift_k = v.drift_k;  // a multiple drifts as one
        p.drift_phase_x = v.drift_phase_x, p.drift_phase_y = v.drift_phase_y;
        // The partner only has to clear the others, not the vessel it touches.
        const Vessel self = vessels_.back();
        vessels_.pop_back();
        if (fits(p)) vessels_.push_back(p);
        vessels_.push_back(self);
      }
    }
  }

  std::uint64_t seed_;
  FileLattice fibres_;
  std::vector<Vessel> vessels_;
};

}  // namespace

std::unique_ptr<Specimen> make_walnut(std::uint64_t seed) { return std::make_unique<Walnut>(seed); }

}  // namespace wood3d::sim
