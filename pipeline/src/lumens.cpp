// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/lumens.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace wood3d::pipeline {

LumenTracker::Outcome LumenTracker::track(const cv::Mat& mask, bool with_contours) {
  Outcome out;
  cv::Mat lumen = mask == 0;
  cv::Mat components;
  // Components without OpenCV's statistics (which cost four times the
  // labelling itself), then area and centroid in one pass of our own.
  const int n = cv::connectedComponents(lumen, components, 4, CV_32S);
  std::vector<int> area(static_cast<std::size_t>(n), 0);
  std::vector<double> sum_x(static_cast<std::size_t>(n), 0.0), sum_y(static_cast<std::size_t>(n), 0.0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* c = components.ptr<int>(y);
    for (int x = 0; x < mask.cols; ++x) {
      const auto k = static_cast<std::size_t>(c[x]);
      if (k == 0) continue;
      ++area[k];
      sum_x[k] += x;
      sum_y[k] += y;
    }
  }

  // Component -> tracked id.
  std::vector<int> id(static_cast<std::size_t>(n), 0);
  std::vector<char> taken;
  for (int c = 1; c < n; ++c) {
    const auto k = static_cast<std::size_t>(c);
    int prev = 0;
    if (!previous_.empty()) {
      const int x = std::clamp(static_cast<int>(std::lround(sum_x[k] / area[k])), 0, mask.cols - 1);
      const int y = std::clamp(static_cast<int>(std::lround(sum_y[k] / area[k])), 0, mask.rows - 1);
      prev = previous_.at<int>(y, x);
    }
    if (prev > 0 && static_cast<std::size_t>(prev) < previous_area_.size()) {
      const int pa = previous_area_[static_cast<std::size_t>(prev)];
      if (taken.size() <= static_cast<std::size_t>(prev)) taken.resize(static_cast<std::size_t>(prev) + 1, 0);
      // Comparable size (a lumen changes slowly along the fibre) and not claimed yet.
      if (pa > 0 && area[k] < 2 * pa + 20 && 2 * area[k] + 20 > pa && !taken[static_cast<std::size_t>(prev)]) {
        id[k] = prev;
        taken[static_cast<std::size_t>(prev)] = 1;
        ++out.kept;
        continue;
      }
    }
    id[k] = next_id_++;
    ++out.born;
  }

  out.labels.create(mask.size(), CV_32S);
  for (int y = 0; y < mask.rows; ++y) {
    const int* src = components.ptr<int>(y);
    int* dst = out.labels.ptr<int>(y);
    for (int x = 0; x < mask.cols; ++x) dst[x] = id[static_cast<std::size_t>(src[x])];
  }
  previous_area_.assign(static_cast<std::size_t>(next_id_), 0);
  for (int c = 1; c < n; ++c) previous_area_[static_cast<std::size_t>(id[static_cast<std::size_t>(c)])] = area[static_cast<std::size_t>(c)];
  previous_ = out.labels;

  if (with_contours) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(lumen, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    out.contours.reserve(contours.size());
    for (auto& c : contours) {
      LumenContour lc;
      lc.label = out.labels.at<int>(c.front());
      lc.area_px = std::fabs(cv::contourArea(c));
      lc.points = std::move(c);
      out.contours.push_back(std::move(lc));
    }
  }
  return out;
}

}  // namespace wood3d::pipeline
