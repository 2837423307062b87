// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Reading and writing images: the adapter around OpenCV's codecs. OpenCV
// exceptions stop here and come back as a Status naming the file.

#include <cstdint>
#include <filesystem>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/image.h"
#include "wood3d/base/png.h"
#include "wood3d/base/status.h"

namespace wood3d::pipeline {

// A cv::Mat header over the image's pixels (no copy). Channel order stays R,G,B.
cv::Mat as_mat(ImageU8& image);
cv::Mat as_mat(const ImageU8& image);  // do not write through it

// Writes a PNG durably (temporary name, fsync, rename), by base's encoder
// (wood3d/base/png.h: deterministic, a third of OpenCV's time; kRuns for
// images of a few uniform regions).
Status write_png(const std::filesystem::path& path, const ImageU8& image, PngCompression compression = PngCompression::kFast);

// The default most pixels an image may declare: 100 Mpx, five times the
// largest camera sensor wood3d drives.
inline constexpr std::uint64_t kDefaultMaxImagePixels = 100'000'000;

// Width and height as the file's header states them, read without decoding:
// one for PNG, JPEG and BMP, one per page for TIFF (a stack saved by Fiji or
// ImageJ as one multi-page file). kCorrupt for another format or a damaged
// header.
struct ImageSize {
  std::uint64_t width = 0, height = 0;
};
Result<std::vector<ImageSize>> read_image_sizes(const std::filesystem::path& path);

// Reads PNG, TIFF, JPEG or BMP; 8 or 16 bit (16 is scaled to 8); grey or
// colour. `channels` 3 -> RGB, 1 -> grey; `page` of a multi-page TIFF. An
// image whose header declares more than `max_pixels` is refused
// (kInvalidArgument) before it is decoded.
Result<ImageU8> read_image(const std::filesystem::path& path, int channels, std::uint64_t max_pixels = kDefaultMaxImagePixels,
                           int page = 0);

}  // namespace wood3d::pipeline
