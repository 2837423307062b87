// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The meshers' view of a label volume: 0 void (lumen or outside), 1 solid
// (cell wall), x fastest, then y, then z, with the voxel size in µm. Slices
// are what the streaming path sees; a whole grid is for the meshers that need
// the whole solid (TetGen, the octree) and for tests.

#include <cstdint>
#include <span>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::mesh {

struct VoxelSize {
  double x_um = 0.47, y_um = 0.47, z_um = 15.0;
};

// Checks a voxel size before anything is meshed with it: every spacing
// positive, finite ("spacing z = 0 µm" must not become a flat mesh) and
// between kMinVoxelUm and kMaxVoxelUm.
inline constexpr double kMinVoxelUm = 1e-6;
inline constexpr double kMaxVoxelUm = 1e6;
Status check_voxel_size(const VoxelSize& size);

struct LabelGrid {
  int nx = 0, ny = 0, nz = 0;
  VoxelSize voxel;
  std::vector<std::uint8_t> labels;  // nx*ny*nz, 0 or 1

  LabelGrid() = default;
  LabelGrid(int x, int y, int z, VoxelSize v)
      : nx(x), ny(y), nz(z), voxel(v), labels(static_cast<std::size_t>(x) * static_cast<std::size_t>(y) * static_cast<std::size_t>(z), 0) {}

  std::size_t slice_size() const { return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny); }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(nx) + static_cast<std::size_t>(x);
  }
  std::uint8_t at(int x, int y, int z) const { return labels[index(x, y, z)]; }
  std::uint8_t& at(int x, int y, int z) { return labels[index(x, y, z)]; }
  // Outside the grid is void: what the meshers see beyond the ROI.
  std::uint8_t get(int x, int y, int z) const {
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) return 0;
    return at(x, y, z);
  }
  std::span<const std::uint8_t> slice(int z) const { return {labels.data() + static_cast<std::size_t>(z) * slice_size(), slice_size()}; }
  std::span<std::uint8_t> slice(int z) { return {labels.data() + static_cast<std::size_t>(z) * slice_size(), slice_size()}; }
  std::size_t solid_count() const;
  double solid_fraction() const;
};

// The pipeline's volume as a grid (labels copied, spacing kept).
LabelGrid grid_from_volume(const pipeline::Volume& volume);

}  // namespace wood3d::mesh
