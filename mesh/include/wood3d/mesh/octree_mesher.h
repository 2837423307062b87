// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The adaptive octree mesh: hexahedra fine at the walls' surfaces and
// coarse inside thick solid, 2:1-balanced (leaves sharing part of a face
// differ by at most one level; with OctreeBalance::kFull also leaves that
// touch at an edge or a corner), made solver-usable with hanging-node
// constraints. Where a fine leaf meets a coarse one, the fine leaf's nodes
// inside the coarse edge or face are tied to the coarse corners by the
// coarse element's own (bi)linear interpolation (u = 1/2 (a + b) at an
// edge's middle, 1/4 (a + b + c + d) at a face's centre), so the mesh is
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

// Which neighbours of a leaf may differ from it by at most one level.
enum class OctreeBalance {
  kFace,  // those through a face: the usual 2:1 octree
  kFull,  // those through a face, an edge or a corner
};

struct OctreeOptions {
  int max_level = 4;  // coarsest leaf 2^max_level voxels on a side
  // Leaves that hold a voxel of the solid's surface are at most this level:
  // 0 keeps the surface at the voxel, where walls bend (their stresses peak
  // there); the default lets any whole cube be a leaf.
  int surface_level = 15;
  OctreeBalance balance = OctreeBalance::kFace;
  bool search_offset = true;  // shift the octree's grid by the one voxel that saves most leaves
};

struct OctreeReport {
  std::uint64_t repaired_voxels = 0;
  std::size_t components_before = 0;    // 26-connected voxels
  std::size_t components_after = 0;     // elements sharing a node
  std::uint64_t uniform_elements = 0;   // the hex mesh at the finest level: solid voxels
  std::uint64_t leaves_per_level[16] = {};
  std::size_t hanging_nodes = 0;
  int balance_passes = 0;
  int offset[3] = {};  // the grid's shift in voxels (x, y, z)
};

// Meshes the solid of `grid` (repaired in place by the connection rule).
Result<Mesh> octree_mesh(LabelGrid& grid, const OctreeOptions& options, OctreeReport* report = nullptr);

}  // namespace wood3d::mesh
