// SPDX-License-Identifier: AGPL-3.0-or-later
#include "anatomy_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/image_io.h"

namespace wood3d::cli {
namespace {

constexpr int kPanelW = 480, kPanelH = 240, kMargin = 44;
const cv::Scalar kInk(40, 40, 40), kLine(165, 110, 59), kFrame(170, 170, 170);

std::string label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// One panel: the frame, the title, the y range at the left and the x range below.
cv::Rect panel(cv::Mat& img, cv::Point at, const std::string& title, double lo, double hi, double x_max, int width = kPanelW) {
  const cv::Rect plot(at.x + kMargin, at.y + 28, width - kMargin - 12, kPanelH - 28 - 24);
  cv::rectangle(img, plot, kFrame, 1);
  cv::putText(img, title, {at.x + kMargin, at.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kInk, 1, cv::LINE_AA);
  cv::putText(img, label(hi), {at.x + 2, plot.y + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(img, label(lo), {at.x + 2, plot.y + plot.height}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(img, "0", {plot.x, plot.y + plot.height + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1, cv::LINE_AA);
  cv::putText(img, label(x_max), {plot.x + plot.width - 24, plot.y + plot.height + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.35, kInk, 1,
              cv::LINE_AA);
  return plot;
}

Status write(const std::filesystem::path& path, const cv::Mat& img) {
  ImageU8 out;
  out.reset(img.cols, img.rows, 3, 0);
  for (int y = 0; y < img.rows; ++y) std::copy_n(img.ptr<std::uint8_t>(y), img.cols * 3, out.row(y));
  return pipeline::write_png(path, out);
}

}  // namespace

Status write_series_plot(const std::filesystem::path& path, const std::vector<PlotSeries>& series) {
  const int rows = static_cast<int>((series.size() + 1) / 2);
  cv::Mat img(std::max(1, rows) * kPanelH, 2 * kPanelW, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t k = 0; k < series.size(); ++k) {
    const std::vector<double>& v = series[k].values;
    double lo = INFINITY, hi = -INFINITY;
    for (double x : v)
      if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
    if (!std::isfinite(lo)) lo = 0, hi = 1;
    if (hi - lo < 1e-12) lo -= 0.5 * std::max(std::fabs(lo), 1e-3), hi += 0.5 * std::max(std::fabs(hi), 1e-3);
    const double x_max = std::max<double>(1, static_cast<double>(v.size()) - 1);
    const cv::Rect p = panel(img, {static_cast<int>(k % 2) * kPanelW, static_cast<int>(k / 2) * kPanelH}, series[k].title, lo, hi, x_max);
    std::vector<cv::Point> run;
    auto flush = [&] {
      if (run.size() == 1) cv::circle(img, run[0], 2, kLine, cv::FILLED, cv::LINE_AA);
      if (run.size() > 1) cv::polylines(img, std::vector<std::vector<cv::Point>>{run}, false, kLine, 2, cv::LINE_AA);
      run.clear();
    };
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) { flush(); continue; }
      run.emplace_back(static_cast<int>(std::lround(p.x + static_cast<double>(i) / x_max * p.width)),
                       static_cast<int>(std::lround(p.y + p.height * (1 - (v[i] - lo) / (hi - lo)))));
    }
    flush();
  }
  return write(path, img);
}

// The histogram's fine bins (the thickness map's steps) grouped into about
// kBars bars: the values a voxel grid allows are sparse at that resolution,
// which would draw a comb.
Status write_histogram_plot(const std::filesystem::path& path, const std::string& title, const anatomy::Histogram& h) {
  constexpr std::size_t kBars = 80;
  const std::size_t group = std::max<std::size_t>(1, (h.counts.size() + kBars - 1) / kBars);
  std::vector<std::uint64_t> bars((h.counts.size() + group - 1) / group, 0);
  for (std::size_t k = 0; k < h.counts.size(); ++k) bars[k / group] += h.counts[k];
  const double bar_um = h.bin_um * static_cast<double>(group);
  std::uint64_t top = 1;
  for (std::uint64_t c : bars) top = std::max(top, c);
  cv::Mat img(kPanelH, 2 * kPanelW, CV_8UC3, cv::Scalar(255, 255, 255));
  const double x_max = std::max(1.0, static_cast<double>(bars.size()) * bar_um);
  const cv::Rect p = panel(img, {0, 0}, title + ", bars of " + label(bar_um) + " um", 0, static_cast<double>(top), x_max, 2 * kPanelW);
  for (std::size_t k = 0; k < bars.size(); ++k) {
    const int x0 = static_cast<int>(p.x + static_cast<double>(k) * bar_um / x_max * p.width);
    const int x1 = static_cast<int>(p.x + static_cast<double>(k + 1) * bar_um / x_max * p.width);
    const int y = static_cast<int>(p.y + p.height * (1 - static_cast<double>(bars[k]) / static_cast<double>(top)));
    cv::rectangle(img, {x0, y}, {std::max(x0, x1 - 2), p.y + p.height}, kLine, cv::FILLED);
  }
  return write(path, img);
}

}  // namespace wood3d::cli
