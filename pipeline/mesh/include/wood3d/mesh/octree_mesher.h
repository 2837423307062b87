// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The adaptive octree mesh: hexahedra fine at the walls' surfaces and
// coarse inside thick solid, 2:1-balanced (neighbours through a face, an
// edge or a corner differ by at most one level), made solver-usable with
// hanging-node constraints. Where a fine leaf meets a coarse one, the fine
// leaf's nodes on the coarse edge or face are tied to the coarse corners by
// linear interpolation (u = 1/2 (a + b) on an edge, 1/4 (a + b + c + d) on
// a face): exactly the field the coarse element has there, so the mesh is
// conforming in displacement. Ties of ties are resolved, so no dependent
// node appears on the right-hand side of another tie (CalculiX and ANSYS
// reject that). Exported as *EQUATION (.inp) and CE (.cdb).
//
// The leaves cover exactly the solid voxels, so the mesh volume equals the
// voxel volume; leaves are cubes in voxel index space (boxes in mm when the
// voxels are not cubes).

#include <cstdint>

#include "wood3d/base/status.h"
#include "wood3d/mesh/label_grid.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

struct OctreeOptions {
  int max_level = 4;  // coarsest leaf 2^max_level voxels on a side
};

struct OctreeReport {
  std::uint64_t repaired_voxels = 0;
  std::size_t components_before = 0;    // 26-connected voxels
  std::size_t components_after = 0;     // elements sharing a node
  std::uint64_t uniform_elements = 0;   // the hex mesh at the finest level: solid voxels
  std::uint64_t leaves_per_level[16] = {};
  std::size_t hanging_nodes = 0;
  int balance_passes = 0;
};

// Meshes the solid of `grid` (repaired in place by the connection rule).
Result<Mesh> octree_mesh(LabelGrid& grid, const OctreeOptions& options, OctreeReport* report = nullptr);

}  // namespace wood3d::mesh
