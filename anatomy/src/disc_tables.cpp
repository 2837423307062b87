// SPDX-License-Identifier: AGPL-3.0-or-later
#include "disc_tables.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>

namespace wood3d::anatomy {
namespace {

// For HeldTable: the smallest holding squared radius at neighbour (ox, oy).
int min_held(int r2, int ox, int oy) {
  const int reach = below_root(r2);
  int far = 0;  // the farthest centre of the disc from the neighbour: at its rows' ends
  for (int dy = -reach; dy <= reach; ++dy) {
    const int half = below_root(r2 - dy * dy);
    far = std::max(far, (half + ox) * (half + ox) + (dy - oy) * (dy - oy));
  }
  return std::max(far + 1, r2);
}

// floor(v / stride) * stride and its ceiling, for v > -64 stride.
int floor_to(int v, int stride) { return (v + stride * 64) / stride * stride - stride * 64; }
int ceil_to(int v, int stride) { return floor_to(v + stride - 1, stride); }

}  // namespace

int below_root(int n) {
  int h = static_cast<int>(std::sqrt(static_cast<double>(n)));
  while (h * h >= n) --h;
  while ((h + 1) * (h + 1) < n) ++h;
  return h;
}

DiscTable::DiscTable() {
  first_.resize(kTable + 1);
  for (int r2 = 1; r2 < kTable; ++r2) {
    first_[static_cast<std::size_t>(r2)] = static_cast<int>(half_.size());
    const int reach = below_root(r2);
    for (int dy = 0; dy <= reach; ++dy) half_.push_back(below_root(r2 - dy * dy));
  }
  first_[kTable] = static_cast<int>(half_.size());
}

HeldTable::HeldTable() : min_(static_cast<std::size_t>(kHeld + 1), Min{INT32_MAX, INT32_MAX}) {
  for (int r2 = 1; r2 < kHeld; ++r2) min_[static_cast<std::size_t>(r2)] = {min_held(r2, 1, 0), min_held(r2, 1, 1)};
}

SampleHeldTable::SampleHeldTable(int shift) : shift_(shift) {
  const int stride = 1 << shift;
  min_.resize(static_cast<std::size_t>(kHeld) * static_cast<std::size_t>(stride * stride) * 8);
  for (int r2 = 1; r2 < kHeld; ++r2)
    for (int py = 0; py < stride; ++py)
      for (int px = 0; px < stride; ++px) fill(r2, px, py);
}

// The disc at (px, py) against the sampled centres (stride i, stride j):
// per sampled row, its leftmost and rightmost sampled centres (the
// farthest from any neighbour are among them). A disc with no sampled
// centre is held by any neighbour's no smaller.
void SampleHeldTable::fill(int r2, int px, int py) {
  const int stride = 1 << shift_, reach = below_root(r2);
  int far[8] = {-1, -1, -1, -1, -1, -1, -1, -1};
  for (int cy = ceil_to(py - reach, stride); cy <= py + reach; cy += stride) {
    const int half = below_root(r2 - (cy - py) * (cy - py));
    const int left = ceil_to(px - half, stride), right = floor_to(px + half, stride);
    if (left > right) continue;
    for (int o = 0; o < 8; ++o) {
      const int nx = px + kOffsets[o][0], ny = py + kOffsets[o][1];
      const int dx = std::max(std::abs(left - nx), std::abs(right - nx));
      far[o] = std::max(far[o], dx * dx + (cy - ny) * (cy - ny));
    }
  }
  int* out = &min_[index(r2, px, py)];
  for (int o = 0; o < 8; ++o) out[o] = std::max(far[o] + 1, o < 4 ? r2 : r2 + 1);
}

const SampleHeldTable* sample_held_table(int shift) {
  switch (shift) {
    case 1: {
      static const SampleHeldTable t(1);
      return &t;
    }
    case 2: {
      static const SampleHeldTable t(2);
      return &t;
    }
    case 3: {
      static const SampleHeldTable t(3);
      return &t;
    }
    default: return nullptr;
  }
}

}  // namespace wood3d::anatomy
