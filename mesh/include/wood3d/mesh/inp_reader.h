// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Reads back the flat .inp files wood3d writes (and other flat decks made of
// *NODE, *ELEMENT, *ELSET and *EQUATION blocks): what the analysis needs to
// place boundary conditions and to map the displacement field onto the mesh.
// Keywords it does not know are skipped; what it cannot read is an error
// that names the file and line.

#include <filesystem>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

// One linear constraint: sum of coefficient * u(node, dof) = 0.
struct InpEquation {
  struct Term { NodeId node; int dof; double coefficient; };
  std::vector<Term> terms;  // the first is the dependent (dense ids)
};

struct InpContents {
  Mesh mesh;                              // ids renumbered densely in file order
  std::vector<std::string> element_sets;  // names seen in ELSET= or *ELSET
  std::vector<NodeId> dependent_nodes;    // first node of every *EQUATION (dense ids)
  std::vector<InpEquation> equations;     // every *EQUATION, in file order
  std::vector<std::int64_t> file_node_ids;  // dense id -> id in the file
};

Result<InpContents> read_inp(const std::filesystem::path& path);

}  // namespace wood3d::mesh
