// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// JSON forms of the station's value types, for manifests and sidecars.
// Internal to the command-line tool (acquisition has the camera settings).

#include <nlohmann/json.hpp>

#include "wood3d/acquisition/settings_json.h"
#include "wood3d/base/affine2.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/sim/disturbances.h"
#include "wood3d/sim/section_plan.h"

namespace wood3d::report {

nlohmann::ordered_json affine_json(const Affine2& a);  // [[a, b, tx], [c, d, ty]]
using acquisition::camera_settings_json;  // shared with the session sidecars
nlohmann::ordered_json disturbances_json(const sim::Disturbances& d);
nlohmann::ordered_json conditions_json(const sim::SectionConditions& c);

}  // namespace wood3d::report
