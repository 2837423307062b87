// SPDX-License-Identifier: AGPL-3.0-or-later
// Gmsh .msh 4.1, ASCII: one volume entity per material (its tag is the
// material number, with a physical group of the same number named WALL or
// LUMEN), all nodes in one block on the first volume, one element block
// per material. Element types 5 (hex8), 4 (tet4) and 11 (tet10).

#include <algorithm>
#include <array>
#include <limits>

#include "export_internal.h"
#include "wood3d/base/file_util.h"

namespace wood3d::mesh::detail {
namespace {

int gmsh_type(ElementType t) {
  switch (t) {
    case ElementType::kHex8: return 5;
    case ElementType::kTet4: return 4;
    case ElementType::kTet10: return 11;
  }
  return 0;
}

// Gmsh's 10-node tetrahedron numbers the edges 01 12 20 03 32 13: its last
// two edge nodes are ours (Abaqus's 13 and 23, 0-based) swapped. Hexahedra
// and linear tetrahedra share our order.
constexpr std::array<std::size_t, 10> kTet10ToGmsh = {0, 1, 2, 3, 4, 5, 6, 7, 9, 8};

// The format, and provenance and units as comments.
void put_head(TextBuffer& b, const Mesh& mesh) {
  b.put("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
  // Comments are sections Gmsh skips; provenance and units live there.
  b.put("$Comments\nwood3d mesh; units: length mm\n");
  for (const auto& [key, value] : mesh.provenance.fields) {
    b.put(one_line(key));
    b.put(": ");
    b.put(one_line(value));
    b.put('\n');
  }
  b.put("$EndComments\n");
}

void put_physical_names(TextBuffer& b, const std::vector<Material>& present) {
  b.put("$PhysicalNames\n");
  b.put_int(static_cast<std::int64_t>(present.size()));
  b.put('\n');
  for (Material m : present) {
    b.put("3 ");
    b.put_int(static_cast<int>(m));
    b.put(" \"");
    b.put(material_name(m));
    b.put("\"\n");
  }
  b.put("$EndPhysicalNames\n");
}

// Bounding box of all nodes for every entity: a reader needs a box, not
// a tight one.
void put_entities(TextBuffer& b, const Mesh& mesh, const std::vector<Material>& present) {
  Point3 lo{0, 0, 0}, hi{0, 0, 0};
  if (!mesh.nodes.empty()) {
    lo = hi = mesh.nodes.front();
    for (const Point3& p : mesh.nodes) {
      for (std::size_t k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], p[k]);
        hi[k] = std::max(hi[k], p[k]);
      }
    }
  }
  b.put("$Entities\n0 0 0 ");
  b.put_int(static_cast<std::int64_t>(present.size()));
  b.put('\n');
  for (Material m : present) {
    b.put_int(static_cast<int>(m));
    for (double v : {lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]}) {
      b.put(' ');
      b.put_double(v);
    }
    b.put(" 1 ");
    b.put_int(static_cast<int>(m));
    b.put(" 0\n");
  }
  b.put("$EndEntities\n");
}

void put_nodes(TextBuffer& b, const Mesh& mesh, const std::vector<Material>& present) {
  const auto node_count = static_cast<std::int64_t>(mesh.nodes.size());
  const int volume = present.empty() ? 1 : static_cast<int>(present.front());
  b.put("$Nodes\n");
  b.put(node_count > 0 ? "1 " : "0 ");
  b.put_int(node_count);
  b.put(node_count > 0 ? " 1 " : " 0 ");
  b.put_int(node_count);
  b.put('\n');
  if (node_count > 0) {
    b.put("3 ");
    b.put_int(volume);
    b.put(" 0 ");
    b.put_int(node_count);
    b.put('\n');
    for (std::int64_t i = 1; i <= node_count; ++i) {
      b.put_int(i);
      b.put('\n');
    }
    for (const Point3& p : mesh.nodes) {
      b.put_coords(p, " ");
      b.put('\n');
    }
  }
  b.put("$EndNodes\n");
}

// One block per material, in `present`'s order.
void put_elements(TextBuffer& b, const Mesh& mesh, const std::vector<Material>& present) {
  const std::size_t element_count = mesh.element_count();
  b.put("$Elements\n");
  b.put_int(static_cast<std::int64_t>(present.size()));
  b.put(' ');
  b.put_int(static_cast<std::int64_t>(element_count));
  b.put(element_count > 0 ? " 1 " : " 0 ");
  b.put_int(static_cast<std::int64_t>(element_count));
  b.put('\n');
  const std::size_t n = static_cast<std::size_t>(nodes_per_element(mesh.type));
  for (Material m : present) {
    const auto in_block = std::count(mesh.materials.begin(), mesh.materials.end(), m);
    b.put("3 ");
    b.put_int(static_cast<int>(m));
    b.put(' ');
    b.put_int(gmsh_type(mesh.type));
    b.put(' ');
    b.put_int(static_cast<std::int64_t>(in_block));
    b.put('\n');
    for (std::size_t e = 0; e < element_count; ++e) {
      if (mesh.materials[e] != m) continue;
      const auto el = mesh.element(e);
      b.put_int(static_cast<std::int64_t>(e + 1));  // element ids are the same in every format
      for (std::size_t k = 0; k < n; ++k) {
        b.put(' ');
        b.put_int(el[mesh.type == ElementType::kTet10 ? kTet10ToGmsh[k] : k]);
      }
      b.put('\n');
    }
  }
  b.put("$EndElements\n");
}

}  // namespace

Status write_msh(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions&) {
  const auto node_count = static_cast<std::int64_t>(mesh.nodes.size());
  const std::size_t element_count = mesh.element_count();
  TextBuffer b(static_cast<std::size_t>(node_count) * 80 + element_count * 120 + 4096);
  std::vector<Material> present;
  for (Material m : {Material::kWall, Material::kLumen}) {
    if (std::find(mesh.materials.begin(), mesh.materials.end(), m) != mesh.materials.end()) present.push_back(m);
  }
  put_head(b, mesh);
  put_physical_names(b, present);
  put_entities(b, mesh, present);
  put_nodes(b, mesh, present);
  put_elements(b, mesh, present);
  return write_file_atomically(path, b.bytes());
}

}  // namespace wood3d::mesh::detail
