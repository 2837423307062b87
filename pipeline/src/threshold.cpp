// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/threshold.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numeric>
#include <utility>

#include <opencv2/imgproc.hpp>

namespace wood3d::pipeline {

int otsu_split(const std::vector<double>& counts, const std::vector<double>& values) {
  const std::size_t bins = counts.size();
  double total = 0, sum_all = 0;
  for (std::size_t i = 0; i < bins; ++i) total += counts[i], sum_all += counts[i] * values[i];
  if (bins < 2 || total <= 0) return static_cast<int>(bins / 2);
  // sigma_b^2(t) = p1 p2 (mu1 - mu2)^2 with class 1 = bins 0..t (paper Eq. 6).
  double w1 = 0, sum1 = 0, best = -1;
  int best_t = static_cast<int>(bins / 2);
  for (std::size_t t = 0; t + 1 < bins; ++t) {
    w1 += counts[t];
    sum1 += counts[t] * values[t];
    const double w2 = total - w1;
    if (w1 <= 0 || w2 <= 0) continue;
    const double mu1 = sum1 / w1, mu2 = (sum_all - sum1) / w2;
    const double between = (w1 / total) * (w2 / total) * (mu1 - mu2) * (mu1 - mu2);
    if (between > best) best = between, best_t = static_cast<int>(t);
  }
  return best_t;
}

double otsu_threshold_from_histogram(const std::vector<double>& counts, double lo, double hi) {
  std::vector<double> index(counts.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = static_cast<double>(i);
  const int t = otsu_split(counts, index);
  return lo + (hi - lo) * (t + 1) / static_cast<double>(counts.size());
}

double otsu_threshold(const std::vector<float>& values, double lo, double hi, int bins) {
  std::vector<double> counts(static_cast<std::size_t>(bins), 0.0);
  const double scale = bins / (hi - lo);
  for (float v : values) {
    const int b = std::clamp(static_cast<int>((v - lo) * scale), 0, bins - 1);
    counts[static_cast<std::size_t>(b)] += 1;
  }
  return otsu_threshold_from_histogram(counts, lo, hi);
}

BinaryLimits binary_limits(const cv::Mat& density, std::optional<double> th1, std::optional<double> th2, double k) {
  BinaryLimits l;
  l.th1 = th1.value_or(0.0);
  if (th2) {
    l.th2 = *th2;
    return l;
  }
  // Mean and standard deviation of the intensity 1 - density (Eqs. 7-9).
  cv::Mat intensity = 1.0 - cv::min(density, 1.0);
  cv::Scalar mean, sd;
  cv::meanStdDev(intensity, mean, sd);
  l.th2 = mean[0] + k * sd[0];
  return l;
}

namespace {

constexpr double kDensityMax = 2.0;  // histogram range of the density (walls about 1)

std::vector<double> density_histogram(const cv::Mat& density, int bins) {
  std::vector<double> counts(static_cast<std::size_t>(bins), 0.0);
  const float scale = static_cast<float>(bins / kDensityMax);
  for (int y = 0; y < density.rows; y += 2) {  // every other row: plenty for 256 bins
    const float* d = density.ptr<float>(y);
    for (int x = 0; x < density.cols; ++x) {
      const int b = std::min(static_cast<int>(d[x] * scale), bins - 1);
      counts[static_cast<std::size_t>(std::max(b, 0))] += 1;
    }
  }
  return counts;
}

std::vector<double> bin_index(int bins) {
  std::vector<double> v(static_cast<std::size_t>(bins));
  for (int i = 0; i < bins; ++i) v[static_cast<std::size_t>(i)] = i;
  return v;
}

// The bin holding the median of bins lo..hi.
int median_bin(const std::vector<double>& counts, int lo, int hi) {
  double total = 0;
  for (int i = lo; i <= hi; ++i) total += counts[static_cast<std::size_t>(i)];
  double run = 0;
  for (int i = lo; i <= hi; ++i)
    if ((run += counts[static_cast<std::size_t>(i)]) >= 0.5 * total) return i;
  return hi;
}

}  // namespace

double Thresholder::own_threshold(const cv::Mat& density, double wall_od) const {
  switch (config_.method) {
    case ThresholdMethod::kOtsu: {
      constexpr int kBins = 512;
      const std::vector<double> counts = density_histogram(density, kBins);
      if (wall_od <= 0) {
        // The signal is linear in wall coverage: Otsu separates the classes,
        // and the boundary (a half-covered pixel) lies half way between the
        // classes' pure levels, their medians (edge pixels are a minority).
        const int split = otsu_split(counts, bin_index(kBins));
        const double lumen = (median_bin(counts, 0, split) + 0.5) * kDensityMax / kBins;
        const double wall = (median_bin(counts, split + 1, kBins - 1) + 0.5) * kDensityMax / kBins;
        return 0.5 * (lumen + wall);
      }
      // Bin values in linear transmission, decreasing with density; Otsu
      // only needs them monotone, so negate to keep them increasing.
      std::vector<double> values(kBins);
      for (int i = 0; i < kBins; ++i) values[static_cast<std::size_t>(i)] = -std::exp(-(i + 0.5) * kDensityMax / kBins * wall_od);
      const int split = otsu_split(counts, values);
      // As above, half way between the classes' pure levels, in transmission.
      const double lumen_t = -values[static_cast<std::size_t>(median_bin(counts, 0, split))];
      const double wall_t = -values[static_cast<std::size_t>(median_bin(counts, split + 1, kBins - 1))];
      const double mid = 0.5 * (lumen_t + wall_t);
      return -std::log(mid) / wall_od;
    }
    case ThresholdMethod::kBinary: return binary_limits(density, config_.th1, config_.th2, config_.k).th2;
    case ThresholdMethod::kSauvola: return config_.sauvola_k;
  }
  return 0.5;
}

cv::Mat Thresholder::apply_fixed(const cv::Mat& density, double threshold) const {
  cv::Mat mask;
  switch (config_.method) {
    case ThresholdMethod::kOtsu:
      cv::compare(density, threshold, mask, cv::CMP_GT);
      break;
    case ThresholdMethod::kBinary: {
      // Structure (wall) where th1 < intensity < th2, intensity = 1 - density.
      cv::Mat intensity = 1.0 - cv::min(density, 1.0);
      cv::Mat above, below;
      cv::compare(intensity, config_.th1.value_or(0.0), above, cv::CMP_GT);
      cv::compare(intensity, threshold, below, cv::CMP_LT);
      // Intensity 0 (fully stained) is structure too: Th1 = 0 is meant as "from black".
      if (!config_.th1) cv::compare(intensity, -1.0, above, cv::CMP_GT);
      cv::bitwise_and(above, below, mask);
      break;
    }
    case ThresholdMethod::kSauvola: {
      // T = m (1 + k (s / R - 1)) on the intensity scale, R = 0.5 (the
      // largest standard deviation of values in [0, 1]); wall below T.
      cv::Mat intensity = 1.0 - cv::min(density, 1.0);
      cv::Mat mean, sq, mean_sq;
      const cv::Size window(config_.sauvola_window, config_.sauvola_window);
      cv::boxFilter(intensity, mean, CV_32F, window);
      cv::boxFilter(intensity.mul(intensity), mean_sq, CV_32F, window);
      cv::Mat var = mean_sq - mean.mul(mean);
      cv::max(var, 0.0, var);
      cv::sqrt(var, sq);
      cv::Mat t = mean.mul(1.0 + threshold * (sq / 0.5 - 1.0));
      cv::compare(intensity, t, mask, cv::CMP_LT);
      break;
    }
  }
  clean_mask(mask, config_.cleanup_radius_px);
  return mask;
}

Thresholder::Outcome Thresholder::apply(const cv::Mat& density, double wall_od, bool remember) {
  Outcome out;
  out.raw = own_threshold(density, wall_od);
  double sum = out.raw;
  int n = 1;
  for (double h : history_) sum += h, ++n;
  out.smoothed = sum / n;
  if (remember) {
    history_.push_back(out.raw);
    while (static_cast<int>(history_.size()) > std::max(0, config_.smoothing_sections - 1)) history_.pop_front();
  }
  out.mask = apply_fixed(density, out.smoothed);
  return out;
}

void clean_mask(cv::Mat& mask, int radius) {
  if (radius <= 0) return;
  const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, disc);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, disc);
}

namespace {

// Pixel counts of a region by density (in 1/100), and how many of
// them another mask calls wall.
struct ShareHistogram {
  std::array<std::int64_t, 256> counts{};
  std::int64_t n = 0, walls = 0;

  // The cut c at which `density > c` covers as many pixels as `walls`.
  int matching_cut() const {
    std::int64_t above = n - counts[0];  // pixels with density > c, falling as c rises
    int best = 0;
    std::int64_t best_gap = std::llabs(above - walls);
    for (int c = 1; c < 255; ++c) {
      above -= counts[static_cast<std::size_t>(c)];
      const std::int64_t gap = std::llabs(above - walls);
      if (gap < best_gap) best = c, best_gap = gap;
    }
    return best;
  }
};

}  // namespace

// The wall share moves only slowly with the cut (edge pixels are a
// minority), so the match wants many pixels; but a tear or a fold must not
// move it: hence the tiles (threshold.h).
std::optional<int> cut_for_wall_share(const cv::Mat& density8, const cv::Mat& where, const cv::Mat& wall) {
  constexpr int kTiles = 4;
  std::vector<ShareHistogram> tiles;
  for (int ty = 0; ty < kTiles; ++ty)
    for (int tx = 0; tx < kTiles; ++tx) {
      const int x0 = density8.cols * tx / kTiles, x1 = density8.cols * (tx + 1) / kTiles;
      const int y0 = density8.rows * ty / kTiles, y1 = density8.rows * (ty + 1) / kTiles;
      ShareHistogram h;
      for (int y = y0; y < y1; y += 2) {  // every other row: plenty of pixels, half the time
        const std::uint8_t* d = density8.ptr<std::uint8_t>(y);
        const std::uint8_t* m = where.ptr<std::uint8_t>(y);
        const std::uint8_t* v = wall.ptr<std::uint8_t>(y);
        for (int x = x0; x < x1; ++x)
          if (m[x] != 0) {
            ++h.counts[d[x]];
            ++h.n;
            h.walls += v[x] != 0;
          }
      }
      if (8 * h.n >= static_cast<std::int64_t>(x1 - x0) * (y1 - y0)) tiles.push_back(h);  // mostly inside the overlap
    }
  if (tiles.size() < 4) return std::nullopt;
  std::vector<std::pair<int, std::size_t>> by_cut;
  for (std::size_t i = 0; i < tiles.size(); ++i) by_cut.emplace_back(tiles[i].matching_cut(), i);
  std::sort(by_cut.begin(), by_cut.end());
  const std::size_t drop = by_cut.size() / 4;
  ShareHistogram kept;
  for (std::size_t j = drop; j + drop < by_cut.size(); ++j) {
    const ShareHistogram& h = tiles[by_cut[j].second];
    for (std::size_t c = 0; c < h.counts.size(); ++c) kept.counts[c] += h.counts[c];
    kept.n += h.n;
    kept.walls += h.walls;
  }
  return kept.matching_cut();
}

}  // namespace wood3d::pipeline
