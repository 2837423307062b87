// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The connection rule for voxels that touch only along an edge or at a
// corner: wood3d CONNECTS them. Such contacts come from sampling a wall that
// runs obliquely through the grid (after binning especially) and are the
// same wall; meshing them as they are would give a hex mesh two elements
// that share one edge or one node (a singular hinge in the solver) and
// TetGen a non-manifold boundary. So before meshing, every critical
// configuration is removed by turning void voxels solid:
//
//   edge: in a 2 x 2 square of voxels around an edge, two diagonal solids
//         and two diagonal voids — one of the voids becomes solid;
//   corner: in a 2 x 2 x 2 cube, solid (or void) only at two opposite
//         corners — void voxels are filled until the pair is face-connected.
//
// The result is "well-composed": solid and void are both manifold, 6- and
// 26-connected components coincide, and the voxel boundary is a closed
// 2-manifold surface. Components (26-connected) are preserved except where a
// filled voxel also touches a third component, which the counts before and
// after report. Only void becomes solid, so the wall never thins.
//
// It works layer by layer (a layer is repaired against the one below and
// never changed again), so that the streaming hex mesher can use it.

#include <cstdint>
#include <span>

#include "wood3d/mesh/label_grid.h"

namespace wood3d::mesh {

// Repairs `current` (nx x ny, 0/1) in place against `below` (empty for the
// first layer, which is then repaired on its own). Returns voxels filled.
std::uint64_t repair_layer(std::span<const std::uint8_t> below, std::span<std::uint8_t> current, int nx, int ny);

// The whole grid, bottom to top. Returns voxels filled.
std::uint64_t make_well_composed(LabelGrid& grid);

// Whether a grid has no critical configuration (for tests and checks).
bool is_well_composed(const LabelGrid& grid);

}  // namespace wood3d::mesh
