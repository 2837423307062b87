// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/resample.h"

#include <algorithm>

namespace wood3d::mesh {

namespace {

// Whether the solid pixels of the block [x0,x1) x [y0,y1) connect its left
// side to its right side, or its top to its bottom (4-connected flood fill
// inside the block; blocks are small, at most 16 x 16 in practice).
// Bit 1: left to right; bit 2: top to bottom.
int solid_spans_block(std::span<const std::uint8_t> s, int nx, int x0, int x1, int y0, int y1) {
  const int w = x1 - x0, h = y1 - y0;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(w * h), 0);
  std::vector<int> stack;
  auto solid = [&](int x, int y) { return s[static_cast<std::size_t>((y0 + y) * nx + x0 + x)] != 0; };
  auto flood = [&](bool from_left) {
    std::fill(seen.begin(), seen.end(), 0);
    stack.clear();
    const int n = from_left ? h : w;
    for (int i = 0; i < n; ++i) {
      const int x = from_left ? 0 : i, y = from_left ? i : 0;
      if (solid(x, y)) { seen[static_cast<std::size_t>(y * w + x)] = 1; stack.push_back(y * w + x); }
    }
    while (!stack.empty()) {
      const int p = stack.back();
      stack.pop_back();
      const int x = p % w, y = p / w;
      if (from_left ? x == w - 1 : y == h - 1) return true;
      const int nbr[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
      for (const auto& q : nbr) {
        if (q[0] < 0 || q[1] < 0 || q[0] >= w || q[1] >= h) continue;
        auto& mark = seen[static_cast<std::size_t>(q[1] * w + q[0])];
        if (mark == 0 && solid(q[0], q[1])) { mark = 1; stack.push_back(q[1] * w + q[0]); }
      }
    }
    return false;
  };
  return (flood(true) ? 1 : 0) | (flood(false) ? 2 : 0);
}

}  // namespace

std::vector<std::uint8_t> bin_slice(std::span<const std::uint8_t> s, int nx, int ny, int factor, BinRule rule,
                                    BinCounts& counts) {
  if (factor <= 1) return {s.begin(), s.end()};
  const int bx = (nx + factor - 1) / factor, by = (ny + factor - 1) / factor;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(bx) * static_cast<std::size_t>(by), 0);
  std::vector<int> solid_in(out.size(), 0), total_in(out.size(), 0);
  auto at = [&](int i, int j) { return static_cast<std::size_t>(j) * static_cast<std::size_t>(bx) + static_cast<std::size_t>(i); };
  // 1. The vote. Half-solid blocks alternate in a checkerboard: always
  //    calling them solid would thicken every wall that crosses blocks at
  //    their middle (+9 % of solid volume on spruce binned 2).
  for (int j = 0; j < by; ++j) {
    const int y0 = j * factor, y1 = std::min(ny, y0 + factor);
    for (int i = 0; i < bx; ++i) {
      const int x0 = i * factor, x1 = std::min(nx, x0 + factor);
      int solid = 0;
      for (int y = y0; y < y1; ++y) {
        const std::uint8_t* row = s.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(nx);
        for (int x = x0; x < x1; ++x) solid += row[x] != 0;
      }
      const int total = (x1 - x0) * (y1 - y0);
      solid_in[at(i, j)] = solid;
      total_in[at(i, j)] = total;
      out[at(i, j)] = (2 * solid > total || (2 * solid == total && ((i + j) & 1) == 0)) ? 1 : 0;
    }
  }
  // 2. Thin walls: a block the vote left void stays solid when a wall
  //    crosses it and no solid block beside the wall carries it already
  //    (for a wall crossing left to right, the blocks above and below). So
  //    the edge of a thick wall does not grow; a one-pixel wall survives.
  if (rule == BinRule::kPreserve) {
    const std::vector<std::uint8_t> vote = out;
    auto voted = [&](int i, int j) { return i >= 0 && j >= 0 && i < bx && j < by && vote[at(i, j)] != 0; };
    for (int j = 0; j < by; ++j) {
      for (int i = 0; i < bx; ++i) {
        if (vote[at(i, j)] != 0 || solid_in[at(i, j)] == 0) continue;
        const int x0 = i * factor, y0 = j * factor;
        const int spans = solid_spans_block(s, nx, x0, std::min(nx, x0 + factor), y0, std::min(ny, y0 + factor));
        const bool across_x = (spans & 1) != 0 && !voted(i, j - 1) && !voted(i, j + 1);
        const bool across_y = (spans & 2) != 0 && !voted(i - 1, j) && !voted(i + 1, j);
        if (across_x || across_y) {
          out[at(i, j)] = 1;
          ++counts.kept_by_span;
        }
      }
    }
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    counts.changed_voxels += static_cast<std::uint64_t>(out[k] != 0 ? total_in[k] - solid_in[k] : solid_in[k]);
  }
  return out;
}

LabelGrid resample(const LabelGrid& grid, int factor, int subdivide, BinRule rule, BinCounts& counts) {
  factor = std::max(1, factor);
  subdivide = std::max(1, subdivide);
  const int bx = (grid.nx + factor - 1) / factor, by = (grid.ny + factor - 1) / factor;
  LabelGrid out(bx, by, grid.nz * subdivide,
                VoxelSize{grid.voxel.x_um * factor, grid.voxel.y_um * factor, grid.voxel.z_um / subdivide});
  for (int z = 0; z < grid.nz; ++z) {
    const auto binned = bin_slice(grid.slice(z), grid.nx, grid.ny, factor, rule, counts);
    for (int k = 0; k < subdivide; ++k) std::copy(binned.begin(), binned.end(), out.slice(z * subdivide + k).begin());
  }
  return out;
}

std::vector<std::uint8_t> refine_slice(std::span<const std::uint8_t> slice, int nx, int ny, int n) {
  const auto w = static_cast<std::size_t>(nx) * static_cast<std::size_t>(n);
  std::vector<std::uint8_t> out(w * static_cast<std::size_t>(ny) * static_cast<std::size_t>(n));
  for (int y = 0; y < ny; ++y) {
    std::uint8_t* row = out.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(n) * w;
    for (int x = 0; x < nx; ++x) {
      std::fill_n(row + static_cast<std::size_t>(x) * static_cast<std::size_t>(n), n, slice[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(x)]);
    }
    for (int k = 1; k < n; ++k) std::copy_n(row, w, row + static_cast<std::size_t>(k) * w);
  }
  return out;
}

LabelGrid refine(const LabelGrid& grid, int n) {
  n = std::max(1, n);
  if (n == 1) return grid;
  LabelGrid out(grid.nx * n, grid.ny * n, grid.nz * n,
                VoxelSize{grid.voxel.x_um / n, grid.voxel.y_um / n, grid.voxel.z_um / n});
  for (int z = 0; z < grid.nz; ++z) {
    const auto fine = refine_slice(grid.slice(z), grid.nx, grid.ny, n);
    for (int k = 0; k < n; ++k) std::copy(fine.begin(), fine.end(), out.slice(z * n + k).begin());
  }
  return out;
}

}  // namespace wood3d::mesh
