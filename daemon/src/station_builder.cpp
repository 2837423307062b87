// SPDX-License-Identifier: AGPL-3.0-or-later
#include "station_builder.h"

#include "wood3d/sim/virtual_clock.h"

#ifdef WOOD3D_HAVE_GPIOD
#include "wood3d/hal/gpiod/gpiod_lines.h"
#endif
#ifdef WOOD3D_HAVE_V4L2
#include "wood3d/hal/v4l2/v4l2_camera.h"
#endif
#ifdef WOOD3D_HAVE_LIBCAMERA
#include "wood3d/hal/libcamera/libcamera_camera.h"
#endif

namespace wood3d::daemon {

int Station::microtome_steps() const {
  if (sim && microtome == &sim->microtome()) return sim->microtome().pulse_count();
  return -1;
}

namespace {

// A real backend's object, owned by the station and lent out as its interface.
template <typename T>
T* keep(Station& st, std::unique_ptr<T> object) {
  std::shared_ptr<T> owned(std::move(object));
  st.owned.push_back(owned);
  return owned.get();
}

// The simulated bench, when anything is simulated: the specimen, and the
// pedal playing the rest of the config's script.
void build_sim(const DaemonConfig& config, int already_cut, sim::Species species, Station& st) {
  sim::SimStationConfig sc;
  sc.species = species;
  sc.seed = config.seed;
  sc.width = config.camera.width;
  sc.height = config.camera.height;
  sc.already_cut = already_cut;
  const int remaining = std::max(0, config.script.presses - already_cut);
  sc.pedal = sim::PedalScript::regular(remaining, std::chrono::milliseconds(config.script.interval_ms),
                                       config.seed + static_cast<std::uint64_t>(already_cut));
  sc.pedal.bounce_min = config.script.bounce_min;
  sc.pedal.bounce_max = config.script.bounce_max;
  sc.pedal.bounce_window = std::chrono::milliseconds(config.script.bounce_window_ms);
  sc.pedal.active_low = config.pedal.active_low;
  st.sim = std::make_unique<sim::SimStation>(sc, *st.clock);
}

// A real camera opened by its backend; the error names camera.device.
template <typename Camera>
Status open_real_camera(const DaemonConfig& config, Station& st) {
  Result<std::unique_ptr<Camera>> cam = Camera::open(config.camera_device, *st.clock);
  if (!cam.is_ok()) return cam.status().with_context("camera.device = \"" + config.camera_device + "\"");
  st.camera = keep(st, std::move(*cam));
  return Status::ok();
}

// [camera] backend: the simulated camera (behind the fault wrapper when
// faults are configured), V4L2 or libcamera.
Status build_camera(const DaemonConfig& config, Station& st) {
  if (config.camera_backend == "sim") {
    const SimFaults& f = config.faults;
    if (!f.camera_timeout_sections.empty() || !f.frozen_sections.empty() || !f.dropped_sections.empty()) {
      st.faulty = std::make_unique<sim::FaultyCamera>(st.sim->camera(), *st.clock);
      st.camera = st.faulty.get();
    } else {
      st.camera = &st.sim->camera();
    }
    return Status::ok();
  }
  if (config.camera_backend == "v4l2") {
#ifdef WOOD3D_HAVE_V4L2
    return open_real_camera<hal::v4l2::V4l2Camera>(config, st);
#else
    return invalid_argument("camera.backend = \"v4l2\": this build has no V4L2 backend (WOOD3D_WITH_V4L2=OFF)");
#endif
  }
  if (config.camera_backend == "libcamera") {
#ifdef WOOD3D_HAVE_LIBCAMERA
    return open_real_camera<hal::libcamera_backend::LibcameraCamera>(config, st);
#else
    return invalid_argument("camera.backend = \"libcamera\": this build has no libcamera backend (WOOD3D_WITH_LIBCAMERA=OFF)");
#endif
  }
  return invalid_argument("camera.backend = \"" + config.camera_backend + "\": not built in this version");
}

#ifdef WOOD3D_HAVE_GPIOD
// The pedal, microtome and (if configured) step-complete lines on a real
// GPIO chip; each error names its key and value.
Status open_gpiod_lines(const DaemonConfig& config, Station& st) {
  namespace g = hal::gpiod;
  Result<std::shared_ptr<g::Chip>> chip = g::Chip::open(config.gpio_chip);
  if (!chip.is_ok()) return chip.status().with_context("gpio.chip = \"" + config.gpio_chip + "\"");
  Result<g::Bias> pedal_bias = g::parse_bias(config.pedal_bias);
  if (!pedal_bias.is_ok()) return pedal_bias.status().with_context("gpio.pedal_bias");
  Result<std::unique_ptr<g::GpiodEdgeInput>> pedal = g::GpiodEdgeInput::open(*chip, config.pedal_line, *pedal_bias, "wood3d-pedal");
  if (!pedal.is_ok()) return pedal.status().with_context("gpio.pedal_line = " + std::to_string(config.pedal_line));
  st.pedal = keep(st, std::move(*pedal));
  Result<std::unique_ptr<g::GpiodOutputLine>> out =
      g::GpiodOutputLine::open(*chip, config.microtome_line, config.microtome_active_low, "wood3d-microtome", *st.clock);
  if (!out.is_ok()) return out.status().with_context("gpio.microtome_line = " + std::to_string(config.microtome_line));
  st.microtome = keep(st, std::move(*out));
  if (config.step_complete_line >= 0) {
    Result<std::unique_ptr<g::GpiodEdgeInput>> step =
        g::GpiodEdgeInput::open(*chip, config.step_complete_line, g::Bias::kAsIs, "wood3d-step-complete");
    if (!step.is_ok()) return step.status().with_context("gpio.step_complete_line = " + std::to_string(config.step_complete_line));
    st.step_complete = keep(st, std::move(*step));
  }
  return Status::ok();
}
#endif

// [gpio] backend: the simulated pedal and microtome, or libgpiod lines.
Status build_gpio(const DaemonConfig& config, Station& st) {
  if (config.gpio_backend == "sim") {
    st.pedal = &st.sim->pedal();
    st.microtome = &st.sim->microtome();
    st.step_complete = config.step_complete_line >= 0 ? &st.sim->step_sensor() : nullptr;
    st.scripted = true;
    return Status::ok();
  }
  if (config.gpio_backend == "libgpiod") {
#ifdef WOOD3D_HAVE_GPIOD
    return open_gpiod_lines(config, st);
#else
    return invalid_argument("gpio.backend = \"libgpiod\": this build has no libgpiod backend (WOOD3D_WITH_LIBGPIOD=OFF)");
#endif
  }
  return invalid_argument("gpio.backend = \"" + config.gpio_backend + "\": expected sim or libgpiod");
}

}  // namespace

Result<std::unique_ptr<Station>> build_station(const DaemonConfig& config, int already_cut, sim::Species species) {
  auto st = std::make_unique<Station>();
  const bool sim_camera = config.camera_backend == "sim";
  const bool sim_gpio = config.gpio_backend == "sim";
  if (config.virtual_clock && !(sim_camera && sim_gpio))
    return invalid_argument(config.source.filename().string() +
                            ": sim.clock = \"virtual\" needs the simulated camera and GPIO; real devices run in real time");
  if (config.virtual_clock) st->clock = std::make_unique<sim::VirtualClock>();
  else st->clock = std::make_unique<hal::SteadyClock>();
  if (sim_camera || sim_gpio) build_sim(config, already_cut, species, *st);
  WOOD3D_RETURN_IF_ERROR(build_camera(config, *st));
  WOOD3D_RETURN_IF_ERROR(build_gpio(config, *st));
  return st;
}

}  // namespace wood3d::daemon
