// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/truth_volume.h"

namespace wood3d::sim {

TruthGrid centred_grid(int nx, int ny, int nz, double vx, double vy, double vz) {
  TruthGrid g{nx, ny, nz, vx, vy, vz, -nx * vx / 2, -ny * vy / 2, 0.0};
  return g;
}

std::vector<std::uint8_t> sample_labels(const Specimen& specimen, const TruthGrid& g) {
  const auto slice_size = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
  std::vector<std::uint8_t> labels(slice_size * static_cast<std::size_t>(g.nz), 0);
  std::vector<float> row(static_cast<std::size_t>(g.nx));
  for (int z = 0; z < g.nz; ++z) {
    const auto slice = specimen.slice(g.origin_z_um + (z + 0.5) * g.voxel_z_um);
    for (int y = 0; y < g.ny; ++y) {
      slice->wall_distance_row(g.origin_x_um + 0.5 * g.voxel_x_um, g.origin_y_um + (y + 0.5) * g.voxel_y_um,
                               g.voxel_x_um, 0.0, g.nx, row.data());
      std::uint8_t* out = labels.data() + static_cast<std::size_t>(z) * slice_size + static_cast<std::size_t>(y) * static_cast<std::size_t>(g.nx);
      for (int x = 0; x < g.nx; ++x) out[x] = row[static_cast<std::size_t>(x)] > 0.0f ? 1 : 0;
    }
  }
  return labels;
}

}  // namespace wood3d::sim
