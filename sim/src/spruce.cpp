// SPDX-License-Identifier: AGPL-3.0-or-later
// Norway spruce (Picea abies) in cross-section: tracheids in radial files.
// Earlywood tracheids are wide (30-40 µm) with thin walls (2-3 µm); across the
// ring they grade into radially flattened latewood (10-15 µm radial) with
// thick walls (4-7 µm); the next ring starts abruptly with earlywood again.
// Uniseriate rays cross the files radially every 5-10 files.

#include <cmath>
#include <sstream>

#include "file_lattice.h"
#include "lattice_builder.h"
#include "species.h"

namespace wood3d::sim {
namespace {

struct SpruceRing {
  double boundary_um;  // one ring boundary; others every width_um
  double width_um;
  double earlywood_end = 0.55;  // fraction of the ring where the transition starts
  double latewood_start = 0.85; // ... and where it is complete

  // Position in the ring, 0 right after a boundary (earlywood) to 1 before the next.
  double fraction(double x) const {
    const double f = std::fmod(x - boundary_um, width_um) / width_um;
    return f < 0 ? f + 1 : f;
  }
  // 0 in earlywood, 1 in latewood, smooth in between.
  double lateness(double x) const {
    const double f = fraction(x);
    if (f <= earlywood_end) return 0;
    if (f >= latewood_start) return 1;
    const double t = (f - earlywood_end) / (latewood_start - earlywood_end);
    return 0.5 - 0.5 * std::cos(3.141592653589793 * t);
  }
};

class SpruceSlice final : public SpecimenSlice {
 public:
  SpruceSlice(const FileLattice& lattice, double z) : slice_(lattice, z) {}
  float wall_distance(double x, double y) const override { return slice_.distance(x, y); }
  void wall_distance_row(double x0, double y0, double dx, double dy, int n, float* out) const override {
    slice_.distance_row(x0, y0, dx, dy, n, out);
  }
  void wall_distance_points(const double* xs, const double* ys, int n, float* out) const override {
    slice_.distance_points(xs, ys, n, out);
  }

 private:
  LatticeSlice slice_;
};

class Spruce final : public Specimen {
 public:
  explicit Spruce(std::uint64_t seed) : seed_(seed) {
    Rng rng(stream_seed(seed, 0x5350525543ull));  // "SPRUC"
    // The ring boundary lies within ±150 µm of the centre so every field of
    // view (±300 µm radially) shows latewood meeting the next earlywood.
    ring_.boundary_um = rng.uniform(-150, 150);
    ring_.width_um = rng.uniform(450, 520);
    LatticeRecipe r;
    const SpruceRing ring = ring_;
    r.cell_at = [ring](double x) {
      const double late = ring.lateness(x);
      return CellShape{36.0 + (13.0 - 36.0) * late, 2.5 + (4.8 - 2.5) * late};
    };
    for (double b = ring_.boundary_um - 3 * ring_.width_um; b < 3 * ring_.width_um; b += ring_.width_um)
      r.hard_boundaries.push_back(b);
    lattice_ = build_file_lattice(r, rng);
  }

  Species species() const override { return Species::kSpruce; }
  std::unique_ptr<SpecimenSlice> slice(double z) const override {
    return std::make_unique<SpruceSlice>(lattice_, z);
  }
  std::string describe() const override {
    std::ostringstream s;
    s << "spruce seed=" << seed_ << " ring_boundary_x_um=" << ring_.boundary_um
      << " ring_width_um=" << ring_.width_um << " files=" << lattice_.files.size();
    return s.str();
  }

 private:
  std::uint64_t seed_;
  SpruceRing ring_{};
  FileLattice lattice_;
};

}  // namespace

std::unique_ptr<Specimen> make_spruce(std::uint64_t seed) { return std::make_unique<Spruce>(seed); }

}  // namespace wood3d::sim
