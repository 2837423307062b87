// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/colour.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/threshold.h"

namespace wood3d::pipeline {
namespace {

constexpr int kShrink = 4;  // the flat field is estimated at 1/4 resolution
constexpr int kSampleStep = 4;

// -log(v) per 8-bit value, with 0 treated as half a count (the log of 0 is
// not a density any camera measured).
const std::array<float, 256>& neg_log_table() {
  static const std::array<float, 256> t = [] {
    std::array<float, 256> a{};
    for (int v = 0; v < 256; ++v) a[static_cast<std::size_t>(v)] = -std::log(std::max(0.5f, static_cast<float>(v)));
    return a;
  }();
  return t;
}

// The share of sampled pixels whose three channels all take the most common
// bright value of their channel. Sensor noise is independent per channel
// and spreads an unclipped lumen over several counts in each, so hardly any
// pixel hits all three modes at once; a clipped lumen sits exactly there
// (the sensor's well, through the ISP's fixed tone curve). The maximum
// would not do: the ISP's saturation pushes a wall edge's red above the
// white point.
double white_point_share(const cv::Mat& rgb) {
  std::array<std::array<int, 256>, 3> counts{};
  std::size_t n = 0;
  for (int y = 0; y < rgb.rows; y += kSampleStep) {
    const auto* p = rgb.ptr<cv::Vec3b>(y);
    for (int x = 0; x < rgb.cols; x += kSampleStep, ++n)
      for (int c = 0; c < 3; ++c) ++counts[static_cast<std::size_t>(c)][p[x][c]];
  }
  int mode[3] = {0, 0, 0};
  for (int c = 0; c < 3; ++c) {
    const auto& h = counts[static_cast<std::size_t>(c)];
    mode[c] = 128;
    for (int v = 129; v < 256; ++v)
      if (h[static_cast<std::size_t>(v)] > h[static_cast<std::size_t>(mode[c])]) mode[c] = v;
  }
  std::size_t at_mode = 0;
  for (int y = 0; y < rgb.rows; y += kSampleStep) {
    const auto* p = rgb.ptr<cv::Vec3b>(y);
    for (int x = 0; x < rgb.cols; x += kSampleStep)
      at_mode += p[x][0] == mode[0] && p[x][1] == mode[1] && p[x][2] == mode[2];
  }
  return n > 0 ? static_cast<double>(at_mode) / static_cast<double>(n) : 0.0;
}

}  // namespace

// The unstained light per channel: lumens are where the section is clear, and
// there is one within a few tens of µm of every pixel, so a local maximum
// over a window wider than a wall, smoothed, is the light field (lamp,
// white balance and vignetting together). Returned as log I0, CV_32FC3, at
// 1/kShrink resolution.
void ColourNormaliser::flat_field(const cv::Mat& rgb, cv::Mat* log_background) const {
  cv::Mat small, bright, smooth;
  cv::resize(rgb, small, cv::Size(rgb.cols / kShrink, rgb.rows / kShrink), 0, 0, cv::INTER_AREA);
  cv::dilate(small, bright, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(15, 15)));
  // Two box passes approximate a Gaussian of sigma ~6 at a cost that does
  // not grow with its width.
  cv::blur(bright, smooth, cv::Size(15, 15));
  cv::blur(smooth, smooth, cv::Size(15, 15));
  smooth.convertTo(*log_background, CV_32FC3);
  cv::max(*log_background, 1.0, *log_background);
  cv::log(*log_background, *log_background);
}

namespace {

using Od = std::array<float, 3>;

// Optical densities on a sparse grid: enough to find the stain direction
// and the wall level, at 1/16 of the cost.
std::vector<Od> sample_od(const cv::Mat& rgb, const cv::Mat& log_i0) {
  const auto& nlog = neg_log_table();
  std::vector<Od> od;
  od.reserve(static_cast<std::size_t>(rgb.rows / kSampleStep + 1) * static_cast<std::size_t>(rgb.cols / kSampleStep + 1));
  for (int y = 0; y < rgb.rows; y += kSampleStep) {
    const auto* p = rgb.ptr<cv::Vec3b>(y);
    const auto* b = log_i0.ptr<cv::Vec3f>(std::min(y / kShrink, log_i0.rows - 1));
    for (int x = 0; x < rgb.cols; x += kSampleStep) {
      const cv::Vec3f& l0 = b[std::min(x / kShrink, log_i0.cols - 1)];
      od.push_back({l0[0] + nlog[p[x][0]], l0[1] + nlog[p[x][1]], l0[2] + nlog[p[x][2]]});
    }
  }
  return od;
}

// The stain direction: the mean OD of the most absorbing quarter of the
// samples (walls), normalised; tracked across sections so that one bad
// section cannot swing it.
void track_stain(const std::vector<Od>& od, std::array<float, 3>& stain, bool& have_stain) {
  std::vector<float> total(od.size());
  for (std::size_t i = 0; i < od.size(); ++i) total[i] = od[i][0] + od[i][1] + od[i][2];
  std::vector<float> sorted = total;
  const std::size_t q = sorted.size() * 3 / 4;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(q), sorted.end());
  const float cut = sorted[q];
  double sum[3] = {0, 0, 0};
  for (std::size_t i = 0; i < od.size(); ++i)
    if (total[i] >= cut)
      for (int c = 0; c < 3; ++c) sum[c] += std::max(0.0f, od[i][static_cast<std::size_t>(c)]);
  const double norm = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
  if (norm > 0) {
    const double alpha = have_stain ? 0.2 : 1.0;
    double s[3];
    double n2 = 0;
    for (int c = 0; c < 3; ++c) {
      s[c] = (1 - alpha) * stain[static_cast<std::size_t>(c)] + alpha * sum[c] / norm;
      n2 += s[c] * s[c];
    }
    for (int c = 0; c < 3; ++c) stain[static_cast<std::size_t>(c)] = static_cast<float>(s[c] / std::sqrt(n2));
    have_stain = true;
  }
}

// The wall signal, linear in how much of the pixel is wall: per channel
// the linear transmission (I / I0)^(1/gamma) (walls and lumens mix
// linearly in light, not in encoded values or in their logarithms),
// weighted by the stain vector, then 1 - that, so lumens read 0. The
// flat field I0 is smooth, so its 1/4-resolution value serves the 4x4
// block: exponent applied there once per channel.
struct WallSignal {
  std::array<std::array<float, 256>, 3> linear{};
  cv::Mat gain;  // I0^(-1/gamma) per channel, in 255ths, at 1/kShrink resolution

  WallSignal(const cv::Mat& log_i0, const std::array<float, 3>& stain, double gamma) {
    const double inv_gamma = 1.0 / std::max(0.05, gamma);
    const float weight_sum = stain[0] + stain[1] + stain[2];
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < 256; ++v)
        linear[static_cast<std::size_t>(c)][static_cast<std::size_t>(v)] =
            stain[static_cast<std::size_t>(c)] / weight_sum * static_cast<float>(std::pow(v / 255.0, inv_gamma));
    // OpenCV's vectorised exp: a quarter of a million of them.
    log_i0.convertTo(gain, CV_32FC3, -inv_gamma, std::log(255.0) * inv_gamma);
    cv::exp(gain, gain);
  }
  float at(const cv::Vec3b& p, const cv::Vec3f& g) const {
    return 1.0f - (linear[0][p[0]] * g[0] + linear[1][p[1]] * g[1] + linear[2][p[2]] * g[2]);
  }
};

// The wall level: the median signal of the samples Otsu calls wall.
double wall_level(const cv::Mat& rgb, const WallSignal& signal, std::size_t expected_samples) {
  const cv::Mat& gain = signal.gain;
  std::vector<float> samples;
  samples.reserve(expected_samples);
  for (int y = 0; y < rgb.rows; y += kSampleStep) {
    const auto* p = rgb.ptr<cv::Vec3b>(y);
    const auto* g = gain.ptr<cv::Vec3f>(std::min(y / kShrink, gain.rows - 1));
    for (int x = 0; x < rgb.cols; x += kSampleStep) samples.push_back(signal.at(p[x], g[std::min(x / kShrink, gain.cols - 1)]));
  }
  const double split = otsu_threshold(samples, 0.0, 1.0, 256);
  std::vector<float> walls;
  walls.reserve(samples.size());
  for (float d : samples)
    if (d > split) walls.push_back(d);
  double level = 1.0;
  if (!walls.empty()) {
    std::nth_element(walls.begin(), walls.begin() + static_cast<std::ptrdiff_t>(walls.size() / 2), walls.end());
    level = std::max(1e-3f, walls[walls.size() / 2]);
  }
  return level;
}

// The signal of every pixel over the wall level: a typical wall reads 1.
void fill_density(const cv::Mat& rgb, const WallSignal& signal, double level, cv::Mat& density) {
  const cv::Mat& gain = signal.gain;
  const float inv = static_cast<float>(1.0 / level);
  density.create(rgb.size(), CV_32F);
  for (int y = 0; y < rgb.rows; ++y) {
    const auto* p = rgb.ptr<cv::Vec3b>(y);
    const auto* g = gain.ptr<cv::Vec3f>(std::min(y / kShrink, gain.rows - 1));
    auto* d = density.ptr<float>(y);
    // A gain serves kShrink pixels: fetched once per block, not per pixel.
    for (int x0 = 0; x0 < rgb.cols; x0 += kShrink) {
      const cv::Vec3f gb = g[std::min(x0 / kShrink, gain.cols - 1)];
      const int x1 = std::min(x0 + kShrink, rgb.cols);
      for (int x = x0; x < x1; ++x) d[x] = std::max(0.0f, signal.at(p[x], gb)) * inv;
    }
  }
}

}  // namespace

DensityImage ColourNormaliser::apply(const cv::Mat& rgb) {
  DensityImage out;
  if (mode_ == ColourMode::kGrey) {
    // The paper's conversion: plain grey, inverted so that walls read high.
    cv::Mat grey;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    grey.convertTo(out.density, CV_32F, -1.0 / 255.0, 1.0);
    out.wall_level = 1.0;
    return out;
  }
  cv::Mat log_i0;
  flat_field(rgb, &log_i0);
  const std::vector<Od> od = sample_od(rgb, log_i0);
  out.saturated_share = white_point_share(rgb);
  track_stain(od, stain_, have_stain_);
  const WallSignal signal(log_i0, stain_, gamma_);
  const double level = wall_level(rgb, signal, od.size());
  out.wall_level = level;
  out.wall_od = 0;
  out.log_background = log_i0;  // the signal is already linear: threshold it as it is
  fill_density(rgb, signal, level, out.density);
  return out;
}

}  // namespace wood3d::pipeline
