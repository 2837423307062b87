// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A plain 8-bit image buffer: interleaved channels, rows packed without
// padding. hal and sim exchange pixels through this type so that neither needs
// OpenCV in its public headers; pipeline code wraps it in a cv::Mat header
// without copying.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wood3d {

struct ImageU8 {
  int width = 0;
  int height = 0;
  int channels = 0;  // 1 (grey / label) or 3 (RGB, in that order)
  std::vector<std::uint8_t> pixels;

  ImageU8() = default;
  ImageU8(int w, int h, int c, std::uint8_t fill = 0)
      : width(w), height(h), channels(c),
        pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(c), fill) {}

  // Re-shapes in place, reusing the buffer when it is large enough (a station
  // renders or captures thousands of same-sized frames).
  void reset(int w, int h, int c, std::uint8_t fill) {
    width = w, height = h, channels = c;
    pixels.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(c), fill);
  }

  // The same, leaving the pixels as they are: for a caller that writes every one.
  void reshape(int w, int h, int c) {
    width = w, height = h, channels = c;
    pixels.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(c));
  }

  bool empty() const { return pixels.empty(); }
  std::size_t row_bytes() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(channels); }
  std::uint8_t* row(int y) { return pixels.data() + static_cast<std::size_t>(y) * row_bytes(); }
  const std::uint8_t* row(int y) const { return pixels.data() + static_cast<std::size_t>(y) * row_bytes(); }
  std::uint8_t& at(int x, int y, int c = 0) {
    return row(y)[static_cast<std::size_t>(x) * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)];
  }
  std::uint8_t at(int x, int y, int c = 0) const {
    return row(y)[static_cast<std::size_t>(x) * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)];
  }
  friend bool operator==(const ImageU8&, const ImageU8&) = default;
};

}  // namespace wood3d
