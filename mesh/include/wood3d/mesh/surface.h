// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The boundary of the solid phase as TetGen's input: every face between a
// solid voxel and a void one (or the outside) is one quadrilateral facet.
// On a well-composed grid this surface is watertight (every edge has exactly
// two faces) and never touches itself, so TetGen gets a valid PLC without
// any repair of its own. Enclosed voids (cavities) get one hole point each,
// so that TetGen carves them out instead of filling them.

#include <array>
#include <cstdint>
#include <vector>

#include "wood3d/mesh/label_grid.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

// A point inside one region of a multi-material PLC and the material TetGen
// should give the tetrahedra of that region (its region attribute).
struct RegionSeed {
  Point3 point;  // µm
  Material material;
};

struct BoundarySurface {
  std::vector<Point3> points;                     // µm
  std::vector<std::array<std::int32_t, 4>> quads; // 0-based point indices, outward-ordered
  std::vector<Point3> holes;                      // µm, one inside each void component
  std::vector<RegionSeed> regions;                // two materials: one per component of each
};

// Precondition: `grid` is well-composed (see well_composed.h).
BoundarySurface voxel_boundary(const LabelGrid& grid);

// Both phases, for a mesh of wall and lumen: the faces between solid and
// void (each once) and the whole box's faces, so the PLC fills the box and
// the wall-lumen interface is shared; one region seed in every solid
// component (kWall) and every void component (kLumen); no holes. Edges where
// the interface meets the box have three faces: the PLC is not a manifold
// surface, but TetGen's piecewise linear complex allows it.
BoundarySurface voxel_interfaces(const LabelGrid& grid);

// Faces between solid and void (or the outside): the size of the surface
// voxel_boundary would build, counted without building it (for estimates).
std::size_t boundary_face_count(const LabelGrid& grid);

// Checks that every edge of the surface has exactly two faces (watertight
// and manifold); returns the number of edges that do not.
std::size_t non_manifold_edges(const BoundarySurface& surface);

}  // namespace wood3d::mesh
