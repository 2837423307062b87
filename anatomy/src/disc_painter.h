// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Paints local_thickness's ridge discs onto the sampled map: each disc's
// value raised at the pixel centres it holds, every stride-th pixel of
// every stride-th row (m(Y, X) is pixel (stride X, stride Y)). Discs alike
// side by side in a row, and such runs stacked in consecutive rows, are
// painted as one block.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace wood3d::anatomy {

// Ridge pixels with the same disc side by side along a row, and such runs
// stacked in consecutive rows: a block of centres [xa, xb] x [ya, yb] whose
// discs are painted as one shape (a straight wall's ridge is one block).
struct Block {
  int xa, xb, ya, yb, r2;
  float value;
  bool trusted;
  bool same_disc(const Block& o) const { return xb == o.xb && r2 == o.r2 && trusted == o.trusted; }
};

// The float map has this many columns more than it samples: the spans are
// raised four pixels at a time.
constexpr int kSpanPad = 3;

// Paints blocks as they close, trusted ones raising `lt` (CV_32F, kSpanPad
// columns more) to their value, the others `untrusted` (CV_8U) to 1; a
// block stays open while the next row has a run of the same disc starting
// at the same x. Runs are added row by row, each row ended by end_row.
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
  void paint(const Block& b);
  cv::Mat& lt_;
  cv::Mat& untrusted_;
  int shift_;  // painted pixels: every (1 << shift_)-th
  std::vector<int> slot_;  // per x: the open block starting there, or -1
  std::vector<Block> open_;
};

}  // namespace wood3d::anatomy
