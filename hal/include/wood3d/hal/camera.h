// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A still camera held at fixed settings. The public methods are not virtual:
// they keep the state (configured, started) and check what every backend must
// honour, then call the protected hooks that a backend fills in. Backends:
// sim::SimCamera now; libcamera and V4L2 in their own folders.
//
// Thread-safety: a Camera is used from one thread at a time.

#include <string>

#include "wood3d/base/status.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/frame.h"

namespace wood3d::hal {

class Camera {
 public:
  virtual ~Camera() = default;
  Camera(const Camera&) = delete;
  Camera& operator=(const Camera&) = delete;

  // Validates and applies `settings`. Allowed while stopped or started.
  Status configure(const CameraSettings& settings);
  Status start();
  void stop();
  // Stop and start again, keeping the settings: what a station does after a
  // capture timeout instead of giving up.
  Status restart();

  // One still. kTimeout when no frame arrives within `timeout`. The frame's
  // size is checked against the configured resolution.
  Result<Frame> capture(Nanos timeout);

  bool is_configured() const { return configured_; }
  bool is_started() const { return started_; }
  const CameraSettings& requested_settings() const { return requested_; }

  // A human-readable identity ("sim:spruce", "libcamera:/base/...").
  virtual std::string name() const = 0;

 protected:
  Camera() = default;
  virtual Status do_configure(const CameraSettings& settings) = 0;
  virtual Status do_start() = 0;
  virtual void do_stop() = 0;
  virtual Result<Frame> do_capture(Nanos timeout) = 0;

 private:
  CameraSettings requested_{};
  bool configured_ = false;
  bool started_ = false;
};

}  // namespace wood3d::hal
