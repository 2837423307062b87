// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/camera_settings.h"

#include <cmath>
#include <sstream>

namespace wood3d::hal {

const char* setting_name(Setting s) {
  switch (s) {
    case Setting::kResolution: return "resolution";
    case Setting::kExposure: return "exposure_us";
    case Setting::kAnalogueGain: return "analogue_gain";
    case Setting::kGamma: return "gamma";
    case Setting::kSaturation: return "saturation";
    case Setting::kBrightness: return "brightness_percent";
    case Setting::kBlackLevel: return "black_level_percent";
    case Setting::kWhiteLevel: return "white_level_percent";
    case Setting::kAutoExposure: return "auto_exposure";
    case Setting::kAutoWhiteBalance: return "auto_white_balance";
    case Setting::kColourGains: return "colour_gains";
  }
  return "unknown";
}

std::vector<Setting> SettingSet::to_vector() const {
  std::vector<Setting> out;
  for (int i = 0; i < kSettingCount; ++i) {
    const auto s = static_cast<Setting>(i);
    if (contains(s)) out.push_back(s);
  }
  return out;
}

namespace {

template <typename T>
Status out_of_range(const char* field, T value, const char* rule) {
  std::ostringstream m;
  m << "camera setting " << field << " = " << value << ": " << rule;
  return invalid_argument(m.str());
}

// Settings compare equal within what any backend can represent: exposure to
// the microsecond, the rest to 1e-6.
bool close(double a, double b) { return std::fabs(a - b) <= 1e-6 * std::max(1.0, std::fabs(b)); }

}  // namespace

Status validate(const CameraSettings& s) {
  if (s.width <= 0 || s.width > 16384) return out_of_range("width", s.width, "must be in 1..16384");
  if (s.height <= 0 || s.height > 16384) return out_of_range("height", s.height, "must be in 1..16384");
  if (s.exposure_us <= 0 || s.exposure_us > 60'000'000)
    return out_of_range("exposure_us", s.exposure_us, "must be in 1..60000000 (60 s)");
  if (!(s.analogue_gain >= 1.0 && s.analogue_gain <= 64.0))
    return out_of_range("analogue_gain", s.analogue_gain, "must be in 1..64");
  if (!(s.gamma > 0.05 && s.gamma <= 5.0)) return out_of_range("gamma", s.gamma, "must be in (0.05, 5]");
  if (!(s.saturation >= 0.0 && s.saturation <= 4.0))
    return out_of_range("saturation", s.saturation, "must be in 0..4");
  if (!(s.brightness_percent > 0.0 && s.brightness_percent <= 100.0))
    return out_of_range("brightness_percent", s.brightness_percent, "must be in (0, 100]");
  if (!(s.black_level_percent >= 0.0 && s.black_level_percent < 100.0))
    return out_of_range("black_level_percent", s.black_level_percent, "must be in [0, 100)");
  if (!(s.white_level_percent > s.black_level_percent && s.white_level_percent <= 100.0))
    return out_of_range("white_level_percent", s.white_level_percent,
                        "must be above black_level_percent and at most 100");
  if (!(s.colour_gains.red > 0.0 && s.colour_gains.red <= 8.0))
    return out_of_range("colour_gains.red", s.colour_gains.red, "must be in (0, 8]");
  if (!(s.colour_gains.blue > 0.0 && s.colour_gains.blue <= 8.0))
    return out_of_range("colour_gains.blue", s.colour_gains.blue, "must be in (0, 8]");
  return Status::ok();
}

SettingSet differing_settings(const CameraSettings& a, const CameraSettings& b) {
  SettingSet d;
  if (a.width != b.width || a.height != b.height) d.insert(Setting::kResolution);
  if (a.exposure_us != b.exposure_us) d.insert(Setting::kExposure);
  if (!close(a.analogue_gain, b.analogue_gain)) d.insert(Setting::kAnalogueGain);
  if (!close(a.gamma, b.gamma)) d.insert(Setting::kGamma);
  if (!close(a.saturation, b.saturation)) d.insert(Setting::kSaturation);
  if (!close(a.brightness_percent, b.brightness_percent)) d.insert(Setting::kBrightness);
  if (!close(a.black_level_percent, b.black_level_percent)) d.insert(Setting::kBlackLevel);
  if (!close(a.white_level_percent, b.white_level_percent)) d.insert(Setting::kWhiteLevel);
  if (a.auto_exposure != b.auto_exposure) d.insert(Setting::kAutoExposure);
  if (a.auto_white_balance != b.auto_white_balance) d.insert(Setting::kAutoWhiteBalance);
  if (!close(a.colour_gains.red, b.colour_gains.red) || !close(a.colour_gains.blue, b.colour_gains.blue))
    d.insert(Setting::kColourGains);
  return d;
}

}  // namespace wood3d::hal
