// SPDX-License-Identifier: AGPL-3.0-or-later
#include "hex_boundary.h"

#include <algorithm>
#include <cstdint>
#include <string>

namespace wood3d::mesh {

namespace {

// The six faces of a hexahedron in our node order, each in cyclic order.
constexpr int kHexFaces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                 {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};

struct FaceRef {
  std::array<NodeId, 4> key;  // sorted node ids: equal for the two sides of a face
  std::uint32_t element;
  std::uint8_t face;
};

// Marks the nodes where `quads` (the closed surface of one material) is not
// a 2-manifold.
void mark_non_manifold(const std::vector<std::array<NodeId, 4>>& quads, std::vector<std::uint8_t>& mark) {
  // Edges: exactly two faces each.
  std::vector<std::pair<NodeId, NodeId>> edges;
  edges.reserve(quads.size() * 4);
  for (const auto& q : quads) {
    for (std::size_t k = 0; k < 4; ++k) edges.emplace_back(std::minmax(q[k], q[(k + 1) % 4]));
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i != 2) {
      mark[static_cast<std::size_t>(edges[i].first - 1)] = 1;
      mark[static_cast<std::size_t>(edges[i].second - 1)] = 1;
    }
    i = j;
  }
  // Vertices: the faces around a node, each seen as the link edge between
  // the node's two neighbours in that face, must form a single cycle. With
  // two faces per edge the links are unions of cycles; more than one cycle
  // means two sheets meet only at this node.
  const std::size_t n = mark.size();
  std::vector<std::size_t> offset(n + 1, 0);
  for (const auto& q : quads) {
    for (NodeId v : q) ++offset[static_cast<std::size_t>(v)];
  }
  for (std::size_t i = 1; i <= n; ++i) offset[i] += offset[i - 1];
  std::vector<std::pair<NodeId, NodeId>> link(offset[n]);
  std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
  for (const auto& q : quads) {
    for (std::size_t k = 0; k < 4; ++k) {
      const auto v = static_cast<std::size_t>(q[k] - 1);
      link[fill[v]++] = {q[(k + 3) % 4], q[(k + 1) % 4]};
    }
  }
  std::vector<std::uint8_t> used;
  for (std::size_t v = 0; v < n; ++v) {
    const std::size_t begin = offset[v], count = offset[v + 1] - begin;
    if (count == 0 || mark[v] != 0) continue;
    used.assign(count, 0);
    used[0] = 1;
    const NodeId start = link[begin].first;
    NodeId at = link[begin].second;
    std::size_t walked = 1;
    while (at != start) {
      std::size_t next = count;
      for (std::size_t k = 0; k < count && next == count; ++k) {
        if (used[k] == 0 && (link[begin + k].first == at || link[begin + k].second == at)) next = k;
      }
      if (next == count) break;  // an open link: the edge count above has marked it already
      used[next] = 1;
      at = link[begin + next].first == at ? link[begin + next].second : link[begin + next].first;
      ++walked;
    }
    if (walked != count) mark[v] = 1;
  }
}

}  // namespace

Result<HexBoundary> hex_boundary(const Mesh& mesh) {
  const std::size_t elements = mesh.element_count();
  if (elements > UINT32_MAX) return invalid_argument("hexahedral mesh: more than 2^32 elements");
  std::vector<FaceRef> faces;
  faces.reserve(elements * 6);
  for (std::size_t e = 0; e < elements; ++e) {
    const auto el = mesh.element(e);
    for (std::uint8_t f = 0; f < 6; ++f) {
      FaceRef r{{}, static_cast<std::uint32_t>(e), f};
      for (std::size_t k = 0; k < 4; ++k) r.key[k] = el[static_cast<std::size_t>(kHexFaces[f][k])];
      std::sort(r.key.begin(), r.key.end());
      faces.push_back(r);
    }
  }
  std::sort(faces.begin(), faces.end(), [](const FaceRef& a, const FaceRef& b) { return a.key < b.key; });

  HexBoundary b;
  b.non_manifold.assign(mesh.nodes.size(), 0);
  // Per material (wall 1, lumen 2), its own closed surface for the manifold test.
  std::vector<std::array<NodeId, 4>> surface[2];
  auto quad_of = [&](const FaceRef& r) {
    const auto el = mesh.element(r.element);
    std::array<NodeId, 4> q{};
    for (std::size_t k = 0; k < 4; ++k) q[k] = el[static_cast<std::size_t>(kHexFaces[r.face][k])];
    return q;
  };
  auto material_slot = [&](const FaceRef& r) { return mesh.materials[r.element] == Material::kWall ? 0 : 1; };
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i > 2) {
      return Status(ErrorCode::kCorrupt, "hexahedral mesh: a face is shared by " + std::to_string(j - i) +
                                             " elements (element " + std::to_string(faces[i].element + 1) + ")");
    }
    if (j - i == 1) {
      const auto q = quad_of(faces[i]);
      b.quads.push_back(q);
      surface[material_slot(faces[i])].push_back(q);
    } else if (mesh.materials[faces[i].element] != mesh.materials[faces[i + 1].element]) {
      const auto q = quad_of(faces[i]);
      b.quads.push_back(q);
      surface[material_slot(faces[i])].push_back(q);
      surface[material_slot(faces[i + 1])].push_back(quad_of(faces[i + 1]));
    }
    i = j;
  }
  for (const auto& s : surface) mark_non_manifold(s, b.non_manifold);
  return b;
}

}  // namespace wood3d::mesh
