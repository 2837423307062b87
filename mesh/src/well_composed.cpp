// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/well_composed.h"

namespace wood3d::mesh {

namespace {

// One pass over the layer; returns voxels filled in it.
std::uint64_t repair_pass(std::span<const std::uint8_t> below, std::span<std::uint8_t> cur, int nx, int ny) {
  const auto w = static_cast<std::size_t>(nx);
  std::uint64_t filled = 0;
  auto fill = [&](std::size_t i) {
    if (cur[i] == 0) { cur[i] = 1; ++filled; }
  };
  const bool has_below = !below.empty();
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
      const bool right = x + 1 < nx, up = y + 1 < ny;
      // In-plane edge configuration in the square (x..x+1, y..y+1).
      if (right && up) {
        const std::uint8_t a = cur[i], b = cur[i + 1], c = cur[i + w], d = cur[i + w + 1];
        if (a == d && b == c && a != b) fill(a == 0 ? i : i + 1);
      }
      if (!has_below) continue;
      // Edge configurations in the vertical squares (x..x+1) and (y..y+1).
      if (right && below[i] == cur[i + 1] && below[i + 1] == cur[i] && below[i] != below[i + 1]) {
        fill(cur[i] == 0 ? i : i + 1);
      }
      if (up && below[i] == cur[i + w] && below[i + w] == cur[i] && below[i] != below[i + w]) {
        fill(cur[i] == 0 ? i : i + w);
      }
      // Corner configurations in the cube (x..x+1, y..y+1, below..cur):
      // exactly two opposite corners differ from the other six.
      if (right && up) {
        const std::size_t q[4] = {i, i + 1, i + w, i + w + 1};  // opposite of q[k] in-plane is q[3-k]
        int solid = 0;
        for (std::size_t k : q) solid += below[k] + cur[k];
        if (solid != 2 && solid != 6) continue;
        const std::uint8_t odd = solid == 2 ? 1 : 0;  // the value of the two odd corners
        for (int k = 0; k < 4; ++k) {
          if (below[q[k]] != odd || cur[q[3 - k]] != odd) continue;
          // The odd pair is below[q[k]] and cur[q[3-k]]; check it is alone.
          int matches = 0;
          for (std::size_t m : q) matches += (below[m] == odd) + (cur[m] == odd);
          if (matches != 2) continue;
          // Solid pair: fill above the lower one; the in-plane pass then
          // joins it to the upper one. Void pair: fill the upper void.
          fill(odd == 1 ? q[k] : q[3 - k]);
        }
      }
    }
  }
  return filled;
}

}  // namespace

std::uint64_t repair_layer(std::span<const std::uint8_t> below, std::span<std::uint8_t> current, int nx, int ny) {
  std::uint64_t total = 0;
  for (;;) {
    const std::uint64_t filled = repair_pass(below, current, nx, ny);
    if (filled == 0) return total;
    total += filled;
  }
}

std::uint64_t make_well_composed(LabelGrid& grid) {
  std::uint64_t total = 0;
  for (int z = 0; z < grid.nz; ++z) {
    std::span<const std::uint8_t> below;
    if (z > 0) below = grid.slice(z - 1);
    total += repair_layer(below, grid.slice(z), grid.nx, grid.ny);
  }
  return total;
}

bool is_well_composed(const LabelGrid& grid) {
  LabelGrid copy = grid;
  return make_well_composed(copy) == 0;
}

}  // namespace wood3d::mesh
