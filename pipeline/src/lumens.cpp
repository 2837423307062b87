// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/lumens.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace wood3d::pipeline {

namespace {

// Union-find over runs; the root of a set is its first run in raster order,
// so numbering roots in run order numbers components by their first pixel.
int find_root(std::vector<int>& parent, int r) {
  while (parent[static_cast<std::size_t>(r)] != r) {
    const int up = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(r)])];
    parent[static_cast<std::size_t>(r)] = up;  // path halving
    r = up;
  }
  return r;
}

void unite(std::vector<int>& parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a == b) return;
  if (a < b) parent[static_cast<std::size_t>(b)] = a;
  else parent[static_cast<std::size_t>(a)] = b;
}

}  // namespace

// Labelled on runs rather than pixels: walls and lumens are tens of pixels
// wide, so a 1.3 Mpx section has a few tens of thousands of runs, and each
// component's area and centroid follow from its runs in closed form.
void LumenTracker::label(const cv::Mat& mask, Components* components) {
  Components& out = *components;
  std::vector<Run>& runs = out.runs;
  std::vector<int>& parent = out.parent;
  runs.clear();
  parent.clear();
  out.row_start.clear();
  std::size_t above = 0, above_end = 0;  // the previous row's runs
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    const std::size_t row_start = runs.size();
    out.row_start.push_back(static_cast<int>(row_start));
    for (int x = 0; x < mask.cols;) {
      if (m[x] != 0) {
        ++x;
        continue;
      }
      const int x0 = x;
      while (x < mask.cols && m[x] == 0) ++x;
      const int r = static_cast<int>(runs.size());
      runs.push_back({y, x0, x});
      parent.push_back(r);
      // 4-connected: runs of the row above that share a column.
      while (above < above_end && runs[above].x1 <= x0) ++above;
      for (std::size_t a = above; a < above_end && runs[a].x0 < x; ++a) unite(parent, static_cast<int>(a), r);
    }
    above = row_start;
    above_end = runs.size();
  }
  out.row_start.push_back(static_cast<int>(runs.size()));

  out.run_component.resize(runs.size());
  out.area.assign(1, 0);  // component 0: the walls
  out.sum_x.assign(1, 0);
  out.sum_y.assign(1, 0);
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const int root = find_root(parent, static_cast<int>(r));
    int c;
    if (static_cast<std::size_t>(root) == r) {
      c = static_cast<int>(out.area.size());
      out.area.push_back(0);
      out.sum_x.push_back(0);
      out.sum_y.push_back(0);
    } else {
      c = out.run_component[static_cast<std::size_t>(root)];
    }
    out.run_component[r] = c;
    const Run& run = runs[r];
    const std::int64_t length = run.x1 - run.x0;
    out.area[static_cast<std::size_t>(c)] += static_cast<int>(length);
    out.sum_x[static_cast<std::size_t>(c)] += length * (run.x0 + run.x1 - 1) / 2;  // x0 + ... + (x1 - 1)
    out.sum_y[static_cast<std::size_t>(c)] += length * run.y;
  }
}

int LumenTracker::id_at(const Components& c, int x, int y) {
  if (y < 0 || y + 1 >= static_cast<int>(c.row_start.size())) return 0;
  const auto first = c.runs.begin() + c.row_start[static_cast<std::size_t>(y)];
  const auto last = c.runs.begin() + c.row_start[static_cast<std::size_t>(y) + 1];
  // The first run of the row ending after x: x lies in it or on the wall before it.
  const auto it = std::upper_bound(first, last, x, [](int v, const Run& r) { return v < r.x1; });
  return it != last && it->x0 <= x ? c.run_id[static_cast<std::size_t>(it - c.runs.begin())] : 0;
}

LumenTracker::Outcome LumenTracker::track(const cv::Mat& mask, bool with_contours, bool with_labels) {
  Outcome out;
  label(mask, &current_);
  const Components& comp = current_;
  const int n = static_cast<int>(comp.area.size());
  const std::vector<int>& area = comp.area;
  const std::vector<std::int64_t>& sum_x = comp.sum_x;
  const std::vector<std::int64_t>& sum_y = comp.sum_y;

  // Component -> tracked id.
  std::vector<int> id(static_cast<std::size_t>(n), 0);
  std::vector<char> taken;
  for (int c = 1; c < n; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const int x = std::clamp(static_cast<int>(std::lround(static_cast<double>(sum_x[k]) / area[k])), 0, mask.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(static_cast<double>(sum_y[k]) / area[k])), 0, mask.rows - 1);
    const int prev = id_at(previous_, x, y);
    if (prev > 0 && static_cast<std::size_t>(prev) < previous_area_.size()) {
      const int pa = previous_area_[static_cast<std::size_t>(prev)];
      if (taken.size() <= static_cast<std::size_t>(prev)) taken.resize(static_cast<std::size_t>(prev) + 1, 0);
      // Comparable size (a lumen changes slowly along the fibre) and not claimed yet.
      if (pa > 0 && area[k] < 2 * pa + 20 && 2 * area[k] + 20 > pa && !taken[static_cast<std::size_t>(prev)]) {
        id[k] = prev;
        taken[static_cast<std::size_t>(prev)] = 1;
        ++out.kept;
        continue;
      }
    }
    id[k] = next_id_++;
    ++out.born;
  }
  current_.run_id.resize(comp.runs.size());
  for (std::size_t r = 0; r < comp.runs.size(); ++r) current_.run_id[r] = id[static_cast<std::size_t>(comp.run_component[r])];

  if (with_labels) {
    // Written run by run: walls 0, lumens their tracked id.
    out.labels.create(mask.size(), CV_32S);
    std::size_t r = 0;
    for (int y = 0; y < mask.rows; ++y) {
      int* dst = out.labels.ptr<int>(y);
      int x = 0;
      for (; r < comp.runs.size() && comp.runs[r].y == y; ++r) {
        const Run& run = comp.runs[r];
        std::fill(dst + x, dst + run.x0, 0);
        std::fill(dst + run.x0, dst + run.x1, comp.run_id[r]);
        x = run.x1;
      }
      std::fill(dst + x, dst + mask.cols, 0);
    }
  }
  previous_area_.assign(static_cast<std::size_t>(next_id_), 0);
  for (int c = 1; c < n; ++c) previous_area_[static_cast<std::size_t>(id[static_cast<std::size_t>(c)])] = area[static_cast<std::size_t>(c)];

  if (with_contours) {
    cv::Mat lumen = mask == 0;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(lumen, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    out.contours.reserve(contours.size());
    for (auto& c : contours) {
      LumenContour lc;
      lc.label = id_at(current_, c.front().x, c.front().y);
      lc.area_px = std::fabs(cv::contourArea(c));
      lc.points = std::move(c);
      out.contours.push_back(std::move(lc));
    }
  }
  std::swap(current_, previous_);
  return out;
}

}  // namespace wood3d::pipeline
