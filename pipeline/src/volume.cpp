// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/volume.h"

#include <string>
#include <utility>

namespace wood3d::pipeline {

Volume::Volume(int width, int height, Spacing spacing) : width_(width), height_(height), spacing_(spacing) {}

Status Volume::append(const cv::Mat& mask) {
  if (width_ <= 0 || height_ <= 0)
    return failed_precondition("volume: slice size " + std::to_string(width_) + "x" + std::to_string(height_) +
                               " cannot hold any voxel");
  if (mask.empty() || mask.type() != CV_8UC1)
    return invalid_argument("volume: a slice must be a non-empty 8-bit single-channel mask");
  if (mask.cols != width_ || mask.rows != height_)
    return invalid_argument("volume: slice is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                            ", the volume is " + std::to_string(width_) + "x" + std::to_string(height_));
  const std::size_t w = static_cast<std::size_t>(width_);
  std::vector<std::uint8_t>& slice = slices_.emplace_back(slice_bytes());
  std::uint8_t* out = slice.data();
  // Row by row: the mask may be a view into a larger image (not continuous).
  for (int y = 0; y < height_; ++y, out += w) {
    const std::uint8_t* in = mask.ptr<std::uint8_t>(y);
    for (std::size_t x = 0; x < w; ++x) out[x] = in[x] != 0 ? 1 : 0;
  }
  ++depth_;
  return Status::ok();
}

Status Volume::repeat_last() {
  if (slices_.empty()) return failed_precondition("volume: no slice to repeat yet");
  std::vector<std::uint8_t> copy = slices_.back();  // copied first: the push may reallocate what it reads
  slices_.push_back(std::move(copy));
  ++depth_;
  return Status::ok();
}

std::vector<std::uint8_t> Volume::labels() const {
  std::vector<std::uint8_t> all;
  all.reserve(bytes());
  for (const auto& s : slices_) all.insert(all.end(), s.begin(), s.end());
  return all;
}

}  // namespace wood3d::pipeline
