// SPDX-License-Identifier: AGPL-3.0-or-later
#include "render_helpers.h"

#include <opencv2/imgproc.hpp>

namespace wood3d::testing {

std::vector<Lumen> find_lumens(const ImageU8& labels) {
  cv::Mat lumen = mat(labels) == 0;
  cv::Mat ids, stats, centroids;
  const int n = cv::connectedComponentsWithStats(lumen, ids, stats, centroids, 4, CV_32S);
  std::vector<Lumen> out;
  for (int i = 1; i < n; ++i) {
    Lumen l;
    l.x0 = stats.at<int>(i, cv::CC_STAT_LEFT);
    l.y0 = stats.at<int>(i, cv::CC_STAT_TOP);
    l.w = stats.at<int>(i, cv::CC_STAT_WIDTH);
    l.h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    l.area = stats.at<int>(i, cv::CC_STAT_AREA);
    l.cx = centroids.at<double>(i, 0);
    l.cy = centroids.at<double>(i, 1);
    l.touches_border = l.x0 == 0 || l.y0 == 0 || l.x0 + l.w == labels.width || l.y0 + l.h == labels.height;
    out.push_back(l);
  }
  return out;
}

}  // namespace wood3d::testing
