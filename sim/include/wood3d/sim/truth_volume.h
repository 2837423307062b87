// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A specimen's exact label volume on a voxel grid, without a camera: what a
// perfect pipeline would produce. The meshers' and the solver's validation
// runs on it (the honeycomb's solid fraction and stiffness are known in
// closed form), and `wood3d phantom` writes it for users who want to test
// their own mesh settings.

#include <cstdint>
#include <vector>

#include "wood3d/sim/specimen.h"

namespace wood3d::sim {

struct TruthGrid {
  int nx = 0, ny = 0, nz = 0;
  double voxel_x_um = 1, voxel_y_um = 1, voxel_z_um = 1;
  double origin_x_um = 0, origin_y_um = 0, origin_z_um = 0;  // centre of voxel (0,0,0) minus half a voxel
};

// Centred on the specimen's axis when the origin is left at its default.
TruthGrid centred_grid(int nx, int ny, int nz, double vx, double vy, double vz);

// 1 where the specimen has cell wall at the voxel's centre, 0 elsewhere;
// x fastest, then y, then z.
std::vector<std::uint8_t> sample_labels(const Specimen& specimen, const TruthGrid& grid);

}  // namespace wood3d::sim
