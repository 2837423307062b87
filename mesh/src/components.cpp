// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/components.h"

#include <algorithm>
#include <numeric>

namespace wood3d::mesh {

ComponentCounter::ComponentCounter(int nx, int ny, int connectivity)
    : nx_(nx), ny_(ny), full_(connectivity == 26),
      previous_rows_(static_cast<std::size_t>(ny) + 1, 0), current_rows_(previous_rows_.size(), 0) {}

std::int32_t ComponentCounter::find(std::int32_t a) {
  while (parent_[static_cast<std::size_t>(a)] != a) {
    parent_[static_cast<std::size_t>(a)] = parent_[static_cast<std::size_t>(parent_[static_cast<std::size_t>(a)])];
    a = parent_[static_cast<std::size_t>(a)];
  }
  return a;
}

void ComponentCounter::unite(std::int32_t a, std::int32_t b) {
  a = find(a);
  b = find(b);
  if (a == b) return;
  parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  --count_;
}

void ComponentCounter::join_rows(std::span<const Run> row, std::span<const Run> other, bool diagonal) {
  // Both sorted by x0: a merge walk. Runs touch through a face when their
  // x ranges overlap, and also through an edge or a corner (diagonal) when
  // they only meet end to end.
  const std::int32_t reach = diagonal ? 1 : 0;
  std::size_t j = 0;
  for (const Run& r : row) {
    while (j < other.size() && other[j].x1 + reach <= r.x0) ++j;
    for (std::size_t k = j; k < other.size() && other[k].x0 < r.x1 + reach; ++k) unite(r.id, other[k].id);
  }
}

void ComponentCounter::push_layer(std::span<const std::uint8_t> s) {
  const auto w = static_cast<std::size_t>(nx_);
  // 1. Runs of this layer, each a new component for now.
  current_.clear();
  const auto base = static_cast<std::int32_t>(parent_.size());
  for (int y = 0; y < ny_; ++y) {
    current_rows_[static_cast<std::size_t>(y)] = static_cast<std::int32_t>(current_.size());
    const std::uint8_t* row = s.data() + static_cast<std::size_t>(y) * w;
    int x = 0;
    while (x < nx_) {
      while (x < nx_ && row[x] == 0) ++x;
      if (x == nx_) break;
      const int x0 = x;
      while (x < nx_ && row[x] != 0) ++x;
      const auto id = base + static_cast<std::int32_t>(current_.size());
      current_.push_back({y, x0, x, id});
    }
  }
  current_rows_[static_cast<std::size_t>(ny_)] = static_cast<std::int32_t>(current_.size());
  parent_.resize(static_cast<std::size_t>(base) + current_.size());
  std::iota(parent_.begin() + base, parent_.end(), base);
  count_ += current_.size();
  auto row_of = [](const std::vector<Run>& runs, const std::vector<std::int32_t>& rows, int y) {
    return std::span<const Run>(runs.data() + rows[static_cast<std::size_t>(y)],
                                static_cast<std::size_t>(rows[static_cast<std::size_t>(y) + 1] - rows[static_cast<std::size_t>(y)]));
  };
  // 2. Within the layer: each row with the one above (4- or 8-connected).
  for (int y = 1; y < ny_; ++y) join_rows(row_of(current_, current_rows_, y), row_of(current_, current_rows_, y - 1), full_);
  // 3. With the layer below: the same row (faces), and for 26 the rows
  //    beside it and the diagonal ends.
  if (layers_ > 0) {
    for (int y = 0; y < ny_; ++y) {
      const auto row = row_of(current_, current_rows_, y);
      if (row.empty()) continue;
      join_rows(row, row_of(previous_, previous_rows_, y), full_);
      if (full_) {
        if (y > 0) join_rows(row, row_of(previous_, previous_rows_, y - 1), true);
        if (y + 1 < ny_) join_rows(row, row_of(previous_, previous_rows_, y + 1), true);
      }
    }
  }
  // 4. Compact: the union-find keeps only this layer's runs, renumbered by root.
  remap_.assign(parent_.size(), -1);
  std::int32_t next = 0;
  for (Run& r : current_) {
    const auto root = static_cast<std::size_t>(find(r.id));
    if (remap_[root] < 0) remap_[root] = next++;
    r.id = remap_[root];
  }
  parent_.resize(static_cast<std::size_t>(next));
  std::iota(parent_.begin(), parent_.end(), 0);
  previous_.swap(current_);
  previous_rows_.swap(current_rows_);
  ++layers_;
}

std::size_t count_components(const LabelGrid& grid, int connectivity) {
  ComponentCounter counter(grid.nx, grid.ny, connectivity);
  for (int z = 0; z < grid.nz; ++z) counter.push_layer(grid.slice(z));
  return counter.count();
}

}  // namespace wood3d::mesh
