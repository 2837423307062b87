// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mesh_fixtures.h"

#include <algorithm>
#include <map>
#include <utility>

namespace wood3d::mesh::testing {
namespace {

NodeId grid_id(int i, int j, int k) { return 1 + i + 3 * j + 9 * k; }

void add_grid_nodes(Mesh& m, double h) {
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 3; ++i) m.nodes.push_back({i * h, j * h, k * h});
    }
  }
}

std::array<NodeId, 8> cube(int i, int j, int k) {
  return {grid_id(i, j, k),         grid_id(i + 1, j, k),     grid_id(i + 1, j + 1, k),
          grid_id(i, j + 1, k),     grid_id(i, j, k + 1),     grid_id(i + 1, j, k + 1),
          grid_id(i + 1, j + 1, k + 1), grid_id(i, j + 1, k + 1)};
}

void add_provenance(Mesh& m, const std::string& what) {
  m.provenance.add("fixture", what);
  m.provenance.add("spacing_mm", "0.00047 0.00047 0.015");
  m.provenance.add("roi", "x 0..512, y 0..512, sections 0..200");
}

}  // namespace

Mesh hex_block(double h) {
  Mesh m;
  m.type = ElementType::kHex8;
  add_grid_nodes(m, h);
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 2; ++i) {
        const auto c = cube(i, j, k);
        m.connectivity.insert(m.connectivity.end(), c.begin(), c.end());
        m.materials.push_back(k == 0 ? Material::kWall : Material::kLumen);
      }
    }
  }
  return m;
}

Mesh tet_block(double h) {
  Mesh m;
  m.type = ElementType::kTet4;
  add_grid_nodes(m, h);
  static constexpr int kTets[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6},
                                      {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 2; ++i) {
        const auto c = cube(i, j, k);
        for (const auto& t : kTets) {
          for (int v : t) m.connectivity.push_back(c[static_cast<std::size_t>(v)]);
          m.materials.push_back(k == 0 ? Material::kWall : Material::kLumen);
        }
      }
    }
  }
  return m;
}

Mesh tet10_block(double h) {
  Mesh lin = tet_block(h);
  Mesh m;
  m.type = ElementType::kTet10;
  m.nodes = lin.nodes;
  m.materials = lin.materials;
  std::map<std::pair<NodeId, NodeId>, NodeId> mid;
  auto midpoint = [&](NodeId a, NodeId b) {
    const std::pair<NodeId, NodeId> key{std::min(a, b), std::max(a, b)};
    auto [it, fresh] = mid.try_emplace(key, 0);
    if (fresh) {
      const Point3& p = m.nodes[static_cast<std::size_t>(a - 1)];
      const Point3& q = m.nodes[static_cast<std::size_t>(b - 1)];
      m.nodes.push_back({(p[0] + q[0]) / 2, (p[1] + q[1]) / 2, (p[2] + q[2]) / 2});
      it->second = static_cast<NodeId>(m.nodes.size());
    }
    return it->second;
  };
  static constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};  // Abaqus C3D10
  for (std::size_t e = 0; e < lin.element_count(); ++e) {
    const auto t = lin.element(e);
    m.connectivity.insert(m.connectivity.end(), t.begin(), t.end());
    for (const auto& ed : kEdges) {
      m.connectivity.push_back(midpoint(t[static_cast<std::size_t>(ed[0])], t[static_cast<std::size_t>(ed[1])]));
    }
  }
  return m;
}

Mesh tied_hexes() {
  Mesh m;
  m.type = ElementType::kHex8;
  // Coarse cube corners 1..8.
  for (double z : {0.0, 1.0}) {
    m.nodes.push_back({0, 0, z});
    m.nodes.push_back({1, 0, z});
    m.nodes.push_back({1, 1, z});
    m.nodes.push_back({0, 1, z});
  }
  const NodeId coarse[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  m.connectivity.insert(m.connectivity.end(), coarse, coarse + 8);
  m.materials.push_back(Material::kWall);
  // Fine grid on z = 1 (corners shared with the coarse top face) and z = 1.5.
  auto fine = [&](int i, int j, int layer) -> NodeId {
    if (layer == 0) {
      if (i == 0 && j == 0) return 5;
      if (i == 2 && j == 0) return 6;
      if (i == 2 && j == 2) return 7;
      if (i == 0 && j == 2) return 8;
    }
    return 0;
  };
  std::map<std::array<int, 3>, NodeId> ids;
  auto id = [&](int i, int j, int layer) {
    if (NodeId c = fine(i, j, layer); c != 0) return c;
    auto [it, fresh] = ids.try_emplace({i, j, layer}, 0);
    if (fresh) {
      m.nodes.push_back({0.5 * i, 0.5 * j, 1.0 + 0.5 * layer});
      it->second = static_cast<NodeId>(m.nodes.size());
    }
    return it->second;
  };
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      const NodeId c[8] = {id(i, j, 0),     id(i + 1, j, 0),     id(i + 1, j + 1, 0), id(i, j + 1, 0),
                           id(i, j, 1),     id(i + 1, j, 1),     id(i + 1, j + 1, 1), id(i, j + 1, 1)};
      m.connectivity.insert(m.connectivity.end(), c, c + 8);
      m.materials.push_back(Material::kWall);
    }
  }
  // Hanging nodes on the coarse top face (corners 5 6 7 8).
  m.ties.push_back({id(1, 0, 0), {{5, 0.5}, {6, 0.5}}});
  m.ties.push_back({id(2, 1, 0), {{6, 0.5}, {7, 0.5}}});
  m.ties.push_back({id(1, 2, 0), {{7, 0.5}, {8, 0.5}}});
  m.ties.push_back({id(0, 1, 0), {{8, 0.5}, {5, 0.5}}});
  m.ties.push_back({id(1, 1, 0), {{5, 0.25}, {6, 0.25}, {7, 0.25}, {8, 0.25}}});
  return m;
}

std::vector<Fixture> all_fixtures() {
  std::vector<Fixture> f;
  f.push_back({"hex_block", hex_block()});
  f.push_back({"tet_block", tet_block()});
  f.push_back({"tet10_block", tet10_block()});
  f.push_back({"tied_hexes", tied_hexes()});
  f.push_back({"hex_oriented", hex_block()});
  f.back().mesh.orientation.enabled = true;  // R and T turned 30 degrees about the stack axis
  f.back().mesh.orientation.radial = {0.8660254037844387, 0.5, 0};
  f.back().mesh.orientation.tangential = {-0.5, 0.8660254037844387, 0};
  for (Fixture& x : f) add_provenance(x.mesh, x.name);
  return f;
}

}  // namespace wood3d::mesh::testing
