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

struct Offset { int x = 0, y = 0, z = 0; };

// The leaf level of every voxel: -1 void, L: the voxel belongs to the
// aligned cube of side 2^L that is one leaf.
class LevelMap {
 public:
  // Cubes of side s start where (x + offset.x) is a multiple of s (and the
  // same in y and z): the offset moves the octree's grid against the walls.
  // Leaves coarser than `surface_level` hold no voxel of the solid's
  // surface (a face towards void; the grid's own faces do not count).
  LevelMap(const LabelGrid& g, int max_level, int surface_level, const Offset& offset)
      : g_(g), offset_(offset), level_(g.labels.size(), -1) {
    for (std::size_t i = 0; i < level_.size(); ++i) level_[i] = g.labels[i] != 0 ? 0 : -1;
    // A cube at level L is one leaf candidate when all its voxels are solid
    // and it lies inside the grid: grow level by level.
    for (int L = 1; L <= max_level; ++L) {
      const bool check_surface = L == surface_level + 1;  // coarser cubes are made of checked ones
      const int s = 1 << L, h = s / 2;
      bool any = false;
      for (int z = first(offset.z, s); z + s <= g.nz; z += s) {
        for (int y = first(offset.y, s); y + s <= g.ny; y += s) {
          for (int x = first(offset.x, s); x + s <= g.nx; x += s) {
            bool full = true;
            for (int c = 0; c < 8 && full; ++c) {
              full = at(x + (c & 1) * h, y + ((c >> 1) & 1) * h, z + ((c >> 2) & 1) * h) == L - 1;
            }
            if (full && check_surface) full = !holds_surface(x, y, z, s);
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
    return ((x + offset_.x) & m) == 0 && ((y + offset_.y) & m) == 0 && ((z + offset_.z) & m) == 0;
  }
  // The number of leaves (elements) the map holds now.
  std::uint64_t leaf_count() const {
    std::uint64_t n = 0;
    for (int z = 0; z < g_.nz; ++z)
      for (int y = 0; y < g_.ny; ++y)
        for (int x = 0; x < g_.nx; ++x) {
          const int L = at(x, y, z);
          n += L >= 0 && is_leaf_origin(x, y, z, L);
        }
    return n;
  }

  // One pass of 2:1 balancing: a leaf with a neighbour voxel two or more
  // levels finer is split into its eight children. Neighbours through a face
  // always count; through an edge or a corner only with `full` (the stricter
  // balance; the ties below handle either).
  bool balance_pass(bool full) {
    bool changed = false;
    for (int z = 0; z < g_.nz; ++z) {
      for (int y = 0; y < g_.ny; ++y) {
        for (int x = 0; x < g_.nx; ++x) {
          const int L = at(x, y, z);
          if (L < 2 || !is_leaf_origin(x, y, z, L)) continue;
          const int s = 1 << L;
          if (full ? finer_in_shell(x, y, z, s, L) : finer_across_faces(x, y, z, s, L)) {
            fill(x, y, z, s, static_cast<std::int8_t>(L - 1));
            changed = true;
          }
        }
      }
    }
    return changed;
  }

 private:
  bool void_at(int x, int y, int z) const {
    return x >= 0 && y >= 0 && z >= 0 && x < g_.nx && y < g_.ny && z < g_.nz && g_.labels[g_.index(x, y, z)] == 0;
  }
  bool holds_surface(int x, int y, int z, int s) const {
    for (int k = z; k < z + s; ++k) {
      for (int j = y; j < y + s; ++j) {
        for (int i = x; i < x + s; ++i) {
          if (void_at(i - 1, j, k) || void_at(i + 1, j, k) || void_at(i, j - 1, k) || void_at(i, j + 1, k) ||
              void_at(i, j, k - 1) || void_at(i, j, k + 1)) {
            return true;
          }
        }
      }
    }
    return false;
  }
  bool finer(int x, int y, int z, int L) const {
    const int n = get(x, y, z);
    return n >= 0 && n < L - 1;
  }
  // Any voxel of the one-voxel shell around the cube (faces, edges, corners).
  bool finer_in_shell(int x, int y, int z, int s, int L) const {
    for (int k = z - 1; k <= z + s; ++k) {
      for (int j = y - 1; j <= y + s; ++j) {
        const bool inner_kj = k >= z && k < z + s && j >= y && j < y + s;
        for (int i = x - 1; i <= x + s; ++i) {
          if (inner_kj && i >= x && i < x + s) { i = x + s - 1; continue; }
          if (finer(i, j, k, L)) return true;
        }
      }
    }
    return false;
  }
  // The voxels beyond the cube's six faces.
  bool finer_across_faces(int x, int y, int z, int s, int L) const {
    for (int a = 0; a < s; ++a) {
      for (int b = 0; b < s; ++b) {
        if (finer(x - 1, y + a, z + b, L) || finer(x + s, y + a, z + b, L) || finer(x + a, y - 1, z + b, L) ||
            finer(x + a, y + s, z + b, L) || finer(x + a, y + b, z - 1, L) || finer(x + a, y + b, z + s, L)) {
          return true;
        }
      }
    }
    return false;
  }

  static int first(int offset, int s) { return (s - offset % s) % s; }

  const LabelGrid& g_;
  Offset offset_;
  std::vector<std::int8_t> level_;
};

}  // namespace

namespace {

// The grid's origin decides which 2-voxel cubes are whole: of the eight
// shifts by one voxel, take the one with the fewest leaves before balancing
// (balancing changes few of them; on spruce binned 2 a shift saved 10 %
// on one ROI and nothing on another).
Offset best_offset(const LabelGrid& grid, const OctreeOptions& options) {
  Offset offset;
  if (options.search_offset && options.max_level > 0) {
    std::uint64_t best = UINT64_MAX;
    for (int c = 0; c < 8; ++c) {
      const Offset o{c & 1, (c >> 1) & 1, (c >> 2) & 1};
      const std::uint64_t n = LevelMap(grid, options.max_level, options.surface_level, o).leaf_count();
      if (n < best) { best = n; offset = o; }
    }
  }
  return offset;
}

using Tie = std::vector<std::pair<NodeId, double>>;

// The mesh's nodes by grid corner: created on first use, numbered in that order.
class CornerNodes {
 public:
  CornerNodes(const LabelGrid& grid, Mesh& m)
      : grid_(grid), m_(m), px_(static_cast<std::int64_t>(grid.nx) + 1), py_(static_cast<std::int64_t>(grid.ny) + 1) {}
  NodeId node(int x, int y, int z) {
    auto [it, fresh] = node_at_.emplace(key(x, y, z), 0);
    if (fresh) {
      m_.nodes.push_back({x * grid_.voxel.x_um / 1000.0, y * grid_.voxel.y_um / 1000.0, z * grid_.voxel.z_um / 1000.0});
      it->second = static_cast<NodeId>(m_.nodes.size());
    }
    return it->second;
  }
  NodeId find(int x, int y, int z) const {  // 0: no node there
    const auto it = node_at_.find(key(x, y, z));
    return it == node_at_.end() ? 0 : it->second;
  }

 private:
  std::int64_t key(int x, int y, int z) const { return (static_cast<std::int64_t>(z) * py_ + y) * px_ + x; }
  const LabelGrid& grid_;
  Mesh& m_;
  std::int64_t px_, py_;
  std::unordered_map<std::int64_t, NodeId> node_at_;
};

struct Leaf { int x, y, z, s; };

// One hexahedron per leaf, in grid order; returns the leaves of side >= 2,
// for the hanging-node search.
std::vector<Leaf> emit_leaves(const LabelGrid& grid, const LevelMap& levels, CornerNodes& nodes, Mesh& m, OctreeReport& r) {
  std::vector<Leaf> coarse;
  for (int z = 0; z < grid.nz; ++z) {
    for (int y = 0; y < grid.ny; ++y) {
      for (int x = 0; x < grid.nx; ++x) {
        const int L = levels.at(x, y, z);
        if (L < 0 || !levels.is_leaf_origin(x, y, z, L)) continue;
        const int s = 1 << L;
        const NodeId ids[8] = {nodes.node(x, y, z), nodes.node(x + s, y, z), nodes.node(x + s, y + s, z), nodes.node(x, y + s, z),
                               nodes.node(x, y, z + s), nodes.node(x + s, y, z + s), nodes.node(x + s, y + s, z + s), nodes.node(x, y + s, z + s)};
        m.connectivity.insert(m.connectivity.end(), ids, ids + 8);
        m.materials.push_back(Material::kWall);
        ++r.leaves_per_level[L];
        if (s >= 2) coarse.push_back({x, y, z, s});
      }
    }
  }
  return coarse;
}

// The nodes inside a coarse leaf's 12 edges, tied to the edge's two ends
// (unless already tied by a coarser leaf).
void tie_edges(const Leaf& c, const CornerNodes& nodes, std::map<NodeId, Tie>& ties) {
  auto node_at_offset = [&](const int d[3]) { return nodes.find(c.x + d[0], c.y + d[1], c.z + d[2]); };
  // Along `axis`, at the corner (p, q) of the two other axes.
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (int p = 0; p <= c.s; p += c.s) {
      for (int q = 0; q <= c.s; q += c.s) {
        int d[3];
        d[u] = p;
        d[v] = q;
        d[axis] = 0;
        const NodeId lo = node_at_offset(d);
        d[axis] = c.s;
        const NodeId hi = node_at_offset(d);
        for (int t = 1; t < c.s; ++t) {
          d[axis] = t;
          const NodeId n = node_at_offset(d);
          if (n == 0 || ties.count(n) != 0) continue;
          const double w = static_cast<double>(t) / c.s;
          ties[n] = {{lo, 1.0 - w}, {hi, w}};
        }
      }
    }
  }
}

// The nodes inside a coarse leaf's 6 faces, tied to the face's four corners
// with bilinear weights (unless already tied).
void tie_faces(const Leaf& c, const CornerNodes& nodes, std::map<NodeId, Tie>& ties) {
  auto node_at_offset = [&](const int d[3]) { return nodes.find(c.x + d[0], c.y + d[1], c.z + d[2]); };
  // Normal to `axis`, on `side`.
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (int side = 0; side <= c.s; side += c.s) {
      NodeId corner[2][2];
      for (int a = 0; a < 2; ++a) {
        for (int b = 0; b < 2; ++b) {
          int d[3];
          d[axis] = side;
          d[u] = a * c.s;
          d[v] = b * c.s;
          corner[a][b] = node_at_offset(d);
        }
      }
      for (int i = 1; i < c.s; ++i) {
        for (int j = 1; j < c.s; ++j) {
          int d[3];
          d[axis] = side;
          d[u] = i;
          d[v] = j;
          const NodeId n = node_at_offset(d);
          if (n == 0 || ties.count(n) != 0) continue;
          const double wu = static_cast<double>(i) / c.s, wv = static_cast<double>(j) / c.s;
          Tie tie;
          for (int a = 0; a < 2; ++a) {
            for (int b = 0; b < 2; ++b) {
              const double w = (a != 0 ? wu : 1.0 - wu) * (b != 0 ? wv : 1.0 - wv);
              if (w != 0.0) tie.emplace_back(corner[a][b], w);
            }
          }
          ties[n] = std::move(tie);
        }
      }
    }
  }
}

// Resolve ties of ties: substitute until every independent is free.
// Dependents always hang on coarser corners, so this terminates.
void resolve_ties(const std::map<NodeId, Tie>& ties, Mesh& m) {
  std::map<NodeId, Tie> resolved;
  std::function<const Tie&(NodeId)> resolve = [&](NodeId n) -> const Tie& {
    if (auto it = resolved.find(n); it != resolved.end()) return it->second;
    std::map<NodeId, double> sum;
    for (const auto& [ind, w] : ties.at(n)) {
      if (ties.count(ind) == 0) { sum[ind] += w; continue; }
      for (const auto& [ind2, w2] : resolve(ind)) sum[ind2] += w * w2;
    }
    return resolved[n] = Tie(sum.begin(), sum.end());
  };
  for (const auto& [dep, _] : ties) m.ties.push_back(NodeTie{dep, resolve(dep)});
}

}  // namespace

Result<Mesh> octree_mesh(LabelGrid& grid, const OctreeOptions& options, OctreeReport* report) {
  if (Status s = check_voxel_size(grid.voxel); !s) return s;
  if (options.max_level < 0 || options.max_level > 15) {
    return invalid_argument("--max-level " + std::to_string(options.max_level) + ": expected 0 to 15");
  }
  if (options.surface_level < 0) {
    return invalid_argument("--surface-level " + std::to_string(options.surface_level) + ": expected 0 or more");
  }
  OctreeReport r;
  r.components_before = count_components(grid, 26);
  r.repaired_voxels = make_well_composed(grid);
  r.uniform_elements = grid.solid_count();
  if (r.uniform_elements == 0) return invalid_argument("the volume has no solid voxel: nothing to mesh");

  const Offset offset = best_offset(grid, options);
  r.offset[0] = offset.x; r.offset[1] = offset.y; r.offset[2] = offset.z;
  LevelMap levels(grid, options.max_level, options.surface_level, offset);
  while (levels.balance_pass(options.balance == OctreeBalance::kFull)) ++r.balance_passes;

  Mesh m;
  m.type = ElementType::kHex8;
  CornerNodes nodes(grid, m);
  std::vector<Leaf> coarse = emit_leaves(grid, levels, nodes, m, r);

  // Hanging nodes: a node inside a coarse leaf's edge or face. It is tied to
  // that edge's two ends or that face's four corners with the coarse
  // element's own (bi)linear weights; any position, so a face-balanced tree
  // (two levels across an edge) is conforming too. Coarsest leaves first: a
  // node on the boundary of several takes its tie from the coarsest, whose
  // field the finer ones follow.
  std::map<NodeId, Tie> ties;
  std::stable_sort(coarse.begin(), coarse.end(), [](const Leaf& a, const Leaf& b) { return a.s > b.s; });
  for (const Leaf& c : coarse) {
    tie_edges(c, nodes, ties);
    tie_faces(c, nodes, ties);
  }
  resolve_ties(ties, m);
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
