// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/v4l2/v4l2_mapping.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace wood3d::hal::v4l2 {
namespace {

// Clamps to the range and snaps to the step grid that starts at minimum.
std::int32_t fit(double v, const ControlRange& r, bool* clamped) {
  const double lo = r.minimum, hi = r.maximum;
  *clamped = v < lo || v > hi;
  v = std::clamp(v, lo, hi);
  const double step = std::max(1, r.step);
  const double snapped = lo + std::round((v - lo) / step) * step;
  return static_cast<std::int32_t>(std::min(snapped, hi));
}

std::uint8_t clamp8(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

Status check_buffer(std::size_t size, int width, int height, std::size_t stride, std::size_t min_stride, const char* what) {
  if (width <= 0 || height <= 0) return invalid_argument(std::string(what) + ": bad size " + std::to_string(width) + "x" + std::to_string(height));
  if (stride < min_stride)
    return invalid_argument(std::string(what) + ": bytes per line " + std::to_string(stride) + " < " + std::to_string(min_stride));
  if (size < stride * static_cast<std::size_t>(height - 1) + min_stride)
    return Status(ErrorCode::kCorrupt, std::string(what) + ": buffer of " + std::to_string(size) + " bytes is too short for " +
                                           std::to_string(width) + "x" + std::to_string(height));
  return Status::ok();
}

}  // namespace

Mapped map_exposure_us(std::int64_t exposure_us, const ControlRange& range) {
  Mapped m;
  m.value = fit(std::round(static_cast<double>(exposure_us) / 100.0), range, &m.clamped);
  m.applied = m.value * 100.0;
  return m;
}

Mapped map_factor(double factor, const ControlRange& range) {
  Mapped m;
  const double unity = range.default_value != 0 ? range.default_value : 1.0;
  m.value = fit(factor * unity, range, &m.clamped);
  m.applied = m.value / unity;
  return m;
}

Mapped map_percent(double percent, const ControlRange& range) {
  Mapped m;
  const double span = static_cast<double>(range.maximum) - range.minimum;
  m.value = fit(range.minimum + percent / 100.0 * span, range, &m.clamped);
  m.applied = span > 0 ? (m.value - range.minimum) / span * 100.0 : 0.0;
  return m;
}

Status yuyv_to_rgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t stride, ImageU8* out) {
  if (width % 2 != 0) return invalid_argument("YUYV: width " + std::to_string(width) + " is odd");
  WOOD3D_RETURN_IF_ERROR(check_buffer(size, width, height, stride, static_cast<std::size_t>(width) * 2, "YUYV"));
  out->reshape(width, height, 3);
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* s = data + static_cast<std::size_t>(y) * stride;
    std::uint8_t* d = out->row(y);
    for (int x = 0; x < width; x += 2, s += 4, d += 6) {
      // BT.601, limited range, in 8-bit fixed point (x256).
      const int u = s[1] - 128, v = s[3] - 128;
      const int ruv = 409 * v, guv = -100 * u - 208 * v, buv = 516 * u;
      for (int k = 0; k < 2; ++k) {
        const int c = 298 * (s[k * 2] - 16) + 128;
        d[k * 3 + 0] = clamp8((c + ruv) >> 8);
        d[k * 3 + 1] = clamp8((c + guv) >> 8);
        d[k * 3 + 2] = clamp8((c + buv) >> 8);
      }
    }
  }
  return Status::ok();
}

Status rgb24_to_rgb(const std::uint8_t* data, std::size_t size, int width, int height, std::size_t stride, ImageU8* out) {
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  WOOD3D_RETURN_IF_ERROR(check_buffer(size, width, height, stride, row, "RGB24"));
  out->reshape(width, height, 3);
  for (int y = 0; y < height; ++y) std::copy_n(data + static_cast<std::size_t>(y) * stride, row, out->row(y));
  return Status::ok();
}

}  // namespace wood3d::hal::v4l2
