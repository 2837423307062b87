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

Result<std::unique_ptr<Station>> build_station(const DaemonConfig& config, int already_cut, sim::Species species) {
  auto st = std::make_unique<Station>();
  const bool sim_camera = config.camera_backend == "sim";
  const bool sim_gpio = config.gpio_backend == "sim";
  if (config.virtual_clock && !(sim_camera && sim_gpio))
    return invalid_argument(config.source.filename().string() +
                            ": sim.clock = \"virtual\" needs the simulated camera and GPIO; real devices run in real time");
  if (config.virtual_clock) st->clock = std::make_unique<sim::VirtualClock>();
  else st->clock = std::make_unique<hal::SteadyClock>();

  if (sim_camera || sim_gpio) {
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
    st->sim = std::make_unique<sim::SimStation>(sc, *st->clock);
  }

  if (sim_camera) {
    const SimFaults& f = config.faults;
    if (!f.camera_timeout_sections.empty() || !f.frozen_sections.empty() || !f.dropped_sections.empty()) {
      st->faulty = std::make_unique<sim::FaultyCamera>(st->sim->camera(), *st->clock);
      st->camera = st->faulty.get();
    } else {
      st->camera = &st->sim->camera();
    }
  } else if (config.camera_backend == "v4l2") {
#ifdef WOOD3D_HAVE_V4L2
    Result<std::unique_ptr<hal::v4l2::V4l2Camera>> cam = hal::v4l2::V4l2Camera::open(config.camera_device, *st->clock);
    if (!cam.is_ok()) return cam.status().with_context("camera.device = \"" + config.camera_device + "\"");
    std::shared_ptr<hal::v4l2::V4l2Camera> owned(std::move(*cam));
    st->camera = owned.get();
    st->owned.push_back(owned);
#else
    return invalid_argument("camera.backend = \"v4l2\": this build has no V4L2 backend (WOOD3D_WITH_V4L2=OFF)");
#endif
  } else if (config.camera_backend == "libcamera") {
#ifdef WOOD3D_HAVE_LIBCAMERA
    Result<std::unique_ptr<hal::libcamera_backend::LibcameraCamera>> cam =
        hal::libcamera_backend::LibcameraCamera::open(config.camera_device, *st->clock);
    if (!cam.is_ok()) return cam.status().with_context("camera.device = \"" + config.camera_device + "\"");
    std::shared_ptr<hal::libcamera_backend::LibcameraCamera> owned(std::move(*cam));
    st->camera = owned.get();
    st->owned.push_back(owned);
#else
    return invalid_argument("camera.backend = \"libcamera\": this build has no libcamera backend (WOOD3D_WITH_LIBCAMERA=OFF)");
#endif
  } else {
    return invalid_argument("camera.backend = \"" + config.camera_backend + "\": not built in this version");
  }

  if (sim_gpio) {
    st->pedal = &st->sim->pedal();
    st->microtome = &st->sim->microtome();
    st->step_complete = config.step_complete_line >= 0 ? &st->sim->step_sensor() : nullptr;
    st->scripted = true;
  } else if (config.gpio_backend == "libgpiod") {
#ifdef WOOD3D_HAVE_GPIOD
    namespace g = hal::gpiod;
    Result<std::shared_ptr<g::Chip>> chip = g::Chip::open(config.gpio_chip);
    if (!chip.is_ok()) return chip.status().with_context("gpio.chip = \"" + config.gpio_chip + "\"");
    Result<g::Bias> pedal_bias = g::parse_bias(config.pedal_bias);
    if (!pedal_bias.is_ok()) return pedal_bias.status().with_context("gpio.pedal_bias");
    Result<std::unique_ptr<g::GpiodEdgeInput>> pedal = g::GpiodEdgeInput::open(*chip, config.pedal_line, *pedal_bias, "wood3d-pedal");
    if (!pedal.is_ok()) return pedal.status().with_context("gpio.pedal_line = " + std::to_string(config.pedal_line));
    std::shared_ptr<g::GpiodEdgeInput> p(std::move(*pedal));
    st->pedal = p.get();
    st->owned.push_back(p);
    Result<std::unique_ptr<g::GpiodOutputLine>> out =
        g::GpiodOutputLine::open(*chip, config.microtome_line, config.microtome_active_low, "wood3d-microtome", *st->clock);
    if (!out.is_ok()) return out.status().with_context("gpio.microtome_line = " + std::to_string(config.microtome_line));
    std::shared_ptr<g::GpiodOutputLine> m(std::move(*out));
    st->microtome = m.get();
    st->owned.push_back(m);
    if (config.step_complete_line >= 0) {
      Result<std::unique_ptr<g::GpiodEdgeInput>> step =
          g::GpiodEdgeInput::open(*chip, config.step_complete_line, g::Bias::kAsIs, "wood3d-step-complete");
      if (!step.is_ok()) return step.status().with_context("gpio.step_complete_line = " + std::to_string(config.step_complete_line));
      std::shared_ptr<g::GpiodEdgeInput> s(std::move(*step));
      st->step_complete = s.get();
      st->owned.push_back(s);
    }
#else
    return invalid_argument("gpio.backend = \"libgpiod\": this build has no libgpiod backend (WOOD3D_WITH_LIBGPIOD=OFF)");
#endif
  } else {
    return invalid_argument("gpio.backend = \"" + config.gpio_backend + "\": expected sim or libgpiod");
  }
  return st;
}

}  // namespace wood3d::daemon
