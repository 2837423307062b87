// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/v4l2/v4l2_camera.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "wood3d/hal/v4l2/v4l2_mapping.h"

namespace wood3d::hal::v4l2 {
namespace {

Status errno_to(const std::string& what, int err) {
  const ErrorCode code = err == ENOENT || err == ENODEV ? ErrorCode::kNotFound
                         : err == EBUSY                ? ErrorCode::kUnavailable
                         : err == EINVAL               ? ErrorCode::kInvalidArgument
                                                       : ErrorCode::kDevice;
  return Status(code, what + ": " + std::strerror(err));
}

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do r = ::ioctl(fd, request, arg);
  while (r == -1 && errno == EINTR);
  return r;
}

// Sets one control and reads it back; false when the device has no such control.
Result<bool> set_control(int fd, const std::string& path, std::uint32_t id, std::int32_t value, std::int32_t* read_back) {
  v4l2_queryctrl q{};
  q.id = id;
  if (xioctl(fd, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) return false;
  v4l2_control c{id, value};
  if (xioctl(fd, VIDIOC_S_CTRL, &c) != 0) return errno_to(path + ": set control " + reinterpret_cast<const char*>(q.name), errno);
  v4l2_control g{id, 0};
  if (xioctl(fd, VIDIOC_G_CTRL, &g) != 0) return errno_to(path + ": read control " + reinterpret_cast<const char*>(q.name), errno);
  *read_back = g.value;
  return true;
}

// A control's range, or none when the device has no such control.
std::optional<ControlRange> control_range(int fd, std::uint32_t id) {
  v4l2_queryctrl q{};
  q.id = id;
  if (xioctl(fd, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) return std::nullopt;
  return ControlRange{q.minimum, q.maximum, q.step, q.default_value};
}

// A setting that is one V4L2 control: how our value maps onto the control's
// range, and how the value read back is stored in our units.
struct MappedControl {
  std::uint32_t id;
  Setting setting;
  Mapped (*map)(const CameraSettings&, const ControlRange&);
  void (*store)(CameraSettings&, std::int32_t, const ControlRange&);
};

const MappedControl kMappedControls[] = {
    {V4L2_CID_EXPOSURE_ABSOLUTE, Setting::kExposure,
     [](const CameraSettings& c, const ControlRange& r) { return map_exposure_us(c.exposure_us, r); },
     [](CameraSettings& c, std::int32_t v, const ControlRange&) { c.exposure_us = std::int64_t{v} * 100; }},
    {V4L2_CID_GAIN, Setting::kAnalogueGain,
     [](const CameraSettings& c, const ControlRange& r) { return map_factor(c.analogue_gain, r); },
     [](CameraSettings& c, std::int32_t v, const ControlRange& r) { c.analogue_gain = r.default_value ? double(v) / r.default_value : v; }},
    {V4L2_CID_GAMMA, Setting::kGamma,
     [](const CameraSettings& c, const ControlRange& r) { return map_factor(c.gamma, r); },
     [](CameraSettings& c, std::int32_t v, const ControlRange& r) { c.gamma = r.default_value ? double(v) / r.default_value : v; }},
    {V4L2_CID_SATURATION, Setting::kSaturation,
     [](const CameraSettings& c, const ControlRange& r) { return map_factor(c.saturation, r); },
     [](CameraSettings& c, std::int32_t v, const ControlRange& r) { c.saturation = r.default_value ? double(v) / r.default_value : v; }},
    {V4L2_CID_BRIGHTNESS, Setting::kBrightness,
     [](const CameraSettings& c, const ControlRange& r) { return map_percent(c.brightness_percent, r); },
     [](CameraSettings& c, std::int32_t v, const ControlRange& r) {
       c.brightness_percent = r.maximum > r.minimum ? (v - r.minimum) * 100.0 / (r.maximum - r.minimum) : 0;
     }},
};

}  // namespace

Result<std::unique_ptr<V4l2Camera>> V4l2Camera::open(const std::string& path, Clock& clock) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return errno_to("open " + path, errno);
  std::unique_ptr<V4l2Camera> cam(new V4l2Camera(fd, path, clock));
  v4l2_capability cap{};
  WOOD3D_RETURN_IF_ERROR(cam->ioctl_or(VIDIOC_QUERYCAP, &cap, "VIDIOC_QUERYCAP"));
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING))
    return device_error(path + " (" + reinterpret_cast<const char*>(cap.card) + "): not a streaming video capture device");
  return cam;
}

V4l2Camera::~V4l2Camera() {
  do_stop();
  unmap_all();
  ::close(fd_);
}

Status V4l2Camera::ioctl_or(unsigned long request, void* arg, const std::string& what) const {
  if (xioctl(fd_, request, arg) == 0) return Status::ok();
  return errno_to(path_ + ": " + what, errno);
}

Status V4l2Camera::do_configure(const CameraSettings& s) {
  if (streaming_) return failed_precondition(path_ + ": stop the stream before changing the format");
  // The format: RGB24 if the device has it at this size, else YUYV, else
  // MJPEG (lossy: what many USB cameras give at full size).
  for (const std::uint32_t fourcc : {V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG}) {
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = static_cast<std::uint32_t>(s.width);
    f.fmt.pix.height = static_cast<std::uint32_t>(s.height);
    f.fmt.pix.pixelformat = fourcc;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(fd_, VIDIOC_S_FMT, &f) != 0) continue;
    if (f.fmt.pix.pixelformat != fourcc || f.fmt.pix.width != static_cast<std::uint32_t>(s.width) ||
        f.fmt.pix.height != static_cast<std::uint32_t>(s.height))
      continue;
    pixel_format_ = fourcc;
    bytes_per_line_ = f.fmt.pix.bytesperline;
    width_ = s.width;
    height_ = s.height;
    break;
  }
  if (pixel_format_ == 0)
    return invalid_argument(path_ + ": offers none of RGB24, YUYV and MJPEG at " + std::to_string(s.width) + "x" +
                            std::to_string(s.height));
  // A frame interval at least as long as the exposure (not every driver has
  // one). Drivers with a list of intervals pick their own nearest, which can
  // be shorter (vivid turns 30 ms into 1/40 s): ask for the shortest listed
  // one that is long enough, and read back what the driver chose.
  frame_interval_us_ = 0;
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_G_PARM, &parm) == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
    v4l2_fract want{static_cast<std::uint32_t>((s.exposure_us + 999) / 1000), 1000};
    std::int64_t best_us = -1;
    for (std::uint32_t i = 0;; ++i) {
      v4l2_frmivalenum e{};
      e.index = i;
      e.pixel_format = pixel_format_;
      e.width = static_cast<std::uint32_t>(s.width);
      e.height = static_cast<std::uint32_t>(s.height);
      if (xioctl(fd_, VIDIOC_ENUM_FRAMEINTERVALS, &e) != 0 || e.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
      if (e.discrete.denominator == 0) continue;
      const std::int64_t us = std::int64_t{e.discrete.numerator} * 1000000 / e.discrete.denominator;
      if (us >= s.exposure_us && (best_us < 0 || us < best_us)) {
        best_us = us;
        want = e.discrete;
      }
    }
    parm.parm.capture.timeperframe = want;
    if (xioctl(fd_, VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.denominator != 0)
      frame_interval_us_ = std::int64_t{parm.parm.capture.timeperframe.numerator} * 1000000 /
                           parm.parm.capture.timeperframe.denominator;
  }
  return set_controls(s);
}

Status V4l2Camera::set_controls(const CameraSettings& s) {
  applied_ = s;
  not_applied_ = SettingSet{};
  on_step_ = SettingSet{};
  std::int32_t got = 0;
  // Auto exposure and auto white balance off first: they would move the rest.
  Result<bool> ok = set_control(fd_, path_, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, &got);
  if (!ok.is_ok()) return ok.status();
  if (!*ok || got != V4L2_EXPOSURE_MANUAL) not_applied_.insert(Setting::kAutoExposure);
  ok = set_control(fd_, path_, V4L2_CID_AUTO_WHITE_BALANCE, 0, &got);
  if (!ok.is_ok()) return ok.status();
  if (!*ok || got != 0) not_applied_.insert(Setting::kAutoWhiteBalance);
  // Auto gain off, or GAIN reads back whatever the loop chose (vivid's moves
  // every second); a device that keeps it on cannot hold the gain.
  ok = set_control(fd_, path_, V4L2_CID_AUTOGAIN, 0, &got);
  if (!ok.is_ok()) return ok.status();
  const bool gain_held = !*ok || got == 0;

  for (const MappedControl& item : kMappedControls) {
    const std::optional<ControlRange> r = control_range(fd_, item.id);
    if (!r) {
      not_applied_.insert(item.setting);
      continue;
    }
    const Mapped want = item.map(s, *r);
    ok = set_control(fd_, path_, item.id, want.value, &got);
    if (!ok.is_ok()) return ok.status();
    item.store(applied_, got, *r);  // what the device holds, in our units
    // Held exactly as set, inside the range: any difference is the step.
    if (got == want.value && !want.clamped) on_step_.insert(item.setting);
  }
  if (!gain_held) not_applied_.insert(Setting::kAnalogueGain);
  if (frame_interval_us_ > 0 && frame_interval_us_ < s.exposure_us) not_applied_.insert(Setting::kExposure);
  // V4L2 has no black or white level: whoever consumes the frame applies them.
  not_applied_.insert(Setting::kBlackLevel);
  not_applied_.insert(Setting::kWhiteLevel);
  not_applied_.insert(Setting::kColourGains);
  return Status::ok();
}

Status V4l2Camera::do_start() {
  v4l2_requestbuffers req{};
  req.count = 4;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  WOOD3D_RETURN_IF_ERROR(ioctl_or(VIDIOC_REQBUFS, &req, "VIDIOC_REQBUFS"));
  if (req.count < 2) return device_error(path_ + ": only " + std::to_string(req.count) + " buffer(s)");
  unmap_all();
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    WOOD3D_RETURN_IF_ERROR(ioctl_or(VIDIOC_QUERYBUF, &b, "VIDIOC_QUERYBUF"));
    void* p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) return errno_to(path_ + ": mmap buffer " + std::to_string(i), errno);
    buffers_.push_back({p, b.length});
    WOOD3D_RETURN_IF_ERROR(ioctl_or(VIDIOC_QBUF, &b, "VIDIOC_QBUF"));
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  WOOD3D_RETURN_IF_ERROR(ioctl_or(VIDIOC_STREAMON, &type, "VIDIOC_STREAMON"));
  streaming_ = true;
  return Status::ok();
}

void V4l2Camera::do_stop() {
  if (!streaming_) return;
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  (void)xioctl(fd_, VIDIOC_STREAMOFF, &type);
  streaming_ = false;
  unmap_all();
  v4l2_requestbuffers req{};
  req.count = 0;  // give the buffers back to the driver
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  (void)xioctl(fd_, VIDIOC_REQBUFS, &req);
}

void V4l2Camera::unmap_all() {
  for (const Buffer& b : buffers_) ::munmap(b.data, b.length);
  buffers_.clear();
}

Result<Frame> V4l2Camera::do_capture(Nanos timeout) {
  // A streaming device fills its buffers while the station waits for the
  // pedal: those frames were exposed before the step and are passed over.
  // The first frame whose exposure started after this call is the one.
  const Nanos asked = clock_.now();
  const Nanos deadline = asked + timeout;
  std::uint64_t skipped = 0;
  v4l2_buffer b{};
  Nanos exposure_start{0};
  while (true) {
    pollfd p{fd_, POLLIN, 0};
    const int ms = static_cast<int>(std::max<std::int64_t>(0, (deadline - clock_.now()).count() / 1000000));
    const int r = ::poll(&p, 1, ms);
    if (r < 0) return errno_to(path_ + ": poll", errno);
    if (r == 0)
      return timeout_error(path_ + ": no frame within " + std::to_string(timeout.count() / 1000000) + " ms" +
                           (skipped > 0 ? " (" + std::to_string(skipped) + " older ones passed over)" : std::string()));
    b = v4l2_buffer{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    WOOD3D_RETURN_IF_ERROR(ioctl_or(VIDIOC_DQBUF, &b, "VIDIOC_DQBUF"));
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
      exposure_start = Nanos(std::int64_t{b.timestamp.tv_sec} * 1000000000 + std::int64_t{b.timestamp.tv_usec} * 1000);
      // Stamped at the end of the frame unless the driver says start of exposure.
      if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) != V4L2_BUF_FLAG_TSTAMP_SRC_SOE)
        exposure_start -= std::chrono::microseconds(frame_interval_us_ > 0 ? frame_interval_us_ : applied_.exposure_us);
    } else {
      exposure_start = clock_.now();  // no usable stamp: only frames dequeued from now on count
    }
    if (exposure_start >= asked) break;
    ++skipped;
    WOOD3D_RETURN_IF_ERROR(ioctl_or(VIDIOC_QBUF, &b, "VIDIOC_QBUF"));
  }
  Frame f;
  Status converted;
  if (b.flags & V4L2_BUF_FLAG_ERROR) {
    converted = Status(ErrorCode::kCorrupt, path_ + ": the driver flagged frame " + std::to_string(b.sequence) + " as corrupted");
  } else if (b.index >= buffers_.size()) {
    converted = device_error(path_ + ": buffer index " + std::to_string(b.index) + " out of range");
  } else {
    const auto* data = static_cast<const std::uint8_t*>(buffers_[b.index].data);
    if (pixel_format_ == V4L2_PIX_FMT_RGB24) converted = rgb24_to_rgb(data, b.bytesused, width_, height_, bytes_per_line_, &f.rgb);
    else if (pixel_format_ == V4L2_PIX_FMT_YUYV) converted = yuyv_to_rgb(data, b.bytesused, width_, height_, bytes_per_line_, &f.rgb);
    else converted = mjpeg_to_rgb(data, b.bytesused, width_, height_, &f.rgb).with_context(path_);
  }
  // What DQBUF said, before QBUF writes the struct over (it comes back with
  // sequence 0 and the timestamp cleared: seen on vivid).
  f.metadata.sequence = b.sequence;
  f.metadata.timestamp = exposure_start;
  f.metadata.stale_skipped = skipped;
  // The buffer goes back to the driver whatever became of the frame.
  const Status requeue = ioctl_or(VIDIOC_QBUF, &b, "VIDIOC_QBUF");
  WOOD3D_RETURN_IF_ERROR(converted);
  WOOD3D_RETURN_IF_ERROR(requeue);
  f.metadata.applied = applied_;
  f.metadata.not_applied_by_device = not_applied_;
  f.metadata.on_control_step = on_step_;
  return f;
}

}  // namespace wood3d::hal::v4l2
