// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>

#include "wood3d/base/file_util.h"
#include "wood3d/base/png.h"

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

Status write_png(const std::filesystem::path& path, const ImageU8& image, PngCompression compression) {
  Result<std::vector<std::uint8_t>> bytes = encode_png_fast(image, compression);
  if (!bytes.is_ok()) return bytes.status().with_context(path.string());
  return write_file_atomically(path, *bytes);
}

namespace {

constexpr std::size_t kMaxTiffPages = 100000;

std::uint32_t be(const std::uint8_t* p, int n) {
  std::uint32_t v = 0;
  for (int i = 0; i < n; ++i) v = v << 8 | p[i];
  return v;
}
std::uint32_t le(const std::uint8_t* p, int n) {
  std::uint32_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = v << 8 | p[i];
  return v;
}

// JPEG: the first start-of-frame marker (SOF0..SOF15 but DHT, JPG, DAC).
std::optional<ImageSize> jpeg_size(const std::string& b) {
  const auto* u = reinterpret_cast<const std::uint8_t*>(b.data());
  std::size_t at = 2;
  while (at + 9 < b.size()) {
    if (u[at] != 0xFF) return std::nullopt;
    const std::uint8_t marker = u[at + 1];
    if (marker == 0xFF) { ++at; continue; }
    const std::uint32_t length = be(u + at + 2, 2);
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
      return ImageSize{be(u + at + 7, 2), be(u + at + 5, 2)};
    at += 2 + length;
  }
  return std::nullopt;
}

// TIFF: tags 256 (width) and 257 (height) of every IFD (page), following
// the chain of IFD offsets through the file.
Result<std::vector<ImageSize>> tiff_pages(int fd, std::uint64_t file_size, bool little, const std::filesystem::path& path) {
  auto num = [&](const std::uint8_t* p, int n) { return little ? le(p, n) : be(p, n); };
  auto damaged = [&](const std::string& why) { return Status(ErrorCode::kCorrupt, path.string() + ": TIFF " + why); };
  std::uint8_t head[8];
  if (::pread(fd, head, 8, 0) != 8) return damaged("header is truncated");
  std::vector<ImageSize> pages;
  std::uint64_t ifd = num(head + 4, 4);
  while (ifd != 0) {
    if (pages.size() >= kMaxTiffPages) return damaged("has more than " + std::to_string(kMaxTiffPages) + " pages (or its IFDs loop)");
    std::uint8_t count_bytes[2];
    if (ifd + 2 > file_size || ::pread(fd, count_bytes, 2, static_cast<off_t>(ifd)) != 2) return damaged("IFD outside the file");
    const std::uint32_t entries = num(count_bytes, 2);
    std::vector<std::uint8_t> table(12 * std::size_t{entries} + 4);
    if (::pread(fd, table.data(), table.size(), static_cast<off_t>(ifd + 2)) != static_cast<ssize_t>(table.size()))
      return damaged("IFD is truncated");
    ImageSize size;
    for (std::uint32_t k = 0; k < entries; ++k) {
      const std::uint8_t* e = table.data() + 12 * k;
      const std::uint32_t tag = num(e, 2), type = num(e + 2, 2);
      const std::uint32_t value = type == 3 ? num(e + 8, 2) : num(e + 8, 4);
      if (tag == 256) size.width = value;
      if (tag == 257) size.height = value;
    }
    if (size.width == 0 || size.height == 0) return damaged("page " + std::to_string(pages.size()) + " has no width and height");
    pages.push_back(size);
    const std::uint64_t next = num(table.data() + 12 * std::size_t{entries}, 4);
    if (next != 0 && next <= ifd) return damaged("IFD chain points backwards (a loop)");
    ifd = next;
  }
  if (pages.empty()) return damaged("has no page");
  return pages;
}

bool is_tiff(const std::string& b) {
  return b.size() >= 8 && (b.compare(0, 4, std::string("II*\0", 4)) == 0 || b.compare(0, 4, std::string("MM\0*", 4)) == 0);
}

}  // namespace

Result<std::vector<ImageSize>> read_image_sizes(const std::filesystem::path& path) {
  Result<OpenedFile> file = open_regular_file(path);
  if (!file.is_ok()) return file.status();
  // Headers are at the start; JPEG's frame header may follow large EXIF data.
  std::string b(static_cast<std::size_t>(std::min<std::uint64_t>(file->size, 1 << 20)), '\0');
  const ssize_t n = ::pread(file->fd.get(), b.data(), b.size(), 0);
  if (n < 0) return errno_status("read", path, errno);
  b.resize(static_cast<std::size_t>(n));
  const auto* u = reinterpret_cast<const std::uint8_t*>(b.data());
  if (is_tiff(b)) return tiff_pages(file->fd.get(), file->size, b[0] == 'I', path);
  std::optional<ImageSize> size;
  if (b.size() >= 24 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 && b.compare(12, 4, "IHDR") == 0)
    size = ImageSize{be(u + 16, 4), be(u + 20, 4)};
  else if (b.size() >= 4 && u[0] == 0xFF && u[1] == 0xD8)
    size = jpeg_size(b);
  else if (b.size() >= 26 && b.compare(0, 2, "BM") == 0)  // height is negative for top-down rows
    size = ImageSize{le(u + 18, 4), static_cast<std::uint64_t>(std::abs(static_cast<std::int64_t>(static_cast<std::int32_t>(le(u + 22, 4)))))};
  else
    return Status(ErrorCode::kCorrupt, path.string() + ": not a readable image (not PNG, JPEG, BMP or TIFF)");
  if (!size) return Status(ErrorCode::kCorrupt, path.string() + ": the image header is damaged (no width and height found)");
  return std::vector<ImageSize>{*size};
}

Result<ImageU8> read_image(const std::filesystem::path& path, int channels, std::uint64_t max_pixels, int page) {
  if (channels != 1 && channels != 3) return invalid_argument("read_image: channels must be 1 or 3");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return not_found(path.string() + ": no such file");
  // Decided from the header: a small file can declare a huge image.
  Result<std::vector<ImageSize>> sizes = read_image_sizes(path);
  if (!sizes.is_ok()) return sizes.status();
  if (page < 0 || static_cast<std::size_t>(page) >= sizes->size())
    return invalid_argument(path.string() + ": no page " + std::to_string(page) + " (it has " + std::to_string(sizes->size()) + ")");
  const ImageSize& size = (*sizes)[static_cast<std::size_t>(page)];
  if (size.width * size.height > max_pixels)
    return invalid_argument(path.string() + (sizes->size() > 1 ? " page " + std::to_string(page) : std::string()) +
                            ": the header declares " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                            " pixels, more than the " + std::to_string(max_pixels) + " allowed (--max-pixels)");
  const int flags = cv::IMREAD_ANYDEPTH | (channels == 3 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  cv::Mat m;
  try {
    if (sizes->size() == 1) {
      m = cv::imread(path.string(), flags);
    } else {
      std::vector<cv::Mat> one;
      if (cv::imreadmulti(path.string(), one, page, 1, flags) && one.size() == 1) m = one[0];
    }
  } catch (const cv::Exception&) {
    return Status(ErrorCode::kCorrupt, path.string() + ": not a readable image (the decoder failed)");
  }
  if (m.empty()) return Status(ErrorCode::kCorrupt, path.string() + ": not a readable image (corrupt or unsupported format)");
  try {
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    else if (m.depth() != CV_8U) return Status(ErrorCode::kCorrupt, path.string() + ": unsupported pixel depth");
    if (channels == 3) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
  } catch (const cv::Exception&) {
    return Status(ErrorCode::kCorrupt, path.string() + ": cannot convert the decoded pixels");
  }
  ImageU8 out(m.cols, m.rows, channels);
  for (int y = 0; y < m.rows; ++y) std::memcpy(out.row(y), m.ptr(y), out.row_bytes());
  return out;
}

}  // namespace wood3d::pipeline
