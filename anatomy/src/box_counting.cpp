// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/box_counting.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace wood3d::anatomy {
namespace {

// A level of the occupancy pyramid: 1 where the box holds a member.
struct Grid {
  int w = 1, h = 1, d = 1;
  std::vector<std::uint8_t> cells;
  std::size_t at(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
  }
};

std::uint64_t count(const Grid& g) {
  std::uint64_t n = 0;
  for (std::uint8_t c : g.cells) n += c;
  return n;
}

// dst[i] |= in(row[2i]) | in(row[2i + 1]) along a row of n; returns how
// many are in. In pairs, not dst[x / 2] per x, so that it vectorises.
template <typename In>
std::uint32_t or_pairs(const std::uint8_t* __restrict row, int n, std::uint8_t* __restrict dst, In in) {
  std::uint32_t members = 0;
  const int pairs = n / 2;
  for (int i = 0; i < pairs; ++i) {
    const std::uint8_t a = in(row[2 * i]), b = in(row[2 * i + 1]);
    members += static_cast<std::uint32_t>(a + b);
    dst[i] |= static_cast<std::uint8_t>(a | b);
  }
  if (n % 2 != 0) {
    const std::uint8_t a = in(row[n - 1]);
    members += a;
    dst[pairs] |= a;
  }
  return members;
}

// The next level: each cell the OR of its (up to) 2 x 2 x 2 children.
Grid halve(const Grid& g) {
  Grid out;
  out.w = (g.w + 1) / 2, out.h = (g.h + 1) / 2, out.d = (g.d + 1) / 2;
  out.cells.assign(static_cast<std::size_t>(out.w) * static_cast<std::size_t>(out.h) * static_cast<std::size_t>(out.d), 0);
  for (int z = 0; z < g.d; ++z)
    for (int y = 0; y < g.h; ++y) {
      or_pairs(&g.cells[g.at(0, y, z)], g.w, &out.cells[out.at(0, y / 2, z / 2)], [](std::uint8_t c) { return c; });
    }
  return out;
}

// Fits log N = -D log s + c over [fit_min, fit_max].
void fit(BoxCounting& b, int smallest_extent, const BoxCountOptions& o) {
  b.fit_min = std::max(1, o.fit_min);
  int top = 1;
  while (top * 2 < smallest_extent) top *= 2;
  b.fit_max = o.fit_max > 0 ? o.fit_max : top;
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  int n = 0;
  for (std::size_t i = 0; i < b.sizes.size(); ++i) {
    if (b.sizes[i] < b.fit_min || b.sizes[i] > b.fit_max || b.counts[i] == 0) continue;
    const double x = std::log(static_cast<double>(b.sizes[i])), y = std::log(static_cast<double>(b.counts[i]));
    sx += x, sy += y, sxx += x * x, sxy += x * y, syy += y * y, ++n;
  }
  const double vx = n * sxx - sx * sx, vy = n * syy - sy * sy, cxy = n * sxy - sx * sy;
  if (n < 2 || vx <= 0) {
    b.dimension = b.r2 = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  b.dimension = -cxy / vx;
  b.r2 = vy > 0 ? cxy * cxy / (vx * vy) : 1.0;
}

// N(s) of the grid's boxes, s = 1, 2, 4, ... cells.
BoxCounting count_levels(Grid g) {
  BoxCounting b;
  for (int s = 1;; s *= 2) {
    b.sizes.push_back(s);
    b.counts.push_back(count(g));
    if (g.w == 1 && g.h == 1 && g.d == 1) break;
    g = halve(g);
  }
  return b;
}

// Boxes of 1 and of 2 straight from the pixels/voxels (rows `stride` bytes
// apart, slices `height` rows), then the pyramid: no full-size copy is made.
template <typename In>
BoxCounting count_set(const std::uint8_t* data, int width, int height, int depth, std::size_t stride, In in,
                      int smallest_extent, const BoxCountOptions& o) {
  Grid g;
  g.w = (width + 1) / 2, g.h = (height + 1) / 2, g.d = (depth + 1) / 2;
  g.cells.assign(static_cast<std::size_t>(g.w) * static_cast<std::size_t>(g.h) * static_cast<std::size_t>(g.d), 0);
  std::uint64_t members = 0;
  for (int z = 0; z < depth; ++z)
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* row = data + (static_cast<std::size_t>(z) * static_cast<std::size_t>(height) + static_cast<std::size_t>(y)) * stride;
      members += or_pairs(row, width, &g.cells[g.at(0, y / 2, z / 2)], in);
    }
  BoxCounting b = count_levels(std::move(g));
  for (int& s : b.sizes) s *= 2;
  b.sizes.insert(b.sizes.begin(), 1);
  b.counts.insert(b.counts.begin(), members);
  fit(b, smallest_extent, o);
  return b;
}

}  // namespace

BoxCounting box_counting_2d(const cv::Mat& set, const BoxCountOptions& options) {
  const cv::Mat m = set.empty() ? cv::Mat(1, 1, CV_8U, cv::Scalar(0)) : set;
  return count_set(m.data, m.cols, m.rows, 1, m.step[0], [](std::uint8_t c) -> std::uint8_t { return c != 0; },
                   std::min(m.cols, m.rows), options);
}

BoxCounting box_counting_3d(const std::uint8_t* voxels, int width, int height, int depth, std::uint8_t label,
                            const BoxCountOptions& options) {
  return count_set(voxels, width, height, depth, static_cast<std::size_t>(width),
                   [label](std::uint8_t c) -> std::uint8_t { return c == label; }, std::min({width, height, depth}), options);
}

}  // namespace wood3d::anatomy
