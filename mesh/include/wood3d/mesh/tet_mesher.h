// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Quality tetrahedra of the solid phase with TetGen 1.5: the voxel boundary
// (surface.h) is the PLC, TetGen's -p -q makes the mesh. The boundary is the
// voxel surface itself, so the mesh volume equals the voxel volume and every
// solid component survives; the price is the staircase of the voxels, which
// the hex mesh has too.
//
// TetGen must not be able to take the caller (the daemon) down: it runs in a
// child process with a memory limit, and a crash, an abort, an exhausted
// limit or one of its error codes come back as a Status.

#include <cstddef>
#include <cstdint>

#include "wood3d/base/status.h"
#include "wood3d/mesh/label_grid.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

struct TetOptions {
  double max_radius_edge = 1.4;   // TetGen -q first value
  double min_dihedral_deg = 12.0; // TetGen -q second value
  double max_edge_um = 0.0;       // > 0: volume bound of a regular tet with this edge (-a)
  bool quadratic = false;         // 10-node tetrahedra (mid-edge nodes added by wood3d)
  bool with_lumen = false;        // mesh the lumen too (material kLumen, TetGen region attributes)
  bool isolate = true;            // run TetGen in a child process
  std::size_t memory_limit_bytes = std::size_t{8} << 30;  // of the child (RLIMIT_AS)
};

struct TetReport {
  std::uint64_t repaired_voxels = 0;
  std::size_t components_before = 0;  // 26-connected voxels
  std::size_t components_after = 0;   // tetrahedra sharing a node
  std::size_t boundary_quads = 0;
  double voxel_volume_mm3 = 0.0;
  double mesh_volume_mm3 = 0.0;   // of the wall
  double lumen_volume_mm3 = 0.0;  // with_lumen: of the lumen tetrahedra
  std::string switches;
};

// Meshes the solid of `grid` (repaired in place by the connection rule).
Result<Mesh> tet_mesh(LabelGrid& grid, const TetOptions& options, TetReport* report = nullptr);

}  // namespace wood3d::mesh
