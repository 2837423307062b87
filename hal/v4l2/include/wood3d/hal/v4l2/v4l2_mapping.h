// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The parts of the V4L2 backend that need no device: how the station's
// fixed settings become V4L2 control values, what they read back as, and
// the conversion of the pixel formats UVC cameras deliver to RGB8.
//
// Controls: V4L2_CID_EXPOSURE_ABSOLUTE counts 100 µs units, so 248640 µs is
// 2486 units, applied as 248600 µs (the rounding is recorded, not hidden).
// Gain, gamma, brightness and saturation are device-specific integer ranges
// (VIDIOC_QUERYCTRL gives min, max, step, default): the mapping takes the
// control's default as "unity" (gain 1.0, gamma 1.0, saturation 1.0) or
// spreads a percentage over the range (brightness), clamps to the range,
// snaps to the step, and maps the snapped value back so that the frame's
// metadata says what was really applied.
//
// Thread-safety: pure functions.
#include <cstddef>
#include <cstdint>

#include "wood3d/base/image.h"
#include "wood3d/base/status.h"

namespace wood3d::hal::v4l2 {

// One integer control as VIDIOC_QUERYCTRL describes it.
struct ControlRange {
  std::int32_t minimum = 0, maximum = 0, step = 1, default_value = 0;
};

struct Mapped {
  std::int32_t value = 0;  // what to set
  double applied = 0;      // what that value means, in the station's units
  bool clamped = false;    // the request was outside the control's range
};

// Exposure in µs to 100-µs units (nearest), within the control's range.
Mapped map_exposure_us(std::int64_t exposure_us, const ControlRange& range);
// A factor where the control's default is 1.0 (gain, gamma, saturation):
// value = default * factor, clamped and snapped to the step.
Mapped map_factor(double factor, const ControlRange& range);
// A percentage spread linearly over [minimum, maximum] (brightness).
Mapped map_percent(double percent, const ControlRange& range);

// YUYV 4:2:2 (Y0 U Y1 V), ITU-R BT.601 limited range, to RGB8. `stride` is
// the bytes per line the driver reports (bytesperline).
Status yuyv_to_rgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t stride, ImageU8* out);
// RGB24 with the driver's stride to a packed RGB8 image.
Status rgb24_to_rgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t stride, ImageU8* out);
// One MJPEG frame (a baseline JPEG; Huffman tables may be left out, as UVC
// cameras do) to RGB8 of the expected size; corrupt data is kCorrupt.
Status mjpeg_to_rgb(const std::uint8_t* data, std::size_t size, int width, int height, ImageU8* out);

}  // namespace wood3d::hal::v4l2
