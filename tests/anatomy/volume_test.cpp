// SPDX-License-Identifier: AGPL-3.0-or-later
// The 3D measures on volumes whose answers are known: a solid block (D = 3),
// a stack of planes (D = 2 below their spacing), an extruded Sierpinski
// carpet (D = 1 + log 8 / log 3) and a Menger sponge (D = log 20 / log 3), a
// square honeycomb extruded through the stack (porosity, thickness, Euler
// characteristic, anisotropy), a ball (surface), and the distance transform
// against brute force and against SciPy. Every figure is printed
// (`validation | …`) for scripts/anatomy-validation.sh.

#include "wood3d/anatomy/volume_measures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>
#include <string>
#include <vector>

#include "wood3d/anatomy/box_counting.h"

namespace wood3d::anatomy {
namespace {

constexpr double kPi = 3.141592653589793;

void report(const std::string& what, double known, double measured) {
  std::printf("validation | %s | %.6g | %.6g | %+.4g |\n", what.c_str(), known, measured, measured - known);
}

VoxelVolume filled(int w, int h, int d, std::uint8_t label, double um = 1.0) {
  VoxelVolume v;
  v.width = w, v.height = h, v.depth = d;
  v.x_um = v.y_um = v.z_um = um;
  v.voxels.assign(v.size(), label);
  return v;
}
std::uint8_t& at(VoxelVolume& v, int x, int y, int z) {
  return v.voxels[(static_cast<std::size_t>(z) * static_cast<std::size_t>(v.height) + static_cast<std::size_t>(y)) *
                      static_cast<std::size_t>(v.width) + static_cast<std::size_t>(x)];
}

// Level-`level` Sierpinski carpet membership of (x, y) on a 3^level grid.
bool in_carpet(int x, int y) {
  for (; x > 0 || y > 0; x /= 3, y /= 3)
    if (x % 3 == 1 && y % 3 == 1) return false;
  return true;
}
bool in_sponge(int x, int y, int z) {
  for (; x > 0 || y > 0 || z > 0; x /= 3, y /= 3, z /= 3)
    if ((x % 3 == 1) + (y % 3 == 1) + (z % 3 == 1) >= 2) return false;
  return true;
}

TEST(BoxCounting3d, SolidBlockIsThree) {
  const VoxelVolume v = filled(256, 256, 256, kWallVoxel);
  const BoxCounting b = box_counting_3d(v.voxels.data(), v.width, v.height, v.depth, kWallVoxel);
  EXPECT_EQ(b.fit_min, 2);
  EXPECT_EQ(b.fit_max, 128);
  EXPECT_NEAR(b.dimension, 3.0, 1e-12);
  EXPECT_NEAR(b.r2, 1.0, 1e-12);
  report("solid block 256^3, D (boxes 2-128)", 3.0, b.dimension);
}

TEST(BoxCounting3d, PlanesAreTwoBelowTheirSpacing) {
  VoxelVolume v = filled(256, 256, 256, kLumenVoxel);
  for (int z = 0; z < 256; z += 64)
    for (int y = 0; y < 256; ++y)
      for (int x = 0; x < 256; ++x) at(v, x, y, z) = kWallVoxel;
  const BoxCounting b = box_counting_3d(v.voxels.data(), 256, 256, 256, kWallVoxel, {2, 32});
  EXPECT_NEAR(b.dimension, 2.0, 1e-12);
  report("4 planes 64 apart in 256^3, D (boxes 2-32)", 2.0, b.dimension);
  // Over the default range the boxes of 128 hold two planes each: above 2.
  const BoxCounting all = box_counting_3d(v.voxels.data(), 256, 256, 256, kWallVoxel);
  EXPECT_GT(all.dimension, 2.0);
  EXPECT_LT(all.dimension, 2.2);
  std::printf("planes, boxes 2-128: D %.4f R2 %.5f\n", all.dimension, all.r2);
}

TEST(BoxCounting3d, ExtrudedSierpinskiCarpet) {
  VoxelVolume v = filled(243, 243, 243, kLumenVoxel);
  for (int z = 0; z < 243; ++z)
    for (int y = 0; y < 243; ++y)
      for (int x = 0; x < 243; ++x)
        if (in_carpet(x, y)) at(v, x, y, z) = kWallVoxel;
  const BoxCounting b = box_counting_3d(v.voxels.data(), 243, 243, 243, kWallVoxel);
  const double known = 1 + std::log(8.0) / std::log(3.0);
  EXPECT_EQ(b.fit_max, 128);
  EXPECT_NEAR(b.dimension, known, 0.03);
  EXPECT_GT(b.r2, 0.99);
  report("extruded Sierpinski carpet level 5 (243^3), D (boxes 2-128)", known, b.dimension);
}

TEST(BoxCounting3d, MengerSponge) {
  VoxelVolume v = filled(243, 243, 243, kLumenVoxel);
  for (int z = 0; z < 243; ++z)
    for (int y = 0; y < 243; ++y)
      for (int x = 0; x < 243; ++x)
        if (in_sponge(x, y, z)) at(v, x, y, z) = kWallVoxel;
  const BoxCounting b = box_counting_3d(v.voxels.data(), 243, 243, 243, kWallVoxel);
  const double known = std::log(20.0) / std::log(3.0);
  EXPECT_NEAR(b.dimension, known, 0.03);
  EXPECT_GT(b.r2, 0.99);
  report("Menger sponge level 5 (243^3), D (boxes 2-128)", known, b.dimension);
}

TEST(BoxCounting2d, FilledAndCarpet) {
  cv::Mat full(512, 512, CV_8U, cv::Scalar(255));
  EXPECT_NEAR(box_counting_2d(full).dimension, 2.0, 1e-12);
  cv::Mat line(512, 512, CV_8U, cv::Scalar(0));
  line.row(100).setTo(255);
  EXPECT_NEAR(box_counting_2d(line).dimension, 1.0, 1e-12);
  cv::Mat carpet(243, 243, CV_8U);
  for (int y = 0; y < 243; ++y)
    for (int x = 0; x < 243; ++x) carpet.at<std::uint8_t>(y, x) = in_carpet(x, y) ? 255 : 0;
  const double known = std::log(8.0) / std::log(3.0);
  const BoxCounting b = box_counting_2d(carpet);
  EXPECT_NEAR(b.dimension, known, 0.03);
  report("Sierpinski carpet level 5 (243^2), 2D D (boxes 2-128)", known, b.dimension);
}

// n x n square cells of size s (wall t, then lumen s - t) and a closing wall,
// extruded through `depth` slices.
VoxelVolume honeycomb(int n, int s, int t, int depth) {
  const int extent = n * s + t;
  VoxelVolume v = filled(extent, extent, depth, kWallVoxel);
  for (int z = 0; z < depth; ++z)
    for (int y = 0; y < extent; ++y)
      for (int x = 0; x < extent; ++x)
        if (x % s >= t && y % s >= t && x < n * s && y < n * s) at(v, x, y, z) = kLumenVoxel;
  return v;
}

TEST(VolumeMeasures, Honeycomb) {
  const int n = 6, s = 20, t = 5, depth = 40;
  const VoxelVolume v = honeycomb(n, s, t, depth);
  Result<VolumeMeasures> m = measure_volume(v);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  const double extent = n * s + t;
  const double porosity = n * n * (s - t) * (s - t) / (extent * extent);
  EXPECT_DOUBLE_EQ(m->porosity, porosity);
  report("honeycomb 6x6, s 20, t 5: porosity", porosity, m->porosity);
  EXPECT_EQ(m->euler.wall_26, 1 - n * n);
  EXPECT_EQ(m->euler.lumen_6, n * n);
  report("honeycomb: Euler characteristic of the wall (26)", 1 - n * n, static_cast<double>(m->euler.wall_26));
  report("honeycomb: Euler characteristic of the lumens (6)", n * n, static_cast<double>(m->euler.lumen_6));
  // Straight walls of t (odd) voxels: t; where walls cross, sqrt(2) (t + 1) - 1.
  EXPECT_NEAR(m->thickness_um.median, t, 1.0 / 32);
  EXPECT_NEAR(m->thickness_um.max, std::sqrt(2.0) * (t + 1) - 1, 1.0 / 32);  // the map holds 1/16 voxel
  report("honeycomb: 3D local thickness median (voxels)", t, m->thickness_um.median);
  report("honeycomb: 3D local thickness max, crossings (voxels)", std::sqrt(2.0) * (t + 1) - 1, m->thickness_um.max);
  // Lumen walls: n^2 prisms of 4 (s - t) x depth faces.
  const double area = n * n * 4.0 * (s - t) * depth * 1e-6;
  // Crofton over 13 directions reads a plane normal to an axis 7.3 % low
  // (2 sum_i w_i |cos theta_i| = 0.9266 with the Voronoi weights).
  EXPECT_GT(m->surface_mm2 / area, 0.91);
  EXPECT_LT(m->surface_mm2 / area, 0.93);
  report("honeycomb: wall surface (mm2, axis-aligned walls)", area, m->surface_mm2);
  // Intercepts are unbounded along z: DA 1, main direction z.
  EXPECT_NEAR(m->anisotropy.degree, 1.0, 1e-9);
  EXPECT_NEAR(std::fabs(m->anisotropy.main_direction[2]), 1.0, 1e-9);
  report("honeycomb: degree of anisotropy", 1.0, m->anisotropy.degree);
}

TEST(VolumeMeasures, BallSurfaceAndIsotropy) {
  // A lumen ball of radius 40 voxels in wall, 0.5 um voxels; and the same
  // ball on 0.5 x 0.5 x 1.5 um voxels (anisotropic Crofton weights).
  for (double zs : {0.5, 1.5}) {
    const double r = 20.0;  // um
    const int w = 100, d = static_cast<int>(std::ceil(2 * r / zs)) + 10;
    VoxelVolume v = filled(w, w, d, kWallVoxel, 0.5);
    v.z_um = zs;
    for (int z = 0; z < d; ++z)
      for (int y = 0; y < w; ++y)
        for (int x = 0; x < w; ++x) {
          const double ex = (x - 49.5) * 0.5, ey = (y - 49.5) * 0.5, ez = (z - (d - 1) / 2.0) * zs;
          if (ex * ex + ey * ey + ez * ez < r * r) at(v, x, y, z) = kLumenVoxel;
        }
    VolumeOptions o;
    o.thickness = false;
    Result<VolumeMeasures> m = measure_volume(v, o);
    ASSERT_TRUE(m.is_ok());
    const double area = 4 * kPi * r * r * 1e-6;
    EXPECT_GT(m->surface_mm2 / area, 1.0) << zs;  // a digital ball's Crofton surface: +3 %
    EXPECT_LT(m->surface_mm2 / area, 1.04) << zs;
    report("ball r 20 um on 0.5x0.5x" + std::to_string(zs).substr(0, 3) + " um voxels: surface (mm2)", area, m->surface_mm2);
    EXPECT_LT(m->anisotropy.degree, 0.05);
    EXPECT_EQ(m->euler.wall_26, 2);  // a shell around a cavity: 1 - 0 + 1
    EXPECT_EQ(m->euler.lumen_6, 1);
  }
}

std::vector<float> brute_force_d2(const std::vector<std::uint8_t>& f, int w, int h, int d, const std::array<double, 3>& sp) {
  std::vector<float> out(f.size(), 1e30f);
  for (int z = 0; z < d; ++z)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double best = 1e30;
        for (int k = 0; k < d; ++k)
          for (int j = 0; j < h; ++j)
            for (int i = 0; i < w; ++i)
              if (f[static_cast<std::size_t>((k * h + j) * w + i)]) {
                const double ex = (x - i) * sp[0], ey = (y - j) * sp[1], ez = (z - k) * sp[2];
                best = std::min(best, ex * ex + ey * ey + ez * ez);
              }
        out[static_cast<std::size_t>((z * h + y) * w + x)] = static_cast<float>(best);
      }
  return out;
}

std::vector<std::uint8_t> random_features(int w, int h, int d, double p, unsigned seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution on(p);
  std::vector<std::uint8_t> f(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(d));
  for (std::uint8_t& c : f) c = on(rng);
  return f;
}

TEST(DistanceTransform3d, MatchesBruteForce) {
  const int w = 23, h = 17, d = 11;
  const std::array<double, 3> sp{0.5, 0.7, 2.0};
  const std::vector<std::uint8_t> f = random_features(w, h, d, 0.01, 7);
  const std::vector<float> fast = squared_distance_transform(f, w, h, d, sp), slow = brute_force_d2(f, w, h, d, sp);
  double worst = 0;
  for (std::size_t i = 0; i < f.size(); ++i) worst = std::max(worst, std::fabs(static_cast<double>(fast[i]) - slow[i]) / (1 + slow[i]));
  EXPECT_LT(worst, 1e-5);
}

// SciPy's distance_transform_edt on the same features (Debian's python3-scipy;
// skipped without it).
TEST(DistanceTransform3d, MatchesScipy) {
  if (std::system("/usr/bin/python3 -c 'import scipy.ndimage' 2>/dev/null") != 0) GTEST_SKIP() << "no python3-scipy";
  const int w = 64, h = 48, d = 20;
  const std::array<double, 3> sp{0.47, 0.47, 3.0};
  const std::vector<std::uint8_t> f = random_features(w, h, d, 0.002, 11);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("wood3d_edt_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "in.raw", std::ios::binary).write(reinterpret_cast<const char*>(f.data()), static_cast<std::streamsize>(f.size()));
  const std::string cmd = "/usr/bin/python3 -c \"import numpy as np, scipy.ndimage as nd; "
                          "f = np.fromfile('" + (dir / "in.raw").string() + "', np.uint8).reshape(20, 48, 64); "
                          "d = nd.distance_transform_edt(f == 0, sampling=(3.0, 0.47, 0.47)); "
                          "(d * d).astype(np.float64).tofile('" + (dir / "out.raw").string() + "')\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::vector<double> ref(f.size());
  std::ifstream(dir / "out.raw", std::ios::binary).read(reinterpret_cast<char*>(ref.data()), static_cast<std::streamsize>(ref.size() * sizeof(double)));
  std::filesystem::remove_all(dir);
  const std::vector<float> ours = squared_distance_transform(f, w, h, d, sp);
  double worst = 0;
  for (std::size_t i = 0; i < f.size(); ++i) worst = std::max(worst, std::fabs(std::sqrt(static_cast<double>(ours[i])) - std::sqrt(ref[i])));
  EXPECT_LT(worst, 1e-4);
  report("distance transform vs SciPy distance_transform_edt, worst difference of d (um)", 0.0, worst);
}

// Half wall, the rest lumen and void (about 4 : 1).
VoxelVolume random_volume(int w, int h, int d, unsigned seed) {
  VoxelVolume v = filled(w, h, d, kLumenVoxel);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> label(0, 9);
  for (std::uint8_t& c : v.voxels) c = label(rng) < 5 ? kWallVoxel : label(rng) < 8 ? kLumenVoxel : kVoidVoxel;
  return v;
}

// The Euler characteristics straight from their definitions: the closed
// cubes of the wall (every vertex, edge, face a wall voxel touches) and the
// dual complex of the lumen voxels (voxels, 6-adjacent pairs, 2 x 2 squares,
// 2 x 2 x 2 cubes), against the plane-by-plane sums of euler_characteristic().
TEST(VolumeMeasures, EulerCharacteristicMatchesItsDefinition) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const int w = 12, h = 10, d = 8;
    VoxelVolume v = random_volume(w, h, d, seed);
    auto is = [&](int x, int y, int z, std::uint8_t l) {
      return x >= 0 && y >= 0 && z >= 0 && x < w && y < h && z < d && at(v, x, y, z) == l;
    };
    // Wall: lattice elements (doubled coordinates: odd along the axes an element spans).
    long long chi26 = 0;
    for (int Z = 0; Z <= 2 * d; ++Z)
      for (int Y = 0; Y <= 2 * h; ++Y)
        for (int X = 0; X <= 2 * w; ++X) {
          const int dim = (X % 2) + (Y % 2) + (Z % 2);
          bool touched = false;  // a wall voxel whose closed cube holds the element
          for (int k = (Z - 1) / 2; k <= Z / 2; ++k)
            for (int j = (Y - 1) / 2; j <= Y / 2; ++j)
              for (int i = (X - 1) / 2; i <= X / 2; ++i) touched = touched || is(i, j, k, kWallVoxel);
          if (touched) chi26 += dim % 2 == 0 ? 1 : -1;
        }
    long long chi6 = 0;
    for (int z = 0; z < d; ++z)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          for (int m = 0; m < 8; ++m) {  // the cell spanned from (x, y, z) along the axes in m
            const int ax = m & 1, ay = (m >> 1) & 1, az = (m >> 2) & 1;
            bool all = true;
            for (int k = 0; k <= az; ++k)
              for (int j = 0; j <= ay; ++j)
                for (int i = 0; i <= ax; ++i) all = all && is(x + i, y + j, z + k, kLumenVoxel);
            if (all) chi6 += (ax + ay + az) % 2 == 0 ? 1 : -1;
          }
    const EulerCharacteristic e = euler_characteristic(v);
    EXPECT_EQ(e.wall_26, chi26) << seed;
    EXPECT_EQ(e.lumen_6, chi6) << seed;
    std::printf("random 12x10x8 volume, seed %u: chi wall (26) %lld, lumen (6) %lld\n", seed, chi26, chi6);
  }
}

// The wall's contribution (Δχ) straight from its definition: every lattice
// element a wall voxel's closed cube holds, weighted by the fraction of the
// voxels around it in the sample, on random volumes with void.
TEST(VolumeMeasures, EulerContributionMatchesItsDefinition) {
  for (unsigned seed : {4u, 5u, 6u}) {
    const int w = 11, h = 9, d = 7;
    VoxelVolume v = random_volume(w, h, d, seed);
    auto is = [&](int x, int y, int z, std::uint8_t l) {
      return x >= 0 && y >= 0 && z >= 0 && x < w && y < h && z < d && at(v, x, y, z) == l;
    };
    double delta = 0;
    for (int Z = 0; Z <= 2 * d; ++Z)
      for (int Y = 0; Y <= 2 * h; ++Y)
        for (int X = 0; X <= 2 * w; ++X) {
          const int dim = (X % 2) + (Y % 2) + (Z % 2);
          bool touched = false;
          int around = 0, in_sample = 0;
          for (int k = (Z - 1) / 2 - (Z == 0); k <= Z / 2; ++k)
            for (int j = (Y - 1) / 2 - (Y == 0); j <= Y / 2; ++j)
              for (int i = (X - 1) / 2 - (X == 0); i <= X / 2; ++i) {
                ++around;
                touched = touched || is(i, j, k, kWallVoxel);
                in_sample += is(i, j, k, kWallVoxel) || is(i, j, k, kLumenVoxel);
              }
          ASSERT_EQ(around, 1 << (3 - dim));
          if (touched) delta += (dim % 2 == 0 ? 1.0 : -1.0) * in_sample / around;
        }
    EXPECT_DOUBLE_EQ(euler_contribution(v), delta) << seed;
    std::printf("random 11x9x7 volume with void, seed %u: wall contribution %.4f (chi %lld)\n", seed, delta,
                euler_characteristic(v).wall_26);
  }
}

// Known contributions: wall around straight lumens through the stack adds
// nothing (a prism's characteristic per length is 0); a cubic lattice of
// rods adds V - E = 1 - 3 = -2 per cell, cut anywhere the lattice is
// mirror-symmetric (the middle of a lumen), also beside void; a floating
// body adds its own characteristic.
TEST(VolumeMeasures, EulerContributionOfKnownStructures) {
  const VoxelVolume comb = honeycomb(6, 20, 5, 40);
  EXPECT_EQ(euler_characteristic(comb).wall_26, 1 - 36);
  EXPECT_DOUBLE_EQ(euler_contribution(comb), 0.0);
  report("honeycomb: wall contribution to the Euler characteristic (delta chi)", 0.0, euler_contribution(comb));

  const int p = 10, t = 4, k = 4, o = 7;  // rods t wide every p; cut at u = 7, between the lumen's mirror pair 6 | 7
  VoxelVolume rods = filled(k * p, k * p, k * p, kLumenVoxel);
  auto band = [&](int u) { return (u + o) % p < t; };
  for (int z = 0; z < k * p; ++z)
    for (int y = 0; y < k * p; ++y)
      for (int x = 0; x < k * p; ++x) {
        const int n = band(x) + band(y) + band(z);
        if (n >= 2) at(rods, x, y, z) = kWallVoxel;
      }
  EXPECT_DOUBLE_EQ(euler_contribution(rods), -2.0 * k * k * k);
  report("cubic rod lattice 4x4x4 cells: wall contribution (delta chi)", -2.0 * k * k * k, euler_contribution(rods));
  const long long floating = euler_characteristic(rods).wall_26;
  EXPECT_NE(static_cast<double>(floating), -2.0 * k * k * k) << "the correction changes something here";
  for (int z = 0; z < k * p; ++z)
    for (int y = 0; y < k * p; ++y)
      for (int x = 0; x < 2 * p; ++x) at(rods, x, y, z) = kVoidVoxel;
  EXPECT_DOUBLE_EQ(euler_contribution(rods), -2.0 * (k - 2) * k * k);
  report("the same, two cells of it void: wall contribution", -2.0 * (k - 2) * k * k, euler_contribution(rods));

  VoxelVolume shell = filled(30, 30, 30, kLumenVoxel);
  for (int z = 0; z < 30; ++z)
    for (int y = 0; y < 30; ++y)
      for (int x = 0; x < 30; ++x) {
        const double r2 = (x - 14.5) * (x - 14.5) + (y - 14.5) * (y - 14.5) + (z - 14.5) * (z - 14.5);
        if (r2 < 100 && r2 >= 36) at(shell, x, y, z) = kWallVoxel;
      }
  EXPECT_DOUBLE_EQ(euler_contribution(shell), 2.0);  // a floating shell around a cavity
  Result<VolumeMeasures> m = measure_volume(shell);
  ASSERT_TRUE(m.is_ok());
  EXPECT_DOUBLE_EQ(m->euler_contribution, 2.0);
  EXPECT_NEAR(m->connectivity_density_per_mm3, (1 - 2.0) / m->sample_mm3, 1e-9);
}

TEST(VolumeMeasures, BadInput) {
  VoxelVolume v = filled(8, 8, 8, kWallVoxel);
  EXPECT_NE(measure_volume(v).status().to_string().find("no lumen voxel (all wall)"), std::string::npos);
  v = filled(8, 8, 8, kLumenVoxel);
  EXPECT_NE(measure_volume(v).status().to_string().find("no wall voxel (an empty volume)"), std::string::npos);
  v.z_um = 0;
  EXPECT_NE(measure_volume(v).status().to_string().find("no voxel spacing"), std::string::npos);
  v = filled(8, 8, 8, kLumenVoxel);
  v.voxels.pop_back();
  EXPECT_NE(measure_volume(v).status().to_string().find("511 voxels for a 8x8x8 volume"), std::string::npos);
  v = filled(8, 8, 0, kLumenVoxel);
  EXPECT_NE(measure_volume(v).status().to_string().find("no voxel"), std::string::npos);
}

}  // namespace
}  // namespace wood3d::anatomy
