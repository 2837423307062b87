// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Resolution for meshing. Sections are 15 µm apart and pixels 0.47 µm wide
// (32:1), so a voxel mesh at full resolution has needle-shaped elements and
// billions of them. Binning in the plane (factor f: f x f pixels become one
// voxel) and subdivision along the stack (each section becomes n layers)
// bring the voxels close to cubes.
//
// Binning must not break thin walls: a wall one or two pixels thick covers
// less than half of a 4 x 4 block and would vanish under a majority vote,
// cutting the lattice into pieces. The `kPreserve` rule keeps such a block
// solid when its solid pixels cross it from one side to the opposite side
// (a wall passing through) and no block beside it along the wall is solid
// already (which would carry the wall: the edge of a thick wall does not
// grow by half a block); isolated specks still go.

#include <cstdint>
#include <span>
#include <vector>

#include "wood3d/mesh/label_grid.h"

namespace wood3d::mesh {

enum class BinRule : std::uint8_t {
  kMajority,  // solid when more than half of the block is solid (exactly half: a checkerboard decides)
  kPreserve,  // majority, or solid pixels spanning the block (thin walls survive)
};

struct BinCounts {
  std::uint64_t changed_voxels = 0;  // fine voxels whose label differs from their block's
  std::uint64_t kept_by_span = 0;    // blocks made solid only by the span rule
};

// Bins one slice (nx x ny, 0/1) by `factor`; the output is ceil(nx/f) x
// ceil(ny/f) (edge blocks are partial). Adds to `counts`.
std::vector<std::uint8_t> bin_slice(std::span<const std::uint8_t> slice, int nx, int ny, int factor, BinRule rule,
                                    BinCounts& counts);

// The whole grid binned in the plane by `factor` and each layer repeated
// `subdivide` times along the stack; voxel sizes follow.
LabelGrid resample(const LabelGrid& grid, int factor, int subdivide, BinRule rule, BinCounts& counts);

// Refinement: every voxel split into n x n x n (a slice: n x n in the
// plane). The same solid, n times finer elements: how a mesh is checked for
// convergence (walls that bend need several elements through them).
std::vector<std::uint8_t> refine_slice(std::span<const std::uint8_t> slice, int nx, int ny, int n);
LabelGrid refine(const LabelGrid& grid, int n);

}  // namespace wood3d::mesh
