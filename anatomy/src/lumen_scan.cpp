// SPDX-License-Identifier: AGPL-3.0-or-later
#include "lumen_scan.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>

#include <opencv2/core.hpp>

namespace wood3d::anatomy {
namespace {

constexpr std::uint8_t kLumen = 0, kVoid = 2;  // anything else is wall

// Calls f(x) for each x in [1, n) where p[x] differs from p[x - 1], in
// increasing x, eight pixels at a time (a row changes class a few dozen
// times in 1280 pixels; a test per pixel costs a branch at each).
template <typename F>
void for_each_change(const std::uint8_t* p, int n, F f) {
  static_assert(std::endian::native == std::endian::little, "the word's low byte is the first pixel");
  int x0 = 1;
  for (; x0 + 8 <= n; x0 += 8) {
    std::uint64_t here = 0, before = 0;
    std::memcpy(&here, p + x0, 8);
    std::memcpy(&before, p + x0 - 1, 8);
    std::uint64_t diff = here ^ before;
    while (diff != 0) {
      const int bit = std::countr_zero(diff);
      f(x0 + bit / 8);
      diff &= ~(std::uint64_t{0xff} << (bit & ~7));
    }
  }
  for (int x = x0; x < n; ++x)
    if (p[x] != p[x - 1]) f(x);
}

// Runs of lumen (id 0 until labelled) and void (-1) along each row of `cls`.
Lines extract(const cv::Mat& cls) {
  Lines lines;
  lines.first.reserve(static_cast<std::size_t>(cls.rows) + 1);
  const auto is_run = [](std::uint8_t v) { return v == kLumen || v == kVoid; };
  for (int y = 0; y < cls.rows; ++y) {
    lines.first.push_back(static_cast<int>(lines.runs.size()));
    const std::uint8_t* p = cls.ptr<std::uint8_t>(y);
    int start = 0;  // where the current stretch of one class began
    const auto close = [&](int end) {
      if (is_run(p[start])) lines.runs.push_back({start, end, p[start] == kLumen ? 0 : -1});
    };
    for_each_change(p, cls.cols, [&](int x) {
      close(x);
      start = x;
    });
    if (cls.cols > 0) close(cls.cols);
  }
  lines.first.push_back(static_cast<int>(lines.runs.size()));
  return lines;
}

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<std::size_t>(i)] != i) {
    parent[static_cast<std::size_t>(i)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
    i = parent[static_cast<std::size_t>(i)];
  }
  return i;
}

// Joins lumen runs that overlap a lumen run of the row above, then numbers
// the components 1.. in raster order of their first run.
int label_rows(Lines& rows) {
  std::vector<int> parent(rows.runs.size());
  std::iota(parent.begin(), parent.end(), 0);
  for (std::size_t y = 1; y + 1 < rows.first.size(); ++y) {
    int i = rows.first[y], j = rows.first[y - 1];
    const int i_end = rows.first[y + 1], j_end = rows.first[y];
    while (i < i_end && j < j_end) {
      const Run& a = rows.runs[static_cast<std::size_t>(i)];
      const Run& b = rows.runs[static_cast<std::size_t>(j)];
      if (a.id == 0 && b.id == 0 && a.begin < b.end && b.begin < a.end) {
        const int ra = find_root(parent, i), rb = find_root(parent, j);
        if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
      }
      (a.end < b.end ? i : j) += 1;
    }
  }
  std::vector<int> id_of(rows.runs.size(), 0);
  int next = 1;
  for (std::size_t k = 0; k < rows.runs.size(); ++k) {
    if (rows.runs[k].id != 0) continue;
    const auto root = static_cast<std::size_t>(find_root(parent, static_cast<int>(k)));
    if (id_of[root] == 0) id_of[root] = next++;
    rows.runs[k].id = id_of[root];
  }
  return next;
}

void gather_stats(LumenLabels& l) {
  const auto n = static_cast<std::size_t>(l.count);
  l.area.assign(n, 0), l.left.assign(n, l.width), l.top.assign(n, l.height), l.right.assign(n, -1), l.bottom.assign(n, -1);
  std::vector<double> sx(n, 0), sy(n, 0);
  for (int y = 0; y < l.height; ++y)
    for (int k = l.rows.first[static_cast<std::size_t>(y)]; k < l.rows.first[static_cast<std::size_t>(y) + 1]; ++k) {
      const Run& r = l.rows.runs[static_cast<std::size_t>(k)];
      if (r.id <= 0) continue;
      const auto i = static_cast<std::size_t>(r.id);
      const int len = r.end - r.begin;
      l.area[i] += len;
      l.left[i] = std::min(l.left[i], r.begin), l.right[i] = std::max(l.right[i], r.end - 1);
      l.top[i] = std::min(l.top[i], y), l.bottom[i] = std::max(l.bottom[i], y);
      sx[i] += 0.5 * (r.begin + r.end - 1) * len, sy[i] += static_cast<double>(y) * len;
    }
  l.cx.assign(n, 0), l.cy.assign(n, 0);
  for (std::size_t i = 1; i < n; ++i)
    if (l.area[i] > 0) l.cx[i] = sx[i] / l.area[i], l.cy[i] = sy[i] / l.area[i];
}

// Removes the runs `gone` says to, keeping each line's runs in order.
template <typename Gone>
void erase_runs(Lines& lines, Gone gone) {
  std::size_t out = 0;
  for (std::size_t k = 0; k + 1 < lines.first.size(); ++k) {
    const auto b = static_cast<std::size_t>(lines.first[k]), e = static_cast<std::size_t>(lines.first[k + 1]);
    lines.first[k] = static_cast<int>(out);
    for (std::size_t i = b; i < e; ++i)
      if (!gone(lines.runs[i])) lines.runs[out++] = lines.runs[i];
  }
  lines.first.back() = static_cast<int>(out);
  lines.runs.resize(out);
}

// Column runs take the id of the row run holding their first pixel.
void label_columns(LumenLabels& l) {
  for (int x = 0; x < l.width; ++x)
    for (int k = l.columns.first[static_cast<std::size_t>(x)]; k < l.columns.first[static_cast<std::size_t>(x) + 1]; ++k) {
      Run& c = l.columns.runs[static_cast<std::size_t>(k)];
      if (c.id < 0) continue;
      const auto y = static_cast<std::size_t>(c.begin);
      const Run* b = l.rows.runs.data() + l.rows.first[y];
      const Run* e = l.rows.runs.data() + l.rows.first[y + 1];
      const Run* r = std::upper_bound(b, e, x, [](int v, const Run& run) { return v < run.begin; });
      c.id = (r != b && (r - 1)->end > x && (r - 1)->id > 0) ? (r - 1)->id : 0;  // 0: a dropped small lumen
    }
}

// The box around each lumen's pixels on the image border or beside the void.
struct CutBoxes {
  std::vector<int> left, top, right, bottom;
  explicit CutBoxes(int count) {
    const auto n = static_cast<std::size_t>(count);
    left.assign(n, std::numeric_limits<int>::max()), top = left, right.assign(n, -1), bottom = right;
  }
  void add(int id, int x, int y) {
    const auto i = static_cast<std::size_t>(id);
    left[i] = std::min(left[i], x), right[i] = std::max(right[i], x);
    top[i] = std::min(top[i], y), bottom[i] = std::max(bottom[i], y);
  }
};

// Lumens touching the image border, or void beside them along a line; their
// pixels there go into `boxes` (lines along x are rows, else columns).
void mark_cut(LumenLabels& l, const Lines& lines, int length, bool rows, CutBoxes& boxes) {
  for (std::size_t k = 0; k + 1 < lines.first.size(); ++k) {
    const bool edge_line = k == 0 || k + 2 == lines.first.size();
    const int line = static_cast<int>(k);
    auto add = [&](int id, int along) { rows ? boxes.add(id, along, line) : boxes.add(id, line, along); };
    for (int i = lines.first[k]; i < lines.first[k + 1]; ++i) {
      const Run& r = lines.runs[static_cast<std::size_t>(i)];
      if (r.id <= 0) continue;
      const bool void_before = i > lines.first[k] && lines.runs[static_cast<std::size_t>(i) - 1].id < 0 &&
                               lines.runs[static_cast<std::size_t>(i) - 1].end == r.begin;
      const bool void_after = i + 1 < lines.first[k + 1] && lines.runs[static_cast<std::size_t>(i) + 1].id < 0 &&
                              lines.runs[static_cast<std::size_t>(i) + 1].begin == r.end;
      if (edge_line || r.begin == 0 || void_before) add(r.id, r.begin);
      if (edge_line || r.end == length || void_after) add(r.id, r.end - 1);
      if (edge_line || r.begin == 0 || r.end == length || void_before || void_after) l.cut[static_cast<std::size_t>(r.id)] = 1;
    }
  }
}

// Central band of each lumen across the scan direction: [lo, hi] of line indices.
struct Bands {
  std::vector<int> lo, hi;
  bool in(int id, int line) const {
    return line >= lo[static_cast<std::size_t>(id)] && line <= hi[static_cast<std::size_t>(id)];
  }
};

Bands central_bands(const LumenLabels& l, bool lines_are_rows) {
  Bands b;
  b.lo.assign(static_cast<std::size_t>(l.count), 1);
  b.hi.assign(static_cast<std::size_t>(l.count), 0);
  for (std::size_t i = 1; i < static_cast<std::size_t>(l.count); ++i) {
    const double c = lines_are_rows ? l.cy[i] : l.cx[i];
    const int extent = lines_are_rows ? l.bottom[i] - l.top[i] + 1 : l.right[i] - l.left[i] + 1;
    const double q = std::max(0.5, 0.25 * extent);
    b.lo[i] = static_cast<int>(std::ceil(c - q));
    b.hi[i] = static_cast<int>(std::floor(c + q));
  }
  return b;
}

// One run seen by a lumen: a chord through it, or the wall before or after it.
struct Sample {
  int id;
  int length;
  int kind;  // 0 chord, 1 wall before, 2 wall after
};

std::vector<Sample> collect(const LumenLabels& l, const Lines& lines, bool lines_are_rows) {
  const Bands bands = central_bands(l, lines_are_rows);
  std::vector<Sample> samples;
  for (std::size_t k = 0; k + 1 < lines.first.size(); ++k) {
    const int line = static_cast<int>(k);
    const Run* prev = nullptr;
    for (int i = lines.first[k]; i < lines.first[k + 1]; ++i) {
      const Run& r = lines.runs[static_cast<std::size_t>(i)];
      if (r.id > 0) {
        if (bands.in(r.id, line)) samples.push_back({r.id, r.end - r.begin, 0});
        if (prev != nullptr && prev->id > 0 && prev->id != r.id && r.begin > prev->end) {
          const int wall = r.begin - prev->end;
          if (bands.in(prev->id, line)) samples.push_back({prev->id, wall, 2});
          if (bands.in(r.id, line)) samples.push_back({r.id, wall, 1});
        }
      }
      prev = &r;
    }
  }
  return samples;
}

// Per id and kind the extreme run (longest chord, shortest wall), then the
// mean of the runs within a pixel of it. A wall run longer than the lumen
// itself is large (its bounding box's longer side) has passed beside the
// lumens across, not into one (lengthwise through a neighbour's wall, to a
// lumen beyond: latewood files side by side): no wall of this lumen.
AxisMeasures summarise(const LumenLabels& l, const std::vector<Sample>& samples) {
  const auto n = static_cast<std::size_t>(l.count);
  constexpr int kNone = -1;
  std::vector<int> extreme(3 * n, kNone);
  auto usable = [&](const Sample& s) {
    const auto i = static_cast<std::size_t>(s.id);
    return s.kind == 0 || s.length <= std::max(l.right[i] - l.left[i], l.bottom[i] - l.top[i]) + 1;
  };
  for (const Sample& s : samples) {
    if (!usable(s)) continue;
    int& e = extreme[3 * static_cast<std::size_t>(s.id) + static_cast<std::size_t>(s.kind)];
    if (e == kNone || (s.kind == 0 ? s.length > e : s.length < e)) e = s.length;
  }
  std::vector<double> sum(3 * n, 0);
  std::vector<int> num(3 * n, 0);
  for (const Sample& s : samples) {
    const std::size_t k = 3 * static_cast<std::size_t>(s.id) + static_cast<std::size_t>(s.kind);
    if (usable(s) && std::abs(s.length - extreme[k]) <= 1) sum[k] += s.length, ++num[k];
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  AxisMeasures m;
  m.chord.assign(n, nan), m.double_wall.assign(n, nan);
  for (std::size_t i = 0; i < n; ++i) {
    if (num[3 * i] > 0) m.chord[i] = sum[3 * i] / num[3 * i];
    double walls = 0;
    int sides = 0;
    for (std::size_t k = 3 * i + 1; k <= 3 * i + 2; ++k)
      if (num[k] > 0) walls += sum[k] / num[k], ++sides;
    if (sides > 0) m.double_wall[i] = walls / sides;
  }
  return m;
}

}  // namespace

LumenLabels label_lumens(const cv::Mat& wall, const cv::Mat& coverage, int min_area_px) {
  LumenLabels l;
  l.width = wall.cols, l.height = wall.rows;
  cv::Mat cls = wall != 0;  // 255 wall, 0 lumen
  const bool partial = !coverage.empty() && cv::countNonZero(coverage) < static_cast<int>(coverage.total());
  if (partial) cls.setTo(kVoid, coverage == 0);
  l.rows = extract(cls);
  l.count = label_rows(l.rows);
  gather_stats(l);
  std::vector<std::uint8_t> small(static_cast<std::size_t>(l.count), 0);
  for (std::size_t i = 1; i < small.size(); ++i) small[i] = l.area[i] < min_area_px;
  erase_runs(l.rows, [&](const Run& r) { return r.id > 0 && small[static_cast<std::size_t>(r.id)]; });
  for (std::size_t i = 1; i < small.size(); ++i)
    if (small[i]) l.area[i] = 0;
  cv::Mat cls_t;
  cv::transpose(cls, cls_t);
  l.columns = extract(cls_t);
  label_columns(l);
  erase_runs(l.columns, [](const Run& r) { return r.id == 0; });
  l.cut.assign(static_cast<std::size_t>(l.count), 0);
  CutBoxes boxes(l.count);
  mark_cut(l, l.rows, l.width, true, boxes);
  mark_cut(l, l.columns, l.height, false, boxes);
  l.cut_length.assign(static_cast<std::size_t>(l.count), 0);
  for (std::size_t i = 1; i < l.cut_length.size(); ++i)
    if (l.cut[i]) l.cut_length[i] = std::hypot(boxes.right[i] - boxes.left[i], boxes.bottom[i] - boxes.top[i]) + 1;
  l.covered_px = partial ? static_cast<std::uint64_t>(cv::countNonZero(coverage)) : static_cast<std::uint64_t>(wall.total());
  for (int a : l.area) l.lumen_px += static_cast<std::uint64_t>(a);
  return l;
}

AxisMeasures scan_along_x(const LumenLabels& l) { return summarise(l, collect(l, l.rows, true)); }
AxisMeasures scan_along_y(const LumenLabels& l) { return summarise(l, collect(l, l.columns, false)); }

}  // namespace wood3d::anatomy
