// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// One conformance suite per hal interface, written once and run against
// every implementation: a "rig" wraps one backend together with whatever
// can stimulate or observe it (for the simulated pedal, its script; for a
// gpio-sim chip in the QEMU guest, the sysfs pull files). The simulated
// rigs run in the normal test run; a real rig registers itself only when
// its device is named in the environment, and its tests skip otherwise.
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "wood3d/hal/camera.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"
#include "wood3d/hal/output_line.h"

namespace wood3d::conformance {

struct CameraRig {
  virtual ~CameraRig() = default;
  virtual hal::Camera& camera() = 0;
  virtual hal::Clock& clock() = 0;
  // Settings the device is expected to hold exactly (size, exposure, ...):
  // everything else may be declared not applied by the device.
  virtual hal::CameraSettings settings() = 0;
  // Make the next capture find no frame (a simulated stall), or false when
  // the rig cannot (real devices: the timeout case is skipped).
  virtual bool stall_next_capture() = 0;
  // A real control has steps (brightness 90 % of 0..255 is 230, 90.2 %):
  // how far a setting the frame declares on_control_step may be from the
  // request, in percentage points for percentages and percent of the
  // request for factors. The suite lists every setting it let through.
  virtual double control_step() const { return 0.0; }
};

// A pedal-like input that plays `presses` presses, each held `hold` with
// `bounces` extra toggles within `bounce_window` after each transition.
struct PressScript {
  int presses = 3;
  hal::Nanos first = std::chrono::milliseconds(100);
  hal::Nanos interval = std::chrono::milliseconds(400);
  hal::Nanos hold = std::chrono::milliseconds(120);
  int bounces = 4;
  hal::Nanos bounce_window = std::chrono::milliseconds(3);
};

struct EdgeRig {
  virtual ~EdgeRig() = default;
  virtual hal::EdgeInput& input() = 0;
  virtual hal::Clock& clock() = 0;
  virtual bool active_low() const = 0;
};

struct OutputRig {
  virtual ~OutputRig() = default;
  virtual hal::OutputLine& line() = 0;
  virtual hal::Clock& clock() = 0;
  // Widths of the pulses seen on the line so far, as observed from outside.
  virtual std::vector<hal::Nanos> observed_pulses() = 0;
  // How far the observer itself may be off: 0 for the simulated line, which
  // records widths exactly; a polling observer in an emulated guest sees a
  // rise or a fall late when it is descheduled (17.5 ms seen for 20 ms).
  virtual hal::Nanos observer_jitter() const { return hal::Nanos::zero(); }
};

// make(): a null rig when the environment names no device (the tests skip,
// saying which variable would name one); an error when it names one that
// cannot be opened (the tests fail: a named device that is not there is a
// broken rig, not an absent one).
struct CameraBackend {
  std::string name;
  std::function<Result<std::unique_ptr<CameraRig>>()> make;
  std::string variable;  // the environment variable naming the device ("" for sim)
};
struct EdgeBackend {
  std::string name;
  std::function<Result<std::unique_ptr<EdgeRig>>(const PressScript&)> make;
  std::string variable;
};
struct OutputBackend {
  std::string name;
  std::function<Result<std::unique_ptr<OutputRig>>()> make;
  std::string variable;
};

// gtest prints parameters in test listings: by name, not as bytes.
inline void PrintTo(const CameraBackend& b, std::ostream* os) { *os << b.name; }
inline void PrintTo(const EdgeBackend& b, std::ostream* os) { *os << b.name; }
inline void PrintTo(const OutputBackend& b, std::ostream* os) { *os << b.name; }

std::vector<CameraBackend> camera_backends();
std::vector<EdgeBackend> edge_backends();
std::vector<OutputBackend> output_backends();

}  // namespace wood3d::conformance
