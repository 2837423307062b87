// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Optional smoothing of the voxel staircase on the boundary of a whole
// hexahedral mesh: Taubin's lambda|mu filter (a shrinking Laplacian step,
// then an inflating one, so the surface loses its corners but hardly any
// volume) applied to the nodes of the solid's surface, with the Laplacian
// over surface neighbours only (nodes joined by an edge of a boundary face).
//
// What may move: only nodes of boundary faces that are not on the box's
// faces (the cut faces of the ROI, where a solver's boundary conditions go).
// A node on one box face moves within that plane, on a box edge along the
// edge, and a box corner not at all, so the box stays a box. Interior nodes
// and nodes where a material's surface is not a 2-manifold stay where they
// are. No node moves more than `max_offset` of the shortest edge from where
// it started: surfaces at least one voxel apart then cannot meet.
//
// The guard: after each step every element touched by a move is measured
// with the quality report's scaled Jacobian; where one falls below
// `min_scaled_jacobian`, the moves of its nodes in that step are halved,
// halved again, then undone, until every element holds the limit. The
// output keeps it for every element because the state before each step did.
//
// Hexahedral meshes only, without ties (an octree's hanging nodes would
// leave their coarse faces). Single-threaded; the mesh is modified in place.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "wood3d/base/status.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

struct SmoothingOptions {
  int iterations = 10;               // Taubin iterations, each a lambda step and a mu step; 0: nothing moves
  double lambda = 0.5;               // 0 < lambda < 1
  double mu = -0.53;                 // mu < -lambda: the inflating step is the stronger
  double min_scaled_jacobian = 0.2;  // every element of the output holds it; in (0, 1)
  double max_offset = 0.45;          // of the mesh's shortest edge; in (0, 0.5)
  // The box whose faces stay planar, {min, max} corners in mm; none: the
  // nodes' bounding box. Give the ROI's box when the solid may not reach it.
  std::optional<std::array<Point3, 2>> box;
};

struct SmoothingReport {
  std::size_t surface_nodes = 0;       // nodes of the boundary faces that do not lie in a box face
  std::size_t box_nodes = 0;           // of them, on a box face or edge (constrained to it)
  std::size_t pinned_nodes = 0;        // of them, held: non-manifold, or a box corner
  std::size_t moved_nodes = 0;         // nodes not where they started
  int iterations = 0;
  double min_scaled_jacobian_before = 0, min_scaled_jacobian_after = 0;  // over all elements
  std::uint64_t moves_rejected = 0;    // node moves of a step the guard cut back (halved, quartered or undone)
  std::uint64_t moves_undone = 0;      // of them, undone entirely
  double max_offset_mm = 0;            // the largest distance a node ended from its start
  double volume_before_mm3 = 0, volume_after_mm3 = 0;            // all elements
  double wall_volume_before_mm3 = 0, wall_volume_after_mm3 = 0;  // material WALL
};

// Fails, leaving the mesh as it was, on a mesh that is not hex8, has ties,
// already has an element below the limit, or on options out of range (each
// error names the option).
Result<SmoothingReport> smooth_boundary(Mesh& mesh, const SmoothingOptions& options);

}  // namespace wood3d::mesh
