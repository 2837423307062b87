// SPDX-License-Identifier: AGPL-3.0-or-later
#include "lattice_builder.h"

#include <algorithm>
#include <cmath>

namespace wood3d::sim {
namespace {

// The lattice reaches a little beyond the specimen's guaranteed extent so
// every point inside it lies in a cell.
constexpr double kReach = kSpecimenHalfExtentUm + 20.0;
constexpr double kTwoPi = 6.283185307179586;

DriftingLine drifting(double position, const LatticeRecipe& r, Rng& rng) {
  DriftingLine line;
  line.position = position;
  line.amplitude = r.drift_amplitude_um * rng.uniform(0.5, 1.0);
  line.wavenumber = kTwoPi / rng.uniform(r.drift_wavelength_min_um, r.drift_wavelength_max_um);
  line.phase = rng.uniform(0, kTwoPi);
  return line;
}

double clamp_sd(Rng& rng, double mean, double rel_sd, double lo) {
  return std::max(lo, mean * (1.0 + rel_sd * rng.normal()));
}

void add_taper(LatticeCell& cell, const LatticeRecipe& r, Rng& rng) {
  if (!rng.chance(r.taper_probability)) return;
  cell.taper_z = static_cast<float>(rng.uniform(0, r.stack_length_um));
  cell.taper_half_length = static_cast<float>(rng.uniform(r.taper_half_min_um, r.taper_half_max_um));
}

// No two cells are alike: rounder or squarer lumens, set a little off centre.
void add_irregularity(LatticeCell& cell, const LatticeRecipe& r, Rng& rng) {
  cell.roundness = static_cast<float>(rng.uniform(r.roundness_min, r.roundness_max));
  cell.offset_x = static_cast<float>(rng.uniform(-1, 1) * r.lumen_offset_fraction * cell.wall);
  cell.offset_y = static_cast<float>(rng.uniform(-1, 1) * r.lumen_offset_fraction * cell.wall);
  cell.drift_amp = static_cast<float>(r.lumen_drift_um * rng.uniform(0.5, 1.0));
  cell.drift_k = static_cast<float>(kTwoPi / rng.uniform(r.drift_wavelength_min_um, r.drift_wavelength_max_um));
  cell.drift_phase_x = static_cast<float>(rng.uniform(0, kTwoPi));
  cell.drift_phase_y = static_cast<float>(rng.uniform(0, kTwoPi));
}

// Ordinary cells along one file, following the radial profile and stopping
// exactly at every hard (ring) boundary.
void grow_ordinary_file(LatticeFile& file, const LatticeRecipe& r, Rng& rng) {
  const double first = r.cell_at(-kReach).radial_um;
  double x = -kReach - rng.uniform(0, first);
  file.x_boundaries.push_back(drifting(x, r, rng));
  auto next_hard = [&](double from) {
    for (double b : r.hard_boundaries)
      if (b > from + 1e-9) return b;
    return 1e300;
  };
  while (x < kReach) {
    // Just inside the cell: a cell starting on a ring boundary belongs to the
    // new ring even when rounding puts x a hair before the boundary.
    const CellShape mean = r.cell_at(x + 1e-3);
    double size = clamp_sd(rng, mean.radial_um, r.size_jitter, r.min_radial_um);
    const double hard = next_hard(x);
    double end = x + size;
    // Do not leave a sliver in front of a ring boundary: when what would be
    // left is less than 40 % of a cell, this cell ends on the boundary.
    if (end > hard - 0.4 * r.cell_at(end).radial_um) end = hard;
    size = end - x;
    LatticeCell cell;
    cell.boundary = file.x_boundaries.size() - 1;
    const CellShape at_centre = r.cell_at(x + 0.5 * size);
    cell.wall = static_cast<float>(clamp_sd(rng, at_centre.wall_um, r.wall_jitter, r.min_wall_um));
    add_taper(cell, r, rng);
    add_irregularity(cell, r, rng);
    // Neighbouring cells drift in opposite directions (the second of each
    // pair mirrors the first), so the drift of any field of view averages
    // out to nearly nothing: the block as a whole does not move.
    if (file.cells.size() % 2 == 1) {
      const LatticeCell& partner = file.cells.back();
      cell.drift_amp = partner.drift_amp;
      cell.drift_k = partner.drift_k;
      cell.drift_phase_x = partner.drift_phase_x + static_cast<float>(0.5 * kTwoPi);
      cell.drift_phase_y = partner.drift_phase_y + static_cast<float>(0.5 * kTwoPi);
    }
    file.cells.push_back(cell);
    x = end;
    DriftingLine line = drifting(x, r, rng);
    // A ring boundary is one straight line shared by every file.
    if (x == hard) line.amplitude = 0;
    file.x_boundaries.push_back(line);
  }
}

void grow_ray_file(LatticeFile& file, const LatticeRecipe& r, Rng& rng) {
  double x = -kReach - rng.uniform(0, r.ray_cell_max);
  file.x_boundaries.push_back(drifting(x, r, rng));
  while (x < kReach) {
    LatticeCell cell;
    cell.boundary = file.x_boundaries.size() - 1;
    cell.wall = static_cast<float>(clamp_sd(rng, r.ray_wall, r.wall_jitter, r.min_wall_um));
    file.cells.push_back(cell);
    x += rng.uniform(r.ray_cell_min, r.ray_cell_max);
    file.x_boundaries.push_back(drifting(x, r, rng));
  }
}

}  // namespace

FileLattice build_file_lattice(const LatticeRecipe& r, Rng& rng) {
  FileLattice lattice;
  double y = -kReach - rng.uniform(0, r.file_width_mean);
  lattice.y_boundaries.push_back(drifting(y, r, rng));
  int until_ray = rng.uniform_int(r.ray_every_min, r.ray_every_max);
  int rays_left = 0;
  while (y < kReach) {
    LatticeFile file;
    file.boundary = lattice.y_boundaries.size() - 1;
    double width;
    if (rays_left > 0) {
      file.ray = true;
      width = rng.uniform(r.ray_width_min, r.ray_width_max);
      --rays_left;
      if (rays_left == 0) until_ray = rng.uniform_int(r.ray_every_min, r.ray_every_max);
      grow_ray_file(file, r, rng);
    } else {
      width = std::clamp(rng.normal(r.file_width_mean, r.file_width_sd), r.file_width_min, r.file_width_max);
      grow_ordinary_file(file, r, rng);
      if (--until_ray == 0) rays_left = rng.uniform_int(r.ray_group_min, r.ray_group_max);
    }
    lattice.files.push_back(std::move(file));
    y += width;
    lattice.y_boundaries.push_back(drifting(y, r, rng));
  }
  return lattice;
}

}  // namespace wood3d::sim
