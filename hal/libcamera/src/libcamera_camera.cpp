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
  std::uint64_t sequence = 0;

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

  void set_controls(lc::ControlList& c) const {
    c.set(lc::controls::AeEnable, false);
    c.set(lc::controls::ExposureTime, static_cast<std::int32_t>(want.exposure_us));
    c.set(lc::controls::AnalogueGain, static_cast<float>(want.analogue_gain));
    c.set(lc::controls::AwbEnable, false);
    const std::array<float, 2> gains = {static_cast<float>(want.colour_gains.red), static_cast<float>(want.colour_gains.blue)};
    c.set(lc::controls::ColourGains, lc::Span<const float, 2>(gains));
    c.set(lc::controls::Saturation, static_cast<float>(want.saturation));
    c.set(lc::controls::Brightness, static_cast<float>((want.brightness_percent - 50.0) / 50.0));
    // The frame may not be shorter than the exposure (plus a little readout).
    const std::array<std::int64_t, 2> limits = {want.exposure_us + 1000, want.exposure_us * 2 + 1000};
    c.set(lc::controls::FrameDurationLimits, lc::Span<const std::int64_t, 2>(limits));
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

Status LibcameraCamera::do_start() {
  Impl& m = *impl_;
  lc::ControlList controls(lc::controls::controls);
  m.set_controls(controls);
  if (m.camera->start(&controls) != 0) return device_error(name() + ": start refused");
  m.running = true;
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

Result<Frame> LibcameraCamera::do_capture(Nanos timeout) {
  Impl& m = *impl_;
  {
    // Completions of requests whose capture timed out earlier are stale:
    // their buffers go back to the pool, their frames are not this one.
    const std::lock_guard<std::mutex> lock(m.mutex);
    for (lc::Request* r : m.done) {
      r->reuse(lc::Request::ReuseBuffers);
      m.idle.push_back(r);
    }
    m.done.clear();
  }
  if (m.idle.empty()) return Status(ErrorCode::kUnavailable, name() + ": every buffer is in flight");
  lc::Request* req = m.idle.back();
  m.idle.pop_back();
  m.set_controls(req->controls());
  if (m.camera->queueRequest(req) != 0) {
    m.idle.push_back(req);
    return device_error(name() + ": queueRequest refused");
  }
  lc::Request* got = nullptr;
  {
    std::unique_lock<std::mutex> lock(m.mutex);
    if (!m.done_cv.wait_for(lock, timeout, [&] { return !m.done.empty(); }))
      return timeout_error(name() + ": no frame within " + std::to_string(timeout.count() / 1000000) + " ms");
    got = m.done.front();
    m.done.pop_front();
  }
  Frame f;
  Status st;
  if (got->status() != lc::Request::RequestComplete) {
    st = Status(ErrorCode::kCorrupt, name() + ": request cancelled or failed");
  } else {
    const auto index = static_cast<std::size_t>(got->cookie());
    const auto* base = static_cast<const std::uint8_t*>(m.mappings[index].data);
    const lc::FrameBuffer* buffer = got->buffers().begin()->second;
    const std::uint8_t* src = base + buffer->planes().front().offset;
    f.rgb.reshape(m.width, m.height, 3);
    const bool bgr_in_memory = m.format == lc::formats::RGB888;  // DRM order: B G R bytes
    const bool xrgb = m.format == lc::formats::XRGB8888;         // B G R X bytes
    for (int y = 0; y < m.height; ++y) {
      const std::uint8_t* s = src + static_cast<std::size_t>(y) * m.stride;
      std::uint8_t* d = f.rgb.row(y);
      for (int x = 0; x < m.width; ++x, d += 3) {
        const std::uint8_t* p = s + static_cast<std::size_t>(x) * (xrgb ? 4 : 3);
        const std::uint8_t r = (bgr_in_memory || xrgb) ? p[2] : p[0], b = (bgr_in_memory || xrgb) ? p[0] : p[2];
        d[0] = m.tone[r];
        d[1] = m.tone[p[1]];
        d[2] = m.tone[b];
      }
    }
    f.metadata.sequence = m.sequence++;
    const lc::ControlList& md = got->metadata();
    CameraSettings applied = m.want;
    if (const auto e = md.get(lc::controls::ExposureTime)) applied.exposure_us = *e;
    if (const auto g = md.get(lc::controls::AnalogueGain)) applied.analogue_gain = std::round(*g * 1000.0) / 1000.0;
    if (const auto c = md.get(lc::controls::ColourGains)) {
      applied.colour_gains.red = std::round((*c)[0] * 1000.0) / 1000.0;
      applied.colour_gains.blue = std::round((*c)[1] * 1000.0) / 1000.0;
    }
    if (const auto t = md.get(lc::controls::SensorTimestamp)) f.metadata.timestamp = Nanos(*t);
    else f.metadata.timestamp = m.clock->now();
    f.metadata.applied = applied;
    for (const Setting s : {Setting::kGamma, Setting::kBlackLevel, Setting::kWhiteLevel}) {
      f.metadata.not_applied_by_device.insert(s);
      f.metadata.applied_in_software.insert(s);
    }
  }
  got->reuse(lc::Request::ReuseBuffers);
  m.idle.push_back(got);
  if (!st.is_ok()) return st;
  return f;
}

}  // namespace wood3d::hal::libcamera_backend
