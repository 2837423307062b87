// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/components.h"

namespace wood3d::mesh {

namespace {

std::int32_t find_local(std::vector<std::int32_t>& p, std::int32_t a) {
  while (p[static_cast<std::size_t>(a)] != a) {
    p[static_cast<std::size_t>(a)] = p[static_cast<std::size_t>(p[static_cast<std::size_t>(a)])];
    a = p[static_cast<std::size_t>(a)];
  }
  return a;
}

}  // namespace

ComponentCounter::ComponentCounter(int nx, int ny, int connectivity)
    : nx_(nx), ny_(ny), full_(connectivity == 26),
      previous_(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), -1),
      current_(previous_.size(), -1), local_(previous_.size(), 0) {}

std::int32_t ComponentCounter::find(std::int32_t a) { return find_local(parent_, a); }

void ComponentCounter::unite(std::int32_t a, std::int32_t b) {
  a = find(a);
  b = find(b);
  if (a != b) parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
}

void ComponentCounter::push_layer(std::span<const std::uint8_t> s) {
  const auto w = static_cast<std::size_t>(nx_);
  // 1. Components inside the layer (4- or 8-connected), pixel union-find.
  for (std::size_t i = 0; i < s.size(); ++i) local_[i] = static_cast<std::int32_t>(i);
  auto join = [&](std::size_t a, std::size_t b) {
    const auto ra = find_local(local_, static_cast<std::int32_t>(a));
    const auto rb = find_local(local_, static_cast<std::int32_t>(b));
    if (ra != rb) local_[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
  };
  for (int y = 0; y < ny_; ++y) {
    for (int x = 0; x < nx_; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
      if (s[i] == 0) continue;
      if (x > 0 && s[i - 1] != 0) join(i, i - 1);
      if (y > 0) {
        if (s[i - w] != 0) join(i, i - w);
        if (full_ && x > 0 && s[i - w - 1] != 0) join(i, i - w - 1);
        if (full_ && x + 1 < nx_ && s[i - w + 1] != 0) join(i, i - w + 1);
      }
    }
  }
  // 2. One global id per layer component.
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == 0) { current_[i] = -1; continue; }
    const auto root = static_cast<std::size_t>(find_local(local_, static_cast<std::int32_t>(i)));
    if (root == i) {
      current_[i] = static_cast<std::int32_t>(parent_.size());
      parent_.push_back(current_[i]);
    } else {
      current_[i] = current_[root];  // roots are the smallest index: already assigned
    }
  }
  // 3. Join with the layer below through faces (and edges and corners for 26).
  if (layers_ > 0) {
    for (int y = 0; y < ny_; ++y) {
      for (int x = 0; x < nx_; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
        if (current_[i] < 0) continue;
        if (!full_) {
          if (previous_[i] >= 0) unite(current_[i], previous_[i]);
          continue;
        }
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int px = x + dx, py = y + dy;
            if (px < 0 || py < 0 || px >= nx_ || py >= ny_) continue;
            const auto q = previous_[static_cast<std::size_t>(py) * w + static_cast<std::size_t>(px)];
            if (q >= 0) unite(current_[i], q);
          }
        }
      }
    }
  }
  previous_.swap(current_);
  ++layers_;
}

std::size_t ComponentCounter::count() {
  std::size_t roots = 0;
  for (std::size_t i = 0; i < parent_.size(); ++i) roots += find(static_cast<std::int32_t>(i)) == static_cast<std::int32_t>(i);
  return roots;
}

std::size_t count_components(const LabelGrid& grid, int connectivity) {
  ComponentCounter counter(grid.nx, grid.ny, connectivity);
  for (int z = 0; z < grid.nz; ++z) counter.push_layer(grid.slice(z));
  return counter.count();
}

}  // namespace wood3d::mesh
