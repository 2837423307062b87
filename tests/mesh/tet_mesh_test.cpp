// SPDX-License-Identifier: AGPL-3.0-or-later
// TetGen through wood3d: watertight voxel boundaries, exact volume,
// components kept, quality as asked, and failures contained.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "wood3d/mesh/components.h"
#include "wood3d/mesh/surface.h"
#include "wood3d/mesh/tet_mesher.h"
#include "wood3d/mesh/well_composed.h"

namespace wood3d::mesh {
namespace {

using V = std::array<double, 3>;
V sub(V a, V b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V cross(V a, V b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double dot(V a, V b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(V a) { return std::sqrt(dot(a, a)); }

// Smallest dihedral angle of a tetrahedron, in degrees.
double min_dihedral(const V p[4]) {
  static constexpr int kEdges[6][4] = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 3, 1, 2}, {1, 2, 0, 3}, {1, 3, 0, 2}, {2, 3, 0, 1}};
  double best = 180;
  for (const auto& e : kEdges) {
    const V axis = sub(p[e[1]], p[e[0]]);
    const V n1 = cross(axis, sub(p[e[2]], p[e[0]])), n2 = cross(axis, sub(p[e[3]], p[e[0]]));
    best = std::min(best, std::acos(std::clamp(dot(n1, n2) / (norm(n1) * norm(n2)), -1.0, 1.0)) * 180 / M_PI);
  }
  return best;
}

LabelGrid block_with_cavity() {
  LabelGrid g(6, 6, 6, VoxelSize{2, 2, 2});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  for (int z = 2; z < 4; ++z) for (int y = 2; y < 4; ++y) for (int x = 2; x < 4; ++x) g.at(x, y, z) = 0;
  return g;
}

TEST(VoxelBoundary, IsWatertightOnRepairedRandomGrids) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    LabelGrid g(10, 10, 10, VoxelSize{1, 1, 1});
    std::mt19937 rng(seed);
    std::bernoulli_distribution solid(0.5);
    for (auto& v : g.labels) v = solid(rng) ? 1 : 0;
    make_well_composed(g);
    const BoundarySurface s = voxel_boundary(g);
    EXPECT_GT(s.quads.size(), 0u);
    EXPECT_EQ(non_manifold_edges(s), 0u) << "seed " << seed;
  }
}

TEST(VoxelBoundary, EdgeContactIsNonManifoldBeforeTheRepair) {
  LabelGrid g(2, 2, 1, VoxelSize{1, 1, 1});
  g.at(0, 0, 0) = g.at(1, 1, 0) = 1;
  EXPECT_GT(non_manifold_edges(voxel_boundary(g)), 0u);
}

TEST(TetMesher, CavityIsCarvedAndVolumeIsExact) {
  LabelGrid g = block_with_cavity();
  TetReport report;
  auto mesh = tet_mesh(g, TetOptions{}, &report);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const double expected = (216 - 8) * 8e-9;  // mm^3
  EXPECT_NEAR(report.voxel_volume_mm3, expected, 1e-15);
  EXPECT_NEAR(mesh_volume(*mesh), expected, expected * 1e-9);
  EXPECT_EQ(report.components_after, 1u);
  for (std::size_t e = 0; e < mesh->element_count(); ++e) ASSERT_GT(element_volume(*mesh, e), 0.0);
}

TEST(TetMesher, SeparateComponentsSurviveAndQualityHolds) {
  LabelGrid g(12, 5, 8, VoxelSize{1.5, 1.5, 1.5});
  for (int z = 0; z < 8; ++z) {
    for (int y = 0; y < 5; ++y) {
      for (int x = 0; x < 4; ++x) g.at(x, y, z) = 1;        // a block
      g.at(8, y, z) = g.at(9, y, z) = 1;                    // a thin wall
    }
  }
  TetReport report;
  auto mesh = tet_mesh(g, TetOptions{}, &report);
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  EXPECT_EQ(report.components_before, 2u);
  EXPECT_EQ(report.components_after, 2u);
  EXPECT_NEAR(report.mesh_volume_mm3, report.voxel_volume_mm3, report.voxel_volume_mm3 * 1e-9);
  std::size_t below = 0;
  for (std::size_t e = 0; e < mesh->element_count(); ++e) {
    V p[4];
    for (int k = 0; k < 4; ++k) p[k] = mesh->node(mesh->element(e)[static_cast<std::size_t>(k)]);
    below += min_dihedral(p) < 10.0;
  }
  EXPECT_LE(static_cast<double>(below), 0.005 * static_cast<double>(mesh->element_count()));
}

// Wall and lumen as two TetGen regions: together they fill the box, the wall
// keeps the voxels' volume and components, and every tetrahedron lies in a
// voxel of its own material (its centroid is an interior point of its region).
TEST(TetMesher, LumenIsASecondRegionFillingTheBox) {
  for (const bool isolate : {true, false}) {
    LabelGrid g(9, 7, 5, VoxelSize{1, 1.5, 2});
    std::mt19937 rng(3);
    std::bernoulli_distribution solid(0.55);
    for (auto& v : g.labels) v = solid(rng) ? 1 : 0;
    make_well_composed(g);
    const std::size_t components = count_components(g, 26);
    TetReport report;
    auto mesh = tet_mesh(g, TetOptions{.with_lumen = true, .isolate = isolate}, &report);
    ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
    const double box = 9 * 7 * 5 * 3e-9, wall = static_cast<double>(g.solid_count()) * 3e-9;
    const Material kWall = Material::kWall, kLumen = Material::kLumen;
    EXPECT_NEAR(mesh_volume(*mesh), box, box * 1e-9);
    EXPECT_NEAR(mesh_volume(*mesh, &kWall), wall, box * 1e-9);
    EXPECT_NEAR(mesh_volume(*mesh, &kLumen), box - wall, box * 1e-9);
    EXPECT_NEAR(report.mesh_volume_mm3, wall, box * 1e-9);
    EXPECT_NEAR(report.lumen_volume_mm3, box - wall, box * 1e-9);
    EXPECT_EQ(report.components_after, components);
    std::size_t lumen = 0;
    for (std::size_t e = 0; e < mesh->element_count(); ++e) {
      Point3 c{0, 0, 0};
      for (NodeId n : mesh->element(e))
        for (std::size_t k = 0; k < 3; ++k) c[k] += mesh->node(n)[k] / 4;
      const int x = static_cast<int>(c[0] * 1000 / 1), y = static_cast<int>(c[1] * 1000 / 1.5), z = static_cast<int>(c[2] * 1000 / 2);
      const Material expected = g.at(x, y, z) != 0 ? Material::kWall : Material::kLumen;
      ASSERT_EQ(mesh->materials[e], expected) << "tetrahedron " << e;
      lumen += mesh->materials[e] == Material::kLumen;
    }
    EXPECT_GT(lumen, 0u);
  }
}

TEST(TetMesher, AllSolidWithLumenIsAClearError) {
  LabelGrid g(3, 3, 3, VoxelSize{1, 1, 1});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  auto mesh = tet_mesh(g, TetOptions{.with_lumen = true});
  ASSERT_FALSE(mesh.is_ok());
  EXPECT_NE(mesh.status().message().find("no lumen"), std::string::npos);
}

TEST(TetMesher, QuadraticTetsHaveSharedMidEdgeNodes) {
  LabelGrid g(2, 2, 2, VoxelSize{1, 1, 1});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  auto lin = tet_mesh(g, TetOptions{});
  LabelGrid g2(2, 2, 2, VoxelSize{1, 1, 1});
  std::fill(g2.labels.begin(), g2.labels.end(), 1);
  auto quad = tet_mesh(g2, TetOptions{.quadratic = true});
  ASSERT_TRUE(lin.is_ok() && quad.is_ok());
  EXPECT_EQ(quad->type, ElementType::kTet10);
  EXPECT_EQ(quad->element_count(), lin->element_count());
  // Every mid-edge node lies halfway between its two corners (Abaqus order).
  static constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};
  for (std::size_t e = 0; e < quad->element_count(); ++e) {
    const auto el = quad->element(e);
    for (int k = 0; k < 6; ++k) {
      const Point3 a = quad->node(el[static_cast<std::size_t>(kEdges[k][0])]);
      const Point3 b = quad->node(el[static_cast<std::size_t>(kEdges[k][1])]);
      const Point3 m = quad->node(el[static_cast<std::size_t>(4 + k)]);
      for (std::size_t c = 0; c < 3; ++c) ASSERT_NEAR(m[c], (a[c] + b[c]) / 2, 1e-12);
    }
  }
  // Shared: fewer nodes than 10 per element.
  EXPECT_LT(quad->nodes.size(), 10 * quad->element_count());
  EXPECT_NEAR(mesh_volume(*quad), 8e-9, 1e-15);
}

TEST(TetMesher, EmptyVolumeIsAClearError) {
  LabelGrid g(3, 3, 3, VoxelSize{1, 1, 1});
  auto mesh = tet_mesh(g, TetOptions{});
  ASSERT_FALSE(mesh.is_ok());
  EXPECT_NE(mesh.status().message().find("no solid"), std::string::npos);
}

TEST(TetMesher, ZeroSpacingIsAClearError) {
  LabelGrid g(3, 3, 3, VoxelSize{1, 1, 0});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  auto mesh = tet_mesh(g, TetOptions{});
  ASSERT_FALSE(mesh.is_ok());
  EXPECT_NE(mesh.status().message().find("spacing z"), std::string::npos) << mesh.status().message();
}

TEST(TetMesher, ExhaustedMemoryLimitIsContainedInTheChild) {
  LabelGrid g = block_with_cavity();
  TetOptions o;
  o.max_edge_um = 0.05;                 // millions of tetrahedra wanted...
  o.memory_limit_bytes = 64u << 20;     // ...with 64 MiB
  auto mesh = tet_mesh(g, o);
  ASSERT_FALSE(mesh.is_ok());
  EXPECT_TRUE(mesh.status().message().find("memory") != std::string::npos ||
              mesh.status().message().find("signal") != std::string::npos)
      << mesh.status().to_string();
}

}  // namespace
}  // namespace wood3d::mesh
