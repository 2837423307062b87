// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/coverage.h"

#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace wood3d::anatomy {

cv::Mat section_coverage(const cv::Mat& wall, double pixel_um, double min_void_um2) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(wall == 0, labels, stats, centroids, 4, CV_32S);
  const double min_px = min_void_um2 / (pixel_um * pixel_um);
  std::vector<std::uint8_t> is_void(static_cast<std::size_t>(n), 0);
  bool any = false;
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool border = x == 0 || y == 0 || x + w == wall.cols || y + h == wall.rows;
    if (border && stats.at<int>(i, cv::CC_STAT_AREA) >= min_px) is_void[static_cast<std::size_t>(i)] = 1, any = true;
  }
  if (!any) return {};
  cv::Mat coverage(wall.size(), CV_8U);
  for (int y = 0; y < wall.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    std::uint8_t* c = coverage.ptr<std::uint8_t>(y);
    for (int x = 0; x < wall.cols; ++x) c[x] = is_void[static_cast<std::size_t>(l[x])] ? 0 : 255;
  }
  return coverage;
}

}  // namespace wood3d::anatomy
