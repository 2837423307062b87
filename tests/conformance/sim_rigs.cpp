// SPDX-License-Identifier: AGPL-3.0-or-later
// The simulated backends as conformance rigs (always registered), and the
// V4L2 camera when WOOD3D_CONFORMANCE_V4L2 names a device.
#include <cstdlib>

#include "conformance.h"
#include "wood3d/sim/faults.h"
#include "wood3d/sim/sim_station.h"
#include "wood3d/sim/virtual_clock.h"
#ifdef WOOD3D_HAVE_V4L2
#include "wood3d/hal/v4l2/v4l2_camera.h"
#endif
#ifdef WOOD3D_HAVE_LIBCAMERA
#include "wood3d/hal/libcamera/libcamera_camera.h"
#endif

namespace wood3d::conformance {
namespace {

sim::SimStationConfig small_station() {
  sim::SimStationConfig c;
  c.width = 320;
  c.height = 256;
  c.seed = 11;
  return c;
}

struct SimCameraRig final : CameraRig {
  sim::VirtualClock clock_;
  sim::SimStation station{small_station(), clock_};
  sim::FaultyCamera faulty{station.camera(), clock_};
  hal::Camera& camera() override { return faulty; }
  hal::Clock& clock() override { return clock_; }
  hal::CameraSettings settings() override {
    hal::CameraSettings s;
    s.width = 320;
    s.height = 256;
    return s;
  }
  bool stall_next_capture() override {
    faulty.timeout_next(1);
    return true;
  }
};

struct SimEdgeRig final : EdgeRig {
  sim::VirtualClock clock_;
  std::unique_ptr<sim::SimPedal> pedal;
  explicit SimEdgeRig(const PressScript& p) {
    sim::PedalScript s;
    s.count = p.presses;
    s.first_press = p.first;
    s.interval = p.interval;
    s.hold = p.hold;
    s.bounce_min = s.bounce_max = p.bounces;
    s.bounce_window = p.bounce_window;
    pedal = std::make_unique<sim::SimPedal>(s, clock_);
  }
  hal::EdgeInput& input() override { return *pedal; }
  hal::Clock& clock() override { return clock_; }
  bool active_low() const override { return true; }
};

struct SimOutputRig final : OutputRig {
  sim::VirtualClock clock_;
  sim::SimStation station{small_station(), clock_};
  hal::OutputLine& line() override { return station.microtome(); }
  hal::Clock& clock() override { return clock_; }
  std::vector<hal::Nanos> observed_pulses() override { return station.microtome().pulse_widths(); }
};

// A real camera as a rig: the settings a test device can hold (640x480,
// 30 ms), and no stalls on demand.
template <typename Cam>
struct RealCameraRig final : CameraRig {
  hal::SteadyClock clock_;
  std::unique_ptr<Cam> cam;
  hal::Camera& camera() override { return *cam; }
  hal::Clock& clock() override { return clock_; }
  hal::CameraSettings settings() override {
    hal::CameraSettings s;
    s.width = 640;
    s.height = 480;
    s.exposure_us = 30000;
    return s;
  }
  bool stall_next_capture() override { return false; }
};

// The rig of the camera the environment variable names, or null.
template <typename Cam>
std::unique_ptr<CameraRig> real_rig(const char* variable) {
  const char* device = std::getenv(variable);
  if (device == nullptr) return nullptr;
  auto rig = std::make_unique<RealCameraRig<Cam>>();
  Result<std::unique_ptr<Cam>> c = Cam::open(device, rig->clock_);
  if (!c.is_ok()) return nullptr;
  rig->cam = std::move(*c);
  return rig;
}

}  // namespace

std::vector<CameraBackend> camera_backends() {
  std::vector<CameraBackend> out = {{"sim", [] { return std::make_unique<SimCameraRig>(); }}};
#ifdef WOOD3D_HAVE_V4L2
  out.push_back({"v4l2", [] { return real_rig<hal::v4l2::V4l2Camera>("WOOD3D_CONFORMANCE_V4L2"); }});
#endif
#ifdef WOOD3D_HAVE_LIBCAMERA
  out.push_back({"libcamera", [] {
                   return real_rig<hal::libcamera_backend::LibcameraCamera>("WOOD3D_CONFORMANCE_LIBCAMERA");
                 }});
#endif
  return out;
}

std::vector<EdgeBackend> edge_backends() {
  return {{"sim", [](const PressScript& p) { return std::make_unique<SimEdgeRig>(p); }}};
}

std::vector<OutputBackend> output_backends() {
  return {{"sim", [] { return std::make_unique<SimOutputRig>(); }}};
}

}  // namespace wood3d::conformance
