// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A procedural block of wood in physical units with exact ground truth.
// Coordinates in µm: x radial, y tangential (the section plane), z along the
// fibre (the stacking axis; section k lies at z = k * thickness). The origin
// is the centre of the block; every specimen is defined on at least
// |x|, |y| <= kSpecimenHalfExtentUm, which covers the field of view under the
// largest simulated motion.
//
// Geometry is described by a signed distance to the nearest lumen boundary:
// positive in cell wall, negative in lumen. Its zero level is the true label;
// near the boundary (within a few µm) it is the Euclidean distance, which is
// what anti-aliasing and defocus need.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "wood3d/base/status.h"

namespace wood3d::sim {

inline constexpr double kSpecimenHalfExtentUm = 800.0;

enum class Species : std::uint8_t { kSpruce, kWalnut, kHoneycomb };

const char* species_name(Species s);
Result<Species> parse_species(std::string_view name);

// The specimen's cross-section at one z. Immutable; safe to share between
// threads.
class SpecimenSlice {
 public:
  virtual ~SpecimenSlice() = default;
  // Signed distance in µm to the nearest lumen boundary (> 0: cell wall).
  virtual float wall_distance(double x_um, double y_um) const = 0;
  // The same along a line of `n` points (x0 + i*dx, y0 + i*dy): what the
  // renderer asks for, one image row at a time. Implementations cache the
  // cell they are in, since neighbouring pixels almost always share it.
  virtual void wall_distance_row(double x0, double y0, double dx, double dy, int n, float* out) const;
  // The same at `n` arbitrary points (xs[i], ys[i]), for a distorted section
  // whose pixels do not lie on a line of the block; neighbours still share
  // cells.
  virtual void wall_distance_points(const double* xs, const double* ys, int n, float* out) const;
};

// A vessel's lumen in one section: the points inside the ellipse with
// semi-axes ax along x and ay along y around (cx, cy), in µm.
struct VesselLumen {
  double cx_um = 0, cy_um = 0, ax_um = 0, ay_um = 0;
};

class Specimen {
 public:
  virtual ~Specimen() = default;
  virtual Species species() const = 0;
  virtual std::unique_ptr<SpecimenSlice> slice(double z_um) const = 0;
  // The solid (cell wall) area fraction when it is known exactly (honeycomb).
  virtual std::optional<double> exact_solid_fraction() const { return std::nullopt; }
  // Every vessel lumen the generator placed, where it lies at z (the lumen
  // slice(z) draws for it, up to float rounding), for comparing measured
  // vessels with the placed ones; empty for species without vessels.
  virtual std::vector<VesselLumen> vessel_lumens(double /*z_um*/) const { return {}; }
  // One line for manifests: the parameters that made this specimen.
  virtual std::string describe() const = 0;
};

// Parameters of the honeycomb, exposed because tests and the mechanics
// validation need them exactly.
struct HoneycombParams {
  double apothem_um = 20.0;  // centre to the middle of a wall (flat-to-flat 40 µm)
  double wall_um = 4.0;      // full thickness of a wall between two cells
};
double honeycomb_solid_fraction(const HoneycombParams& p);

// Same species and seed -> the same block, on every machine.
std::unique_ptr<Specimen> make_specimen(Species species, std::uint64_t seed);
std::unique_ptr<Specimen> make_honeycomb(const HoneycombParams& params);

}  // namespace wood3d::sim
