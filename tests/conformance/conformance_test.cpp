// SPDX-License-Identifier: AGPL-3.0-or-later
// The hal conformance suites, instantiated for every registered backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>

#include "conformance.h"
#include "wood3d/acquisition/press_detector.h"

namespace wood3d::conformance {
namespace {

using std::chrono::milliseconds;

// WOOD3D_CONFORMANCE_BREAK=debounce sets the debounce window to zero, to show
// that the suite catches a broken debouncer (tests/vm and ctest's
// conformance.broken_debounce_is_caught run it and expect a failure).
bool debounce_broken_on_purpose() {
  const char* b = std::getenv("WOOD3D_CONFORMANCE_BREAK");
  return b != nullptr && std::string(b) == "debounce";
}

// --- Camera ---------------------------------------------------------------
// How far an applied continuous setting is from the request: percentage
// points for percentages, percent of the request for factors; nullopt for
// the others (size, exposure in µs, the auto switches), which must match.
std::optional<double> step_distance(hal::Setting s, const hal::CameraSettings& a, const hal::CameraSettings& w) {
  auto rel = [](double x, double y) { return std::fabs(x - y) * 100.0 / std::max(std::fabs(y), 1e-9); };
  switch (s) {
    case hal::Setting::kAnalogueGain: return rel(a.analogue_gain, w.analogue_gain);
    case hal::Setting::kGamma: return rel(a.gamma, w.gamma);
    case hal::Setting::kSaturation: return rel(a.saturation, w.saturation);
    case hal::Setting::kBrightness: return std::fabs(a.brightness_percent - w.brightness_percent);
    case hal::Setting::kBlackLevel: return std::fabs(a.black_level_percent - w.black_level_percent);
    case hal::Setting::kWhiteLevel: return std::fabs(a.white_level_percent - w.white_level_percent);
    case hal::Setting::kColourGains:
      return std::max(rel(a.colour_gains.red, w.colour_gains.red), rel(a.colour_gains.blue, w.colour_gains.blue));
    default: return std::nullopt;
  }
}

class CameraConformance : public ::testing::TestWithParam<CameraBackend> {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<CameraRig>> rig = GetParam().make();
    ASSERT_TRUE(rig.is_ok()) << GetParam().variable << ": " << rig.status().to_string();
    rig_ = std::move(*rig);
    if (!rig_) GTEST_SKIP() << GetParam().name << ": no device (" << GetParam().variable << " names one)";
  }
  void configure_and_start(const hal::CameraSettings& want) {
    const Status c = rig_->camera().configure(want);
    ASSERT_TRUE(c.is_ok()) << c.to_string();
    const Status s = rig_->camera().start();
    ASSERT_TRUE(s.is_ok()) << s.to_string();
  }
  std::unique_ptr<CameraRig> rig_;
};

TEST_P(CameraConformance, SettingsReadBackAsRequestedOrDeclaredNotApplied) {
  const hal::CameraSettings want = rig_->settings();
  configure_and_start(want);
  if (HasFatalFailure()) return;
  Result<hal::Frame> f = rig_->camera().capture(std::chrono::seconds(3));
  ASSERT_TRUE(f.is_ok()) << f.status().to_string();
  const hal::SettingSet differ = hal::differing_settings(f->metadata.applied, want);
  std::vector<std::string> undeclared, skipped, stepped;
  for (const hal::Setting s : differ.to_vector()) {
    if (f->metadata.not_applied_by_device.contains(s)) continue;
    const std::optional<double> off = step_distance(s, f->metadata.applied, want);
    const std::string text = hal::setting_name(s) + (off ? " off by " + std::to_string(*off) : std::string());
    // Declared as the control's nearest step, and no further off than one.
    if (f->metadata.on_control_step.contains(s) && off && *off <= rig_->control_step()) {
      stepped.push_back(text);
      continue;
    }
    undeclared.push_back(text);
  }
  RecordProperty("applied_on_the_control_step", ::testing::PrintToString(stepped));
  for (const hal::Setting s : f->metadata.not_applied_by_device.to_vector()) skipped.push_back(hal::setting_name(s));
  EXPECT_TRUE(undeclared.empty()) << "applied differs from requested without being declared: " << ::testing::PrintToString(undeclared);
  RecordProperty("not_applied_by_device", ::testing::PrintToString(skipped));  // listed, not silently passed
  EXPECT_FALSE(f->metadata.not_applied_by_device.contains(hal::Setting::kResolution));
}

TEST_P(CameraConformance, FramesAreRgbAtTheSizeAndTheSequenceIsContinuous) {
  const hal::CameraSettings want = rig_->settings();
  configure_and_start(want);
  if (HasFatalFailure()) return;
  std::uint64_t last = 0;
  for (int k = 0; k < 4; ++k) {
    Result<hal::Frame> f = rig_->camera().capture(std::chrono::seconds(3));
    ASSERT_TRUE(f.is_ok()) << f.status().to_string();
    EXPECT_EQ(f->rgb.width, want.width);
    EXPECT_EQ(f->rgb.height, want.height);
    EXPECT_EQ(f->rgb.channels, 3);
    EXPECT_EQ(f->rgb.pixels.size(), static_cast<std::size_t>(want.width) * static_cast<std::size_t>(want.height) * 3u);
    if (k > 0) {  // no frame lost: the device's counter moves by one per frame seen or passed over
      EXPECT_EQ(f->metadata.sequence, last + 1 + f->metadata.stale_skipped) << "frame " << k;
    }
    last = f->metadata.sequence;
  }
}

// The station captures after the microtome has stepped: a frame exposed
// while it waited for the pedal shows the previous slide.
TEST_P(CameraConformance, TheFrameIsExposedAfterTheCaptureWasAskedFor) {
  configure_and_start(rig_->settings());
  if (HasFatalFailure()) return;
  rig_->clock().sleep_for(milliseconds(300));  // a streaming device fills its buffers meanwhile
  for (int k = 0; k < 2; ++k) {
    const hal::Nanos asked = rig_->clock().now();
    Result<hal::Frame> f = rig_->camera().capture(std::chrono::seconds(3));
    ASSERT_TRUE(f.is_ok()) << f.status().to_string();
    EXPECT_GE(f->metadata.timestamp, asked) << "capture " << k << ": exposure began "
                                            << (asked - f->metadata.timestamp).count() / 1000 << " us before it was asked for";
    RecordProperty("stale_skipped_" + std::to_string(k), static_cast<int>(f->metadata.stale_skipped));
    rig_->clock().sleep_for(milliseconds(150));
  }
}

TEST_P(CameraConformance, ACaptureThatFindsNoFrameTimesOutInTimeAndTheCameraRecovers) {
  configure_and_start(rig_->settings());
  if (HasFatalFailure()) return;
  if (!rig_->stall_next_capture()) GTEST_SKIP() << GetParam().name << ": cannot stall a real device on demand";
  const hal::Nanos before = rig_->clock().now();
  Result<hal::Frame> f = rig_->camera().capture(milliseconds(500));
  EXPECT_EQ(f.status().code(), ErrorCode::kTimeout);
  const hal::Nanos waited = rig_->clock().now() - before;
  EXPECT_GE(waited, milliseconds(500));
  EXPECT_LT(waited, milliseconds(1500));
  const Status r = rig_->camera().restart();
  ASSERT_TRUE(r.is_ok()) << r.to_string();
  Result<hal::Frame> after = rig_->camera().capture(std::chrono::seconds(3));
  EXPECT_TRUE(after.is_ok()) << after.status().to_string();
}

INSTANTIATE_TEST_SUITE_P(Backends, CameraConformance, ::testing::ValuesIn(camera_backends()),
                         [](const auto& info) { return info.param.name; });

// --- Edge input -------------------------------------------------------------
class EdgeConformance : public ::testing::TestWithParam<EdgeBackend> {
 protected:
  // The rig playing `script`, or null after a skip or a failure.
  void make(const PressScript& script, std::unique_ptr<EdgeRig>* rig) {
    Result<std::unique_ptr<EdgeRig>> made = GetParam().make(script);
    ASSERT_TRUE(made.is_ok()) << GetParam().variable << ": " << made.status().to_string();
    if (!*made) GTEST_SKIP() << GetParam().name << ": no device (" << GetParam().variable << " names one)";
    *rig = std::move(*made);
  }
};

// Bounce toggles 5 ms apart: every toggle is its own event, in time order,
// and the last edge of each burst has the kind the line settled to. The
// kinds inside a burst may repeat on a real line: the v1 GPIO uAPI (libgpiod
// 1.6) reads an event's kind from the line's level when its interrupt thread
// runs, so a toggle that comes before that thread does takes the next
// toggle's kind (seen on gpio-sim in the guest: 2 of 30 at 2 and at 5 ms).
// The count of those is recorded, not judged; the debouncer relies on
// levels, not on kinds (next test).
TEST_P(EdgeConformance, EveryEdgeArrivesInTimeOrderAndEachBurstEndsOnTheSettledKind) {
  PressScript script;
  script.bounces = 4;
  script.bounce_window = milliseconds(20);
  std::unique_ptr<EdgeRig> rig;
  make(script, &rig);
  if (!rig) return;
  const hal::Edge press_kind = rig->active_low() ? hal::Edge::kFalling : hal::Edge::kRising;
  const hal::Edge release_kind = rig->active_low() ? hal::Edge::kRising : hal::Edge::kFalling;
  std::vector<hal::EdgeEvent> seen;
  while (true) {
    Result<hal::EdgeEvent> e = rig->input().wait_edge(milliseconds(600));
    if (!e.is_ok()) {
      EXPECT_EQ(e.status().code(), ErrorCode::kTimeout) << e.status().to_string();
      break;
    }
    seen.push_back(*e);
  }
  ASSERT_EQ(static_cast<int>(seen.size()), script.presses * 2 * (1 + script.bounces));  // each transition and its toggles
  int repeated = 0;
  for (std::size_t k = 0; k < seen.size(); ++k) {
    if (k > 0) {
      EXPECT_GE(seen[k].timestamp, seen[k - 1].timestamp) << "edge " << k;
      repeated += seen[k].edge == seen[k - 1].edge;
    }
    const std::size_t burst = k / static_cast<std::size_t>(1 + script.bounces);
    if ((k + 1) % static_cast<std::size_t>(1 + script.bounces) == 0) {  // the burst's last edge
      EXPECT_EQ(seen[k].edge, burst % 2 == 0 ? press_kind : release_kind) << "burst " << burst;
    }
  }
  RecordProperty("edges_of_a_repeated_kind", repeated);
  Result<bool> level = rig->input().read_level();
  ASSERT_TRUE(level.is_ok()) << level.status().to_string();
  EXPECT_EQ(*level, rig->active_low()) << "released at the end";
}

// Contact bounce as a foot switch makes it: four toggles within 3 ms of each
// transition. Whatever the input merges, the debouncer sees one press per
// physical press.
TEST_P(EdgeConformance, EachBouncyPressIsExactlyOnePress) {
  PressScript script;
  std::unique_ptr<EdgeRig> rig;
  make(script, &rig);
  if (!rig) return;
  acquisition::PressDetectorConfig pc;
  pc.active_low = rig->active_low();
  if (debounce_broken_on_purpose()) pc.confirm = pc.hold_off = hal::Nanos::zero();
  acquisition::PressDetector presses(rig->input(), rig->clock(), pc);
  std::vector<hal::Nanos> at;
  while (true) {
    Result<acquisition::Press> p = presses.wait_press(milliseconds(800));
    if (!p.is_ok()) break;
    at.push_back(p->timestamp);
  }
  EXPECT_EQ(static_cast<int>(at.size()), script.presses);
  for (std::size_t k = 1; k < at.size(); ++k)  // one press per interval, not two close together
    EXPECT_GE(at[k] - at[k - 1], script.interval / 2) << "press " << k;
}

INSTANTIATE_TEST_SUITE_P(Backends, EdgeConformance, ::testing::ValuesIn(edge_backends()),
                         [](const auto& info) { return info.param.name; });

// --- Output line ------------------------------------------------------------
class OutputConformance : public ::testing::TestWithParam<OutputBackend> {};

// Three pulses 20 ms apart, as the microtome gets them (one per section,
// never back to back: an observer could not tell two from one long one).
TEST_P(OutputConformance, APulseIsSeenOnTheLineWithItsWidthAndTheLineEndsReleased) {
  Result<std::unique_ptr<OutputRig>> made = GetParam().make();
  ASSERT_TRUE(made.is_ok()) << GetParam().variable << ": " << made.status().to_string();
  std::unique_ptr<OutputRig> rig = std::move(*made);
  if (!rig) GTEST_SKIP() << GetParam().name << ": no device (" << GetParam().variable << " names one)";
  for (int k = 0; k < 3; ++k) {
    const Status s = rig->line().pulse(milliseconds(20));
    ASSERT_TRUE(s.is_ok()) << s.to_string();
    rig->clock().sleep_for(milliseconds(20));
  }
  EXPECT_FALSE(rig->line().level());
  const std::vector<hal::Nanos> seen = rig->observed_pulses();
  ASSERT_EQ(seen.size(), 3u);
  for (const hal::Nanos w : seen) {  // within 5 ms of the request, as far as the observer can tell
    EXPECT_GE(w, milliseconds(20) - rig->observer_jitter()) << "pulse width";
    EXPECT_LE(w, milliseconds(25) + rig->observer_jitter()) << "pulse width";
    RecordProperty("pulse_us", static_cast<int>(w.count() / 1000));
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, OutputConformance, ::testing::ValuesIn(output_backends()),
                         [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace wood3d::conformance
