// SPDX-License-Identifier: AGPL-3.0-or-later
// MJPEG frames to RGB8 with libjpeg(-turbo). libjpeg reports errors by
// calling error_exit, which by default exits the process: ours longjmps back
// here instead. Nothing with a destructor lives between setjmp and the
// calls that may jump, so no C++ object is skipped; the decompressor is
// destroyed on every path.
#include <csetjmp>
#include <cstdio>
#include <string>

#include <jpeglib.h>

#include "wood3d/hal/v4l2/v4l2_mapping.h"

namespace wood3d::hal::v4l2 {

namespace {

struct ErrorManager {
  jpeg_error_mgr base;  // first: libjpeg sees a jpeg_error_mgr*
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void on_error(j_common_ptr info) {
  auto* err = reinterpret_cast<ErrorManager*>(info->err);
  (*info->err->format_message)(info, err->message);
  std::longjmp(err->jump, 1);
}

// libjpeg goes on after a warning ("premature end of data segment") with
// grey where the data ran out: the first warning's text is kept, and the
// frame is refused as corrupt.
void on_message(j_common_ptr info) {
  auto* err = reinterpret_cast<ErrorManager*>(info->err);
  (*info->err->format_message)(info, err->message);
}

// One decompressor, destroyed whatever happens.
struct Decompressor {
  jpeg_decompress_struct info{};
  ErrorManager err{};
  Decompressor() {
    info.err = jpeg_std_error(&err.base);
    err.base.error_exit = on_error;
    err.base.output_message = on_message;
  }
  ~Decompressor() { jpeg_destroy_decompress(&info); }
};

// The decoding itself: only C objects in here, so a longjmp skips nothing.
// Returns false with err.message set on a libjpeg error.
bool decode(Decompressor& d, const std::uint8_t* data, std::size_t size, int width, int height, ImageU8* out,
            std::string* why) {
  if (setjmp(d.err.jump) != 0) return false;
  jpeg_create_decompress(&d.info);
  jpeg_mem_src(&d.info, data, static_cast<unsigned long>(size));
  jpeg_read_header(&d.info, TRUE);
  // UVC cameras leave the Huffman tables out of MJPEG frames; libjpeg-turbo
  // then uses the standard ones (JPEG Annex K), which is what they mean.
  d.info.out_color_space = JCS_RGB;
  d.info.dct_method = JDCT_ISLOW;
  if (static_cast<int>(d.info.image_width) != width || static_cast<int>(d.info.image_height) != height) {
    *why = "MJPEG frame is " + std::to_string(d.info.image_width) + "x" + std::to_string(d.info.image_height) +
           ", the format says " + std::to_string(width) + "x" + std::to_string(height);
    return true;  // not a libjpeg error: reported by the caller
  }
  jpeg_start_decompress(&d.info);
  out->reshape(width, height, 3);
  while (d.info.output_scanline < d.info.output_height) {
    JSAMPROW row = out->row(static_cast<int>(d.info.output_scanline));
    jpeg_read_scanlines(&d.info, &row, 1);
  }
  jpeg_finish_decompress(&d.info);
  return true;
}

}  // namespace

Status mjpeg_to_rgb(const std::uint8_t* data, std::size_t size, int width, int height, ImageU8* out) {
  if (size < 4 || data[0] != 0xFF || data[1] != 0xD8) {
    return Status(ErrorCode::kCorrupt, "MJPEG: the frame (" + std::to_string(size) + " bytes) does not start with a JPEG SOI marker");
  }
  Decompressor d;
  std::string why;
  if (!decode(d, data, size, width, height, out, &why)) {
    return Status(ErrorCode::kCorrupt, std::string("MJPEG: ") + d.err.message);
  }
  if (!why.empty()) return Status(ErrorCode::kCorrupt, why);
  if (d.err.base.num_warnings > 0) return Status(ErrorCode::kCorrupt, std::string("MJPEG: corrupt frame: ") + d.err.message);
  return Status::ok();
}

}  // namespace wood3d::hal::v4l2
