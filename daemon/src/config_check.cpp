// SPDX-License-Identifier: AGPL-3.0-or-later
#include "config_check.h"

#include <string>

#include "daemon_config.h"
#include "station_builder.h"
#include "wood3d/hal/frame.h"

namespace wood3d::daemon {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string value_of(const hal::CameraSettings& s, hal::Setting which) {
  using hal::Setting;
  switch (which) {
    case Setting::kResolution: return std::to_string(s.width) + "x" + std::to_string(s.height);
    case Setting::kExposure: return std::to_string(s.exposure_us);
    case Setting::kAnalogueGain: return num(s.analogue_gain);
    case Setting::kGamma: return num(s.gamma);
    case Setting::kSaturation: return num(s.saturation);
    case Setting::kBrightness: return num(s.brightness_percent);
    case Setting::kBlackLevel: return num(s.black_level_percent);
    case Setting::kWhiteLevel: return num(s.white_level_percent);
    case Setting::kAutoExposure: return s.auto_exposure ? "on" : "off";
    case Setting::kAutoWhiteBalance: return s.auto_white_balance ? "on" : "off";
    case Setting::kColourGains:
      return "red " + num(s.colour_gains.red) + ", blue " + num(s.colour_gains.blue);
  }
  return "?";
}

// One frame at the configured settings; what the device applied, setting by setting.
Status check_camera(const DaemonConfig& config, hal::Camera& camera, std::FILE* out) {
  const std::string where = config.source.filename().string() + ": camera (" + camera.name() + ")";
  WOOD3D_RETURN_IF_ERROR(camera.configure(config.camera).with_context(where + ": configure"));
  WOOD3D_RETURN_IF_ERROR(camera.start().with_context(where + ": start"));
  Result<hal::Frame> frame = camera.capture(config.session.cycle.capture_timeout);
  camera.stop();
  if (!frame.is_ok()) return frame.status().with_context(where + ": capture");
  const hal::FrameMetadata& m = frame->metadata;
  std::fprintf(out, "camera %s: one frame %dx%d\n", camera.name().c_str(), frame->rgb.width, frame->rgb.height);
  const hal::SettingSet differ = hal::differing_settings(config.camera, m.applied);
  int cannot = 0;
  for (int i = 0; i < hal::kSettingCount; ++i) {
    const auto s = static_cast<hal::Setting>(i);
    std::string how = "applied by the device";
    if (m.applied_in_software.contains(s)) how = "CANNOT be applied by the device: applied in software";
    else if (m.not_applied_by_device.contains(s)) how = "CANNOT be applied by the device: NOT applied";
    else if (m.on_control_step.contains(s)) how = "applied by the device at its control's nearest step";
    else if (differ.contains(s)) how = "DIFFERS from the request";
    if (m.not_applied_by_device.contains(s) || m.applied_in_software.contains(s)) ++cannot;
    std::fprintf(out, "  %-20s requested %-24s read back %-24s %s\n", hal::setting_name(s),
                 value_of(config.camera, s).c_str(), value_of(m.applied, s).c_str(), how.c_str());
  }
  std::fprintf(out, "camera: %d of %d settings cannot be applied by the device\n", cannot, hal::kSettingCount);
  return Status::ok();
}

}  // namespace

Status check_config(const std::filesystem::path& path, std::FILE* out) {
  Result<DaemonConfig> loaded = load_daemon_config(path);
  if (!loaded.is_ok()) return loaded.status();
  const DaemonConfig& config = *loaded;
  const std::string file = config.source.filename().string();
  std::fprintf(out, "config %s: valid (camera %s \"%s\", gpio %s \"%s\", data_dir %s)\n", path.c_str(),
               config.camera_backend.c_str(), config.camera_device.c_str(), config.gpio_backend.c_str(),
               config.gpio_chip.c_str(), config.data_dir.c_str());
  Result<std::unique_ptr<Station>> station = build_station(config, 0, config.species);
  if (!station.is_ok()) return station.status().with_context(file);
  if (config.gpio_backend == "sim") {
    std::fprintf(out, "gpio: simulated pedal, microtome%s\n", config.step_complete_line >= 0 ? " and step-complete line" : "");
  } else {
    std::fprintf(out, "gpio %s: opened pedal line %d (input, bias %s), microtome line %d (output)", config.gpio_chip.c_str(),
                 config.pedal_line, config.pedal_bias.c_str(), config.microtome_line);
    if (config.step_complete_line >= 0) std::fprintf(out, ", step-complete line %d (input)", config.step_complete_line);
    std::fprintf(out, "\n");
  }
  WOOD3D_RETURN_IF_ERROR(check_camera(config, *(*station)->camera, out));
  std::fprintf(out, "check-config: %s is usable; no session was opened\n", path.c_str());
  return Status::ok();
}

}  // namespace wood3d::daemon
