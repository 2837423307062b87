// SPDX-License-Identifier: AGPL-3.0-or-later
#include "lumen_scan.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace wood3d::anatomy {
namespace {

// Marks lumens that touch the image border or a pixel outside the coverage.
void mark_cut(LumenLabels& l) {
  const cv::Mat& lab = l.labels;
  auto mark = [&](int v) {
    if (v > 0) l.cut[static_cast<std::size_t>(v)] = 1;
  };
  for (int x = 0; x < lab.cols; ++x) mark(lab.at<int>(0, x)), mark(lab.at<int>(lab.rows - 1, x));
  for (int y = 0; y < lab.rows; ++y) mark(lab.at<int>(y, 0)), mark(lab.at<int>(y, lab.cols - 1));
  for (int y = 0; y < lab.rows; ++y) {
    const int* row = lab.ptr<int>(y);
    const int* up = y > 0 ? lab.ptr<int>(y - 1) : row;
    const int* down = y + 1 < lab.rows ? lab.ptr<int>(y + 1) : row;
    for (int x = 0; x < lab.cols; ++x) {
      if (row[x] >= 0) continue;  // only uncovered pixels mark their 4-neighbours
      if (x > 0) mark(row[x - 1]);
      if (x + 1 < lab.cols) mark(row[x + 1]);
      mark(up[x]), mark(down[x]);
    }
  }
}

// Ids of components below the minimum area become wall (0).
void drop_small(LumenLabels& l, int min_area_px) {
  std::vector<int> remap(static_cast<std::size_t>(l.count));
  bool any = false;
  for (int i = 0; i < l.count; ++i) {
    const bool small = i > 0 && l.stats.at<int>(i, cv::CC_STAT_AREA) < min_area_px;
    remap[static_cast<std::size_t>(i)] = small ? 0 : i;
    if (small) l.lumen_px -= static_cast<std::uint64_t>(l.stats.at<int>(i, cv::CC_STAT_AREA)), any = true;
  }
  if (!any) return;
  for (int y = 0; y < l.labels.rows; ++y) {
    int* row = l.labels.ptr<int>(y);
    for (int x = 0; x < l.labels.cols; ++x)
      if (row[x] > 0) row[x] = remap[static_cast<std::size_t>(row[x])];
  }
  for (int i = 1; i < l.count; ++i)
    if (remap[static_cast<std::size_t>(i)] == 0) l.stats.at<int>(i, cv::CC_STAT_AREA) = 0;
}

// The run currently open on one line, and the two closed before it.
struct LineState {
  int value = std::numeric_limits<int>::min();
  int start = 0;
  int prev_value = -1, prev_len = 0;  // the run just before
  int prev2_value = -1;               // the one before that
};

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
  for (int i = 1; i < l.count; ++i) {
    const double c = l.centroids.at<double>(i, lines_are_rows ? 1 : 0);
    const int extent = l.stats.at<int>(i, lines_are_rows ? cv::CC_STAT_HEIGHT : cv::CC_STAT_WIDTH);
    const double q = std::max(0.5, 0.25 * extent);
    b.lo[static_cast<std::size_t>(i)] = static_cast<int>(std::ceil(c - q));
    b.hi[static_cast<std::size_t>(i)] = static_cast<int>(std::floor(c + q));
  }
  return b;
}

// One run seen by a lumen: a chord through it, or the wall before or after it.
struct Sample {
  int id;
  int length;
  int kind;  // 0 chord, 1 wall before, 2 wall after
};

class Scanner {
 public:
  Scanner(const LumenLabels& l, bool lines_are_rows)
      : bands_(central_bands(l, lines_are_rows)), count_(l.count), size_(static_cast<std::size_t>(l.count), 0) {
    for (int i = 1; i < l.count; ++i)
      size_[static_cast<std::size_t>(i)] = std::max(l.stats.at<int>(i, cv::CC_STAT_WIDTH), l.stats.at<int>(i, cv::CC_STAT_HEIGHT));
  }

  void step(LineState& st, int value, int pos, int line) {
    if (value == st.value) return;
    close(st, pos, line);
    st.value = value, st.start = pos;
  }
  // Closes the open run, which ends before `pos`.
  void close(LineState& st, int pos, int line) {
    const int v = st.value, len = pos - st.start;
    if (v > 0) {
      if (bands_.in(v, line)) samples_.push_back({v, len, 0});
      const int a = st.prev2_value;
      if (st.prev_value == 0 && a > 0 && a != v) {
        if (bands_.in(a, line)) samples_.push_back({a, st.prev_len, 2});
        if (bands_.in(v, line)) samples_.push_back({v, st.prev_len, 1});
      }
    }
    st.prev2_value = st.prev_value;
    st.prev_value = v, st.prev_len = len;
  }
  AxisMeasures finish() const;

 private:
  Bands bands_;
  int count_;
  std::vector<int> size_;  // per id: the longer side of its bounding box, px
  std::vector<Sample> samples_;
};

// Per id and kind the extreme run (longest chord, shortest wall), then the
// mean of the runs within a pixel of it. A wall run longer than the lumen
// itself is large (its bounding box's longer side) has passed beside the
// lumens across, not into one (lengthwise through a neighbour's wall, to a
// lumen beyond: latewood files side by side): no wall of this lumen.
AxisMeasures Scanner::finish() const {
  const auto n = static_cast<std::size_t>(count_);
  constexpr int kNone = -1;
  std::vector<int> extreme(3 * n, kNone);
  auto usable = [&](const Sample& s) { return s.kind == 0 || s.length <= size_[static_cast<std::size_t>(s.id)]; };
  for (const Sample& s : samples_) {
    if (!usable(s)) continue;
    int& e = extreme[3 * static_cast<std::size_t>(s.id) + static_cast<std::size_t>(s.kind)];
    if (e == kNone || (s.kind == 0 ? s.length > e : s.length < e)) e = s.length;
  }
  std::vector<double> sum(3 * n, 0);
  std::vector<int> num(3 * n, 0);
  for (const Sample& s : samples_) {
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
  cv::Mat lumen = wall == 0;
  const bool partial = !coverage.empty() && cv::countNonZero(coverage) < coverage.rows * coverage.cols;
  if (partial) lumen.setTo(0, coverage == 0);
  l.count = cv::connectedComponentsWithStats(lumen, l.labels, l.stats, l.centroids, 4, CV_32S);
  l.covered_px = partial ? static_cast<std::uint64_t>(cv::countNonZero(coverage))
                         : static_cast<std::uint64_t>(wall.rows) * static_cast<std::uint64_t>(wall.cols);
  l.lumen_px = static_cast<std::uint64_t>(cv::countNonZero(lumen));
  if (partial) l.labels.setTo(-1, coverage == 0);
  l.cut.assign(static_cast<std::size_t>(l.count), 0);
  drop_small(l, min_area_px);
  mark_cut(l);
  return l;
}

AxisMeasures scan_along_x(const LumenLabels& l) {
  Scanner s(l, true);
  for (int y = 0; y < l.labels.rows; ++y) {
    const int* row = l.labels.ptr<int>(y);
    LineState st;
    for (int x = 0; x < l.labels.cols; ++x) s.step(st, row[x], x, y);
    s.close(st, l.labels.cols, y);
  }
  return s.finish();
}

// Column lines scanned row by row, one state per column, so that the
// label image is read in memory order.
AxisMeasures scan_along_y(const LumenLabels& l) {
  Scanner s(l, false);
  std::vector<LineState> states(static_cast<std::size_t>(l.labels.cols));
  for (int y = 0; y < l.labels.rows; ++y) {
    const int* row = l.labels.ptr<int>(y);
    for (int x = 0; x < l.labels.cols; ++x) s.step(states[static_cast<std::size_t>(x)], row[x], y, x);
  }
  for (int x = 0; x < l.labels.cols; ++x) s.close(states[static_cast<std::size_t>(x)], l.labels.rows, x);
  return s.finish();
}

}  // namespace wood3d::anatomy
