// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/local_thickness.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

namespace wood3d::anatomy {
namespace {

// Distance from each pixel centre to the nearest centre outside the covered
// image (the image border counts as outside).
cv::Mat edge_distance(const cv::Mat& coverage, cv::Size size) {
  cv::Mat e(size, CV_32F);
  for (int y = 0; y < size.height; ++y) {
    float* row = e.ptr<float>(y);
    const int dy = std::min(y + 1, size.height - y);
    for (int x = 0; x < size.width; ++x) row[x] = static_cast<float>(std::min(dy, std::min(x + 1, size.width - x)));
  }
  if (coverage.empty() || cv::countNonZero(coverage) == size.area()) return e;
  cv::Mat covered = coverage != 0, d;
  cv::distanceTransform(covered, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return cv::min(e, d);
}

// q is on the ridge unless a neighbour's disc holds its disc.
bool on_ridge(const cv::Mat& dt, int x, int y) {
  constexpr float kSlack = 1e-3f;
  const float d = dt.at<float>(y, x);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      if (dx == 0 && dy == 0) continue;
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= dt.cols || ny >= dt.rows) continue;
      const float step = (dx != 0 && dy != 0) ? 1.41421356f : 1.0f;
      if (dt.at<float>(ny, nx) >= d + step - kSlack) return false;
    }
  return true;
}

// The largest integer h with h * h < n (n >= 1).
int below_root(int n) {
  int h = static_cast<int>(std::sqrt(static_cast<double>(n)));
  while (h * h >= n) --h;
  while ((h + 1) * (h + 1) < n) ++h;
  return h;
}

// Raises lt to `value` at the pixel centres strictly inside the disc of
// squared radius r2 (an integer: the distance transform's distances are
// roots of integers, so the test |p - q|^2 < r2 is exact).
template <typename T>
void paint_disc(cv::Mat& lt, int cx, int cy, int r2, T value) {
  const int reach = below_root(r2);
  for (int dy = -reach; dy <= reach; ++dy) {
    const int y = cy + dy;
    if (y < 0 || y >= lt.rows) continue;
    const int half = below_root(r2 - dy * dy);
    const int x0 = std::max(0, cx - half), x1 = std::min(lt.cols - 1, cx + half);
    T* row = lt.ptr<T>(y);
    for (int x = x0; x <= x1; ++x) row[x] = std::max(row[x], value);
  }
}

}  // namespace

cv::Mat local_thickness(const cv::Mat& wall, const cv::Mat& coverage) {
  cv::Mat solid = wall != 0;
  if (!coverage.empty()) solid.setTo(255, coverage == 0);
  cv::Mat dt;
  cv::distanceTransform(solid, dt, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  const cv::Mat edge = edge_distance(coverage, wall.size());
  cv::Mat lt = cv::Mat::zeros(wall.size(), CV_32F);
  cv::Mat untrusted = cv::Mat::zeros(wall.size(), CV_8U);  // inside a disc that leaves the coverage
  for (int y = 0; y < dt.rows; ++y) {
    const float* d = dt.ptr<float>(y);
    const float* e = edge.ptr<float>(y);
    for (int x = 0; x < dt.cols; ++x) {
      if (d[x] <= 0 || !on_ridge(dt, x, y)) continue;
      const int r2 = static_cast<int>(std::lround(static_cast<double>(d[x]) * d[x]));
      if (d[x] > e[x]) paint_disc(untrusted, x, y, r2, std::uint8_t{1});
      else paint_disc(lt, x, y, r2, 2 * d[x] - 1);
    }
  }
  lt.setTo(0, untrusted);
  lt.setTo(0, wall == 0);
  if (!coverage.empty()) lt.setTo(0, coverage == 0);
  return lt;
}

}  // namespace wood3d::anatomy
