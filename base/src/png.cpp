// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/png.h"

#include <zlib.h>

#include <array>
#include <cstring>
#include <string>

namespace wood3d {
namespace {

void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 24));
  out.push_back(static_cast<std::uint8_t>(v >> 16));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}

// Appends a chunk: length, type, data, CRC of type and data.
void put_chunk(std::vector<std::uint8_t>& out, const char type[4], const std::uint8_t* data, std::size_t size) {
  put_u32(out, static_cast<std::uint32_t>(size));
  const std::size_t type_at = out.size();
  out.insert(out.end(), type, type + 4);
  if (size > 0) out.insert(out.end(), data, data + size);
  put_u32(out, crc32_of(out.data() + type_at, size + 4));
}

// zlib's stream, owned.
class Deflater {
 public:
  Deflater(int level, int strategy) { ok_ = deflateInit2(&z_, level, Z_DEFLATED, 15, 8, strategy) == Z_OK; }
  ~Deflater() {
    if (ok_) deflateEnd(&z_);
  }
  Deflater(const Deflater&) = delete;
  Deflater& operator=(const Deflater&) = delete;
  bool ok() const { return ok_; }
  z_stream& stream() { return z_; }

 private:
  z_stream z_{};
  bool ok_ = false;
};

}  // namespace

std::uint32_t crc32_of(const std::uint8_t* data, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths: feed large buffers in pieces.
  while (size > 0) {
    const auto piece = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    crc = crc32(crc, data, piece);
    data += piece;
    size -= piece;
  }
  return static_cast<std::uint32_t>(crc);
}

Result<std::vector<std::uint8_t>> encode_png_fast(const ImageU8& image, PngCompression compression) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return invalid_argument("PNG encoder: expected a non-empty grey or RGB image, got " + std::to_string(image.width) +
                            "x" + std::to_string(image.height) + "x" + std::to_string(image.channels));
  const std::size_t row = image.row_bytes();
  const int bpp = image.channels;

  // Filtered scanlines: a filter byte, then the row. Sub predicts each byte
  // from the same channel of the pixel to its left; kRuns uses Up below.
  std::vector<std::uint8_t> raw((row + 1) * static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* src = image.row(y);
    std::uint8_t* dst = raw.data() + (row + 1) * static_cast<std::size_t>(y);
    if (compression == PngCompression::kStored) {
      dst[0] = 0;  // None: nothing gained by predicting bytes that are not compressed
      std::memcpy(dst + 1, src, row);
      continue;
    }
    if (compression == PngCompression::kRuns && y > 0) {
      // Up: a few uniform regions make most rows their predecessor, all
      // zeros once filtered (the first row has none above: Sub).
      const std::uint8_t* above = image.row(y - 1);
      dst[0] = 2;
      for (std::size_t x = 0; x < row; ++x) dst[1 + x] = static_cast<std::uint8_t>(src[x] - above[x]);
      continue;
    }
    dst[0] = 1;
    std::memcpy(dst + 1, src, static_cast<std::size_t>(bpp));
    for (std::size_t x = static_cast<std::size_t>(bpp); x < row; ++x)
      dst[1 + x] = static_cast<std::uint8_t>(src[x] - src[x - static_cast<std::size_t>(bpp)]);
  }

  Deflater deflater(compression == PngCompression::kStored ? 0 : 1,
                    compression == PngCompression::kFast   ? Z_HUFFMAN_ONLY
                    : compression == PngCompression::kRuns ? Z_RLE
                                                           : Z_DEFAULT_STRATEGY);
  if (!deflater.ok()) return internal_error("PNG encoder: zlib would not initialise");
  z_stream& z = deflater.stream();
  std::vector<std::uint8_t> idat(deflateBound(&z, static_cast<uLong>(raw.size())));
  z.next_in = raw.data();
  z.avail_in = static_cast<uInt>(raw.size());
  z.next_out = idat.data();
  z.avail_out = static_cast<uInt>(idat.size());
  if (deflate(&z, Z_FINISH) != Z_STREAM_END) return internal_error("PNG encoder: zlib did not finish the stream");
  idat.resize(z.total_out);

  std::vector<std::uint8_t> out;
  out.reserve(idat.size() + 64);
  static constexpr std::array<std::uint8_t, 8> kSignature = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.insert(out.end(), kSignature.begin(), kSignature.end());
  std::vector<std::uint8_t> ihdr;
  put_u32(ihdr, static_cast<std::uint32_t>(image.width));
  put_u32(ihdr, static_cast<std::uint32_t>(image.height));
  ihdr.push_back(8);                           // bit depth
  ihdr.push_back(image.channels == 3 ? 2 : 0);  // colour type: truecolour or grey
  ihdr.push_back(0);                           // deflate
  ihdr.push_back(0);                           // adaptive filtering (per-row filter byte)
  ihdr.push_back(0);                           // no interlace
  put_chunk(out, "IHDR", ihdr.data(), ihdr.size());
  put_chunk(out, "IDAT", idat.data(), idat.size());
  put_chunk(out, "IEND", nullptr, 0);
  return out;
}

}  // namespace wood3d
