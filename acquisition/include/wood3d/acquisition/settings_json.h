// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// JSON forms of the camera's settings, for sidecars, manifests and the API.
#include <nlohmann/json.hpp>

#include "wood3d/hal/camera_settings.h"

namespace wood3d::acquisition {

nlohmann::ordered_json camera_settings_json(const hal::CameraSettings& s);
nlohmann::ordered_json setting_set_json(const hal::SettingSet& s);  // ["gamma", "black_level", ...]

}  // namespace wood3d::acquisition
