// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/label_grid.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace wood3d::mesh {

Status check_voxel_size(const VoxelSize& size) {
  const std::pair<const char*, double> axes[] = {{"x", size.x_um}, {"y", size.y_um}, {"z", size.z_um}};
  for (const auto& [axis, value] : axes) {
    if (!std::isfinite(value) || value <= 0.0) {
      return invalid_argument(std::string("spacing ") + axis + " = " + std::to_string(value) +
                              " µm: every voxel spacing must be a positive number");
    }
    // Beyond these the mesh's coordinates (in mm) lose their precision or
    // overflow in TetGen's predicates.
    if (value < kMinVoxelUm || value > kMaxVoxelUm) {
      char shown[32];
      std::snprintf(shown, sizeof shown, "%g", value);
      return invalid_argument(std::string("spacing ") + axis + " = " + shown + " µm: expected 1e-6 µm to 1e6 µm (1 m)");
    }
  }
  return Status::ok();
}

std::size_t LabelGrid::solid_count() const {
  return static_cast<std::size_t>(std::count_if(labels.begin(), labels.end(), [](std::uint8_t v) { return v != 0; }));
}

double LabelGrid::solid_fraction() const {
  return labels.empty() ? 0.0 : static_cast<double>(solid_count()) / static_cast<double>(labels.size());
}

LabelGrid grid_from_volume(const pipeline::Volume& volume) {
  LabelGrid grid(volume.width(), volume.height(), volume.depth(),
                 VoxelSize{volume.spacing().x_um, volume.spacing().y_um, volume.spacing().z_um});
  for (int z = 0; z < volume.depth(); ++z) {
    const auto& s = volume.slice(z);
    auto out = grid.slice(z);
    std::transform(s.begin(), s.end(), out.begin(), [](std::uint8_t v) -> std::uint8_t { return v != 0 ? 1 : 0; });
  }
  return grid;
}

}  // namespace wood3d::mesh
