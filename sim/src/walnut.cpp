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
// all that rendering needs), positive outside. inv2 = 1/a^2, inv4 = 1/a^4.
float ellipse_distance(float px, float py, float inv2x, float inv2y, float inv4x, float inv4y) {
  const float q = px * px * inv2x + py * py * inv2y;
  // Deep in the lumen (within 70 % of the semi-axes, so at least 7 µm from
  // the wall of the smallest vessel) only the sign matters: skip the roots.
  if (q < 0.49f) return -1e3f;
  const float k0 = std::sqrt(q);
  const float k1 = std::sqrt(px * px * inv4x + py * py * inv4y);
  if (k1 < 1e-12f) return -1e3f;  // at the centre: deep in the lumen
  return k0 * (k0 - 1.0f) / k1;
}

// Where a vessel's centre lies at z (it drifts along the fibre).
float drifted_x(const Vessel& v, double z) {
  return static_cast<float>(v.cx + v.drift_amp * std::sin(v.drift_k * z + v.drift_phase_x));
}
float drifted_y(const Vessel& v, double z) {
  return static_cast<float>(v.cy + v.drift_amp * std::sin(v.drift_k * z + v.drift_phase_y));
}

struct PlacedVessel {
  float cx, cy, wall;
  float inv2x, inv2y, inv4x, inv4y;
  float reach2;  // squared radius beyond which the vessel does not matter
};

class WalnutSlice final : public SpecimenSlice {
 public:
  WalnutSlice(const FileLattice& fibres, const std::vector<Vessel>& vessels, double z)
      : fibres_(fibres, z) {
    cells_ = static_cast<int>(std::ceil(2 * kSpecimenHalfExtentUm / kGridUm)) + 1;
    grid_.assign(static_cast<std::size_t>(cells_ * cells_), {});
    for (const Vessel& v : vessels) {
      PlacedVessel p;
      p.cx = drifted_x(v, z), p.cy = drifted_y(v, z);
      p.inv2x = static_cast<float>(1.0 / (v.ax * v.ax));
      p.inv2y = static_cast<float>(1.0 / (v.ay * v.ay));
      p.inv4x = p.inv2x * p.inv2x;
      p.inv4y = p.inv2y * p.inv2y;
      p.wall = static_cast<float>(v.wall);
      const double reach = std::max(v.ax, v.ay) + v.wall + kFibreWallMax + 1;
      p.reach2 = static_cast<float>(reach * reach);
      const auto index = static_cast<std::uint32_t>(placed_.size());
      placed_.push_back(p);
      // The grid lists every vessel whose reach (a circle) covers a bin, so a
      // point look-up and a row look-up find the same vessels.
      const int gx0 = bin(p.cx - reach), gx1 = bin(p.cx + reach);
      const int gy0 = bin(p.cy - reach), gy1 = bin(p.cy + reach);
      for (int gy = gy0; gy <= gy1; ++gy)
        for (int gx = gx0; gx <= gx1; ++gx) grid_[static_cast<std::size_t>(gy * cells_ + gx)].push_back(index);
    }
  }

  float wall_distance(double x, double y) const override {
    return combine(fibres_.distance(x, y), x, y);
  }
  void wall_distance_points(const double* xs, const double* ys, int n, float* out) const override {
    fibres_.distance_points(xs, ys, n, out);
    for (int i = 0; i < n; ++i) out[i] = combine(out[i], xs[i], ys[i]);
  }
  // Along a row only the few vessels whose reach the row crosses matter, and
  // only over the stretch where it does: solve |p0 + i d - c|^2 <= reach^2
  // for i, then apply exactly the per-point rule inside that stretch.
  void wall_distance_row(double x0, double y0, double dx, double dy, int n, float* out) const override {
    fibres_.distance_row(x0, y0, dx, dy, n, out);
    thread_local std::vector<float> lumen, outer;
    lumen.assign(static_cast<std::size_t>(n), 1e9f);
    outer.assign(static_cast<std::size_t>(n), 1e9f);
    int touched_lo = n, touched_hi = -1;
    const double a = dx * dx + dy * dy;
    for (const PlacedVessel& v : placed_) {
      const double ox = x0 - v.cx, oy = y0 - v.cy;
      const double b = 2 * (ox * dx + oy * dy);
      const double c = ox * ox + oy * oy - static_cast<double>(v.reach2);
      const double disc = b * b - 4 * a * c;
      if (disc < 0) continue;
      const double root = std::sqrt(disc);
      const int lo = std::max(0, static_cast<int>(std::floor((-b - root) / (2 * a))) - 1);
      const int hi = std::min(n - 1, static_cast<int>(std::ceil((-b + root) / (2 * a))) + 1);
      for (int i = lo; i <= hi; ++i) {
        const float px = static_cast<float>(x0 + i * dx) - v.cx, py = static_cast<float>(y0 + i * dy) - v.cy;
        if (px * px + py * py > v.reach2) continue;
        const float d = ellipse_distance(px, py, v.inv2x, v.inv2y, v.inv4x, v.inv4y);
        lumen[static_cast<std::size_t>(i)] = std::min(lumen[static_cast<std::size_t>(i)], d);
        outer[static_cast<std::size_t>(i)] = std::min(outer[static_cast<std::size_t>(i)], d - v.wall);
        touched_lo = std::min(touched_lo, i);
        touched_hi = std::max(touched_hi, i);
      }
    }
    for (int i = touched_lo; i <= touched_hi; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (lumen[k] < 1e8f) out[i] = merge(out[i], lumen[k], outer[k]);
    }
  }

 private:
  int bin(double v) const {
    return std::clamp(static_cast<int>((v + kSpecimenHalfExtentUm) * (1.0 / kGridUm)), 0, cells_ - 1);
  }

  // Lumen = vessel lumens, plus fibre lumens that keep a fibre wall's
  // distance from every vessel's outer surface.
  static float merge(float fibre, float lumen, float outer) {
    const float fibre_kept = std::max(fibre, static_cast<float>(kFibreWallMax * 0.7) - outer);
    return std::min(lumen, fibre_kept);
  }

  float combine(float fibre, double x, double y) const {
    const auto& near = grid_[static_cast<std::size_t>(bin(y) * cells_ + bin(x))];
    float lumen = 1e9f, outer = 1e9f;
    for (std::uint32_t k : near) {
      const PlacedVessel& v = placed_[k];
      const float px = static_cast<float>(x) - v.cx, py = static_cast<float>(y) - v.cy;
      // Beyond the reach of its wall and a fibre wall the vessel changes nothing.
      if (px * px + py * py > v.reach2) continue;
      const float d = ellipse_distance(px, py, v.inv2x, v.inv2y, v.inv4x, v.inv4y);
      lumen = std::min(lumen, d);
      outer = std::min(outer, d - v.wall);
    }
    return lumen < 1e8f ? merge(fibre, lumen, outer) : fibre;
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
  std::vector<VesselLumen> vessel_lumens(double z) const override {
    std::vector<VesselLumen> out;
    for (const Vessel& v : vessels_) out.push_back({drifted_x(v, z), drifted_y(v, z), v.ax, v.ay});
    return out;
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
    v.drift_amp = rng.uniform(0.2, 0.5);  // a few vessels carry much of the registration: keep them steady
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
      // Two draws in a fixed order: as arguments of one call they would be
      // unsequenced, and g++ draws them right to left on amd64 but left to
      // right on aarch64 (every vessel mirrored; docs/arm64.md). This order is
      // amd64's, so its sections stay what they were.
      const double cy = rng.uniform(-span / 2, span / 2);
      const double cx = rng.uniform(-span / 2, span / 2);
      Vessel v = random_vessel(rng, cx, cy);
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
