// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/libcamera/libcamera_camera.h"

#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <vector>

#include <libcamera/libcamera.h>

namespace wood3d::hal::libcamera_backend {

namespace lc = libcamera;

struct LibcameraCamera::Impl {
  Clock* clock = nullptr;
  std::unique_ptr<lc::CameraManager> manager;
  std::shared_ptr<lc::Camera> camera;
  bool acquired = false;
  std::unique_ptr<lc::CameraConfiguration> config;
  lc::Stream* stream = nullptr;
  lc::PixelFormat format;
  unsigned stride = 0;
  int width = 0, height = 0;
  std::unique_ptr<lc::FrameBufferAllocator> allocator;
  struct Mapping {
    void* data = MAP_FAILED;
    std::size_t length = 0;
  };
  std::vector<Mapping> mappings;  // per buffer: its first plane
  std::vector<std::unique_ptr<lc::Request>> requests;
  std::vector<lc::Request*> idle;  // not queued
  CameraSettings want{};
  std::array<std::uint8_t, 256> tone{};  // software gamma, black and white level
  bool running = false;
  SettingSet unsupported;  // settings whose control this camera does not have

  std::mutex mutex;
  std::condition_variable done_cv;
  std::deque<lc::Request*> done;  // guarded by mutex

  void on_complete(lc::Request* r) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      done.push_back(r);
    }
    done_cv.notify_all();
  }

  void unmap() {
    for (Mapping& m : mappings)
      if (m.data != MAP_FAILED) ::munmap(m.data, m.length);
    mappings.clear();
  }

  bool has(const lc::ControlId& id) const { return camera->controls().find(id.id()) != camera->controls().end(); }

  // Only the controls the camera has (vimc has Brightness, Contrast and
  // Saturation): setting another is refused with an error in libcamera's log.
  void set_controls(lc::ControlList& c) const {
    if (has(lc::controls::AeEnable)) c.set(lc::controls::AeEnable, false);
    if (has(lc::controls::ExposureTime)) c.set(lc::controls::ExposureTime, static_cast<std::int32_t>(want.exposure_us));
    if (has(lc::controls::AnalogueGain)) c.set(lc::controls::AnalogueGain, static_cast<float>(want.analogue_gain));
    if (has(lc::controls::AwbEnable)) c.set(lc::controls::AwbEnable, false);
    const std::array<float, 2> gains = {static_cast<float>(want.colour_gains.red), static_cast<float>(want.colour_gains.blue)};
    if (has(lc::controls::ColourGains)) c.set(lc::controls::ColourGains, lc::Span<const float, 2>(gains));
    if (has(lc::controls::Saturation)) c.set(lc::controls::Saturation, static_cast<float>(want.saturation));
    if (has(lc::controls::Brightness))
      c.set(lc::controls::Brightness, static_cast<float>((want.brightness_percent - 50.0) / 50.0));
    // The frame may not be shorter than the exposure (plus a little readout).
    const std::array<std::int64_t, 2> limits = {want.exposure_us + 1000, want.exposure_us * 2 + 1000};
    if (has(lc::controls::FrameDurationLimits))
      c.set(lc::controls::FrameDurationLimits, lc::Span<const std::int64_t, 2>(limits));
  }

  SettingSet missing_controls() const {
    SettingSet out;
    if (!has(lc::controls::AeEnable)) out.insert(Setting::kAutoExposure);
    if (!has(lc::controls::ExposureTime)) out.insert(Setting::kExposure);
    if (!has(lc::controls::AnalogueGain)) out.insert(Setting::kAnalogueGain);
    if (!has(lc::controls::AwbEnable)) out.insert(Setting::kAutoWhiteBalance);
    if (!has(lc::controls::ColourGains)) out.insert(Setting::kColourGains);
    if (!has(lc::controls::Saturation)) out.insert(Setting::kSaturation);
    if (!has(lc::controls::Brightness)) out.insert(Setting::kBrightness);
    return out;
  }

  // Back to the camera with the fixed controls; kept idle if it refuses.
  bool requeue(lc::Request* r) {
    r->reuse(lc::Request::ReuseBuffers);
    set_controls(r->controls());
    if (camera->queueRequest(r) != 0) {
      idle.push_back(r);
      return false;
    }
    return true;
  }

  // When the frame's exposure began: libcamera's sensor timestamp, else the
  // buffer's (the end of the frame) less the exposure, else now.
  Nanos exposure_start(lc::Request* r) const {
    const lc::FrameBuffer* buffer = r->buffers().begin()->second;
    if (const auto t = r->metadata().get(lc::controls::SensorTimestamp)) return Nanos(*t);
    if (buffer->metadata().timestamp != 0)
      return Nanos(static_cast<std::int64_t>(buffer->metadata().timestamp)) - std::chrono::microseconds(want.exposure_us);
    return clock->now();
  }

  // The first completed request whose exposure began at `asked` or later (or
  // the first that failed); older ones go back to the camera, counted in
  // *skipped. Null when none completes by `until`.
  lc::Request* wait_fresh(Nanos asked, std::chrono::steady_clock::time_point until, std::uint64_t* skipped,
                          Nanos* started) {
    while (true) {
      lc::Request* got = nullptr;
      {
        std::unique_lock<std::mutex> lock(mutex);
        if (!done_cv.wait_until(lock, until, [&] { return !done.empty(); })) return nullptr;
        got = done.front();
        done.pop_front();
      }
      if (got->status() != lc::Request::RequestComplete) return got;
      *started = exposure_start(got);
      if (*started >= asked) return got;
      ++*skipped;
      requeue(got);
    }
  }

  // The request's buffer as RGB8 through the software tone table.
  void copy_rgb(const lc::Request* got, ImageU8& rgb) const {
    const auto index = static_cast<std::size_t>(got->cookie());
    const lc::FrameBuffer* buffer = got->buffers().begin()->second;
    const auto* base = static_cast<const std::uint8_t*>(mappings[index].data);
    const std::uint8_t* src = base + buffer->planes().front().offset;
    rgb.reshape(width, height, 3);
    const bool bgr_in_memory = format == lc::formats::RGB888;  // DRM order: B G R bytes
    const bool xrgb = format == lc::formats::XRGB8888;         // B G R X bytes
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* s = src + static_cast<std::size_t>(y) * stride;
      std::uint8_t* d = rgb.row(y);
      for (int x = 0; x < width; ++x, d += 3) {
        const std::uint8_t* p = s + static_cast<std::size_t>(x) * (xrgb ? 4 : 3);
        const std::uint8_t r = (bgr_in_memory || xrgb) ? p[2] : p[0], b = (bgr_in_memory || xrgb) ? p[0] : p[2];
        d[0] = tone[r];
        d[1] = tone[p[1]];
        d[2] = tone[b];
      }
    }
  }

  // What the frame was taken with: the request's metadata over the settings
  // asked for, the settings the camera lacks, those applied in software.
  FrameMetadata frame_metadata(lc::Request* got, std::uint64_t skipped, Nanos started) const {
    FrameMetadata out;
    out.sequence = got->buffers().begin()->second->metadata().sequence;
    out.stale_skipped = skipped;
    const lc::ControlList& md = got->metadata();
    CameraSettings applied = want;
    if (const auto e = md.get(lc::controls::ExposureTime)) applied.exposure_us = *e;
    if (const auto g = md.get(lc::controls::AnalogueGain)) applied.analogue_gain = std::round(*g * 1000.0) / 1000.0;
    if (const auto c = md.get(lc::controls::ColourGains)) {
      applied.colour_gains.red = std::round((*c)[0] * 1000.0) / 1000.0;
      applied.colour_gains.blue = std::round((*c)[1] * 1000.0) / 1000.0;
    }
    out.timestamp = started;
    out.applied = applied;
    for (const Setting s : unsupported.to_vector()) out.not_applied_by_device.insert(s);
    for (const Setting s : {Setting::kGamma, Setting::kBlackLevel, Setting::kWhiteLevel}) {
      out.not_applied_by_device.insert(s);
      out.applied_in_software.insert(s);
    }
    return out;
  }

  // A request whose frame has been read: queued again while running, else idle.
  void give_back(lc::Request* r) {
    if (running) {
      requeue(r);
      return;
    }
    r->reuse(lc::Request::ReuseBuffers);
    idle.push_back(r);
  }
};

LibcameraCamera::LibcameraCamera(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Result<std::unique_ptr<LibcameraCamera>> LibcameraCamera::open(const std::string& id, Clock& clock) {
  auto impl = std::make_unique<Impl>();
  impl->clock = &clock;
  impl->manager = std::make_unique<lc::CameraManager>();
  if (const int r = impl->manager->start(); r != 0) return device_error("libcamera: camera manager would not start (" + std::to_string(r) + ")");
  const std::vector<std::shared_ptr<lc::Camera>> cameras = impl->manager->cameras();
  if (cameras.empty()) return not_found("libcamera: no camera found");
  impl->camera = id.empty() ? cameras.front() : impl->manager->get(id);
  if (!impl->camera) return not_found("libcamera: no camera '" + id + "' (first is '" + cameras.front()->id() + "')");
  if (impl->camera->acquire() != 0) return Status(ErrorCode::kUnavailable, "libcamera: camera " + impl->camera->id() + " is in use");
  impl->acquired = true;
  impl->camera->requestCompleted.connect(impl.get(), &Impl::on_complete);
  return std::unique_ptr<LibcameraCamera>(new LibcameraCamera(std::move(impl)));
}

LibcameraCamera::~LibcameraCamera() {
  do_stop();
  Impl& m = *impl_;
  m.requests.clear();
  m.unmap();
  m.allocator.reset();
  if (m.camera) {
    m.camera->requestCompleted.disconnect(&m, &Impl::on_complete);
    if (m.acquired) m.camera->release();
  }
  m.camera.reset();
  if (m.manager) m.manager->stop();
}

std::string LibcameraCamera::name() const { return "libcamera:" + (impl_->camera ? impl_->camera->id() : std::string("?")); }

Status LibcameraCamera::do_configure(const CameraSettings& s) {
  Impl& m = *impl_;
  if (m.running) return failed_precondition(name() + ": stop before configuring");
  m.config = m.camera->generateConfiguration({lc::StreamRole::StillCapture});
  if (!m.config || m.config->empty()) return device_error(name() + ": no still-capture configuration");
  lc::StreamConfiguration& sc = m.config->at(0);
  bool ok = false;
  std::string offered;  // what validate() made of each request, for the error
  for (const lc::PixelFormat f : {lc::formats::BGR888, lc::formats::RGB888, lc::formats::XRGB8888}) {
    sc.pixelFormat = f;
    sc.size = lc::Size(static_cast<unsigned>(s.width), static_cast<unsigned>(s.height));
    if (m.config->validate() == lc::CameraConfiguration::Invalid) {
      offered += " " + f.toString() + ": invalid;";
      continue;
    }
    if (sc.pixelFormat == f && sc.size.width == static_cast<unsigned>(s.width) && sc.size.height == static_cast<unsigned>(s.height)) {
      ok = true;
      break;
    }
    offered += " " + f.toString() + " -> " + sc.toString() + ";";
  }
  if (!ok)
    return invalid_argument(name() + ": no packed RGB format at " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                            " (the pipeline adjusted:" + offered + ")");
  if (m.camera->configure(m.config.get()) != 0) return device_error(name() + ": configure refused");
  m.stream = sc.stream();
  m.format = sc.pixelFormat;
  m.stride = sc.stride;
  m.width = s.width;
  m.height = s.height;
  m.want = s;
  m.unsupported = m.missing_controls();
  // Software tone: black and white level, then gamma, on each 8-bit value.
  const double black = s.black_level_percent / 100.0, white = s.white_level_percent / 100.0;
  for (int v = 0; v < 256; ++v) {
    const double x = std::clamp((v / 255.0 - black) / std::max(1e-6, white - black), 0.0, 1.0);
    m.tone[static_cast<std::size_t>(v)] = static_cast<std::uint8_t>(std::lround(255.0 * std::pow(x, s.gamma)));
  }
  // Buffers, mapped once, and one reusable request per buffer.
  m.requests.clear();
  m.idle.clear();
  m.unmap();
  m.allocator = std::make_unique<lc::FrameBufferAllocator>(m.camera);
  if (m.allocator->allocate(m.stream) < 0) return device_error(name() + ": buffer allocation failed");
  for (const std::unique_ptr<lc::FrameBuffer>& b : m.allocator->buffers(m.stream)) {
    const lc::FrameBuffer::Plane& p = b->planes().front();
    Impl::Mapping map;
    map.length = p.offset + p.length;
    map.data = ::mmap(nullptr, map.length, PROT_READ, MAP_SHARED, p.fd.get(), 0);
    if (map.data == MAP_FAILED) return device_error(name() + ": mmap of a frame buffer failed");
    m.mappings.push_back(map);
    std::unique_ptr<lc::Request> r = m.camera->createRequest(m.mappings.size() - 1);
    if (!r || r->addBuffer(m.stream, b.get()) != 0) return device_error(name() + ": request creation failed");
    m.idle.push_back(r.get());
    m.requests.push_back(std::move(r));
  }
  return Status::ok();
}

// Every request is queued at start and again as soon as its frame is read:
// drivers hold back streaming until enough buffers are queued (vimc's
// capture needs two), so one request at a time would never see a frame.
Status LibcameraCamera::do_start() {
  Impl& m = *impl_;
  lc::ControlList controls(m.camera->controls());
  m.set_controls(controls);
  if (m.camera->start(&controls) != 0) return device_error(name() + ": start refused");
  m.running = true;
  std::vector<lc::Request*> idle;
  idle.swap(m.idle);
  for (lc::Request* r : idle)
    if (!m.requeue(r)) return device_error(name() + ": queueRequest refused");
  return Status::ok();
}

void LibcameraCamera::do_stop() {
  Impl& m = *impl_;
  if (!m.running) return;
  m.camera->stop();  // completes (cancels) every queued request
  m.running = false;
  const std::lock_guard<std::mutex> lock(m.mutex);
  for (lc::Request* r : m.done) {
    r->reuse(lc::Request::ReuseBuffers);
    m.idle.push_back(r);
  }
  m.done.clear();
}

// The first completed frame whose exposure started after the call: frames
// completed while the station waited for the pedal were exposed before the
// step, and go back to the camera (counted in stale_skipped).
Result<Frame> LibcameraCamera::do_capture(Nanos timeout) {
  Impl& m = *impl_;
  const Nanos asked = m.clock->now();
  const auto until = std::chrono::steady_clock::now() + timeout;
  {
    std::vector<lc::Request*> idle;  // refused earlier: try again
    idle.swap(m.idle);
    for (lc::Request* r : idle) m.requeue(r);
  }
  std::uint64_t skipped = 0;
  Nanos started{0};
  lc::Request* got = m.wait_fresh(asked, until, &skipped, &started);
  if (got == nullptr)
    return timeout_error(name() + ": no frame within " + std::to_string(timeout.count() / 1000000) + " ms" +
                         (skipped > 0 ? " (" + std::to_string(skipped) + " older ones passed over)" : std::string()));
  if (got->status() != lc::Request::RequestComplete) {
    m.give_back(got);
    return Status(ErrorCode::kCorrupt, name() + ": request cancelled or failed");
  }
  Frame f;
  m.copy_rgb(got, f.rgb);
  f.metadata = m.frame_metadata(got, skipped, started);
  m.give_back(got);
  return f;
}

}  // namespace wood3d::hal::libcamera_backend
