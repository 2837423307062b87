// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The PNG encoder for what wood3d writes: 8-bit RGB or grey images
// (sections, masks, previews), losslessly, fast enough for the station to
// persist a section within a capture cycle.
// OpenCV's encoder (libpng with adaptive filtering) takes 77-103 ms for a
// 1280x1024 section here; this one picks the filter itself (Sub: a section
// is smooth along its rows) and lets zlib do Huffman coding only, which
// costs about a third of that and compresses nearly as well on noisy
// images (docs/benchmarks.md). kStored skips compression entirely. kRuns is
// for images of a few large uniform regions, such as a section's coverage
// (255 covered, 0 not), which Huffman coding alone cannot take below one bit
// a pixel (1280x1024: 166 KB): the Up filter (most rows are then zeros) and
// zlib's run-length matching take it to 3.3 KB in 8 ms (BM_EncodeCoveragePng).
//
// Thread-safety: a free function, reentrant.
#include <cstdint>
#include <vector>

#include "wood3d/base/image.h"
#include "wood3d/base/status.h"

namespace wood3d {

enum class PngCompression { kFast, kStored, kRuns };

Result<std::vector<std::uint8_t>> encode_png_fast(const ImageU8& image, PngCompression compression);

// CRC-32 (the PNG/zlib polynomial) of a buffer: the manifest's checksum.
std::uint32_t crc32_of(const std::uint8_t* data, std::size_t size);

}  // namespace wood3d
