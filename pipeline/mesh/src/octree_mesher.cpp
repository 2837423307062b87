// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/octree_mesher.h"

#include <algorithm>
#include <functional>
#include <map>
#include <unordered_map>

#include "wood3d/mesh/components.h"
#include "wood3d/mesh/well_composed.h"

namespace wood3d::mesh {

namespace {

// The leaf level of every voxel: -1 void, L: the voxel belongs to the
// aligned cube of side 2^L that is one leaf.
class LevelMap {
 public:
  LevelMap(const LabelGrid& g, int max_level) : g_(g), level_(g.labels.size(), -1) {
    for (std::size_t i = 0; i < level_.size(); ++i) level_[i] = g.labels[i] != 0 ? 0 : -1;
    // A cube at level L is one leaf candidate when all its voxels are solid
    // and it lies inside the grid: grow level by level.
    for (int L = 1; L <= max_level; ++L) {
      const int s = 1 << L, h = s / 2;
      bool any = false;
      for (int z = 0; z + s <= g.nz; z += s) {
        for (int y = 0; y + s <= g.ny; y += s) {
          for (int x = 0; x + s <= g.nx; x += s) {
            bool full = true;
            for (int c = 0; c < 8 && full; ++c) {
              full = at(x + (c & 1) * h, y + ((c >> 1) & 1) * h, z + ((c >> 2) & 1) * h) == L - 1;
            }
            if (full) { fill(x, y, z, s, static_cast<std::int8_t>(L)); any = true; }
          }
        }
      }
      if (!any) break;
    }
  }

  std::int8_t at(int x, int y, int z) const { return level_[g_.index(x, y, z)]; }
  std::int8_t get(int x, int y, int z) const {
    if (x < 0 || y < 0 || z < 0 || x >= g_.nx || y >= g_.ny || z >= g_.nz) return -1;
    return at(x, y, z);
  }
  void fill(int x, int y, int z, int s, std::int8_t L) {
    for (int k = z; k < z + s; ++k)
      for (int j = y; j < y + s; ++j)
        for (int i = x; i < x + s; ++i) level_[g_.index(i, j, k)] = L;
  }
  // Whether (x, y, z) is the first voxel of a leaf.
  bool is_leaf_origin(int x, int y, int z, int L) const {
    const int m = (1 << L) - 1;
    return (x & m) == 0 && (y & m) == 0 && (z & m) == 0;
  }

  // One pass of 2:1 balancing: a leaf with a neighbour voxel (face, edge or
  // corner) two or more levels finer is split into its eight children.
  bool balance_pass() {
    bool changed = false;
    for (int z = 0; z < g_.nz; ++z) {
      for (int y = 0; y < g_.ny; ++y) {
        for (int x = 0; x < g_.nx; ++x) {
          const int L = at(x, y, z);
          if (L < 2 || !is_leaf_origin(x, y, z, L)) continue;
          const int s = 1 << L;
          bool split = false;
          for (int k = z - 1; k <= z + s && !split; ++k) {
            for (int j = y - 1; j <= y + s && !split; ++j) {
              const bool inner_kj = k >= z && k < z + s && j >= y && j < y + s;
              for (int i = x - 1; i <= x + s; ++i) {
                // Only the shell around the leaf.
                if (inner_kj && i >= x && i < x + s) { i = x + s - 1; continue; }
                const int n = get(i, j, k);
                if (n >= 0 && n < L - 1) { split = true; break; }
              }
            }
          }
          if (split) { fill(x, y, z, s, static_cast<std::int8_t>(L - 1)); changed = true; }
        }
      }
    }
    return changed;
  }

 private:
  const LabelGrid& g_;
  std::vector<std::int8_t> level_;
};

}  // namespace

Result<Mesh> octree_mesh(LabelGrid& grid, const OctreeOptions& options, OctreeReport* report) {
  if (Status s = check_voxel_size(grid.voxel); !s) return s;
  if (options.max_level < 0 || options.max_level > 15) {
    return invalid_argument("--max-level " + std::to_string(options.max_level) + ": expected 0 to 15");
  }
  OctreeReport r;
  r.components_before = count_components(grid, 26);
  r.repaired_voxels = make_well_composed(grid);
  r.uniform_elements = grid.solid_count();
  if (r.uniform_elements == 0) return invalid_argument("the volume has no solid voxel: nothing to mesh");

  LevelMap levels(grid, options.max_level);
  while (levels.balance_pass()) ++r.balance_passes;

  Mesh m;
  m.type = ElementType::kHex8;
  const auto px = static_cast<std::int64_t>(grid.nx) + 1, py = static_cast<std::int64_t>(grid.ny) + 1;
  std::unordered_map<std::int64_t, NodeId> node_at;
  auto key = [&](int x, int y, int z) { return (static_cast<std::int64_t>(z) * py + y) * px + x; };
  auto node = [&](int x, int y, int z) {
    auto [it, fresh] = node_at.emplace(key(x, y, z), 0);
    if (fresh) {
      m.nodes.push_back({x * grid.voxel.x_um / 1000.0, y * grid.voxel.y_um / 1000.0, z * grid.voxel.z_um / 1000.0});
      it->second = static_cast<NodeId>(m.nodes.size());
    }
    return it->second;
  };
  struct Leaf { int x, y, z, s; };
  std::vector<Leaf> coarse;  // leaves of side >= 2, for the hanging-node search
  for (int z = 0; z < grid.nz; ++z) {
    for (int y = 0; y < grid.ny; ++y) {
      for (int x = 0; x < grid.nx; ++x) {
        const int L = levels.at(x, y, z);
        if (L < 0 || !levels.is_leaf_origin(x, y, z, L)) continue;
        const int s = 1 << L;
        const NodeId ids[8] = {node(x, y, z), node(x + s, y, z), node(x + s, y + s, z), node(x, y + s, z),
                               node(x, y, z + s), node(x + s, y, z + s), node(x + s, y + s, z + s), node(x, y + s, z + s)};
        m.connectivity.insert(m.connectivity.end(), ids, ids + 8);
        m.materials.push_back(Material::kWall);
        ++r.leaves_per_level[L];
        if (s >= 2) coarse.push_back({x, y, z, s});
      }
    }
  }

  // Hanging nodes: a node in the middle of a coarse leaf's edge or face.
  std::map<NodeId, std::vector<std::pair<NodeId, double>>> ties;
  auto find = [&](int x, int y, int z) -> NodeId {
    const auto it = node_at.find(key(x, y, z));
    return it == node_at.end() ? 0 : it->second;
  };
  for (const Leaf& c : coarse) {
    const int h = c.s / 2;
    // 12 edges: midpoint and its two ends, as offsets in units of h.
    static constexpr int kEdges[12][3][3] = {
        {{1, 0, 0}, {0, 0, 0}, {2, 0, 0}}, {{1, 2, 0}, {0, 2, 0}, {2, 2, 0}}, {{1, 0, 2}, {0, 0, 2}, {2, 0, 2}},
        {{1, 2, 2}, {0, 2, 2}, {2, 2, 2}}, {{0, 1, 0}, {0, 0, 0}, {0, 2, 0}}, {{2, 1, 0}, {2, 0, 0}, {2, 2, 0}},
        {{0, 1, 2}, {0, 0, 2}, {0, 2, 2}}, {{2, 1, 2}, {2, 0, 2}, {2, 2, 2}}, {{0, 0, 1}, {0, 0, 0}, {0, 0, 2}},
        {{2, 0, 1}, {2, 0, 0}, {2, 0, 2}}, {{0, 2, 1}, {0, 2, 0}, {0, 2, 2}}, {{2, 2, 1}, {2, 2, 0}, {2, 2, 2}}};
    auto at = [&](const int o[3]) { return find(c.x + o[0] * h, c.y + o[1] * h, c.z + o[2] * h); };
    for (const auto& e : kEdges) {
      const NodeId mid = at(e[0]);
      if (mid == 0 || ties.count(mid) != 0) continue;
      ties[mid] = {{at(e[1]), 0.5}, {at(e[2]), 0.5}};
    }
    // 6 faces: centre and four corners.
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side <= 2; side += 2) {
        int centre[3] = {1, 1, 1};
        centre[axis] = side;
        const NodeId mid = at(centre);
        if (mid == 0 || ties.count(mid) != 0) continue;
        std::vector<std::pair<NodeId, double>> corners;
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int a = 0; a <= 2; a += 2) {
          for (int b = 0; b <= 2; b += 2) {
            int o[3];
            o[axis] = side;
            o[u] = a;
            o[v] = b;
            corners.emplace_back(at(o), 0.25);
          }
        }
        ties[mid] = corners;
      }
    }
  }
  // Resolve ties of ties: substitute until every independent is free.
  // Dependents always hang on coarser corners, so this terminates.
  std::map<NodeId, std::vector<std::pair<NodeId, double>>> resolved;
  std::function<const std::vector<std::pair<NodeId, double>>&(NodeId)> resolve = [&](NodeId n) -> const std::vector<std::pair<NodeId, double>>& {
    if (auto it = resolved.find(n); it != resolved.end()) return it->second;
    std::map<NodeId, double> sum;
    for (const auto& [ind, w] : ties.at(n)) {
      if (ties.count(ind) == 0) { sum[ind] += w; continue; }
      for (const auto& [ind2, w2] : resolve(ind)) sum[ind2] += w * w2;
    }
    return resolved[n] = std::vector<std::pair<NodeId, double>>(sum.begin(), sum.end());
  };
  for (const auto& [dep, _] : ties) m.ties.push_back(NodeTie{dep, resolve(dep)});
  r.hanging_nodes = m.ties.size();
  for (const auto& t : m.ties) {
    for (const auto& [ind, w] : t.independents) {
      if (ind == 0) return internal_error("octree: a hanging node's corner is missing");
    }
  }
  r.components_after = element_components(m);
  if (report != nullptr) *report = r;
  return m;
}

}  // namespace wood3d::mesh
