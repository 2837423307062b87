// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Digital discs as local_thickness paints and compares them: the disc of
// squared radius r2 around pixel q is the pixel centres p with
// |p - q|^2 < r2. Tables, each computed once on first use: the half-widths
// of a disc's rows, and the smallest neighbour's disc that holds every
// centre of one (HeldTable), or every centre on a sampled grid
// (SampleHeldTable).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace wood3d::anatomy {

// The largest integer h with h * h < n (n >= 1).
int below_root(int n);

// Half-widths of the rows of a disc of squared radius r2, for every r2
// below kTable.
class DiscTable {
 public:
  static constexpr int kTable = 4096;
  DiscTable();
  const int* halves(int r2) const { return half_.data() + first_[static_cast<std::size_t>(r2)]; }
  // below_root(r2) for any r2 >= 1, from the table when it can (no double sqrt).
  int reach(int r2) const { return r2 < kTable ? halves(r2)[0] : below_root(r2); }

 private:
  std::vector<int> first_, half_;
};
inline const DiscTable& disc_table() {
  static const DiscTable table;
  return table;
}

// For a disc of squared radius r2 < kHeld and a neighbour at offset
// (ox, oy): the smallest squared radius of a disc there that holds every
// pixel centre of the first and is no smaller (so one comparison decides).
// Centres, not the continuous discs: a neighbour whose continuous disc does
// not hold the other's often holds all its centres (on the simulator's
// sections a third of the discs are left). The disc's centres are symmetric
// under mirroring and swapping the axes, so the four side neighbours share
// one figure and the four diagonal ones another. At kHeld and beyond: none
// (no disc is held by this test).
class HeldTable {
 public:
  static constexpr int kHeld = 1024;
  struct Min {
    int side, diag;
  };
  HeldTable();
  // For any r2 >= 0.
  const Min& at(int r2) const { return min_[static_cast<std::size_t>(std::min(r2, kHeld))]; }

 private:
  std::vector<Min> min_;
};

// The same on the sampled centres only (every stride-th of every
// stride-th row): a ridge disc whose sampled centres a neighbour's disc
// holds paints nothing the neighbour's does not (its value no larger). For
// a disc of squared radius r2 < kHeld at phase (x mod stride, y mod
// stride), per neighbour (in kOffsets' order) the smallest squared radius
// that holds them; a tie only for the neighbours before it in raster
// order, so that of two discs alike each holding the other's one is kept
// (the holding runs one way: to larger discs, or to earlier ones).
// kHeld x stride^2 x 8 ints: 2 MB at stride 8.
class SampleHeldTable {
 public:
  static constexpr int kHeld = 1024;
  static constexpr int kOffsets[8][2] = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  explicit SampleHeldTable(int shift);
  // The 8 thresholds, or null at kHeld and beyond (none held).
  const int* at(int r2, int x, int y) const {
    if (r2 >= kHeld) return nullptr;
    const int mask = (1 << shift_) - 1;
    return &min_[index(r2, x & mask, y & mask)];
  }

 private:
  std::size_t index(int r2, int px, int py) const {
    return ((static_cast<std::size_t>(r2) << (2 * shift_)) + static_cast<std::size_t>((py << shift_) + px)) * 8;
  }
  void fill(int r2, int px, int py);
  int shift_;
  std::vector<int> min_;
};
// The table of stride 1 << shift for shift 1 to 3 (strides 2 to 8); null
// for the others (stride 1: the centre test is the same; 16: not held).
const SampleHeldTable* sample_held_table(int shift);

}  // namespace wood3d::anatomy
