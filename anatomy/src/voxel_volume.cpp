// SPDX-License-Identifier: AGPL-3.0-or-later
// Sections binned into the slices of a voxel volume.
#include <string>

#include <opencv2/core.hpp>

#include "wood3d/anatomy/volume_measures.h"

namespace wood3d::anatomy {

Status append_binned_section(VoxelVolume& v, const cv::Mat& wall, const cv::Mat& coverage, int bin) {
  if (bin < 1) return invalid_argument("bin " + std::to_string(bin) + ": must be at least 1");
  if (wall.type() != CV_8UC1 || (!coverage.empty() && (coverage.type() != CV_8UC1 || coverage.size() != wall.size())))
    return invalid_argument("binning: the wall and coverage must be CV_8UC1 of one size");
  const int w = (wall.cols + bin - 1) / bin, h = (wall.rows + bin - 1) / bin;
  if (v.depth == 0) v.width = w, v.height = h;
  if (w != v.width || h != v.height)
    return invalid_argument("section binned to " + std::to_string(w) + "x" + std::to_string(h) + ", the slices before are " +
                            std::to_string(v.width) + "x" + std::to_string(v.height));
  // Counts per bin x bin block (edge blocks are partial: compared with their own pixel count).
  cv::Mat wall_count(h, w, CV_32S, cv::Scalar(0)), void_count(h, w, CV_32S, cv::Scalar(0)), all(h, w, CV_32S, cv::Scalar(0));
  for (int y = 0; y < wall.rows; ++y) {
    const std::uint8_t* wr = wall.ptr<std::uint8_t>(y);
    const std::uint8_t* cr = coverage.empty() ? nullptr : coverage.ptr<std::uint8_t>(y);
    int* wc = wall_count.ptr<int>(y / bin);
    int* vc = void_count.ptr<int>(y / bin);
    int* ac = all.ptr<int>(y / bin);
    for (int x = 0; x < wall.cols; ++x) {
      const bool in = cr == nullptr || cr[x] != 0;
      wc[x / bin] += in && wr[x] != 0;
      vc[x / bin] += !in;
      ac[x / bin] += 1;
    }
  }
  const std::size_t base = v.voxels.size();
  v.voxels.resize(base + static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int n = all.at<int>(y, x), vo = void_count.at<int>(y, x), wa = wall_count.at<int>(y, x);
      std::uint8_t label = kLumenVoxel;
      if (2 * vo >= n) label = kVoidVoxel;
      else if (2 * wa >= n - vo) label = kWallVoxel;
      v.voxels[base + static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] = label;
    }
  ++v.depth;
  return Status::ok();
}

}  // namespace wood3d::anatomy
