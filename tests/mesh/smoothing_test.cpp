// SPDX-License-Identifier: AGPL-3.0-or-later
// Boundary smoothing of voxel hex meshes: the staircase of a voxelised
// sphere and cylinder is smoothed towards the true surface, the box stays a
// box, interior nodes stay put, and the Jacobian guard holds every element
// of the output at the limit, also where the smoothing would crush a thin
// or random shape.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "wood3d/mesh/hex_mesher.h"
#include "wood3d/mesh/octree_mesher.h"
#include "wood3d/mesh/quality.h"
#include "wood3d/mesh/smoothing.h"

namespace wood3d::mesh {
namespace {

// The repaired, streamed hex mesh of a grid, collected whole.
Mesh hex_mesh_of(const LabelGrid& g, bool lumen = false) {
  Mesh m;
  MeshBuilder builder(m);
  StreamingHexPipeline pipe(g.nx, g.ny, g.voxel, HexOptions{.with_lumen = lumen}, builder);
  for (int z = 0; z < g.nz; ++z) EXPECT_TRUE(pipe.push_layer(g.slice(z)).is_ok());
  EXPECT_TRUE(pipe.finish().is_ok());
  return m;
}

// The grid's box in mm (the hex mesher's coordinates).
std::array<Point3, 2> box_of(const LabelGrid& g) {
  return {Point3{0, 0, 0}, Point3{g.nx * g.voxel.x_um / 1000, g.ny * g.voxel.y_um / 1000, g.nz * g.voxel.z_um / 1000}};
}

// Every element measured: the guarantee is about all of them.
double min_jacobian(const Mesh& m) {
  double worst = 1;
  for (std::size_t e = 0; e < m.element_count(); ++e) worst = std::min(worst, hex_scaled_jacobian(m, m.element(e)));
  return worst;
}

std::vector<int> elements_per_node(const Mesh& m) {
  std::vector<int> uses(m.nodes.size(), 0);
  for (NodeId v : m.connectivity) ++uses[static_cast<std::size_t>(v - 1)];
  return uses;
}

// Voxels whose centres lie within `radius` (voxels) of `centre`.
LabelGrid sphere_grid(int n, double radius) {
  LabelGrid g(n, n, n, VoxelSize{1, 1, 1});
  const double c = n / 2.0;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double dx = x + 0.5 - c, dy = y + 0.5 - c, dz = z + 0.5 - c;
        g.at(x, y, z) = dx * dx + dy * dy + dz * dz <= radius * radius ? 1 : 0;
      }
  return g;
}

// RMS of (distance to the centre - radius) over the nodes that `take`, in voxels (1 um = 0.001 mm).
template <typename Take>
double rms_radial_error(const Mesh& m, const Point3& centre_mm, double radius_mm, Take take, bool in_plane = false) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.nodes.size(); ++i) {
    if (!take(i)) continue;
    const Point3& p = m.nodes[i];
    const double dx = p[0] - centre_mm[0], dy = p[1] - centre_mm[1], dz = in_plane ? 0.0 : p[2] - centre_mm[2];
    const double e = (std::sqrt(dx * dx + dy * dy + dz * dz) - radius_mm) / 0.001;
    sum += e * e;
    ++n;
  }
  return std::sqrt(sum / static_cast<double>(n));
}

// The true sphere of radius 10 voxels, voxelised on a 28^3 grid (4 224
// hexahedra), smoothed with the defaults.
TEST(BoundarySmoothing, SphereGetsRounderKeepsVolumeAndEveryElementHoldsTheLimit) {
  const LabelGrid g = sphere_grid(28, 10.0);
  Mesh m = hex_mesh_of(g);
  const Mesh before = m;
  const auto uses = elements_per_node(m);
  auto surface = [&](std::size_t i) { return uses[i] < 8; };
  const Point3 centre{0.014, 0.014, 0.014};
  const double rms_before = rms_radial_error(m, centre, 0.010, surface);

  SmoothingOptions o;
  o.box = box_of(g);
  auto r = smooth_boundary(m, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const double rms_after = rms_radial_error(m, centre, 0.010, surface);
  const double volume_change = r->volume_after_mm3 / r->volume_before_mm3 - 1;
  std::printf("sphere: %zu elements, %zu surface nodes, %zu moved; RMS radial error %.4f -> %.4f voxels; "
              "min scaled Jacobian %.4f -> %.4f; %llu moves cut back; volume %+.3f %%; largest offset %.3f voxels\n",
              m.element_count(), r->surface_nodes, r->moved_nodes, rms_before, rms_after, r->min_scaled_jacobian_before,
              r->min_scaled_jacobian_after, static_cast<unsigned long long>(r->moves_rejected), 100 * volume_change,
              r->max_offset_mm / 0.001);
  // Measured: 0.4396 -> 0.2247 voxels, +0.28 %, min 0.269.
  EXPECT_GT(rms_before, 0.43);
  EXPECT_LT(rms_after, 0.23);
  EXPECT_LT(rms_after / rms_before, 0.52);
  EXPECT_LT(std::abs(volume_change), 0.005);
  EXPECT_GE(min_jacobian(m), 0.2);
  EXPECT_DOUBLE_EQ(r->min_scaled_jacobian_after, min_jacobian(m));
  EXPECT_NEAR(r->min_scaled_jacobian_before, 1.0, 1e-12);
  EXPECT_EQ(r->iterations, 10);
  EXPECT_EQ(r->surface_nodes, 1898u);
  EXPECT_EQ(r->moved_nodes, r->surface_nodes);
  EXPECT_EQ(r->pinned_nodes, 0u);
  EXPECT_EQ(r->box_nodes, 0u);
  // Interior nodes (eight elements around them) never move.
  std::size_t interior = 0;
  for (std::size_t i = 0; i < m.nodes.size(); ++i) {
    if (uses[i] != 8) continue;
    ++interior;
    ASSERT_EQ(m.nodes[i], before.nodes[i]) << "node " << i + 1;
  }
  EXPECT_EQ(interior + r->surface_nodes, m.nodes.size());
  EXPECT_LE(r->max_offset_mm, 0.45 * 0.001 * (1 + 1e-12));
}

// Half a cylinder (radius 9 voxels, axis along z on the box face x = 0),
// cut by the box at x = 0, z = 0 and z = 6: the cuts stay planar while the
// curved surface and its rims on the cuts get rounder.
TEST(BoundarySmoothing, BoxFacesStayPlanarWhileTheCutCylinderGetsRounder) {
  LabelGrid g(14, 24, 6, VoxelSize{1, 1, 1});
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        const double dx = x + 0.5, dy = y + 0.5 - 12;
        g.at(x, y, z) = dx * dx + dy * dy <= 81 ? 1 : 0;
      }
  Mesh m = hex_mesh_of(g);
  const Mesh before = m;
  const auto box = box_of(g);
  const auto uses = elements_per_node(m);
  auto on_plane = [&](const Point3& p, std::size_t a) { return p[a] == box[0][a] || p[a] == box[1][a]; };
  // Nodes of the curved surface: off the cut x = 0, and on a cut z only on
  // its rim (fewer than the four elements of the cut's inside).
  auto curved = [&](std::size_t i) {
    const Point3& p = before.nodes[i];
    return uses[i] < 8 && p[0] > 0 && (on_plane(p, 2) ? uses[i] < 4 : true);
  };
  auto rim = [&](std::size_t i) { return curved(i) && before.nodes[i][2] == 0; };
  const Point3 axis{0, 0.012, 0};
  const double rms_before = rms_radial_error(m, axis, 0.009, curved, true);
  const double rim_before = rms_radial_error(m, axis, 0.009, rim, true);

  SmoothingOptions o;
  o.box = box;
  auto r = smooth_boundary(m, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const double rms_after = rms_radial_error(m, axis, 0.009, curved, true);
  const double rim_after = rms_radial_error(m, axis, 0.009, rim, true);
  std::printf("half cylinder: %zu elements, %zu surface nodes (%zu on the box), RMS radial error %.4f -> %.4f voxels "
              "(rim on z = 0: %.4f -> %.4f), min scaled Jacobian %.4f, %llu moves cut back, volume %+.3f %%\n",
              m.element_count(), r->surface_nodes, r->box_nodes, rms_before, rms_after, rim_before, rim_after,
              r->min_scaled_jacobian_after, static_cast<unsigned long long>(r->moves_rejected),
              100 * (r->volume_after_mm3 / r->volume_before_mm3 - 1));
  EXPECT_LT(rms_after, 0.6 * rms_before);
  EXPECT_LT(rim_after, 0.6 * rim_before);
  EXPECT_GE(min_jacobian(m), 0.2);
  EXPECT_GT(r->box_nodes, 0u);
  EXPECT_LT(std::abs(r->volume_after_mm3 / r->volume_before_mm3 - 1), 0.005);
  std::size_t on_edges = 0, edge_moved = 0, face_moved = 0;
  for (std::size_t i = 0; i < m.nodes.size(); ++i) {
    const Point3& p0 = before.nodes[i];
    const Point3& p = m.nodes[i];
    int planes = 0;
    for (std::size_t a = 0; a < 3; ++a) {
      if (!on_plane(p0, a)) continue;
      ++planes;
      ASSERT_EQ(p[a], p0[a]) << "node " << i + 1 << " left its box face on axis " << a;
    }
    if (planes == 3) {
      EXPECT_EQ(p, p0);
    }
    if (planes == 2) {
      ++on_edges;
      edge_moved += p != p0 ? 1 : 0;
    }
    if (planes == 1) face_moved += p != p0 ? 1 : 0;
    if (uses[i] == 8) {
      EXPECT_EQ(p, p0);
    }
  }
  // The rims meet the box edge x = 0, z = 0 (and z = 6) at y = 12 +- 9:
  // those nodes slide along the edge.
  EXPECT_GT(on_edges, 0u);
  EXPECT_GT(edge_moved, 0u);
  EXPECT_GT(face_moved, 0u);
}

// With the lumen meshed too, the wall-lumen interface is the surface; the
// box stays filled, so the total volume is the box's to rounding.
TEST(BoundarySmoothing, LumenMeshSmoothsTheInterfaceAndStillFillsTheBox) {
  const LabelGrid g = sphere_grid(20, 7.0);
  Mesh m = hex_mesh_of(g, true);
  SmoothingOptions o;
  o.box = box_of(g);
  auto r = smooth_boundary(m, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  std::printf("lumen sphere: %zu elements, %zu interface nodes moved, total volume %+.2e %%, wall volume %+.3f %%, "
              "min scaled Jacobian %.4f\n", m.element_count(), r->moved_nodes, 100 * (r->volume_after_mm3 / 8000e-9 - 1),
              100 * (r->wall_volume_after_mm3 / r->wall_volume_before_mm3 - 1), r->min_scaled_jacobian_after);
  EXPECT_EQ(m.element_count(), 8000u);
  EXPECT_EQ(r->moved_nodes, r->surface_nodes);
  EXPECT_NEAR(r->volume_after_mm3, 8000e-9, 8000e-9 * 1e-12);
  // Measured: +1.03 % (a smaller sphere than above: more of it is corners).
  EXPECT_LT(std::abs(r->wall_volume_after_mm3 / r->wall_volume_before_mm3 - 1), 0.015);
  EXPECT_GE(min_jacobian(m), 0.2);
}

// A plate one voxel thick across the diagonal (x + y + z = 16, repaired into
// a staircase): the smoothing alone would crush its elements, so the guard
// has to act, and every element keeps the limit, whichever it is.
TEST(BoundarySmoothing, GuardHoldsAThinDiagonalPlateAtTheLimit) {
  LabelGrid g(12, 12, 12, VoxelSize{1, 1, 1});
  for (int z = 0; z < 12; ++z)
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 12; ++x) g.at(x, y, z) = x + y + z == 16 ? 1 : 0;
  const Mesh voxels = hex_mesh_of(g);
  auto run = [&](double limit, Mesh& m) {
    m = voxels;
    SmoothingOptions o;
    o.box = box_of(g);
    o.min_scaled_jacobian = limit;
    auto r = smooth_boundary(m, o);
    EXPECT_TRUE(r.is_ok()) << r.status().to_string();
    std::printf("diagonal plate, limit %g: %zu elements, min scaled Jacobian %.4f, %llu moves cut back, %llu undone\n", limit,
                m.element_count(), min_jacobian(m), static_cast<unsigned long long>(r->moves_rejected),
                static_cast<unsigned long long>(r->moves_undone));
    return *r;
  };
  Mesh loose, held, strict;
  // Nearly unguarded, the plate's elements collapse (measured: 0.070).
  run(1e-6, loose);
  EXPECT_LT(min_jacobian(loose), 0.1);
  const SmoothingReport r = run(0.2, held);
  EXPECT_GT(r.moves_rejected, 0u);  // measured: 796
  EXPECT_GE(min_jacobian(held), 0.2);
  EXPECT_DOUBLE_EQ(r.min_scaled_jacobian_after, min_jacobian(held));
  // A strict limit needs whole moves undone (measured: 276), and holds too.
  const SmoothingReport s = run(0.9, strict);
  EXPECT_GT(s.moves_undone, 0u);
  EXPECT_GE(min_jacobian(strict), 0.9);
}

// Random solids (repaired): many small features, all guarded.
TEST(BoundarySmoothing, RandomSolidsKeepEveryElementAtTheLimit) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    LabelGrid g(14, 14, 14, VoxelSize{1.88, 1.88, 1.875});
    std::mt19937 rng(seed);
    std::bernoulli_distribution solid(0.3 + 0.05 * seed);
    for (auto& v : g.labels) v = solid(rng) ? 1 : 0;
    Mesh m = hex_mesh_of(g);
    SmoothingOptions o;
    o.box = box_of(g);
    auto r = smooth_boundary(m, o);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_GE(min_jacobian(m), 0.2) << "seed " << seed;
    EXPECT_GT(r->moves_rejected, 0u) << "seed " << seed;
    EXPECT_GT(r->moved_nodes, r->surface_nodes / 2) << "seed " << seed;
  }
}

// Without the connection rule, two blocks touching along an edge and a
// third touching one at a corner: the surface is not a manifold there, and
// those nodes stay put.
TEST(BoundarySmoothing, NonManifoldNodesArePinned) {
  LabelGrid g(6, 6, 6, VoxelSize{1, 1, 1});
  auto block = [&](int x0, int y0, int z0) {
    for (int z = z0; z < z0 + 2; ++z)
      for (int y = y0; y < y0 + 2; ++y)
        for (int x = x0; x < x0 + 2; ++x) g.at(x, y, z) = 1;
  };
  block(1, 1, 1);  // A
  block(3, 1, 3);  // B: shares A's edge x = 3, z = 3
  block(3, 3, 3);  // C: face to face with B, a corner of A at (3, 3, 3)
  Mesh m;
  MeshBuilder builder(m);
  HexMesher mesher(g.nx, g.ny, g.voxel, HexOptions{}, builder);
  for (int z = 0; z < g.nz; ++z) ASSERT_TRUE(mesher.push_layer(g.slice(z)).is_ok());
  ASSERT_TRUE(mesher.finish().is_ok());
  const Mesh before = m;
  SmoothingOptions o;
  o.box = box_of(g);
  auto r = smooth_boundary(m, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->pinned_nodes, 3u);  // (3, 1, 3), (3, 2, 3), (3, 3, 3)
  std::size_t found = 0;
  for (std::size_t i = 0; i < m.nodes.size(); ++i) {
    const Point3& p = before.nodes[i];
    if (p[0] == 0.003 && p[2] == 0.003 && p[1] >= 0.001 && p[1] <= 0.003) {
      ++found;
      EXPECT_EQ(m.nodes[i], p);
    }
  }
  EXPECT_EQ(found, 3u);
  EXPECT_GT(r->moved_nodes, 0u);
  EXPECT_GE(min_jacobian(m), 0.2);
}

TEST(BoundarySmoothing, ZeroIterationsMoveNothing) {
  Mesh m = hex_mesh_of(sphere_grid(10, 3.5));
  const Mesh before = m;
  SmoothingOptions o;
  o.iterations = 0;
  auto r = smooth_boundary(m, o);
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->moved_nodes, 0u);
  EXPECT_EQ(m.nodes, before.nodes);
}

TEST(BoundarySmoothing, BadInputIsAClearErrorAndLeavesTheMeshAlone) {
  Mesh tet;
  tet.type = ElementType::kTet4;
  tet.nodes = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.connectivity = {1, 2, 3, 4};
  tet.materials = {Material::kWall};
  auto r = smooth_boundary(tet, SmoothingOptions{});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("hexahedral (hex8) mesh, not tet4"), std::string::npos) << r.status().message();

  // An octree's hanging nodes.
  LabelGrid g(16, 16, 17, VoxelSize{1, 1, 1});
  for (int z = 0; z < 16; ++z) for (int y = 0; y < 16; ++y) for (int x = 0; x < 16; ++x) g.at(x, y, z) = 1;
  g.at(5, 6, 16) = 1;
  auto octree = octree_mesh(g, OctreeOptions{});
  ASSERT_TRUE(octree.is_ok());
  const auto octree_nodes = octree->nodes;
  r = smooth_boundary(*octree, SmoothingOptions{});
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("tied (hanging) nodes"), std::string::npos) << r.status().message();
  EXPECT_EQ(octree->nodes, octree_nodes);

  Mesh m = hex_mesh_of(sphere_grid(10, 3.5));
  const Mesh before = m;
  auto expect_option_error = [&](auto change, const std::string& names) {
    SmoothingOptions o;
    change(o);
    auto e = smooth_boundary(m, o);
    ASSERT_FALSE(e.is_ok());
    EXPECT_EQ(e.status().code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(e.status().message().find(names), std::string::npos) << e.status().message();
  };
  expect_option_error([](SmoothingOptions& o) { o.iterations = -1; }, "iterations -1");
  expect_option_error([](SmoothingOptions& o) { o.lambda = 1.5; }, "lambda 1.5");
  expect_option_error([](SmoothingOptions& o) { o.mu = -0.4; }, "mu -0.4");
  expect_option_error([](SmoothingOptions& o) { o.min_scaled_jacobian = 1.2; }, "minimum scaled Jacobian 1.2");
  expect_option_error([](SmoothingOptions& o) { o.max_offset = 0.7; }, "max_offset 0.7");
  expect_option_error([](SmoothingOptions& o) { o.box = std::array<Point3, 2>{Point3{0, 0, 1}, Point3{1, 1, 0}}; }, "box z from 1 to 0 mm");
  EXPECT_EQ(m.nodes, before.nodes);

  // A mesh that already breaks the limit cannot be promised it.
  Mesh sheared = hex_mesh_of(sphere_grid(6, 2.0));
  for (Point3& p : sheared.nodes) p[0] += 10 * p[2];
  const auto sheared_nodes = sheared.nodes;
  r = smooth_boundary(sheared, SmoothingOptions{});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("below the limit 0.2"), std::string::npos) << r.status().message();
  EXPECT_EQ(sheared.nodes, sheared_nodes);
}

}  // namespace
}  // namespace wood3d::mesh
