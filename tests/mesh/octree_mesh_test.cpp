// SPDX-License-Identifier: AGPL-3.0-or-later
// The octree mesh: coarse inside, fine at the surface, 2:1 balanced, every
// hanging node tied to the corners it lies between.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "wood3d/mesh/components.h"
#include "wood3d/mesh/octree_mesher.h"

namespace wood3d::mesh {
namespace {

struct Box { Point3 lo, hi; };
Box bounds(const Mesh& m, std::size_t e) {
  Box b{{1e9, 1e9, 1e9}, {-1e9, -1e9, -1e9}};
  for (NodeId n : m.element(e)) {
    for (std::size_t k = 0; k < 3; ++k) {
      b.lo[k] = std::min(b.lo[k], m.node(n)[k]);
      b.hi[k] = std::max(b.hi[k], m.node(n)[k]);
    }
  }
  return b;
}

void expect_ties_interpolate(const Mesh& m) {
  std::set<NodeId> dependents;
  for (const auto& t : m.ties) dependents.insert(t.dependent);
  for (const auto& t : m.ties) {
    Point3 p{0, 0, 0};
    double w = 0;
    for (const auto& [n, c] : t.independents) {
      EXPECT_EQ(dependents.count(n), 0u) << "node " << n << " is dependent and independent";
      for (std::size_t k = 0; k < 3; ++k) p[k] += c * m.node(n)[k];
      w += c;
    }
    EXPECT_NEAR(w, 1.0, 1e-12);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(p[k], m.node(t.dependent)[k], 1e-12);
  }
}

// Elements that share part of a face (balance kFace) or touch at all
// (kFull) differ by at most one level.
void expect_two_to_one(const Mesh& m, OctreeBalance balance) {
  for (std::size_t a = 0; a < m.element_count(); ++a) {
    const Box A = bounds(m, a);
    for (std::size_t b = a + 1; b < m.element_count(); ++b) {
      const Box B = bounds(m, b);
      bool touch = true;
      int overlapping_axes = 0;  // axes along which the two overlap in an interval, not a point
      for (std::size_t k = 0; k < 3; ++k) {
        touch = touch && A.lo[k] <= B.hi[k] + 1e-12 && B.lo[k] <= A.hi[k] + 1e-12;
        overlapping_axes += std::min(A.hi[k], B.hi[k]) - std::max(A.lo[k], B.lo[k]) > 1e-12;
      }
      if (!touch || (balance == OctreeBalance::kFace && overlapping_axes < 2)) continue;
      const double sa = A.hi[0] - A.lo[0], sb = B.hi[0] - B.lo[0];
      ASSERT_LE(std::max(sa, sb) / std::min(sa, sb), 2.0 + 1e-9) << "elements " << a << " and " << b;
    }
  }
}

// Conformity: a node that lies on an element's boundary without being one of
// its corners (inside an edge or a face) is tied, with the weights of that
// element's own interpolation there (checked by the ties' positions above).
void expect_every_hanging_node_tied(const Mesh& m) {
  std::set<NodeId> dependents;
  for (const auto& t : m.ties) dependents.insert(t.dependent);
  std::size_t hanging = 0;
  for (std::size_t e = 0; e < m.element_count(); ++e) {
    const Box B = bounds(m, e);
    const auto corners = m.element(e);
    for (NodeId n = 1; n <= static_cast<NodeId>(m.nodes.size()); ++n) {
      const Point3& p = m.node(n);
      bool inside_or_on = true;
      int on_boundary = 0;
      for (std::size_t k = 0; k < 3; ++k) {
        inside_or_on = inside_or_on && p[k] >= B.lo[k] - 1e-12 && p[k] <= B.hi[k] + 1e-12;
        on_boundary += std::abs(p[k] - B.lo[k]) < 1e-12 || std::abs(p[k] - B.hi[k]) < 1e-12;
      }
      if (!inside_or_on || on_boundary == 0) continue;
      if (std::find(corners.begin(), corners.end(), n) != corners.end()) continue;
      ++hanging;
      ASSERT_EQ(dependents.count(n), 1u) << "node " << n << " lies on element " << e << " but is not tied";
    }
  }
  EXPECT_EQ(hanging > 0, !m.ties.empty());
}

TEST(OctreeMesher, SolidCubeIsOneElement) {
  LabelGrid g(8, 8, 8, VoxelSize{1, 1, 1});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  OctreeReport r;
  auto m = octree_mesh(g, OctreeOptions{.max_level = 3}, &r);
  ASSERT_TRUE(m.is_ok());
  EXPECT_EQ(m->element_count(), 1u);
  EXPECT_EQ(m->nodes.size(), 8u);
  EXPECT_TRUE(m->ties.empty());
  EXPECT_EQ(r.uniform_elements, 512u);
}

TEST(OctreeMesher, AFineBumpIsBalancedAndTied) {
  LabelGrid g(16, 16, 17, VoxelSize{1, 1, 1});
  for (int z = 0; z < 16; ++z) for (int y = 0; y < 16; ++y) for (int x = 0; x < 16; ++x) g.at(x, y, z) = 1;
  g.at(5, 6, 16) = 1;  // one voxel on top
  OctreeReport r;
  auto m = octree_mesh(g, OctreeOptions{.max_level = 4}, &r);
  ASSERT_TRUE(m.is_ok());
  EXPECT_NEAR(mesh_volume(*m), 4097e-9, 1e-15);
  EXPECT_GT(r.hanging_nodes, 0u);
  EXPECT_LT(m->element_count(), 4097u / 10);
  EXPECT_EQ(r.components_after, 1u);
  expect_ties_interpolate(*m);
  expect_two_to_one(*m, OctreeBalance::kFace);
  expect_every_hanging_node_tied(*m);
}

// A face-balanced tree lets a leaf two levels finer touch a coarse leaf
// along an edge: its corner lies a quarter of the way along that edge and
// must end up tied with weights 3/4 and 1/4 (directly, or through the tie
// of the middle leaf beside it).
TEST(OctreeMesher, LeavesTwoLevelsApartAcrossAnEdgeAreTied) {
  LabelGrid g(8, 8, 8, VoxelSize{1, 1, 1});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  g.at(1, 4, 4) = 0;  // a cavity beside the edge y = z = 4 of the leaf [0, 4)^3
  OctreeReport r;
  auto m = octree_mesh(g, OctreeOptions{.max_level = 2, .balance = OctreeBalance::kFace, .search_offset = false}, &r);
  ASSERT_TRUE(m.is_ok());
  EXPECT_EQ(r.leaves_per_level[2], 5u);  // the cavity's leaf and its two face neighbours split
  bool quarter = false;
  for (const auto& t : m->ties) {
    for (const auto& [n, w] : t.independents) quarter = quarter || std::abs(w - 0.25) < 1e-12 || std::abs(w - 0.75) < 1e-12;
  }
  EXPECT_TRUE(quarter);
  EXPECT_NEAR(mesh_volume(*m), 511e-9, 1e-15);
  expect_ties_interpolate(*m);
  expect_two_to_one(*m, OctreeBalance::kFace);
  expect_every_hanging_node_tied(*m);
}

TEST(OctreeMesher, RandomSolidsKeepVolumeComponentsAndBalance) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    const OctreeBalance balance = seed % 2 == 0 ? OctreeBalance::kFull : OctreeBalance::kFace;
    LabelGrid g(16, 16, 16, VoxelSize{1, 2, 3});
    std::mt19937 rng(seed);
    // Random boxes: thick solid with thin parts between.
    for (int b = 0; b < 6; ++b) {
      std::uniform_int_distribution<int> pos(0, 12), len(1, 10);
      const int x0 = pos(rng), y0 = pos(rng), z0 = pos(rng), lx = len(rng), ly = len(rng), lz = len(rng);
      for (int z = z0; z < std::min(16, z0 + lz); ++z)
        for (int y = y0; y < std::min(16, y0 + ly); ++y)
          for (int x = x0; x < std::min(16, x0 + lx); ++x) g.at(x, y, z) = 1;
    }
    OctreeReport r;
    LabelGrid copy = g;
    auto m = octree_mesh(copy, OctreeOptions{.balance = balance}, &r);
    ASSERT_TRUE(m.is_ok());
    EXPECT_NEAR(mesh_volume(*m), static_cast<double>(copy.solid_count()) * 6e-9, 1e-12) << "seed " << seed;
    EXPECT_EQ(r.components_after, count_components(copy, 6)) << "seed " << seed;
    for (std::size_t e = 0; e < m->element_count(); ++e) ASSERT_GT(element_volume(*m, e), 0.0);
    expect_ties_interpolate(*m);
    expect_two_to_one(*m, balance);
    expect_every_hanging_node_tied(*m);
  }
}

TEST(OctreeMesher, EmptyVolumeIsAClearError) {
  LabelGrid g(4, 4, 4, VoxelSize{1, 1, 1});
  auto m = octree_mesh(g, OctreeOptions{});
  ASSERT_FALSE(m.is_ok());
  EXPECT_NE(m.status().message().find("no solid"), std::string::npos);
}

}  // namespace
}  // namespace wood3d::mesh
