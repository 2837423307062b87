// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Grows a FileLattice from a recipe: what the cambium would lay down for a
// species. Spruce and walnut differ only in their recipes.

#include <functional>
#include <vector>

#include "file_lattice.h"
#include "wood3d/sim/random.h"

namespace wood3d::sim {

struct CellShape {
  double radial_um = 30;  // box size along x
  double wall_um = 2.5;   // single wall thickness
};

struct LatticeRecipe {
  // Tangential width of ordinary files.
  double file_width_mean = 34, file_width_sd = 2.5, file_width_min = 26, file_width_max = 42;
  // Rays: after every ray_every_min..max ordinary files, a group of
  // ray_group_min..max ray files.
  int ray_every_min = 5, ray_every_max = 10;
  int ray_group_min = 1, ray_group_max = 1;
  double ray_width_min = 10, ray_width_max = 14;
  double ray_cell_min = 40, ray_cell_max = 120;
  double ray_wall = 1.5;
  // Mean cell shape at radial position x; per cell jittered by these relative sds.
  std::function<CellShape(double x)> cell_at;
  double size_jitter = 0.07, wall_jitter = 0.08;
  double min_radial_um = 8, min_wall_um = 1.0;
  // Lumen shape: corner radius as a fraction of the smaller half-size, and
  // how far off centre a lumen may sit, as a fraction of the wall.
  double roundness_min = 0.35, roundness_max = 0.95;
  double lumen_offset_fraction = 0.2;
  // Cells end exactly at these x (annual-ring boundaries), increasing.
  std::vector<double> hard_boundaries;
  // Lateral drift along z: of every lumen within its cell, and (smaller) of
  // every boundary.
  double lumen_drift_um = 0.4;
  double drift_amplitude_um = 0.15;
  double drift_wavelength_min_um = 500, drift_wavelength_max_um = 2000;
  // Tapered ends: probability per cell within the first stack_length_um of z.
  double taper_probability = 0.3;
  double taper_half_min_um = 20, taper_half_max_um = 45;
  double stack_length_um = 3000;
};

FileLattice build_file_lattice(const LatticeRecipe& recipe, Rng& rng);

}  // namespace wood3d::sim
