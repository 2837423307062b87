// SPDX-License-Identifier: AGPL-3.0-or-later
// Resampling, components, the connection rule and the streaming hex mesher,
// on grids small enough to know every answer.
#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include "wood3d/mesh/components.h"
#include "wood3d/mesh/hex_mesher.h"
#include "wood3d/mesh/resample.h"
#include "wood3d/mesh/well_composed.h"

namespace wood3d::mesh {
namespace {

LabelGrid random_grid(int n, double p, unsigned seed) {
  LabelGrid g(n, n, n, VoxelSize{1, 1, 1});
  std::mt19937 rng(seed);
  std::bernoulli_distribution solid(p);
  for (auto& v : g.labels) v = solid(rng) ? 1 : 0;
  return g;
}

TEST(Components, CornerContactCountsOnceWith26AndTwiceWith6) {
  LabelGrid g(2, 2, 2, VoxelSize{});
  g.at(0, 0, 0) = 1;
  g.at(1, 1, 1) = 1;
  EXPECT_EQ(count_components(g, 26), 1u);
  EXPECT_EQ(count_components(g, 6), 2u);
}

TEST(Components, UShapeJoinsInALaterLayer) {
  // Two pillars that only meet at the top: separate until the last layer.
  LabelGrid g(3, 1, 3, VoxelSize{});
  g.at(0, 0, 0) = g.at(2, 0, 0) = g.at(0, 0, 1) = g.at(2, 0, 1) = 1;
  g.at(0, 0, 2) = g.at(1, 0, 2) = g.at(2, 0, 2) = 1;
  EXPECT_EQ(count_components(g, 6), 1u);
  g.at(1, 0, 2) = 0;
  EXPECT_EQ(count_components(g, 6), 2u);
}

// A flood fill over the whole grid: the reference the streaming counter must match.
std::size_t flood_components(const LabelGrid& g, int connectivity) {
  std::vector<std::uint8_t> seen(g.labels.size(), 0);
  std::size_t n = 0;
  std::vector<std::array<int, 3>> stack;
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        if (g.at(x, y, z) == 0 || seen[g.index(x, y, z)] != 0) continue;
        ++n;
        seen[g.index(x, y, z)] = 1;
        stack.push_back({x, y, z});
        while (!stack.empty()) {
          const auto p = stack.back();
          stack.pop_back();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int d = std::abs(dx) + std::abs(dy) + std::abs(dz);
                if (d == 0 || (connectivity == 6 && d > 1)) continue;
                const int qx = p[0] + dx, qy = p[1] + dy, qz = p[2] + dz;
                if (g.get(qx, qy, qz) == 0 || seen[g.index(qx, qy, qz)] != 0) continue;
                seen[g.index(qx, qy, qz)] = 1;
                stack.push_back({qx, qy, qz});
              }
        }
      }
  return n;
}

TEST(Components, StreamingCountMatchesAFloodFill) {
  for (unsigned seed = 1; seed <= 30; ++seed) {
    LabelGrid g(9 + static_cast<int>(seed % 5), 7 + static_cast<int>(seed % 3), 8, VoxelSize{});
    std::mt19937 rng(seed);
    std::bernoulli_distribution solid(0.15 + 0.02 * (seed % 10));
    for (auto& v : g.labels) v = solid(rng) ? 1 : 0;
    EXPECT_EQ(count_components(g, 6), flood_components(g, 6)) << "seed " << seed;
    EXPECT_EQ(count_components(g, 26), flood_components(g, 26)) << "seed " << seed;
  }
}

TEST(WellComposed, EdgeContactIsFilledWithOneVoxel) {
  LabelGrid g(2, 2, 1, VoxelSize{});
  g.at(0, 0, 0) = g.at(1, 1, 0) = 1;
  EXPECT_FALSE(is_well_composed(g));
  EXPECT_EQ(make_well_composed(g), 1u);
  EXPECT_EQ(g.solid_count(), 3u);
  EXPECT_EQ(count_components(g, 6), 1u);
}

TEST(WellComposed, CornerContactIsFilledInTheUpperLayer) {
  LabelGrid g(2, 2, 2, VoxelSize{});
  g.at(0, 0, 0) = g.at(1, 1, 1) = 1;
  EXPECT_EQ(make_well_composed(g), 2u);
  EXPECT_EQ(g.at(0, 0, 0), 1);
  EXPECT_EQ(g.at(0, 0, 1), 1);  // above the lower solid
  EXPECT_EQ(count_components(g, 6), 1u);
  EXPECT_TRUE(is_well_composed(g));
}

TEST(WellComposed, VoidCornerPinchIsClosed) {
  LabelGrid g(2, 2, 2, VoxelSize{});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  g.at(0, 0, 0) = g.at(1, 1, 1) = 0;
  EXPECT_EQ(make_well_composed(g), 1u);
  EXPECT_EQ(g.at(1, 1, 1), 1);
  EXPECT_EQ(g.at(0, 0, 0), 0);
}

TEST(WellComposed, RandomGridsEndWellComposedWithMatchingCounts) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    LabelGrid g = random_grid(12, seed % 2 ? 0.3 : 0.55, seed);
    const auto before26 = count_components(g, 26);
    const auto solid_before = g.solid_count();
    const auto filled = make_well_composed(g);
    ASSERT_TRUE(is_well_composed(g)) << "seed " << seed;
    EXPECT_EQ(g.solid_count(), solid_before + filled);
    EXPECT_EQ(count_components(g, 6), count_components(g, 26)) << "seed " << seed;
    EXPECT_LE(count_components(g, 26), before26);  // fills may only join, never split
  }
}

TEST(Resample, MajorityLosesAThinWallThatPreserveKeeps) {
  // 8 x 8 with a wall one pixel wide down column 5: every 4 x 4 block is 1/4 solid.
  std::vector<std::uint8_t> s(64, 0);
  for (int y = 0; y < 8; ++y) s[static_cast<std::size_t>(y * 8 + 5)] = 1;
  BinCounts majority_counts, preserve_counts;
  const auto majority = bin_slice(s, 8, 8, 4, BinRule::kMajority, majority_counts);
  const auto preserve = bin_slice(s, 8, 8, 4, BinRule::kPreserve, preserve_counts);
  EXPECT_EQ(majority, (std::vector<std::uint8_t>{0, 0, 0, 0}));
  EXPECT_EQ(preserve, (std::vector<std::uint8_t>{0, 1, 0, 1}));
  EXPECT_EQ(majority_counts.changed_voxels, 8u);        // the 8 wall pixels
  EXPECT_EQ(preserve_counts.changed_voxels, 2u * 12u);  // 12 void pixels in each kept block
  EXPECT_EQ(preserve_counts.kept_by_span, 2u);
}

TEST(Resample, SubdivisionRepeatsLayersAndScalesSpacing) {
  LabelGrid g(4, 4, 2, VoxelSize{0.5, 0.5, 15});
  g.at(0, 0, 1) = 1;
  BinCounts c;
  const LabelGrid r = resample(g, 2, 8, BinRule::kMajority, c);
  EXPECT_EQ(r.nx, 2);
  EXPECT_EQ(r.nz, 16);
  EXPECT_DOUBLE_EQ(r.voxel.x_um, 1.0);
  EXPECT_DOUBLE_EQ(r.voxel.z_um, 15.0 / 8);
  EXPECT_EQ(r.solid_count(), 0u);  // 1 of 4 pixels: majority says void
  EXPECT_EQ(c.changed_voxels, 1u);
}

Mesh hex_mesh_of(const LabelGrid& g, HexOptions options = {}) {
  Mesh m;
  MeshBuilder builder(m);
  HexMesher mesher(g.nx, g.ny, g.voxel, options, builder);
  for (int z = 0; z < g.nz; ++z) EXPECT_TRUE(mesher.push_layer(g.slice(z)));
  EXPECT_TRUE(mesher.finish());
  return m;
}

// Refinement keeps the solid and multiplies the elements: the same volume
// and components, n^3 hexahedra per voxel, every fine voxel its parent's label.
TEST(Resample, RefinementSplitsEveryVoxelAndKeepsTheSolid) {
  LabelGrid g(5, 4, 3, VoxelSize{1, 2, 3});
  std::mt19937 rng(7);
  for (auto& v : g.labels) v = static_cast<std::uint8_t>(rng() % 2);
  make_well_composed(g);
  const LabelGrid r = refine(g, 3);
  ASSERT_EQ(r.nx, 15);
  ASSERT_EQ(r.ny, 12);
  ASSERT_EQ(r.nz, 9);
  EXPECT_DOUBLE_EQ(r.voxel.y_um, 2.0 / 3);
  for (int z = 0; z < r.nz; ++z)
    for (int y = 0; y < r.ny; ++y)
      for (int x = 0; x < r.nx; ++x) ASSERT_EQ(r.at(x, y, z), g.at(x / 3, y / 3, z / 3)) << x << "," << y << "," << z;
  const Mesh coarse = hex_mesh_of(g), fine = hex_mesh_of(r);
  EXPECT_EQ(fine.element_count(), 27 * coarse.element_count());
  EXPECT_NEAR(mesh_volume(fine), mesh_volume(coarse), 1e-12 * mesh_volume(coarse));
  EXPECT_EQ(element_components(fine), element_components(coarse));
}

TEST(HexMesher, SolidBlockSharesEveryNode) {
  LabelGrid g(2, 2, 2, VoxelSize{10, 10, 20});
  std::fill(g.labels.begin(), g.labels.end(), 1);
  const Mesh m = hex_mesh_of(g);
  EXPECT_EQ(m.nodes.size(), 27u);
  EXPECT_EQ(m.element_count(), 8u);
  EXPECT_NEAR(mesh_volume(m), 0.02 * 0.02 * 0.04, 1e-15);  // mm^3
  for (std::size_t e = 0; e < m.element_count(); ++e) EXPECT_NEAR(element_volume(m, e), 0.01 * 0.01 * 0.02, 1e-15);
}

TEST(HexMesher, RandomWellComposedGridsMeshExactly) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    LabelGrid g = random_grid(10, 0.45, 100 + seed);
    g.voxel = VoxelSize{2, 3, 5};
    make_well_composed(g);
    const Mesh m = hex_mesh_of(g);
    ASSERT_EQ(m.element_count(), g.solid_count());
    // No duplicate nodes: every coordinate appears once.
    std::set<Point3> unique(m.nodes.begin(), m.nodes.end());
    EXPECT_EQ(unique.size(), m.nodes.size());
    // Every node is used.
    std::set<NodeId> used(m.connectivity.begin(), m.connectivity.end());
    EXPECT_EQ(used.size(), m.nodes.size());
    for (std::size_t e = 0; e < m.element_count(); ++e) ASSERT_GT(element_volume(m, e), 0.0);
    EXPECT_NEAR(mesh_volume(m), static_cast<double>(g.solid_count()) * 30e-9, 1e-12);
    // Elements joined through shared nodes form exactly the face-connected
    // components: no hinge through an edge or a corner.
    EXPECT_EQ(element_components(m), count_components(g, 6)) << "seed " << seed;
  }
}

TEST(HexMesher, LumenIsASecondMaterialFillingTheBox) {
  LabelGrid g(3, 3, 2, VoxelSize{1, 1, 1});
  g.at(1, 1, 0) = g.at(1, 1, 1) = 1;
  const Mesh m = hex_mesh_of(g, HexOptions{.with_lumen = true});
  EXPECT_EQ(m.element_count(), 18u);
  EXPECT_EQ(m.nodes.size(), 4u * 4u * 3u);
  const Material wall = Material::kWall, lumen = Material::kLumen;
  EXPECT_NEAR(mesh_volume(m, &wall), 2e-9, 1e-18);
  EXPECT_NEAR(mesh_volume(m, &lumen), 16e-9, 1e-18);
}

TEST(StreamingHexPipeline, ReportsRepairAndComponents) {
  LabelGrid g(4, 4, 2, VoxelSize{1, 1, 1});
  g.at(0, 0, 0) = g.at(1, 1, 1) = 1;  // corner contact
  g.at(3, 3, 0) = 1;                  // a separate speck
  Mesh m;
  MeshBuilder builder(m);
  StreamingHexPipeline pipe(g.nx, g.ny, g.voxel, {}, builder);
  for (int z = 0; z < g.nz; ++z) ASSERT_TRUE(pipe.push_layer(g.slice(z)));
  auto report = pipe.finish();
  ASSERT_TRUE(report.is_ok());
  EXPECT_EQ(report->repaired_voxels, 2u);
  EXPECT_EQ(report->components_before, 2u);
  EXPECT_EQ(report->components_after, 2u);
  EXPECT_EQ(report->counts.wall_elements, 5u);
  EXPECT_EQ(element_components(m), 2u);
}

}  // namespace
}  // namespace wood3d::mesh
