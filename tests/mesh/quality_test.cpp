// SPDX-License-Identifier: AGPL-3.0-or-later
// Quality figures against shapes whose values are known in closed form.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mesh_fixtures.h"
#include "wood3d/base/file_util.h"
#include "wood3d/mesh/quality.h"

namespace wood3d::mesh {
namespace {
namespace fs = std::filesystem;

Mesh one_tet(const Point3& a, const Point3& b, const Point3& c, const Point3& d) {
  Mesh m;
  m.type = ElementType::kTet4;
  m.nodes = {a, b, c, d};
  m.connectivity = {1, 2, 3, 4};
  m.materials = {Material::kWall};
  return m;
}

TEST(QualityTest, HexBlockIsOnePieceOfPerfectCubes) {
  const QualityReport r = measure_quality(testing::hex_block(0.5));
  EXPECT_EQ(r.nodes, 27u);
  EXPECT_EQ(r.elements, 8u);
  EXPECT_EQ(r.elements_wall, 4u);
  EXPECT_EQ(r.elements_lumen, 4u);
  EXPECT_NEAR(r.volume, 1.0, 1e-12);
  EXPECT_NEAR(r.volume_wall, 0.5, 1e-12);
  EXPECT_EQ(r.components, 1u);
  EXPECT_EQ(r.inverted, 0u);
  EXPECT_DOUBLE_EQ(r.scaled_jacobian.min, 1.0);
  EXPECT_DOUBLE_EQ(r.scaled_jacobian.max, 1.0);
  EXPECT_EQ(r.scaled_jacobian.histogram.back(), 8u);  // the [0.95, 1] bin
}

TEST(QualityTest, ShearedHexHasTheCosineOfItsShear) {
  // Top face shifted by tan(30 deg) along x: the corner edge vectors are
  // unit x, unit y and (sin 30, 0, cos 30)-direction, so the scaled
  // Jacobian is cos 30 at every corner.
  Mesh m = testing::hex_block(1.0);
  const double t = std::tan(30.0 * 3.14159265358979323846 / 180.0);
  for (Point3& p : m.nodes) p[0] += t * p[2];
  const QualityReport r = measure_quality(m);
  EXPECT_NEAR(r.scaled_jacobian.min, std::sqrt(3.0) / 2, 1e-12);
  EXPECT_NEAR(r.scaled_jacobian.max, std::sqrt(3.0) / 2, 1e-12);
  EXPECT_NEAR(r.volume, 8.0, 1e-12);  // shear keeps volume
}

TEST(QualityTest, InvertedHexIsCountedAndNegative) {
  Mesh m = testing::hex_block();
  std::swap(m.connectivity[1], m.connectivity[3]);  // first hex numbered clockwise
  const QualityReport r = measure_quality(m);
  EXPECT_EQ(r.inverted, 1u);
  EXPECT_EQ(r.scaled_jacobian_below_0_2, 1u);
  EXPECT_NEAR(r.scaled_jacobian.min, -1.0, 1e-12);
}

TEST(QualityTest, RegularTetrahedron) {
  const QualityReport r = measure_quality(one_tet({1, 1, 1}, {-1, 1, -1}, {1, -1, -1}, {-1, -1, 1}));
  EXPECT_NEAR(r.radius_edge_ratio.min, std::sqrt(6.0) / 4, 1e-12);
  EXPECT_NEAR(r.min_dihedral_degrees.min, std::acos(1.0 / 3) * 180 / 3.14159265358979323846, 1e-9);  // 70.53
  EXPECT_DOUBLE_EQ(r.fraction_radius_edge_at_most_2, 1.0);
  EXPECT_DOUBLE_EQ(r.fraction_min_dihedral_at_least_10, 1.0);
  EXPECT_NEAR(r.volume, 8.0 / 3, 1e-12);
}

TEST(QualityTest, CubeTetrahedraAndASliver) {
  // The six tetrahedra around a cube's diagonal: circumradius sqrt(3)/2 of
  // the cube over its unit edge; smallest dihedral angle 45 degrees.
  const QualityReport cube = measure_quality(testing::tet_block(1.0));
  EXPECT_EQ(cube.elements, 48u);
  EXPECT_NEAR(cube.volume, 8.0, 1e-12);
  EXPECT_NEAR(cube.radius_edge_ratio.max, std::sqrt(3.0) / 2, 1e-12);
  EXPECT_NEAR(cube.min_dihedral_degrees.min, 45.0, 1e-9);
  EXPECT_EQ(cube.components, 1u);
  // A sliver: four nearly coplanar points on a square.
  const QualityReport sliver = measure_quality(one_tet({0, 0, 0}, {1, 0, 0.01}, {1, 1, 0}, {0, 1, 0.01}));
  EXPECT_LT(sliver.min_dihedral_degrees.min, 2.0);
  EXPECT_DOUBLE_EQ(sliver.fraction_min_dihedral_at_least_10, 0.0);
  // ... which the radius-edge ratio alone does not see (why both are reported).
  EXPECT_LT(sliver.radius_edge_ratio.max, 1.0);
}

TEST(QualityTest, Tet10IsJudgedByItsCorners) {
  const QualityReport lin = measure_quality(testing::tet_block(1.0));
  const QualityReport quad = measure_quality(testing::tet10_block(1.0));
  EXPECT_EQ(quad.nodes, 125u);
  EXPECT_EQ(quad.elements, 48u);
  EXPECT_DOUBLE_EQ(quad.volume, lin.volume);
  EXPECT_DOUBLE_EQ(quad.min_dihedral_degrees.min, lin.min_dihedral_degrees.min);
}

TEST(QualityTest, ComponentsCountPiecesThatShareNoNode) {
  Mesh m = testing::hex_block();
  const std::size_t n = m.nodes.size();
  // A second, separate block shifted away.
  for (std::size_t i = 0; i < n; ++i) m.nodes.push_back({m.nodes[i][0] + 5, m.nodes[i][1], m.nodes[i][2]});
  const std::size_t c = m.connectivity.size();
  for (std::size_t i = 0; i < c; ++i) m.connectivity.push_back(m.connectivity[i] + static_cast<NodeId>(n));
  m.materials.insert(m.materials.end(), m.materials.begin(), m.materials.end());
  EXPECT_EQ(measure_quality(m).components, 2u);
  // Cubes that touch only along an edge (cubes 0 and 3 of the block) or at
  // a corner (0 and 7) share nodes: one piece each.
  for (std::size_t other : {3u, 7u}) {
    Mesh two = testing::hex_block();
    const auto first = two.element(0), second = two.element(other);
    std::vector<NodeId> c(first.begin(), first.end());
    c.insert(c.end(), second.begin(), second.end());
    two.connectivity = c;
    two.materials = {Material::kWall, Material::kWall};
    EXPECT_EQ(measure_quality(two).components, 1u) << other;
  }
}

TEST(QualityTest, ReportIsJsonAndAPngHistogram) {
  const fs::path dir = fs::temp_directory_path() / ("wood3d_quality_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const QualityReport tets = measure_quality(testing::tet10_block());
  ASSERT_TRUE(write_quality_report(tets, dir / "q.json", dir / "q.png"));
  auto text = read_file(dir / "q.json");
  ASSERT_TRUE(text.is_ok());
  const auto j = nlohmann::json::parse(*text);
  EXPECT_EQ(j["element_type"], "tet10");
  EXPECT_EQ(j["nodes"], 125);
  EXPECT_EQ(j["elements"], 48);
  EXPECT_EQ(j["components"], 1);
  EXPECT_NEAR(j["volume"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["min_dihedral_degrees"]["min"].get<double>(), 45.0, 1e-9);
  EXPECT_EQ(j["min_dihedral_degrees"]["histogram"]["counts"].size(), 45u);
  EXPECT_DOUBLE_EQ(j["fraction_min_dihedral_at_least_10"].get<double>(), 1.0);
  const cv::Mat png = cv::imread((dir / "q.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 900);
  EXPECT_EQ(png.rows, 560);
  // The bar colour (BGR 180 110 40) is present: bars were drawn.
  cv::Mat bars;
  cv::inRange(png, cv::Scalar(170, 100, 30), cv::Scalar(190, 120, 50), bars);
  EXPECT_GT(cv::countNonZero(bars), 1000);

  const QualityReport hexes = measure_quality(testing::hex_block());
  ASSERT_TRUE(write_quality_report(hexes, dir / "h.json", dir / "h.png"));
  const auto h = nlohmann::json::parse(*read_file(dir / "h.json"));
  EXPECT_EQ(h["scaled_jacobian"]["min"], 1.0);
  EXPECT_FALSE(h.contains("min_dihedral_degrees"));
  // Unwritable: the error names the file and nothing is left.
  Status s = write_quality_report(hexes, dir / "missing" / "r.json", dir / "missing" / "r.png");
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("missing"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wood3d::mesh
