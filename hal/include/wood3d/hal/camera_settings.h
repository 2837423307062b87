// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The camera is held at fixed settings for a whole session: every section must
// be imaged under the same light so that thresholds mean the same thing from
// section to section (the WOOD3D paper's main difficulty). The defaults are the
// paper's Table I (Leica DFC280 through "DFC TWAIN 6.9.0").

#include <cstdint>
#include <string>
#include <vector>

#include "wood3d/base/status.h"

namespace wood3d::hal {

// Fixed white balance: multipliers of the red and blue channels relative to
// green (libcamera's ColourGains convention).
struct ColourGains {
  double red = 1.0;
  double blue = 1.0;
  friend bool operator==(const ColourGains&, const ColourGains&) = default;
};

struct CameraSettings {
  int width = 1280;
  int height = 1024;
  std::int64_t exposure_us = 248640;  // 248.64 ms
  double analogue_gain = 1.0;
  double gamma = 0.6;                 // output = input^gamma on [0, 1]
  double saturation = 1.5;            // 1 = unchanged, 0 = grey
  double brightness_percent = 90.0;   // fraction of full scale an unobstructed field reaches
  double black_level_percent = 0.0;   // input at or below this maps to 0
  double white_level_percent = 100.0; // input at or above this maps to full scale
  bool auto_exposure = false;
  bool auto_white_balance = false;
  ColourGains colour_gains{};

  friend bool operator==(const CameraSettings&, const CameraSettings&) = default;
};

// The individual settings, so that a backend can say which of them it could
// not apply in hardware (and software therefore must).
enum class Setting : std::uint8_t {
  kResolution,
  kExposure,
  kAnalogueGain,
  kGamma,
  kSaturation,
  kBrightness,
  kBlackLevel,
  kWhiteLevel,
  kAutoExposure,
  kAutoWhiteBalance,
  kColourGains,
};
inline constexpr int kSettingCount = 11;

const char* setting_name(Setting s);

// A small set of Settings (bit mask).
class SettingSet {
 public:
  SettingSet() = default;
  void insert(Setting s) { bits_ |= bit(s); }
  void erase(Setting s) { bits_ &= static_cast<std::uint32_t>(~bit(s)); }
  bool contains(Setting s) const { return (bits_ & bit(s)) != 0; }
  bool empty() const { return bits_ == 0; }
  std::vector<Setting> to_vector() const;
  friend bool operator==(const SettingSet&, const SettingSet&) = default;

 private:
  static std::uint32_t bit(Setting s) { return 1u << static_cast<unsigned>(s); }
  std::uint32_t bits_ = 0;
};

// Checks ranges a real camera could possibly honour; the error names the field
// and the value ("exposure_us = -5: must be positive").
Status validate(const CameraSettings& settings);

// The settings in which `a` and `b` differ (for "applied != requested").
SettingSet differing_settings(const CameraSettings& a, const CameraSettings& b);

}  // namespace wood3d::hal
