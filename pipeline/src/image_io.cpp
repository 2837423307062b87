// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstring>

#include "wood3d/base/file_util.h"

namespace wood3d::pipeline {

namespace {
int mat_type(int channels) { return channels == 3 ? CV_8UC3 : CV_8UC1; }
}  // namespace

cv::Mat as_mat(ImageU8& image) {
  return cv::Mat(image.height, image.width, mat_type(image.channels), image.pixels.data());
}

cv::Mat as_mat(const ImageU8& image) {
  return cv::Mat(image.height, image.width, mat_type(image.channels), const_cast<std::uint8_t*>(image.pixels.data()));
}

Result<std::vector<std::uint8_t>> encode_png(const ImageU8& image) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return invalid_argument("encode_png: need a non-empty grey or RGB image");
  try {
    cv::Mat view = as_mat(image);
    cv::Mat bgr;
    if (image.channels == 3) cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
    std::vector<std::uint8_t> bytes;
    // Level 1: sections are noisy and barely compress further, and the
    // station writes one per cut.
    const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 1};
    if (!cv::imencode(".png", image.channels == 3 ? bgr : view, bytes, params))
      return internal_error("encode_png: OpenCV refused the image");
    return bytes;
  } catch (const cv::Exception& e) {
    return internal_error(std::string("encode_png: ") + e.what());
  }
}

Status write_png(const std::filesystem::path& path, const ImageU8& image) {
  Result<std::vector<std::uint8_t>> bytes = encode_png(image);
  if (!bytes.is_ok()) return bytes.status().with_context(path.string());
  return write_file_atomically(path, *bytes);
}

Result<ImageU8> read_image(const std::filesystem::path& path, int channels) {
  if (channels != 1 && channels != 3) return invalid_argument("read_image: channels must be 1 or 3");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return not_found(path.string() + ": no such file");
  cv::Mat m;
  try {
    m = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | (channels == 3 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE));
  } catch (const cv::Exception& e) {
    return Status(ErrorCode::kCorrupt, path.string() + ": " + e.what());
  }
  if (m.empty()) return Status(ErrorCode::kCorrupt, path.string() + ": not a readable image (corrupt or unsupported format)");
  try {
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    else if (m.depth() != CV_8U) return Status(ErrorCode::kCorrupt, path.string() + ": unsupported pixel depth");
    if (channels == 3) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
  } catch (const cv::Exception& e) {
    return Status(ErrorCode::kCorrupt, path.string() + ": " + e.what());
  }
  ImageU8 out(m.cols, m.rows, channels);
  for (int y = 0; y < m.rows; ++y) std::memcpy(out.row(y), m.ptr(y), out.row_bytes());
  return out;
}

}  // namespace wood3d::pipeline
