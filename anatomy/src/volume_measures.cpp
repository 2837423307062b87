// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/volume_measures.h"

#include <algorithm>
#include <utility>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/core.hpp>

namespace wood3d::anatomy {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::array<double, 3> physical(const std::array<int, 3>& step, const std::array<double, 3>& sp) {
  return {step[0] * sp[0], step[1] * sp[1], step[2] * sp[2]};
}
double norm(const std::array<double, 3>& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

// Along one lattice direction: voxel pairs (p, p + step) both in the sample,
// and those of them across the wall-lumen interface.
struct PairCount {
  std::uint64_t pairs = 0, crossings = 0;
};

PairCount count_pairs(const VoxelVolume& v, const std::array<int, 3>& s) {
  PairCount c;
  const int w = v.width, h = v.height, d = v.depth;
  const int x0 = std::max(0, -s[0]), x1 = std::min(w, w - s[0]);
  for (int z = std::max(0, -s[2]); z < std::min(d, d - s[2]); ++z)
    for (int y = std::max(0, -s[1]); y < std::min(h, h - s[1]); ++y) {
      const std::uint8_t* a = &v.voxels[(static_cast<std::size_t>(z) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)) *
                                        static_cast<std::size_t>(w)];
      const std::uint8_t* b = a + (static_cast<std::ptrdiff_t>(s[2]) * h + s[1]) * w + s[0];
      std::uint32_t pairs = 0, crossings = 0;  // per row: vectorises
      for (int x = x0; x < x1; ++x) {
        pairs += (a[x] | b[x]) <= 1;          // labels 0 lumen, 1 wall, 2 void
        crossings += (a[x] ^ b[x]) == 1;      // exactly one of them wall, neither void
      }
      c.pairs += pairs, c.crossings += crossings;
    }
  return c;
}

// u^T M u = 1 / MIL(u)^2 fitted to the 13 directions; DA from its eigenvalues.
Anisotropy fit_anisotropy(const std::array<CroftonDirection, 13>& dirs, const std::array<PairCount, 13>& counts,
                          const std::array<double, 3>& sp) {
  Anisotropy a;
  cv::Mat A(13, 6, CV_64F), b(13, 1, CV_64F);
  for (int i = 0; i < 13; ++i) {
    const std::array<double, 3> p = physical(dirs[static_cast<std::size_t>(i)].step, sp);
    const double n = norm(p), u[3] = {p[0] / n, p[1] / n, p[2] / n};
    const PairCount& c = counts[static_cast<std::size_t>(i)];
    a.direction_mil_um[static_cast<std::size_t>(i)] = c.crossings > 0 ? static_cast<double>(c.pairs) * n / static_cast<double>(c.crossings) : kInf;
    const double inv = c.pairs > 0 ? static_cast<double>(c.crossings) / (static_cast<double>(c.pairs) * n) : 0;
    const double row[6] = {u[0] * u[0], u[1] * u[1], u[2] * u[2], 2 * u[0] * u[1], 2 * u[0] * u[2], 2 * u[1] * u[2]};
    for (int k = 0; k < 6; ++k) A.at<double>(i, k) = row[k];
    b.at<double>(i) = inv * inv;
  }
  cv::Mat m;
  cv::solve(A, b, m, cv::DECOMP_SVD);
  const double* q = m.ptr<double>();
  const cv::Matx33d M(q[0], q[3], q[4], q[3], q[1], q[5], q[4], q[5], q[2]);
  cv::Mat values, vectors;
  cv::eigen(M, values, vectors);  // descending
  for (int k = 0; k < 3; ++k) {
    const double lambda = values.at<double>(2 - k);
    a.mil_um[static_cast<std::size_t>(k)] = lambda > 0 ? 1 / std::sqrt(lambda) : kInf;
  }
  a.degree = std::isfinite(a.mil_um[0]) && a.mil_um[0] > 0 ? 1 - a.mil_um[2] / a.mil_um[0] : 1.0;
  const double sign = vectors.at<double>(2, 2) < 0 ? -1 : 1;
  for (int k = 0; k < 3; ++k) a.main_direction[static_cast<std::size_t>(k)] = sign * vectors.at<double>(2, k);
  return a;
}

// Euler characteristic of a 2D set from its 2 x 2 bit quads (Gray 1971):
// (Q1 - Q3 - 2 QD) / 4 for 8-connectivity, (Q1 - Q3 + 2 QD) / 4 for 4.
long long euler_2d(const std::vector<std::uint8_t>& img, int w, int h, bool eight) {
  long long q1 = 0, q3 = 0, qd = 0;
  auto px = [&](int x, int y) -> int {
    return x >= 0 && y >= 0 && x < w && y < h ? img[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] : 0;
  };
  for (int y = -1; y < h; ++y)
    for (int x = -1; x < w; ++x) {
      const int a = px(x, y), b = px(x + 1, y), c = px(x, y + 1), d = px(x + 1, y + 1);
      const int n = a + b + c + d;
      q1 += n == 1, q3 += n == 3;
      qd += n == 2 && a == d;
    }
  return (q1 - q3 + (eight ? -2 : 2) * qd) / 4;
}

// One plane of lattice cells (euler_contribution): for every (x, y) column
// of voxels around the plane's cells along z (two voxels, or one when the
// cells span z), whether any is wall and how many belong to the sample, on
// a grid padded by one void column on every side.
struct PlaneColumns {
  int w, h;  // padded: (width + 2) x (height + 2)
  std::vector<std::uint8_t> wall, sample;
  std::uint8_t* row(std::vector<std::uint8_t>& v, int y) { return v.data() + static_cast<std::size_t>(y) * w; }
};

// Slice z's columns (all void beyond the volume's depth).
void fill_columns(const VoxelVolume& v, int z, PlaneColumns& c) {
  std::fill(c.wall.begin(), c.wall.end(), 0);
  std::fill(c.sample.begin(), c.sample.end(), 0);
  if (z < 0 || z >= v.depth) return;
  for (int y = 0; y < v.height; ++y) {
    const std::uint8_t* in = v.voxels.data() + static_cast<std::size_t>(z) * v.slice_size() + static_cast<std::size_t>(y) * v.width;
    std::uint8_t* wall = c.row(c.wall, y + 1) + 1;
    std::uint8_t* sample = c.row(c.sample, y + 1) + 1;
    for (int x = 0; x < v.width; ++x) wall[x] = in[x] == kWallVoxel, sample[x] = in[x] != kVoidVoxel;
  }
}

// The columns of two slices together: wall in either, sample voxels of both.
void join_columns(const PlaneColumns& below, const PlaneColumns& above, PlaneColumns& both) {
  for (std::size_t i = 0; i < both.wall.size(); ++i) {
    both.wall[i] = below.wall[i] | above.wall[i];
    both.sample[i] = static_cast<std::uint8_t>(below.sample[i] + above.sample[i]);
  }
}

// 8 x the plane's share: for the cells spanning x (sx) and y (sy) or not,
// each touched by the wall counted with sign (-1)^dim and weight 2^dim x the
// sample voxels around it (dim including z when the plane's cells span it).
long long plane_share(PlaneColumns& c, bool spans_z) {
  long long sum = 0;
  for (int sy = 0; sy <= 1; ++sy)
    for (int sx = 0; sx <= 1; ++sx) {
      const int dim = sx + sy + (spans_z ? 1 : 0);
      const long long weight = (dim % 2 == 0 ? 1 : -1) * (1LL << dim);
      // Cell (X, Y) of the padded grid: the columns X - 1 + sx .. X along x (one when it spans x).
      for (int y = 1; y < c.h; ++y) {
        const std::uint8_t *w0 = c.row(c.wall, y - 1 + sy), *w1 = c.row(c.wall, y);
        const std::uint8_t *s0 = c.row(c.sample, y - 1 + sy), *s1 = c.row(c.sample, y);
        const bool two_rows = sy == 0;
        long long row_sum = 0;
        for (int x = 1; x < c.w; ++x) {
          const int xa = x - 1 + sx;
          const bool wall = w1[x] | w1[xa] | (two_rows ? (w0[x] | w0[xa]) : 0);
          if (!wall) continue;
          int n = s1[x] + (sx == 0 ? s1[xa] : 0);
          if (two_rows) n += s0[x] + (sx == 0 ? s0[xa] : 0);
          row_sum += n;
        }
        sum += weight * row_sum;
      }
    }
  return sum;
}

}  // namespace

Status check_volume(const VoxelVolume& v) {
  if (v.width <= 0 || v.height <= 0 || v.depth <= 0)
    return invalid_argument("volume " + std::to_string(v.width) + "x" + std::to_string(v.height) + "x" +
                            std::to_string(v.depth) + ": no voxel");
  if (v.voxels.size() != v.size())
    return invalid_argument("volume: " + std::to_string(v.voxels.size()) + " voxels for a " + std::to_string(v.width) +
                            "x" + std::to_string(v.height) + "x" + std::to_string(v.depth) + " volume");
  for (double s : {v.x_um, v.y_um, v.z_um})
    if (!std::isfinite(s) || s <= 0) return invalid_argument("volume: no voxel spacing (" + std::to_string(s) + " um)");
  if (std::any_of(v.voxels.begin(), v.voxels.end(), [](std::uint8_t c) { return c > kVoidVoxel; }))
    return invalid_argument("volume: a voxel label other than 0 (lumen), 1 (wall), 2 (void)");
  return Status::ok();
}

std::array<CroftonDirection, 13> crofton_directions(const std::array<double, 3>& sp) {
  std::array<CroftonDirection, 13> dirs{{{{1, 0, 0}, 0}, {{0, 1, 0}, 0}, {{0, 0, 1}, 0}, {{1, 1, 0}, 0}, {{1, -1, 0}, 0},
                                         {{1, 0, 1}, 0}, {{1, 0, -1}, 0}, {{0, 1, 1}, 0}, {{0, 1, -1}, 0}, {{1, 1, 1}, 0},
                                         {{1, 1, -1}, 0}, {{1, -1, 1}, 0}, {{1, -1, -1}, 0}}};
  // Voronoi cells on the sphere of directions (antipodes merged), by a
  // Fibonacci sample of it: uniform to ~1e-5.
  std::array<std::array<double, 3>, 13> u;
  for (std::size_t i = 0; i < 13; ++i) {
    const std::array<double, 3> p = physical(dirs[i].step, sp);
    const double n = norm(p);
    u[i] = {p[0] / n, p[1] / n, p[2] / n};
  }
  constexpr int kSamples = 100000;
  const double golden = 3.141592653589793 * (3 - std::sqrt(5.0));
  std::array<int, 13> hits{};
  for (int k = 0; k < kSamples; ++k) {
    const double z = 1 - (k + 0.5) / kSamples, r = std::sqrt(1 - z * z), phi = golden * k;
    const double x = r * std::cos(phi), y = r * std::sin(phi);
    std::size_t best = 0;
    double best_dot = -1;
    for (std::size_t i = 0; i < 13; ++i) {
      const double dot = std::fabs(x * u[i][0] + y * u[i][1] + z * u[i][2]);
      if (dot > best_dot) best_dot = dot, best = i;
    }
    ++hits[best];
  }
  for (std::size_t i = 0; i < 13; ++i) dirs[i].weight = static_cast<double>(hits[i]) / kSamples;
  return dirs;
}

// The wall (26) as the union of closed voxel cubes: chi = sum over the lattice
// planes z' of chi_8 of (slice z'-1 OR slice z') minus sum over the slices of
// chi_8 of the slice. The lumen (6) by the dual complex: sum over slices of
// chi_4 minus sum over consecutive pairs of chi_4 of (slice z AND slice z+1).
double euler_contribution(const VoxelVolume& v) {
  PlaneColumns below{v.width + 2, v.height + 2, {}, {}};
  below.wall.assign(static_cast<std::size_t>(below.w) * static_cast<std::size_t>(below.h), 0);
  below.sample = below.wall;  // slice -1: none
  PlaneColumns above = below, both = below;
  long long eighths = 0;
  // Each slice read once: the lattice plane z (cells not spanning z) takes
  // slices z - 1 and z, the cells spanning z slice z alone.
  for (int z = 0; z <= v.depth; ++z) {
    fill_columns(v, z, above);
    join_columns(below, above, both);
    eighths += plane_share(both, false);
    if (z == v.depth) break;
    eighths += plane_share(above, true);
    std::swap(below, above);
  }
  return static_cast<double>(eighths) / 8.0;
}

EulerCharacteristic euler_characteristic(const VoxelVolume& v) {
  EulerCharacteristic e;
  const int w = v.width, h = v.height;
  const std::size_t n = v.slice_size();
  std::vector<std::uint8_t> wall_prev(n, 0), wall(n), lumen_prev(n, 0), lumen(n), joined(n);
  for (int z = 0; z <= v.depth; ++z) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t c = z < v.depth ? v.voxels[static_cast<std::size_t>(z) * n + i] : kVoidVoxel;
      wall[i] = c == kWallVoxel, lumen[i] = c == kLumenVoxel;
    }
    for (std::size_t i = 0; i < n; ++i) joined[i] = wall[i] | wall_prev[i];
    e.wall_26 += euler_2d(joined, w, h, true);
    if (z < v.depth) e.wall_26 -= euler_2d(wall, w, h, true), e.lumen_6 += euler_2d(lumen, w, h, false);
    if (z > 0 && z < v.depth) {
      for (std::size_t i = 0; i < n; ++i) joined[i] = lumen[i] & lumen_prev[i];
      e.lumen_6 -= euler_2d(joined, w, h, false);
    }
    wall.swap(wall_prev), lumen.swap(lumen_prev);
  }
  return e;
}

namespace {

// Thickness distribution over measured wall voxels, from the map's codes (1/16
// of the smallest spacing, as the 2D one in 1/16 px).
void thickness_measures(const VoxelVolume& v, VolumeMeasures& m) {
  double bin = 0;
  const std::vector<std::uint16_t> t = local_thickness_3d(v, &bin);
  Histogram& hist = m.thickness_histogram;
  hist.bin_um = bin;
  double sum = 0, sum2 = 0, top = 0;
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (v.voxels[i] != kWallVoxel || t[i] == 0 || t[i] == kThicknessUnmeasured) continue;
    const double x = t[i] * bin;
    if (t[i] >= hist.counts.size()) hist.counts.resize(t[i] + 1u, 0);
    ++hist.counts[t[i]];
    sum += x, sum2 += x * x, top = std::max(top, x), ++n;
  }
  Distribution& d = m.thickness_um;
  d.n = static_cast<int>(std::min<std::uint64_t>(n, std::numeric_limits<int>::max()));
  if (n == 0) {
    d.mean = d.sd = d.median = d.p10 = d.p90 = d.max = kNaN;
    return;
  }
  d.mean = sum / static_cast<double>(n);
  d.sd = std::sqrt(std::max(0.0, sum2 / static_cast<double>(n) - d.mean * d.mean));
  d.max = top;
  auto rank = [&](double p) {  // nearest rank (bin k holds the thickness k * bin)
    const std::uint64_t want = static_cast<std::uint64_t>(std::max(1.0, std::ceil(p * static_cast<double>(n))));
    std::uint64_t seen = 0;
    for (std::size_t k = 0; k < hist.counts.size(); ++k)
      if ((seen += hist.counts[k]) >= want) return static_cast<double>(k) * bin;
    return top;
  };
  d.median = rank(0.5), d.p10 = rank(0.1), d.p90 = rank(0.9);
}

}  // namespace

Result<VolumeMeasures> measure_volume(const VoxelVolume& v, const VolumeOptions& o) {
  WOOD3D_RETURN_IF_ERROR(check_volume(v));
  VolumeMeasures m;
  for (std::uint8_t c : v.voxels) (c == kWallVoxel ? m.wall_voxels : c == kLumenVoxel ? m.lumen_voxels : m.void_voxels)++;
  if (m.wall_voxels == 0) return invalid_argument("volume: no wall voxel (an empty volume)");
  if (m.lumen_voxels == 0) return invalid_argument("volume: no lumen voxel (all wall)");
  const double voxel_mm3 = v.x_um * v.y_um * v.z_um * 1e-9;
  m.sample_mm3 = static_cast<double>(m.wall_voxels + m.lumen_voxels) * voxel_mm3;
  m.porosity = static_cast<double>(m.lumen_voxels) / static_cast<double>(m.wall_voxels + m.lumen_voxels);

  auto t0 = std::chrono::steady_clock::now();
  const std::array<double, 3> sp{v.x_um, v.y_um, v.z_um};
  const std::array<CroftonDirection, 13> dirs = crofton_directions(sp);
  std::array<PairCount, 13> counts;
  double sv_per_um = 0;  // Cauchy-Crofton: S_V = 2 E[P_L] over isotropic directions
  for (std::size_t i = 0; i < 13; ++i) {
    counts[i] = count_pairs(v, dirs[i].step);
    const double len = norm(physical(dirs[i].step, sp));
    if (counts[i].pairs > 0) sv_per_um += 2 * dirs[i].weight * static_cast<double>(counts[i].crossings) / (static_cast<double>(counts[i].pairs) * len);
  }
  m.surface_per_volume_per_mm = sv_per_um * 1e3;
  m.surface_mm2 = m.surface_per_volume_per_mm * m.sample_mm3;
  m.surface_per_wall_per_mm = m.surface_mm2 / (static_cast<double>(m.wall_voxels) * voxel_mm3);
  m.anisotropy = fit_anisotropy(dirs, counts, sp);
  m.ms_surface = ms_since(t0);

  t0 = std::chrono::steady_clock::now();
  if (o.thickness) {
    thickness_measures(v, m);
  } else {
    m.thickness_um.mean = m.thickness_um.sd = m.thickness_um.median = m.thickness_um.p10 = m.thickness_um.p90 =
        m.thickness_um.max = kNaN;
  }
  m.ms_thickness = ms_since(t0);
  t0 = std::chrono::steady_clock::now();
  m.euler = euler_characteristic(v);
  m.euler_contribution = euler_contribution(v);
  m.connectivity_density_per_mm3 = (1 - m.euler_contribution) / m.sample_mm3;
  m.ms_euler = ms_since(t0);
  t0 = std::chrono::steady_clock::now();
  m.box_counting = box_counting_3d(v.voxels.data(), v.width, v.height, v.depth, kWallVoxel, o.box_counting);
  m.ms_box_counting = ms_since(t0);
  return m;
}

}  // namespace wood3d::anatomy
