// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A V4L2 capture device (a UVC microscope camera, or vivid) held at fixed
// settings, through raw ioctls and mmap streaming.
//
// configure(): the format (RGB24 preferred, else YUYV, else MJPEG, at the
// requested size exactly), then the controls: exposure_auto = manual,
// exposure_absolute in 100 µs units, autogain = 0, gain, gamma, saturation
// (relative to the control's default as 1.0), brightness (percent of its
// range), white_balance_temperature_auto = 0; each control read back after
// it is set. What the device lacks goes to FrameMetadata::not_applied_by_device
// (so does the gain when auto gain stays on, and the exposure when the
// driver's frame interval is shorter), what it rounds or clamps is in
// FrameMetadata::applied (and a control held at the step nearest the
// request in FrameMetadata::on_control_step). The frame interval is the shortest the driver
// lists that is at least the exposure, read back after it is set.
// capture(): poll() with the timeout, VIDIOC_DQBUF; frames whose exposure
// started before the call (filled while the station waited) are queued
// again and counted in FrameMetadata::stale_skipped; a buffer flagged
// V4L2_BUF_FLAG_ERROR is refused (kCorrupt); the driver's sequence number is
// the frame's; the buffer is converted to RGB8 and queued again.
//
// Every descriptor and mapping has one owner (this object).
// Thread-safety: one thread.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"

namespace wood3d::hal::v4l2 {

class V4l2Camera final : public Camera {
 public:
  // Opens the device; kNotFound when it is not there, kDevice when it is not
  // a streaming capture device.
  static Result<std::unique_ptr<V4l2Camera>> open(const std::string& path, Clock& clock);
  ~V4l2Camera() override;
  std::string name() const override { return "v4l2:" + path_; }

 protected:
  Status do_configure(const CameraSettings& settings) override;
  Status do_start() override;
  void do_stop() override;
  Result<Frame> do_capture(Nanos timeout) override;

 private:
  V4l2Camera(int fd, std::string path, Clock& clock) : fd_(fd), path_(std::move(path)), clock_(clock) {}
  struct Buffer {
    void* data = nullptr;
    std::size_t length = 0;
  };
  Status ioctl_or(unsigned long request, void* arg, const std::string& what) const;
  Status set_controls(const CameraSettings& s);
  void unmap_all();

  int fd_;
  std::string path_;
  Clock& clock_;
  std::uint32_t pixel_format_ = 0;
  std::uint32_t bytes_per_line_ = 0;
  std::int64_t frame_interval_us_ = 0;  // as the driver set it; 0: unknown (exposure then not checked against it)
  int width_ = 0, height_ = 0;
  std::vector<Buffer> buffers_;
  CameraSettings applied_{};
  SettingSet not_applied_;
  SettingSet on_step_;  // held at the control step nearest the request
  bool streaming_ = false;
};

}  // namespace wood3d::hal::v4l2
