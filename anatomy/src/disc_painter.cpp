// SPDX-License-Identifier: AGPL-3.0-or-later
#include "disc_painter.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <type_traits>

#include <opencv2/core.hpp>

#include "disc_tables.h"

namespace wood3d::anatomy {
namespace {

// row[x] = max(row[x], v) for x in [x0, x1], four at a time: most spans of
// a sampled map (stride 4 or 8) are 1-5 pixels, where a loop's count
// mispredicts. The row has room for three more; they are kept (the values
// are not negative: a lane off the span takes the maximum with 0).
void raise_span(float* row, int x0, int x1, float v) {
  using F4 = float __attribute__((vector_size(16)));
  using I4 = std::int32_t __attribute__((vector_size(16)));
  const I4 lane = {0, 1, 2, 3};
  const I4 value = std::bit_cast<I4>(F4{v, v, v, v});
  for (int x = x0; x <= x1; x += 4) {
    F4 old;
    std::memcpy(&old, row + x, sizeof old);
    const I4 raised = value & (lane < (x1 - x + 1));
    const I4 keep = old > std::bit_cast<F4>(raised);
    const I4 out = (std::bit_cast<I4>(old) & keep) | (raised & ~keep);
    std::memcpy(row + x, &out, sizeof out);
  }
}

// Raises `m` to `value` at the pixel centres strictly inside some disc of
// squared radius b.r2 centred in the block: row y is dy = its distance from
// [ya, yb] off the nearest centre row, and reaches `half(dy)` beyond [xa, xb].
// `m` holds every stride-th pixel of every stride-th row: m(Y, X) is pixel
// (stride X, stride Y); a float map has kSpanPad columns more.
template <typename T>
void paint_block(cv::Mat& m, int shift, const Block& b, T value) {
  constexpr int kPad = std::is_same_v<T, float> ? kSpanPad : 0;
  const DiscTable& table = disc_table();
  const int stride = 1 << shift, up = stride - 1;
  const int* halves = b.r2 < DiscTable::kTable ? table.halves(b.r2) : nullptr;
  const int reach = table.reach(b.r2);
  const auto half = [&](int dy) { return halves ? halves[dy] : below_root(b.r2 - dy * dy); };
  const auto span = [&](int y, int h) {
    const int x0 = (std::max(0, b.xa - h) + up) >> shift;
    const int x1 = std::min(m.cols - 1 - kPad, (b.xb + h) >> shift);
    T* row = m.ptr<T>(y >> shift);
    if constexpr (kPad > 0) raise_span(row, x0, x1, value);
    else
      for (int x = x0; x <= x1; ++x) row[x] = std::max(row[x], value);
  };
  const int y0 = std::max(0, b.ya - reach), y1 = std::min((m.rows << shift) - 1, b.yb + reach);
  // Above the centre rows, along them (the same span: one half-width), below.
  int y = (y0 + up) >> shift << shift;
  for (; y < b.ya && y <= y1; y += stride) span(y, half(b.ya - y));
  for (; y <= b.yb && y <= y1; y += stride) span(y, reach);
  for (; y <= y1; y += stride) span(y, half(y - b.yb));
}

}  // namespace

void BlockPainter::paint(const Block& b) {
  if (b.trusted) paint_block(lt_, shift_, b, b.value);
  else paint_block(untrusted_, shift_, b, std::uint8_t{1});
}

}  // namespace wood3d::anatomy
