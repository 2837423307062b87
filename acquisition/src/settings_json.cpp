// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/acquisition/settings_json.h"

namespace wood3d::acquisition {

nlohmann::ordered_json camera_settings_json(const hal::CameraSettings& s) {
  nlohmann::ordered_json j;
  j["width"] = s.width;
  j["height"] = s.height;
  j["exposure_us"] = s.exposure_us;
  j["analogue_gain"] = s.analogue_gain;
  j["gamma"] = s.gamma;
  j["saturation"] = s.saturation;
  j["brightness_percent"] = s.brightness_percent;
  j["black_level_percent"] = s.black_level_percent;
  j["white_level_percent"] = s.white_level_percent;
  j["auto_exposure"] = s.auto_exposure;
  j["auto_white_balance"] = s.auto_white_balance;
  j["colour_gains"] = {{"red", s.colour_gains.red}, {"blue", s.colour_gains.blue}};
  return j;
}

nlohmann::ordered_json setting_set_json(const hal::SettingSet& s) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const hal::Setting x : s.to_vector()) j.push_back(hal::setting_name(x));
  return j;
}

}  // namespace wood3d::acquisition
