// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/local_thickness.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace wood3d::anatomy {
namespace {

// Distances are searched up to this many pixels: a disc wider than twice
// it (240 µm at 0.47 µm) is not a cell wall, and is treated as leaving the
// image (not measured).
constexpr int kMaxReach = 256;
constexpr int kFar2 = (kMaxReach + 1) * (kMaxReach + 1);

// Squared Euclidean distance from every pixel centre to the nearest pixel
// where `zero` is nonzero (none outside the image), exact up to kMaxReach
// and kFar2 beyond: the column distances first, then along each row only as
// far as the best distance so far (walls are thin, so the search is short).
void squared_distance(const cv::Mat& zero, cv::Mat& g, cv::Mat& d2) {
  const int w = zero.cols, h = zero.rows;
  g.create(h, w, CV_16U);
  constexpr std::uint16_t kFar = kMaxReach + 1;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* z = zero.ptr<std::uint8_t>(y);
    const std::uint16_t* up = y > 0 ? g.ptr<std::uint16_t>(y - 1) : nullptr;
    std::uint16_t* row = g.ptr<std::uint16_t>(y);
    for (int x = 0; x < w; ++x)
      row[x] = z[x] ? 0 : (up ? static_cast<std::uint16_t>(std::min<int>(up[x] + 1, kFar)) : kFar);
  }
  for (int y = h - 2; y >= 0; --y) {
    const std::uint16_t* down = g.ptr<std::uint16_t>(y + 1);
    std::uint16_t* row = g.ptr<std::uint16_t>(y);
    for (int x = 0; x < w; ++x) row[x] = std::min<std::uint16_t>(row[x], static_cast<std::uint16_t>(down[x] + 1));
  }
  // Along each row, on the squared column distances padded with "far" on
  // both sides, so that the search needs no bounds.
  d2.create(h, w, CV_32S);
  std::vector<int> padded(static_cast<std::size_t>(w + 2 * kMaxReach + 2), kFar2);
  int* sq = padded.data() + kMaxReach + 1;
  for (int y = 0; y < h; ++y) {
    const std::uint16_t* gr = g.ptr<std::uint16_t>(y);
    for (int x = 0; x < w; ++x) sq[x] = gr[x] >= kFar ? kFar2 : gr[x] * gr[x];
    int* out = d2.ptr<int>(y);
    for (int x = 0; x < w; ++x) {
      int best = sq[x];
      for (int k = 1; k * k < best; ++k) best = std::min(best, k * k + std::min(sq[x - k], sq[x + k]));
      out[x] = std::min(best, kFar2);
    }
  }
}

// Squared distance to the nearest centre outside the covered image, when
// the coverage is not the whole image (the image border alone is analytic:
// edge2()).
void squared_void_distance(const cv::Mat& coverage, cv::Mat& scratch, cv::Mat& g, cv::Mat& e2) {
  cv::compare(coverage, 0, scratch, cv::CMP_EQ);
  squared_distance(scratch, g, e2);
}

int edge2(int x, int y, cv::Size size) {
  const int e = std::min(std::min(y + 1, size.height - y), std::min(x + 1, size.width - x));
  return e * e;
}

// The largest integer h with h * h < n (n >= 1).
int below_root(int n) {
  int h = static_cast<int>(std::sqrt(static_cast<double>(n)));
  while (h * h >= n) --h;
  while ((h + 1) * (h + 1) < n) ++h;
  return h;
}

// Half-widths of the rows of a disc of squared radius r2 (the pixel centres
// with |p - q|^2 < r2), for every r2 below kTable, computed once.
class DiscTable {
 public:
  static constexpr int kTable = 4096;
  DiscTable() {
    first_.resize(kTable + 1);
    for (int r2 = 1; r2 < kTable; ++r2) {
      first_[static_cast<std::size_t>(r2)] = static_cast<int>(half_.size());
      const int reach = below_root(r2);
      for (int dy = 0; dy <= reach; ++dy) half_.push_back(below_root(r2 - dy * dy));
    }
    first_[kTable] = static_cast<int>(half_.size());
  }
  const int* halves(int r2) const { return half_.data() + first_[static_cast<std::size_t>(r2)]; }

 private:
  std::vector<int> first_, half_;
};

// Ridge pixels with the same disc side by side along a row, and such runs
// stacked in consecutive rows: a block of centres [xa, xb] x [ya, yb] whose
// discs are painted as one shape (a straight wall's ridge is one block).
struct Block {
  int xa, xb, ya, yb, r2;
  float value;
  bool trusted;
  bool same_disc(const Block& o) const { return xb == o.xb && r2 == o.r2 && trusted == o.trusted; }
};

// Raises `m` to `value` at the pixel centres strictly inside some disc of
// squared radius b.r2 centred in the block: row y is dy = its distance from
// [ya, yb] off the nearest centre row, and reaches `half(dy)` beyond [xa, xb].
// `m` holds every stride-th pixel of every stride-th row: m(Y, X) is pixel
// (stride X, stride Y).
template <typename T>
void paint_block(cv::Mat& m, int shift, const Block& b, T value) {
  static const DiscTable table;
  const int stride = 1 << shift, up = stride - 1;
  const int reach = below_root(b.r2);
  const int* halves = b.r2 < DiscTable::kTable ? table.halves(b.r2) : nullptr;
  const int y0 = std::max(0, b.ya - reach), y1 = std::min((m.rows << shift) - 1, b.yb + reach);
  for (int y = (y0 + up) >> shift << shift; y <= y1; y += stride) {
    const int dy = std::max({0, b.ya - y, y - b.yb});
    const int half = halves ? halves[dy] : below_root(b.r2 - dy * dy);
    const int x0 = (std::max(0, b.xa - half) + up) >> shift;
    const int x1 = std::min(m.cols - 1, (b.xb + half) >> shift);
    T* row = m.ptr<T>(y >> shift);
    for (int x = x0; x <= x1; ++x) row[x] = std::max(row[x], value);
  }
}

// Paints blocks as they close; a block stays open while the next row has a
// run of the same disc starting at the same x.
class BlockPainter {
 public:
  BlockPainter(cv::Mat& lt, cv::Mat& untrusted, int shift, int width)
      : lt_(lt), untrusted_(untrusted), shift_(shift), slot_(static_cast<std::size_t>(width), -1) {}
  void add(const Block& run, int y) {
    int& s = slot_[static_cast<std::size_t>(run.xa)];
    if (s >= 0 && open_[static_cast<std::size_t>(s)].yb == y - 1 && open_[static_cast<std::size_t>(s)].same_disc(run)) {
      open_[static_cast<std::size_t>(s)].yb = y;
      return;
    }
    if (s >= 0) paint(open_[static_cast<std::size_t>(s)]), open_[static_cast<std::size_t>(s)] = run;
    else s = static_cast<int>(open_.size()), open_.push_back(run);
  }
  // Closes the blocks that row y did not continue.
  void end_row(int y) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < open_.size(); ++i) {
      if (open_[i].yb < y) {
        paint(open_[i]);
        slot_[static_cast<std::size_t>(open_[i].xa)] = -1;
        continue;
      }
      slot_[static_cast<std::size_t>(open_[i].xa)] = static_cast<int>(kept);
      open_[kept++] = open_[i];
    }
    open_.resize(kept);
  }
  void finish() { end_row(INT32_MAX); }

 private:
  void paint(const Block& b) {
    if (b.trusted) paint_block(lt_, shift_, b, b.value);
    else paint_block(untrusted_, shift_, b, std::uint8_t{1});
  }
  cv::Mat& lt_;
  cv::Mat& untrusted_;
  int shift_;  // painted pixels: every (1 << shift_)-th
  std::vector<int> slot_;  // per x: the open block starting there, or -1
  std::vector<Block> open_;
};

// Ridge pixels of row y: a disc not held by a neighbour's disc (a neighbour
// n holds q's when d(n) >= d(q) + |n - q|).
void ridge_row(const cv::Mat& d, int y, std::vector<std::uint8_t>& ridge) {
  constexpr float kSlack = 1e-3f, kDiag = 1.41421356f;
  const int w = d.cols;
  const float* c = d.ptr<float>(y);
  const float* u = y > 0 ? d.ptr<float>(y - 1) : nullptr;
  const float* b = y + 1 < d.rows ? d.ptr<float>(y + 1) : nullptr;
  for (int x = 0; x < w; ++x) {
    float held = -1e9f;
    const bool l = x > 0, r = x + 1 < w;
    if (l) held = std::max(held, c[x - 1] - 1);
    if (r) held = std::max(held, c[x + 1] - 1);
    if (u) {
      held = std::max(held, u[x] - 1);
      if (l) held = std::max(held, u[x - 1] - kDiag);
      if (r) held = std::max(held, u[x + 1] - kDiag);
    }
    if (b) {
      held = std::max(held, b[x] - 1);
      if (l) held = std::max(held, b[x - 1] - kDiag);
      if (r) held = std::max(held, b[x + 1] - kDiag);
    }
    ridge[static_cast<std::size_t>(x)] = c[x] > 0 && held < c[x] - kSlack;
  }
}

// Buffers of the size of a section, kept between calls on a thread:
// allocating them afresh costs more than filling them (page faults).
struct Scratch {
  cv::Mat lumen, g, d2, e2, d, untrusted, keep;
};

}  // namespace

void local_thickness(const cv::Mat& wall, const cv::Mat& coverage, int stride, cv::Mat& lt) {
  thread_local Scratch k;
  // The wall goes on outside the coverage: only lumen pixels are at distance 0.
  cv::compare(wall, 0, k.lumen, cv::CMP_EQ);
  const bool partial = !coverage.empty() && cv::countNonZero(coverage) < static_cast<int>(coverage.total());
  if (partial) k.lumen.setTo(0, coverage == 0);
  squared_distance(k.lumen, k.g, k.d2);
  if (partial) squared_void_distance(coverage, k.keep, k.g, k.e2);
  k.d2.convertTo(k.d, CV_32F);
  cv::sqrt(k.d, k.d);
  int shift = 0;
  while ((2 << shift) <= std::clamp(stride, 1, 16)) ++shift;
  stride = 1 << shift;
  const cv::Size sampled((wall.cols + stride - 1) / stride, (wall.rows + stride - 1) / stride);
  lt.create(sampled, CV_32F);
  lt.setTo(0);
  k.untrusted.create(sampled, CV_8U);  // inside a disc that leaves the coverage
  k.untrusted.setTo(0);
  std::vector<std::uint8_t> ridge(static_cast<std::size_t>(wall.cols));
  BlockPainter painter(lt, k.untrusted, shift, wall.cols);
  for (int y = 0; y < wall.rows; ++y) {
    ridge_row(k.d, y, ridge);
    const int* r2 = k.d2.ptr<int>(y);
    const int* e = partial ? k.e2.ptr<int>(y) : nullptr;
    const float* dr = k.d.ptr<float>(y);
    auto inside = [&](int x) { return r2[x] <= std::min(edge2(x, y, wall.size()), e ? e[x] : kFar2); };
    for (int x = 0; x < wall.cols; ++x) {
      if (!ridge[static_cast<std::size_t>(x)]) continue;
      const bool trusted = inside(x) && r2[x] < kFar2;
      int end = x;
      while (end + 1 < wall.cols && ridge[static_cast<std::size_t>(end) + 1] && r2[end + 1] == r2[x] &&
             inside(end + 1) == inside(x))
        ++end;
      painter.add({x, end, y, y, std::min(r2[x], kFar2), 2 * dr[x] - 1, trusted}, y);
      x = end;
    }
    painter.end_row(y);
  }
  painter.finish();
  // Measured: wall pixels inside the coverage that no untrusted disc holds.
  for (int y = 0; y < sampled.height; ++y) {
    float* out = lt.ptr<float>(y);
    const std::uint8_t* u = k.untrusted.ptr<std::uint8_t>(y);
    const std::uint8_t* l = k.lumen.ptr<std::uint8_t>(y * stride);
    const std::uint8_t* c = partial ? coverage.ptr<std::uint8_t>(y * stride) : nullptr;
    for (int x = 0; x < sampled.width; ++x)
      if (u[x] || l[x * stride] || (c && !c[x * stride])) out[x] = 0;
  }
}

cv::Mat local_thickness(const cv::Mat& wall, const cv::Mat& coverage, int stride) {
  cv::Mat lt;
  local_thickness(wall, coverage, stride, lt);
  return lt;
}

}  // namespace wood3d::anatomy
