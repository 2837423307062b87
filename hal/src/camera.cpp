// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/camera.h"

#include <string>

namespace wood3d::hal {

Status Camera::configure(const CameraSettings& settings) {
  WOOD3D_RETURN_IF_ERROR(validate(settings));
  WOOD3D_RETURN_IF_ERROR(do_configure(settings).with_context("camera " + name()));
  requested_ = settings;
  configured_ = true;
  return Status::ok();
}

Status Camera::start() {
  if (!configured_) return failed_precondition("camera " + name() + ": start() before configure()");
  if (started_) return Status::ok();
  WOOD3D_RETURN_IF_ERROR(do_start().with_context("camera " + name()));
  started_ = true;
  return Status::ok();
}

void Camera::stop() {
  if (!started_) return;
  do_stop();
  started_ = false;
}

Status Camera::restart() {
  stop();
  return start();
}

Result<Frame> Camera::capture(Nanos timeout) {
  if (!started_) return failed_precondition("camera " + name() + ": capture() while not started");
  if (timeout <= Nanos::zero()) return invalid_argument("camera " + name() + ": capture timeout must be positive");
  Result<Frame> frame = do_capture(timeout);
  if (!frame.is_ok()) return frame.status().with_context("camera " + name());
  const ImageU8& rgb = frame->rgb;
  if (rgb.channels != 3 || rgb.width != requested_.width || rgb.height != requested_.height ||
      rgb.pixels.size() != rgb.row_bytes() * static_cast<std::size_t>(rgb.height)) {
    return device_error("camera " + name() + ": frame is " + std::to_string(rgb.width) + "x" +
                        std::to_string(rgb.height) + "x" + std::to_string(rgb.channels) + ", configured " +
                        std::to_string(requested_.width) + "x" + std::to_string(requested_.height) + "x3");
  }
  return frame;
}

}  // namespace wood3d::hal
