// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/mesh.h"

#include <numeric>
#include <string>
#include <vector>

namespace wood3d::mesh {

int nodes_per_element(ElementType t) {
  switch (t) {
    case ElementType::kHex8: return 8;
    case ElementType::kTet4: return 4;
    case ElementType::kTet10: return 10;
  }
  return 0;
}

const char* element_type_name(ElementType t) {
  switch (t) {
    case ElementType::kHex8: return "hex8";
    case ElementType::kTet4: return "tet4";
    case ElementType::kTet10: return "tet10";
  }
  return "?";
}

const char* material_name(Material m) {
  switch (m) {
    case Material::kWall: return "WALL";
    case Material::kLumen: return "LUMEN";
  }
  return "?";
}

Status MeshBuilder::add_nodes(std::span<const Point3> points) {
  mesh_.nodes.insert(mesh_.nodes.end(), points.begin(), points.end());
  return Status::ok();
}

Status MeshBuilder::add_elements(ElementType type, Material material, std::span<const NodeId> connectivity) {
  if (has_elements_ && type != mesh_.type) {
    return invalid_argument(std::string("a mesh holds one element type: got ") + element_type_name(type) +
                            " after " + element_type_name(mesh_.type));
  }
  const auto n = static_cast<std::size_t>(nodes_per_element(type));
  if (connectivity.size() % n != 0) return internal_error("connectivity is not a whole number of elements");
  const auto node_count = static_cast<NodeId>(mesh_.nodes.size());
  for (NodeId id : connectivity) {
    if (id < 1 || id > node_count) {
      return internal_error("element names node " + std::to_string(id) + " of " + std::to_string(node_count));
    }
  }
  mesh_.type = type;
  has_elements_ = true;
  mesh_.connectivity.insert(mesh_.connectivity.end(), connectivity.begin(), connectivity.end());
  mesh_.materials.insert(mesh_.materials.end(), connectivity.size() / n, material);
  return Status::ok();
}

Status MeshBuilder::add_ties(std::span<const NodeTie> ties) {
  mesh_.ties.insert(mesh_.ties.end(), ties.begin(), ties.end());
  return Status::ok();
}

Status replay(const Mesh& mesh, MeshSink& sink) {
  if (Status s = sink.add_nodes(mesh.nodes); !s) return s;
  // Runs of one material go together, so that writers see few blocks.
  const auto n = static_cast<std::size_t>(nodes_per_element(mesh.type));
  std::size_t begin = 0;
  while (begin < mesh.element_count()) {
    std::size_t end = begin + 1;
    while (end < mesh.element_count() && mesh.materials[end] == mesh.materials[begin]) ++end;
    std::span<const NodeId> run(mesh.connectivity.data() + begin * n, (end - begin) * n);
    if (Status s = sink.add_elements(mesh.type, mesh.materials[begin], run); !s) return s;
    begin = end;
  }
  if (Status s = sink.add_ties(mesh.ties); !s) return s;
  return sink.finish();
}

double tet_volume(const Point3& a, const Point3& b, const Point3& c, const Point3& d) {
  const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  const double wx = d[0] - a[0], wy = d[1] - a[1], wz = d[2] - a[2];
  return (ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx)) / 6.0;
}


double element_volume(const Mesh& mesh, std::size_t e) {
  const auto el = mesh.element(e);
  auto p = [&](int i) -> const Point3& { return mesh.node(el[static_cast<std::size_t>(i)]); };
  if (mesh.type == ElementType::kHex8) {
    // Six tetrahedra around the 0-6 diagonal: exact for any trilinear hex
    // whose faces are planar, which is every hex wood3d makes until the
    // boundary smoother bends a few faces slightly (smoothing.h).
    return tet_volume(p(0), p(1), p(2), p(6)) + tet_volume(p(0), p(2), p(3), p(6)) +
           tet_volume(p(0), p(3), p(7), p(6)) + tet_volume(p(0), p(7), p(4), p(6)) +
           tet_volume(p(0), p(4), p(5), p(6)) + tet_volume(p(0), p(5), p(1), p(6));
  }
  return tet_volume(p(0), p(1), p(2), p(3));  // corners of a tet4 or tet10
}

std::size_t element_components(const Mesh& m, const Material* material) {
  std::vector<std::size_t> parent(m.nodes.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  std::vector<std::uint8_t> used(m.nodes.size(), 0);
  for (std::size_t e = 0; e < m.element_count(); ++e) {
    if (material != nullptr && m.materials[e] != *material) continue;
    const auto el = m.element(e);
    const auto first = static_cast<std::size_t>(el[0] - 1);
    for (NodeId n : el) {
      const auto k = static_cast<std::size_t>(n - 1);
      used[k] = 1;
      parent[find(k)] = find(first);
    }
  }
  std::size_t roots = 0;
  for (std::size_t i = 0; i < parent.size(); ++i) roots += used[i] != 0 && find(i) == i;
  return roots;
}

double mesh_volume(const Mesh& mesh, const Material* material) {
  double v = 0.0;
  for (std::size_t e = 0; e < mesh.element_count(); ++e) {
    if (material == nullptr || mesh.materials[e] == *material) v += element_volume(mesh, e);
  }
  return v;
}

}  // namespace wood3d::mesh
