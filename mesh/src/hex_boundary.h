// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The boundary of a whole hexahedral mesh, found from its elements alone
// (the boundary smoother has the mesh, not the label grid): a face is on the
// boundary when one element has it, or when the two elements that share it
// are of different materials (the wall-lumen interface of `--lumen`). It also
// marks the nodes where the surface of one material is not a 2-manifold,
// which the smoother must not move: an edge with other than two boundary
// faces, or a node whose faces form more than one fan (two pieces touching
// at a corner). Moving such a node would drag both pieces at once and could
// push one into the other, which no per-element check sees.

#include <array>
#include <cstdint>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

struct HexBoundary {
  // Each boundary face once, its four nodes in cyclic order.
  std::vector<std::array<NodeId, 4>> quads;
  // One per node (index id - 1): 1 where a material's surface is not manifold.
  std::vector<std::uint8_t> non_manifold;
};

// Precondition: mesh.type is kHex8. Fails (kCorrupt) when a face belongs to
// more than two elements, which no valid mesh has.
Result<HexBoundary> hex_boundary(const Mesh& mesh);

}  // namespace wood3d::mesh
