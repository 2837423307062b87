// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Small meshes built by hand, with known volumes, for the exporter and
// quality tests and for the independent readers of the script test.

#include <string>
#include <vector>

#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh::testing {

// A 2 x 2 x 2 block of cubes of side `h` sharing nodes (27 nodes); the lower
// layer WALL, the upper LUMEN.
Mesh hex_block(double h = 0.5);
// The same block with every cube cut into six tetrahedra around its 0-6
// diagonal (48 tetrahedra, 27 nodes).
Mesh tet_block(double h = 0.5);
// tet_block with a node in the middle of every edge (C3D10 order).
Mesh tet10_block(double h = 0.5);
// One unit cube with four half-size cubes on top (an octree's 2:1 step):
// five hanging nodes on the shared face, tied to the coarse face's corners.
Mesh tied_hexes();

struct Fixture {
  std::string name;
  Mesh mesh;
};
// Every fixture above, with provenance and (for one of them) an orientation.
std::vector<Fixture> all_fixtures();

}  // namespace wood3d::mesh::testing
