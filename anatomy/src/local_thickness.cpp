// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/local_thickness.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "disc_painter.h"
#include "disc_tables.h"

namespace wood3d::anatomy {
namespace {

// The loops over whole rows that GCC vectorises, built twice on x86-64:
// for the baseline (SSE2) and for AVX2 (x86-64-v3), the one run chosen
// when the program loads (an ifunc). On the machine of docs/anatomy.md's
// figures AVX2 takes ~1 ms off a section's local thickness.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define WOOD3D_ROW_LOOP __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define WOOD3D_ROW_LOOP
#endif

// Distances are searched up to this many pixels: a disc wider than twice
// it (240 µm at 0.47 µm) is not a cell wall, and is treated as leaving the
// image (not measured).
constexpr int kMaxReach = 256;
constexpr int kFar2 = (kMaxReach + 1) * (kMaxReach + 1);

// Three consecutive rows of a distance map padded by a pixel on both sides:
// the neighbours of x are at x - 1 and x + 1, those of row y in rows y - 1
// and y + 1, with no test for the edges.
template <typename T>
struct Rows3 {
  const T *up, *mid, *down;
};

// The rows of a distance map kept three at a time, y - 1 to y + 1 (all
// that the ridge test reads), each padded by a pixel on both sides with
// `border`, a row outside the image being all border: the map itself
// (5 MB) would be written out to memory and read back.
template <typename T>
class RowRing {
 public:
  void reset(int w, T border) {
    w_ = w, border_ = border;
    rows_.assign(static_cast<std::size_t>(3 * (w + 2)), border);
  }
  // Row y >= -1 (its slot holds y - 3 until written).
  T* row(int y) { return rows_.data() + static_cast<std::size_t>((y + 3) % 3 * (w_ + 2) + 1); }
  void set_outside(int y) { std::fill(row(y), row(y) + w_, border_); }
  Rows3<T> around(int y) { return {row(y - 1), row(y), row(y + 1)}; }

 private:
  int w_ = 0;
  T border_{};
  std::vector<T> rows_;
};

// Distance in pixels along each column to the nearest pixel where `zero` is
// nonzero, kFar beyond kMaxReach (or with none in the column): a sweep up
// the columns (the nearest below or at) over the whole map, then one down,
// a row at a time (`column_down`: row y from the finished row y - 1),
// which the distance's row pass takes in turn while the row is in cache.
// Raw pointers that do not alias, so that the loops vectorise without a
// run-time overlap test.
constexpr std::uint16_t kFar = kMaxReach + 1;
WOOD3D_ROW_LOOP void column_up(const cv::Mat& zero, cv::Mat& g) {
  const int w = zero.cols, h = zero.rows;
  if (h == 0) return;
  const auto up = [w](const std::uint8_t* __restrict z, const std::uint16_t* __restrict below, std::uint16_t* __restrict row) {
    // A product, not `z[x] ? 0 : ...`, which GCC 12 does not vectorise.
    for (int x = 0; x < w; ++x) row[x] = static_cast<std::uint16_t>((z[x] == 0) * std::min(below[x] + 1, int{kFar}));
  };
  const std::vector<std::uint16_t> far(static_cast<std::size_t>(w), kFar - 1);  // below the last row: "far"
  up(zero.ptr<std::uint8_t>(h - 1), far.data(), g.ptr<std::uint16_t>(h - 1));
  for (int y = h - 2; y >= 0; --y) up(zero.ptr<std::uint8_t>(y), g.ptr<std::uint16_t>(y + 1), g.ptr<std::uint16_t>(y));
}
WOOD3D_ROW_LOOP void column_down(const std::uint16_t* __restrict above, std::uint16_t* __restrict row, int w) {
  for (int x = 0; x < w; ++x) row[x] = std::min<std::uint16_t>(row[x], above[x] + 1);
}
void column_distance(const cv::Mat& zero, cv::Mat& g) {
  column_up(zero, g);
  for (int y = 1; y < zero.rows; ++y) column_down(g.ptr<std::uint16_t>(y - 1), g.ptr<std::uint16_t>(y), zero.cols);
}

// Along one row: best[x] = min over k of k^2 + min(sq[x - k], sq[x + k]),
// from the squared column distances `sq` (padded with kFar2 by kRowPad on
// the left and kRowPad + kChunk on the right). Pixels whose `best`
// starts at 0 stay 0. The row is taken kChunk pixels at a time, across the
// chunk for each k (a loop the compiler vectorises, where one pixel at a
// time is a chain of dependent minima), and only as far as the chunk's
// largest best so far: further k cannot lower it (walls are thin, so the
// search is short; one far pixel costs its chunk, not its row). Floats,
// since SSE2 has a float minimum and no 32-bit integer one; every value is
// an integer below 2^24, so exact. `best` has room for whole chunks.
constexpr int kChunk = 16;
constexpr int kRowPad = kMaxReach + 4;  // the last steps end at most 2 past kMaxReach
// One step k across a chunk; returns whether its best is then above t
// anywhere (a count, which vectorises where a float maximum does not
// without -ffast-math; in the same pass, as reading the chunk again costs
// about what a step does).
bool step_above(float* __restrict b, const float* __restrict s, int k, float t) {
  const float kk = static_cast<float>(k * k);
  int n = 0;
  for (int i = 0; i < kChunk; ++i) {
    b[i] = std::min(b[i], kk + std::min(s[i - k], s[i + k]));
    n += b[i] > t;
  }
  return n != 0;
}
WOOD3D_ROW_LOOP void row_distance(const float* sq, int w, float* best) {
  for (int x0 = 0; x0 < w; x0 += kChunk) {
    float* b = best + x0;
    const float* s = sq + x0;
    // After step k, k + 1 is needed where best > (k + 1)^2; tested every
    // third step (every step or every second: 1-3 % slower; the first three
    // always, as testing before any costs more in mispredictions than the
    // lumen chunks it spares).
    for (int k = 1;; k += 3) {
      step_above(b, s, k, 0);
      step_above(b, s, k + 1, 0);
      if (!step_above(b, s, k + 2, static_cast<float>((k + 3) * (k + 3)))) break;
    }
  }
}

// The squared column distances of a row (kFar squared is kFar2), and the
// best distances to start from: those, 0 where `in` is 0 (when not null).
WOOD3D_ROW_LOOP void start_row(const std::uint16_t* g, const std::uint8_t* in, int w, float* __restrict sq, float* __restrict best) {
  for (int x = 0; x < w; ++x) sq[x] = static_cast<float>(g[x] * g[x]);
  if (in == nullptr) std::copy(sq, sq + w, best);
  else
    for (int x = 0; x < w; ++x) best[x] = sq[x] * static_cast<float>(std::min<int>(in[x], 1));  // a product vectorises, a ?: not
}

// A row's squared distances as integers and their roots.
WOOD3D_ROW_LOOP void store_row(const float* __restrict best, int w, int* __restrict d2, float* __restrict d) {
  for (int x = 0; x < w; ++x) {
    d2[x] = static_cast<int>(best[x]);
    d[x] = std::sqrt(best[x]);
  }
}

// Squared Euclidean distance from every pixel centre to the nearest pixel
// where `zero` is nonzero (none outside the image), exact up to kMaxReach
// and kFar2 beyond: the column distances first, then along each row.
// Only where `region` is nonzero (everywhere when it is empty); 0 elsewhere.
// Into `d2` and its square root into `d`, a row at a time from the top,
// calling `row_done(y)` after each (the ridge test of row y - 1 then has
// its three rows). `g`, `padded` and `best` are working buffers.
template <typename F>
void squared_distance(const cv::Mat& zero, const cv::Mat& region, cv::Mat& g, std::vector<float>& padded,
                      std::vector<float>& best, RowRing<int>& d2, RowRing<float>& d, F row_done) {
  const int w = zero.cols, h = zero.rows;
  g.create(h, w, CV_16U);
  column_up(zero, g);
  padded.assign(static_cast<std::size_t>(w + 2 * kRowPad + kChunk), static_cast<float>(kFar2));
  best.assign(static_cast<std::size_t>((w + kChunk - 1) / kChunk * kChunk), 0.0f);
  float* sq = padded.data() + kRowPad;
  for (int y = 0; y < h; ++y) {
    std::uint16_t* gr = g.ptr<std::uint16_t>(y);
    if (y > 0) column_down(g.ptr<std::uint16_t>(y - 1), gr, w);
    const std::uint8_t* in = region.empty() ? nullptr : region.ptr<std::uint8_t>(y);
    start_row(gr, in, w, sq, best.data());
    row_distance(sq, w, best.data());
    store_row(best.data(), w, d2.row(y), d.row(y));
    row_done(y);
  }
}

int edge2(int x, int y, cv::Size size) {
  const int e = std::min(std::min(y + 1, size.height - y), std::min(x + 1, size.width - x));
  return e * e;
}

// Whether a neighbour's disc holds every pixel centre of the disc at x
// (squared radii padded with 0: no disc). Always inlined: GCC 12 left it a
// call in ridge_row's loop (0.2 ms a section).
[[gnu::always_inline]] inline bool held_by_neighbour(const HeldTable& held, const Rows3<int>& d2, int x) {
  const HeldTable::Min& m = held.at(d2.mid[x]);
  const int side = std::max(std::max(d2.up[x], d2.down[x]), std::max(d2.mid[x - 1], d2.mid[x + 1]));
  const int diag = std::max(std::max(d2.up[x - 1], d2.up[x + 1]), std::max(d2.down[x - 1], d2.down[x + 1]));
  return (side >= m.side) | (diag >= m.diag);
}

// The continuous test over a row (a neighbour n holds q's disc when
// d(n) >= d(q) + |n - q|): 1 where no neighbour's disc holds the pixel's
// and it is wall, as straight-line arithmetic the compiler vectorises (the
// distances padded with kNone: no disc). The largest neighbour minus the
// step is the largest of the differences (rounding is monotone), exactly.
constexpr float kNone = -static_cast<float>(kFar);
// `keep` (null: all) masks it to the pixels where it is nonzero. Raw
// pointers that do not alias, or the loop is not vectorised.
WOOD3D_ROW_LOOP void continuous_ridge_row(const int* __restrict d2, const float* __restrict u, const float* __restrict c,
                                          const float* __restrict b, const std::uint8_t* __restrict keep, int w,
                                          std::uint8_t* __restrict out) {
  constexpr float kSlack = 1e-3f, kDiag = 1.41421356f;
  for (int x = 0; x < w; ++x) {
    const float side = std::max(std::max(c[x - 1], c[x + 1]), std::max(u[x], b[x])) - 1;
    const float diag = std::max(std::max(u[x - 1], u[x + 1]), std::max(b[x - 1], b[x + 1])) - kDiag;
    const float limit = c[x] - kSlack;
    out[x] = static_cast<std::uint8_t>((d2[x] > 0) & (side < limit) & (diag < limit));
  }
  if (keep != nullptr)
    for (int x = 0; x < w; ++x) out[x] &= static_cast<std::uint8_t>(keep[x] != 0);
}
void continuous_ridge(const Rows3<int>& d2, const Rows3<float>& d, const std::uint8_t* keep, int w, std::uint8_t* out) {
  continuous_ridge_row(d2.mid, d.up, d.mid, d.down, keep, w, out);
}

// Ridge pixels of row y among the pixels where `keep` is nonzero (all when
// it is null): a disc that no neighbour's disc holds. First the continuous
// test on the whole row, then for the few that pass, below HeldTable::kHeld,
// the test on the discs' pixel centres. Their x in increasing order at the
// start of `ridge` (of the row's width); returns how many. `pass` is a
// working buffer of the row's width.
std::size_t ridge_row(const Rows3<int>& r2, const Rows3<float>& d, int w, const std::uint8_t* keep,
                      std::vector<std::uint8_t>& pass, std::vector<int>& ridge) {
  static const HeldTable held;
  std::uint8_t* out = pass.data();  // not pass[x] in the loop: a byte store may alias the vector's pointer
  continuous_ridge(r2, d, keep, w, out);
  // Eight at a time, and every pixel of a word with a survivor (kept when
  // it passed and no neighbour holds it): a loop over only the set bytes
  // mispredicts its count at nearly every word.
  std::size_t n = 0;
  const int whole = w / 8 * 8;
  for (int x0 = 0; x0 < whole; x0 += 8) {
    std::uint64_t word = 0;
    std::memcpy(&word, out + x0, 8);
    if (word == 0) continue;
    for (int x = x0; x < x0 + 8; ++x) {
      ridge[n] = x;
      n += out[x] & !held_by_neighbour(held, r2, x);
    }
  }
  for (int x = whole; x < w; ++x) {
    ridge[n] = x;
    n += out[x] & !held_by_neighbour(held, r2, x);
  }
  return n;
}

// Whether the disc of squared radius r2 at (x, y) holds the centre of an
// uncovered pixel, from the squared column distances to the uncovered
// pixels of row y (`void2`, padded with kFar2 by kMaxReach on both sides)
// and their minimum per kVoidBlock pixels (`block_min`, kFar2 past the
// row): a disc whose blocks are all at least r2 away reaches none, without
// the search (most discs, far from the coverage's edge).
constexpr int kVoidBlock = 16;
[[gnu::always_inline]] inline bool reaches_void(const int* void2, const int* block_min, int x, int r2) {
  const int reach = disc_table().reach(r2);
  int column = kFar2;  // a lower bound of the distance: the nearest in a column
  for (int b = std::max(0, x - reach) / kVoidBlock; b <= (x + reach) / kVoidBlock; ++b) column = std::min(column, block_min[b]);
  if (column >= r2) return false;
  int nearest = kFar2;
  for (int dx = -reach; dx <= reach; ++dx) nearest = std::min(nearest, dx * dx + void2[x + dx]);  // a minimum, not an early exit: it vectorises
  return nearest < r2;
}

// Buffers of the size of a section, kept between calls on a thread:
// allocating them afresh costs more than filling them (page faults).
struct Scratch {
  int shift = 0;  // painted pixels: every (1 << shift)-th
  cv::Mat lumen, region, uncovered, g, gv, untrusted, canvas;
  RowRing<int> d2;  // the squared distance, 0 outside: no disc
  RowRing<float> d;  // its root, kNone outside
  std::vector<float> padded, best;
  std::vector<int> void2, void_min, ridge;
  std::vector<std::uint8_t> pass, inside;
};

// Discs centred outside the coverage are untrusted by definition: only
// those of the uncovered pixels within kBand of it (the band) are taken,
// since a deeper disc reaches no further into the coverage (the distance to
// the nearest lumen grows no faster than the depth; up to a pixel's
// rounding).
constexpr int kBand = 2;

// The pixels whose distance is needed: the covered ones and the band.
void partial_coverage(const cv::Mat& coverage, Scratch& k) {
  cv::compare(coverage, 0, k.uncovered, cv::CMP_EQ);
  cv::dilate(coverage, k.region, cv::getStructuringElement(cv::MORPH_RECT, {2 * kBand + 1, 2 * kBand + 1}));
  k.gv.create(coverage.size(), CV_16U);
  column_distance(k.uncovered, k.gv);
}

// Drops from the ridge of row y (`ridge`, `inside` of its first n) the
// trusted discs whose sampled centres a neighbour's disc holds (a tainted
// one is kept: its taint may reach a centre the neighbour's does not hold);
// returns how many are left.
std::size_t drop_sample_held(const Rows3<int>& d2, int y, int shift, std::vector<int>& ridge, std::vector<std::uint8_t>& inside,
                             std::size_t n) {
  const SampleHeldTable* table = sample_held_table(shift);
  if (table == nullptr) return n;
  const int* rows[3] = {d2.up, d2.mid, d2.down};
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int x = ridge[i];
    const int* min = inside[i] ? table->at(d2.mid[x], x, y) : nullptr;
    bool held = false;
    if (min != nullptr)
      for (int o = 0; o < 8; ++o)
        held |= rows[SampleHeldTable::kOffsets[o][1] + 1][x + SampleHeldTable::kOffsets[o][0]] >= min[o];
    if (held) continue;
    ridge[kept] = x, inside[kept] = inside[i], ++kept;
  }
  return kept;
}

// The discs of row y's ridge pixels (with a partial `coverage`, those of
// its band too) to `painter`, runs of the same disc as one; the distance
// rows in `k` known down to row y + 1.
void paint_row(Scratch& k, const cv::Mat& coverage, int y, BlockPainter& painter) {
  const bool partial = !coverage.empty();
  const int w = k.lumen.cols;
  // The ridge of the covered pixels and the band: a band disc that a
  // neighbour's holds is held by a tainted disc (one holding the band
  // pixel's own, uncovered centre), and adds nothing.
  const std::uint8_t* cov = partial ? coverage.ptr<std::uint8_t>(y) : nullptr;
  const std::size_t ridges = ridge_row(k.d2.around(y), k.d.around(y), w, partial ? k.region.ptr<std::uint8_t>(y) : nullptr, k.pass, k.ridge);
  const int* r2 = k.d2.row(y);
  const float* dr = k.d.row(y);
  int* void2 = k.void2.data() + kMaxReach + 1;
  if (partial) {
    const std::uint16_t* gv = k.gv.ptr<std::uint16_t>(y);
    for (int x = 0; x < w; ++x) void2[x] = gv[x] * gv[x];
    for (int x0 = 0; x0 < w; x0 += kVoidBlock)
      k.void_min[static_cast<std::size_t>(x0 / kVoidBlock)] = *std::min_element(void2 + x0, void2 + std::min(w, x0 + kVoidBlock));
  }
  // Whether each ridge disc lies inside the image and the coverage, once.
  const std::vector<int>& ridge = k.ridge;
  std::uint8_t* in = k.inside.data();
  const int* void_min = k.void_min.data();
  for (std::size_t i = 0; i < ridges; ++i) {
    const int x = ridge[i];
    in[i] = r2[x] <= edge2(x, y, k.lumen.size()) && !(partial && (cov[x] == 0 || reaches_void(void2, void_min, x, r2[x])));
  }
  const std::size_t kept = drop_sample_held(k.d2.around(y), y, k.shift, k.ridge, k.inside, ridges);
  for (std::size_t i = 0; i < kept;) {
    const int x = ridge[i];
    const bool trusted = in[i] && r2[x] < kFar2;
    std::size_t j = i + 1;  // past the run of the same disc
    while (j < kept && ridge[j] == ridge[j - 1] + 1 && r2[ridge[j]] == r2[x] && in[j] == in[i]) ++j;
    painter.add({x, ridge[j - 1], y, y, std::min(r2[x], kFar2), 2 * dr[x] - 1, trusted}, y);
    i = j;
  }
  painter.end_row(y);
}

}  // namespace

void local_thickness(const cv::Mat& wall, const cv::Mat& coverage, int stride, cv::Mat& lt) {
  thread_local Scratch k;
  // The wall goes on outside the coverage: only lumen pixels are at distance 0.
  cv::compare(wall, 0, k.lumen, cv::CMP_EQ);
  const bool partial = !coverage.empty() && cv::countNonZero(coverage) < static_cast<int>(coverage.total());
  if (partial) {
    partial_coverage(coverage, k);
    k.lumen.setTo(0, k.uncovered);
  }
  int shift = 0;
  while ((2 << shift) <= std::clamp(stride, 1, 16)) ++shift;
  stride = 1 << shift;
  k.shift = shift;
  const cv::Size sampled((wall.cols + stride - 1) / stride, (wall.rows + stride - 1) / stride);
  k.canvas.create(sampled.height, sampled.width + kSpanPad, CV_32F);  // painted, then measured into lt
  k.canvas.setTo(0);
  k.untrusted.create(sampled, CV_8U);  // inside a disc that leaves the coverage
  k.untrusted.setTo(0);
  k.pass.resize(static_cast<std::size_t>(wall.cols));
  k.ridge.resize(static_cast<std::size_t>(wall.cols));
  k.inside.resize(static_cast<std::size_t>(wall.cols));
  k.void2.assign(static_cast<std::size_t>(wall.cols + 2 * kMaxReach + 2), kFar2);
  k.void_min.assign(static_cast<std::size_t>((wall.cols + kMaxReach) / kVoidBlock + 2), kFar2);
  k.d2.reset(wall.cols, 0);
  k.d.reset(wall.cols, kNone);
  BlockPainter painter(k.canvas, k.untrusted, shift, wall.cols);
  // Each row's ridge as soon as the distances of the row below are known.
  squared_distance(k.lumen, partial ? k.region : cv::Mat(), k.g, k.padded, k.best, k.d2, k.d, [&](int y) {
    if (y > 0) paint_row(k, partial ? coverage : cv::Mat(), y - 1, painter);
  });
  if (wall.rows > 0) {  // the last row, below it none
    k.d2.set_outside(wall.rows);
    k.d.set_outside(wall.rows);
    paint_row(k, partial ? coverage : cv::Mat(), wall.rows - 1, painter);
  }
  painter.finish();
  // Measured: wall pixels inside the coverage that no untrusted disc holds.
  lt.create(sampled, CV_32F);
  for (int y = 0; y < sampled.height; ++y) {
    float* out = lt.ptr<float>(y);
    std::copy_n(k.canvas.ptr<float>(y), sampled.width, out);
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
