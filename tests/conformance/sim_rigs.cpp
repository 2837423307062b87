// SPDX-License-Identifier: AGPL-3.0-or-later
// The simulated backends as conformance rigs (always registered), and the
// real ones when the environment names a device: the V4L2 camera
// (WOOD3D_CONFORMANCE_V4L2), the libcamera camera
// (WOOD3D_CONFORMANCE_LIBCAMERA) and a gpio-sim chip through libgpiod
// (WOOD3D_CONFORMANCE_GPIOSIM).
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
#ifdef WOOD3D_HAVE_GPIOD
#include <gtest/gtest.h>

#include "gpio_sim.h"
#include "wood3d/hal/gpiod/gpiod_lines.h"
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

// A real camera as a rig: a size the test device offers (vivid 640x480;
// vimc through libcamera 0.0.3 adjusts 640 to 636), 30 ms, and no stalls on
// demand.
template <typename Cam>
struct RealCameraRig final : CameraRig {
  RealCameraRig(int w, int h) : width(w), height(h) {}
  int width, height;
  hal::SteadyClock clock_;
  std::unique_ptr<Cam> cam;
  hal::Camera& camera() override { return *cam; }
  hal::Clock& clock() override { return clock_; }
  hal::CameraSettings settings() override {
    hal::CameraSettings s;
    s.width = width;
    s.height = height;
    s.exposure_us = 30000;
    return s;
  }
  bool stall_next_capture() override { return false; }
  double control_step() const override { return 0.5; }  // one step of an 8-bit control is 0.4 %
};

// The rig of the camera the environment variable names, null when it names
// none, an error when the device cannot be opened.
template <typename Cam>
Result<std::unique_ptr<CameraRig>> real_rig(const char* variable, int width, int height) {
  const char* device = std::getenv(variable);
  if (device == nullptr) return std::unique_ptr<CameraRig>();
  auto rig = std::make_unique<RealCameraRig<Cam>>(width, height);
  Result<std::unique_ptr<Cam>> c = Cam::open(device, rig->clock_);
  if (!c.is_ok()) return c.status().with_context(std::string("'") + device + "'");
  rig->cam = std::move(*c);
  return std::unique_ptr<CameraRig>(std::move(rig));
}

#ifdef WOOD3D_HAVE_GPIOD
// A gpio-sim chip, named by WOOD3D_CONFORMANCE_GPIOSIM (its sysfs directory,
// /sys/devices/platform/gpio-sim.0/gpiochipN): line 0 is the pedal (edge
// input, pull-up bias, active low, pressed by writing pull-down to its pull
// file), line 1 the microtome output (watched through its value file).
constexpr const char* kGpioSimVariable = "WOOD3D_CONFORMANCE_GPIOSIM";
constexpr int kPedalLine = 0;
constexpr int kOutputLine = 1;

Result<GpioSimChip> named_gpio_sim() {
  const char* dir = std::getenv(kGpioSimVariable);
  if (dir == nullptr) return not_found("unset");
  return gpio_sim_chip(dir);
}

struct GpiodEdgeRig final : EdgeRig {
  hal::SteadyClock clock_;
  std::unique_ptr<hal::gpiod::GpiodEdgeInput> line;
  std::unique_ptr<PressPlayer> player;  // after the line: it starts toggling at once
  hal::EdgeInput& input() override { return *line; }
  hal::Clock& clock() override { return clock_; }
  bool active_low() const override { return true; }
};

Result<std::unique_ptr<EdgeRig>> gpiod_edge_rig(const PressScript& script) {
  if (std::getenv(kGpioSimVariable) == nullptr) return std::unique_ptr<EdgeRig>();
  Result<GpioSimChip> sim = named_gpio_sim();
  if (!sim.is_ok()) return sim.status();
  Result<SysfsFile> pull = SysfsFile::open(sim->line_file(kPedalLine, "pull"), true);
  if (!pull.is_ok()) return pull.status();
  if (Status s = pull->write("pull-up"); !s) return s;  // released before the line is requested
  Result<std::shared_ptr<hal::gpiod::Chip>> chip = hal::gpiod::Chip::open(sim->name);
  if (!chip.is_ok()) return chip.status();
  auto rig = std::make_unique<GpiodEdgeRig>();
  Result<std::unique_ptr<hal::gpiod::GpiodEdgeInput>> line =
      hal::gpiod::GpiodEdgeInput::open(*chip, kPedalLine, hal::gpiod::Bias::kPullUp, "wood3d-conformance");
  if (!line.is_ok()) return line.status();
  rig->line = std::move(*line);
  rig->player = std::make_unique<PressPlayer>(std::move(*pull), script);
  return std::unique_ptr<EdgeRig>(std::move(rig));
}

struct GpiodOutputRig final : OutputRig {
  hal::SteadyClock clock_;
  std::unique_ptr<hal::gpiod::GpiodOutputLine> out;
  std::unique_ptr<PulseWatcher> watcher;
  hal::OutputLine& line() override { return *out; }
  hal::Clock& clock() override { return clock_; }
  std::vector<hal::Nanos> observed_pulses() override {
    clock_.sleep_for(std::chrono::milliseconds(5));  // the watcher sees the last release
    EXPECT_TRUE(watcher->status().is_ok()) << watcher->status().to_string();
    return watcher->pulses();
  }
  hal::Nanos observer_jitter() const override { return std::chrono::milliseconds(5); }  // sysfs polled every 0.5 ms
};

Result<std::unique_ptr<OutputRig>> gpiod_output_rig() {
  if (std::getenv(kGpioSimVariable) == nullptr) return std::unique_ptr<OutputRig>();
  Result<GpioSimChip> sim = named_gpio_sim();
  if (!sim.is_ok()) return sim.status();
  Result<std::shared_ptr<hal::gpiod::Chip>> chip = hal::gpiod::Chip::open(sim->name);
  if (!chip.is_ok()) return chip.status();
  auto rig = std::make_unique<GpiodOutputRig>();
  Result<std::unique_ptr<hal::gpiod::GpiodOutputLine>> out =
      hal::gpiod::GpiodOutputLine::open(*chip, kOutputLine, false, "wood3d-conformance", rig->clock_);
  if (!out.is_ok()) return out.status();
  rig->out = std::move(*out);
  Result<SysfsFile> value = SysfsFile::open(sim->line_file(kOutputLine, "value"), false);
  if (!value.is_ok()) return value.status();
  rig->watcher = std::make_unique<PulseWatcher>(std::move(*value));
  return std::unique_ptr<OutputRig>(std::move(rig));
}
#endif

}  // namespace

std::vector<CameraBackend> camera_backends() {
  std::vector<CameraBackend> out = {
      {"sim", [] { return Result<std::unique_ptr<CameraRig>>(std::make_unique<SimCameraRig>()); }, ""}};
#ifdef WOOD3D_HAVE_V4L2
  out.push_back({"v4l2", [] { return real_rig<hal::v4l2::V4l2Camera>("WOOD3D_CONFORMANCE_V4L2", 640, 480); },
                 "WOOD3D_CONFORMANCE_V4L2=/dev/videoN"});
#endif
#ifdef WOOD3D_HAVE_LIBCAMERA
  out.push_back({"libcamera",
                 [] { return real_rig<hal::libcamera_backend::LibcameraCamera>("WOOD3D_CONFORMANCE_LIBCAMERA", 636, 480); },
                 "WOOD3D_CONFORMANCE_LIBCAMERA=<camera id>"});
#endif
  return out;
}

std::vector<EdgeBackend> edge_backends() {
  std::vector<EdgeBackend> out = {
      {"sim",
       [](const PressScript& p) { return Result<std::unique_ptr<EdgeRig>>(std::make_unique<SimEdgeRig>(p)); }, ""}};
#ifdef WOOD3D_HAVE_GPIOD
  out.push_back({"gpiod", gpiod_edge_rig, "WOOD3D_CONFORMANCE_GPIOSIM=/sys/devices/platform/gpio-sim.N/gpiochipM"});
#endif
  return out;
}

std::vector<OutputBackend> output_backends() {
  std::vector<OutputBackend> out = {
      {"sim", [] { return Result<std::unique_ptr<OutputRig>>(std::make_unique<SimOutputRig>()); }, ""}};
#ifdef WOOD3D_HAVE_GPIOD
  out.push_back({"gpiod", gpiod_output_rig, "WOOD3D_CONFORMANCE_GPIOSIM=/sys/devices/platform/gpio-sim.N/gpiochipM"});
#endif
  return out;
}

}  // namespace wood3d::conformance
