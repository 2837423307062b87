// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// wood3dd's configuration: a TOML file with every setting of the station.
// Every key is checked: a wrong type, a value out of range or a key that is
// not known is an error naming the file, the key and the value
// ("sim.toml: camera.exposure_us = -5: must be positive").
// config/sim.toml is the simulated station, documented key by key.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "wood3d/base/png.h"
#include "wood3d/acquisition/press_detector.h"
#include "wood3d/acquisition/session.h"
#include "wood3d/base/status.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::daemon {

struct SimSessionScript {
  bool open_at_launch = true;   // start (or resume) a session when the daemon starts
  std::string id;               // session id; empty: from the UTC time
  int presses = 40;             // pedal presses to play (a resumed session plays the rest)
  std::int64_t interval_ms = 1500;
  int bounce_min = 2, bounce_max = 5;
  std::int64_t bounce_window_ms = 3;
  bool exit_when_done = true;   // finish the session and exit after the last press
};

struct SimFaults {
  std::vector<int> camera_timeout_sections;  // these sections time out on every attempt
  std::vector<int> frozen_sections;          // first frame of these is frozen
  std::vector<int> dropped_sections;         // a frame is dropped before these
  std::vector<int> storage_error_sections;   // the PNG write of these fails (a few times)
};

struct DaemonConfig {
  std::filesystem::path source;  // the file it came from

  // [storage]
  std::filesystem::path data_dir = "/var/lib/wood3d";
  PngCompression png = PngCompression::kFast;

  // [camera]
  std::string camera_backend = "sim";  // sim | v4l2
  std::string camera_device = "/dev/video0";  // v4l2
  hal::CameraSettings camera{};

  // [gpio]
  std::string gpio_backend = "sim";  // sim | libgpiod
  std::string gpio_chip = "gpiochip0";
  int pedal_line = 17, microtome_line = 27, step_complete_line = -1;  // -1: none
  std::string pedal_bias = "pull-up";  // as-is | disabled | pull-up | pull-down
  bool microtome_active_low = false;
  acquisition::PressDetectorConfig pedal{};
  acquisition::SessionConfig session{};

  // [pipeline]
  bool pipeline = true;
  bool live_mesh = false;    // grow pipeline/mesh.inp section by section
  pipeline::ElasticConfig elastic{};  // deformation, grid_spacing_px, regularisation, window_sections, max_distortion_px
  int live_mesh_bin = 4;
  int live_mesh_subdivide = 0;

  // [control]
  bool control = true;
  std::string listen = "127.0.0.1";
  int port = 8733;                   // 0: any free port (written to DATA_DIR/control.json)
  std::filesystem::path token_file;  // empty: DATA_DIR/token
  // TLS (PEM files, both or neither; relative to the config's folder):
  // unset, a self-signed pair made under DATA_DIR/tls/. TLS is used beyond
  // loopback always (plain HTTP is refused there), on loopback when these are set.
  std::filesystem::path tls_certificate;
  std::filesystem::path tls_key;

  // [console]
  // The operator's page (console/: index.html, its modules, and three.js
  // under node_modules/three/build/); empty: no page, the API alone. The
  // default is the build's WOOD3D_CONSOLE_DIR (the source tree's console/).
  std::filesystem::path console_root;

  // [sim]
  sim::Species species = sim::Species::kSpruce;
  std::uint64_t seed = 1;
  bool virtual_clock = true;
  SimSessionScript script{};
  SimFaults faults{};
};

Result<DaemonConfig> load_daemon_config(const std::filesystem::path& path);

}  // namespace wood3d::daemon
