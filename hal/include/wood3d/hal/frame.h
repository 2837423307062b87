// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

#include <cstdint>

#include "wood3d/base/image.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/hal/clock.h"

namespace wood3d::hal {

struct FrameMetadata {
  std::uint64_t sequence = 0;  // the device's own counter; a gap means a lost frame
  // Frames the backend passed over since the frame it returned before this
  // one, because they were exposed before this capture was asked for (a
  // streaming device fills its buffers between sections). They are not lost
  // frames: sequence - previous - 1 - stale_skipped is.
  std::uint64_t stale_skipped = 0;
  Nanos timestamp{0};          // start of exposure, on the station's Clock
  CameraSettings applied;      // what the device reports it actually used
  // Settings the device could not apply itself. Either the backend applied
  // them in software (then they are also in `applied_in_software`) or whoever
  // consumes the frame must.
  SettingSet not_applied_by_device;
  SettingSet applied_in_software;
  // Settings the device holds at the step of its control nearest the
  // request (brightness 90 % on a 0..255 control is 230: 90.2 %): `applied`
  // says the value, it is stable, and it is not a mismatch. A value off the
  // grid, or one that moves, is not in here.
  SettingSet on_control_step;
};

struct Frame {
  ImageU8 rgb;  // 3 channels, R G B, width x height of the configured settings
  FrameMetadata metadata;
};

}  // namespace wood3d::hal
