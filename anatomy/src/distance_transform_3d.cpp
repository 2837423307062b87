// SPDX-License-Identifier: AGPL-3.0-or-later
// The exact 3D Euclidean distance transform (Felzenszwalb and Huttenlocher
// 2012, one pass of lower envelopes of parabolas per axis) and the 3D local
// thickness painted from it (Hildebrand and Rüegsegger 1997, as BoneJ).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "wood3d/anatomy/volume_measures.h"

namespace wood3d::anatomy {
namespace {

constexpr double kFar = 1e30;

// In place along one line of n samples `step` apart (µm): f(p) <- min_q f(q) + (step (p - q))^2.
struct Envelope {
  std::vector<double> f, z;
  std::vector<int> v;
  void resize(int n) {
    f.resize(static_cast<std::size_t>(n));
    z.resize(static_cast<std::size_t>(n) + 1);
    v.resize(static_cast<std::size_t>(n));
  }
  void run(float* line, int n, std::ptrdiff_t stride, double step) {
    const double s2 = step * step;
    int first = 0;
    for (int q = 0; q < n; ++q) f[static_cast<std::size_t>(q)] = line[q * stride];
    while (first < n && f[static_cast<std::size_t>(first)] >= kFar) ++first;
    if (first == n) return;  // no feature on the line: stays far
    int k = 0;
    v[0] = first, z[0] = -kFar, z[1] = kFar;
    for (int q = first + 1; q < n; ++q) {
      const double fq = f[static_cast<std::size_t>(q)];
      if (fq >= kFar) continue;
      double s = 0;
      for (;;) {  // z[0] = -far: stops at k = 0
        const int p = v[static_cast<std::size_t>(k)];
        s = ((fq + s2 * q * q) - (f[static_cast<std::size_t>(p)] + s2 * p * p)) / (2 * s2 * (q - p));
        if (s > z[static_cast<std::size_t>(k)]) break;
        --k;
      }
      ++k;
      v[static_cast<std::size_t>(k)] = q, z[static_cast<std::size_t>(k)] = s, z[static_cast<std::size_t>(k) + 1] = kFar;
    }
    k = 0;
    for (int q = 0; q < n; ++q) {
      while (z[static_cast<std::size_t>(k) + 1] < q) ++k;
      const int p = v[static_cast<std::size_t>(k)];
      line[q * stride] = static_cast<float>(s2 * (q - p) * (q - p) + f[static_cast<std::size_t>(p)]);
    }
  }
};

std::size_t at(int x, int y, int z, int w, int h) {
  return (static_cast<std::size_t>(z) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)) *
             static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
}

// In place: `dist` holds 0 at features, kFar elsewhere.
void transform(std::vector<float>& dist, int w, int h, int d, const std::array<double, 3>& sp) {
  Envelope e;
  e.resize(std::max({w, h, d}));
  for (int z = 0; z < d; ++z)
    for (int y = 0; y < h; ++y) e.run(&dist[at(0, y, z, w, h)], w, 1, sp[0]);
  for (int z = 0; z < d; ++z)
    for (int x = 0; x < w; ++x) e.run(&dist[at(x, 0, z, w, h)], h, w, sp[1]);
  // z: one row of every slice at a time, so that the lines are read row by row.
  std::vector<float> tile(static_cast<std::size_t>(w) * static_cast<std::size_t>(d));
  for (int y = 0; y < h; ++y) {
    for (int z = 0; z < d; ++z) std::copy_n(&dist[at(0, y, z, w, h)], w, &tile[static_cast<std::size_t>(z) * static_cast<std::size_t>(w)]);
    for (int x = 0; x < w; ++x) e.run(&tile[static_cast<std::size_t>(x)], d, w, sp[2]);
    for (int z = 0; z < d; ++z) std::copy_n(&tile[static_cast<std::size_t>(z) * static_cast<std::size_t>(w)], w, &dist[at(0, y, z, w, h)]);
  }
}

}  // namespace

std::vector<float> squared_distance_transform(const std::vector<std::uint8_t>& feature, int w, int h, int d,
                                              const std::array<double, 3>& sp) {
  std::vector<float> dist(feature.size());
  for (std::size_t i = 0; i < feature.size(); ++i) dist[i] = feature[i] ? 0.0f : static_cast<float>(kFar);
  transform(dist, w, h, d, sp);
  return dist;
}

namespace {

struct Ridge {
  int x, y, z;
  float r;  // µm
};

// Calls f(ridge) for the wall voxels whose sphere no 26-neighbour's sphere
// contains (d(n) >= d(q) + |n - q|), in raster order: no list is kept (on
// anisotropic voxels most wall voxels are on the ridge).
template <typename F>
void for_each_ridge(const VoxelVolume& v, const std::vector<float>& d2, F&& f) {
  const int w = v.width, h = v.height, dz = v.depth;
  double len[27];
  std::ptrdiff_t off[27];
  int n = 0;
  for (int k = -1; k <= 1; ++k)
    for (int j = -1; j <= 1; ++j)
      for (int i = -1; i <= 1; ++i) {
        if (i == 0 && j == 0 && k == 0) continue;
        len[n] = std::sqrt(i * i * v.x_um * v.x_um + j * j * v.y_um * v.y_um + k * k * v.z_um * v.z_um);
        off[n++] = (static_cast<std::ptrdiff_t>(k) * h + j) * w + i;
      }
  for (int z = 0; z < dz; ++z)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t q = at(x, y, z, w, h);
        if (v.voxels[q] != kWallVoxel || d2[q] >= kFar / 2) continue;
        const double r = std::sqrt(static_cast<double>(d2[q]));
        const bool inner = x > 0 && y > 0 && z > 0 && x + 1 < w && y + 1 < h && z + 1 < dz;
        bool top = true;
        for (int m = 0, i = 0; m < 27 && top; ++m) {
          const int di = m % 3 - 1, dj = (m / 3) % 3 - 1, dk = m / 9 - 1;
          if (di == 0 && dj == 0 && dk == 0) continue;
          const int c = i++;
          if (!inner && (x + di < 0 || y + dj < 0 || z + dk < 0 || x + di >= w || y + dj >= h || z + dk >= dz)) continue;
          const float dn = d2[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(q) + off[c])];
          if (dn < kFar / 2 && std::sqrt(static_cast<double>(dn)) >= r + len[c] - 1e-9) top = false;
        }
        if (top) f(Ridge{x, y, z, static_cast<float>(r)});
      }
}


// Largest k with k * step < r: the sphere's half-extent along one axis.
int reach(double r, double step) { return std::max(0, static_cast<int>(std::ceil(r / step)) - 1); }

// Calls f(index) for every voxel centre strictly inside the sphere, within the
// volume; returns false (and calls nothing) when the sphere leaves the volume
// or holds a void voxel: the wall beyond is unknown, and such a sphere is
// not trusted.
template <typename F>
bool for_sphere(const VoxelVolume& v, const Ridge& q, F&& f) {
  const int rx = reach(q.r, v.x_um), ry = reach(q.r, v.y_um), rz = reach(q.r, v.z_um);
  if (q.x - rx < 0 || q.y - ry < 0 || q.z - rz < 0 || q.x + rx >= v.width || q.y + ry >= v.height || q.z + rz >= v.depth)
    return false;
  const double r2 = static_cast<double>(q.r) * q.r;
  for (int pass = 0; pass < 2; ++pass)
    for (int k = q.z - rz; k <= q.z + rz; ++k) {
      const double ez = (k - q.z) * v.z_um;
      for (int j = q.y - ry; j <= q.y + ry; ++j) {
        const double ey = (j - q.y) * v.y_um, rest = r2 - ez * ez - ey * ey;
        if (rest <= 0) continue;
        const int span = std::min(rx, reach(std::sqrt(rest), v.x_um));
        const std::size_t row = at(0, j, k, v.width, v.height);
        for (std::size_t i = row + static_cast<std::size_t>(q.x - span); i <= row + static_cast<std::size_t>(q.x + span); ++i) {
          if (pass == 0 && v.voxels[i] == kVoidVoxel) return false;
          if (pass == 1) f(i);
        }
      }
    }
  return true;
}

// Paints `diameter` into the wall voxels of a trusted sphere; marks those of
// an untrusted one kThicknessUnmeasured, which no other sphere overwrites.
void paint_sphere(const VoxelVolume& v, const Ridge& q, std::uint16_t diameter, std::vector<std::uint16_t>& t) {
  const bool trusted = for_sphere(v, q, [&](std::size_t i) {
    std::uint16_t& cell = t[i];
    if (cell != kThicknessUnmeasured && v.voxels[i] == kWallVoxel) cell = std::max(cell, diameter);
  });
  if (trusted) return;
  // The untrusted sphere, clipped to the volume.
  const double r2 = static_cast<double>(q.r) * q.r;
  const int rx = reach(q.r, v.x_um), ry = reach(q.r, v.y_um), rz = reach(q.r, v.z_um);
  for (int k = std::max(0, q.z - rz); k <= std::min(v.depth - 1, q.z + rz); ++k)
    for (int j = std::max(0, q.y - ry); j <= std::min(v.height - 1, q.y + ry); ++j)
      for (int i = std::max(0, q.x - rx); i <= std::min(v.width - 1, q.x + rx); ++i) {
        const double ex = (i - q.x) * v.x_um, ey = (j - q.y) * v.y_um, ez = (k - q.z) * v.z_um;
        if (ex * ex + ey * ey + ez * ez < r2) t[at(i, j, k, v.width, v.height)] = kThicknessUnmeasured;
      }
}

}  // namespace

std::vector<std::uint16_t> local_thickness_3d(const VoxelVolume& v, double* unit_um) {
  const int w = v.width, h = v.height, d = v.depth;
  const double s = std::min({v.x_um, v.y_um, v.z_um}), unit = s / kThicknessSteps;
  if (unit_um != nullptr) *unit_um = unit;
  // 4 + 2 bytes a voxel besides the volume: the distances and the map.
  std::vector<float> d2(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) d2[i] = v.voxels[i] == kLumenVoxel ? 0.0f : static_cast<float>(kFar);
  transform(d2, w, h, d, {v.x_um, v.y_um, v.z_um});
  std::vector<std::uint16_t> t(v.size(), 0);
  for_each_ridge(v, d2, [&](const Ridge& q) {
    const double code = std::round((2 * q.r - s) / unit);
    paint_sphere(v, q, static_cast<std::uint16_t>(std::clamp(code, 1.0, kThicknessUnmeasured - 1.0)), t);
  });
  return t;
}

}  // namespace wood3d::anatomy
