// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A camera through libcamera 0.0.3, held at fixed settings for still capture.
//
// configure(): a StillCapture stream at the requested size exactly, in a
// packed 8-bit RGB format (BGR888: bytes R G B; RGB888 and XRGB8888 are
// reordered), buffers allocated and mapped once.
// Controls on every request: AeEnable = false, ExposureTime, AnalogueGain,
// AwbEnable = false with fixed ColourGains, Saturation, Brightness (0..100 %
// mapped onto libcamera's -1..1, 50 % = 0), and FrameDurationLimits long
// enough that the exposure is not clipped. Each frame's settings are read
// back from the request's metadata into FrameMetadata::applied: the session
// refuses a frame whose applied exposure or gain differ from the request
// (the first frames after start often do) and captures again.
// Gamma, black and white level are not libcamera 0.0.3 controls: they are
// applied here in software, and recorded in applied_in_software.
//
// Only the controls the camera has are set; the settings of the others are
// declared in FrameMetadata::not_applied_by_device. Every request is queued
// at start (drivers such as vimc stream only with two buffers queued) and
// again when its frame has been read; capture() returns the first frame
// whose exposure began after the call, the older ones counted in
// FrameMetadata::stale_skipped; the sequence is the buffer's own.
//
// libcamera runs its own threads: completed requests are handed over under
// a mutex. The CameraManager, the camera (acquired), the allocator and the
// mappings have one owner each: this object.
// Thread-safety: one caller thread.
#include <memory>
#include <string>

#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"

namespace wood3d::hal::libcamera_backend {

class LibcameraCamera final : public Camera {
 public:
  // `id`: a libcamera camera id, or "" for the first camera. kNotFound when
  // there is none.
  static Result<std::unique_ptr<LibcameraCamera>> open(const std::string& id, Clock& clock);
  ~LibcameraCamera() override;
  std::string name() const override;

 protected:
  Status do_configure(const CameraSettings& settings) override;
  Status do_start() override;
  void do_stop() override;
  Result<Frame> do_capture(Nanos timeout) override;

 private:
  struct Impl;
  explicit LibcameraCamera(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace wood3d::hal::libcamera_backend
