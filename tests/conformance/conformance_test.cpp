// SPDX-License-Identifier: AGPL-3.0-or-later
// The hal conformance suites, instantiated for every registered backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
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
class CameraConformance : public ::testing::TestWithParam<CameraBackend> {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<CameraRig>> rig = GetParam().make();
    ASSERT_TRUE(rig.is_ok()) << GetParam().variable << ": " << rig.status().to_string();
    rig_ = std::move(*rig);
    if (!rig_) GTEST_SKIP() << GetParam().name << ": no device (" << GetParam().variable << " names one)";
  }
  std::unique_ptr<CameraRig> rig_;
};

TEST_P(CameraConformance, SettingsReadBackAsRequestedOrDeclaredNotApplied) {
  const hal::CameraSettings want = rig_->settings();
  ASSERT_TRUE(rig_->camera().configure(want).is_ok());
  ASSERT_TRUE(rig_->camera().start().is_ok());
  Result<hal::Frame> f = rig_->camera().capture(std::chrono::seconds(3));
  ASSERT_TRUE(f.is_ok()) << f.status().to_string();
  const hal::SettingSet differ = hal::differing_settings(f->metadata.applied, want);
  std::vector<std::string> undeclared, skipped;
  for (const hal::Setting s : differ.to_vector())
    if (!f->metadata.not_applied_by_device.contains(s)) undeclared.push_back(hal::setting_name(s));
  for (const hal::Setting s : f->metadata.not_applied_by_device.to_vector()) skipped.push_back(hal::setting_name(s));
  EXPECT_TRUE(undeclared.empty()) << "applied differs from requested without being declared: " << ::testing::PrintToString(undeclared);
  RecordProperty("not_applied_by_device", ::testing::PrintToString(skipped));  // listed, not silently passed
  EXPECT_FALSE(f->metadata.not_applied_by_device.contains(hal::Setting::kResolution));
}

TEST_P(CameraConformance, FramesAreRgbAtTheSizeAndTheSequenceIsContinuous) {
  const hal::CameraSettings want = rig_->settings();
  ASSERT_TRUE(rig_->camera().configure(want).is_ok());
  ASSERT_TRUE(rig_->camera().start().is_ok());
  std::uint64_t last = 0;
  for (int k = 0; k < 4; ++k) {
    Result<hal::Frame> f = rig_->camera().capture(std::chrono::seconds(3));
    ASSERT_TRUE(f.is_ok()) << f.status().to_string();
    EXPECT_EQ(f->rgb.width, want.width);
    EXPECT_EQ(f->rgb.height, want.height);
    EXPECT_EQ(f->rgb.channels, 3);
    EXPECT_EQ(f->rgb.pixels.size(), static_cast<std::size_t>(want.width) * static_cast<std::size_t>(want.height) * 3u);
    if (k > 0) {
      EXPECT_EQ(f->metadata.sequence, last + 1) << "frame " << k;
    }
    last = f->metadata.sequence;
  }
}

TEST_P(CameraConformance, ACaptureThatFindsNoFrameTimesOutInTimeAndTheCameraRecovers) {
  ASSERT_TRUE(rig_->camera().configure(rig_->settings()).is_ok());
  ASSERT_TRUE(rig_->camera().start().is_ok());
  if (!rig_->stall_next_capture()) GTEST_SKIP() << GetParam().name << ": cannot stall a real device on demand";
  const hal::Nanos before = rig_->clock().now();
  Result<hal::Frame> f = rig_->camera().capture(milliseconds(500));
  EXPECT_EQ(f.status().code(), ErrorCode::kTimeout);
  const hal::Nanos waited = rig_->clock().now() - before;
  EXPECT_GE(waited, milliseconds(500));
  EXPECT_LT(waited, milliseconds(1500));
  ASSERT_TRUE(rig_->camera().restart().is_ok());
  EXPECT_TRUE(rig_->camera().capture(std::chrono::seconds(3)).is_ok());
}

INSTANTIATE_TEST_SUITE_P(Backends, CameraConformance, ::testing::ValuesIn(camera_backends()),
                         [](const auto& info) { return info.param.name; });

// --- Edge input -------------------------------------------------------------
class EdgeConformance : public ::testing::TestWithParam<EdgeBackend> {};

TEST_P(EdgeConformance, EdgesAlternateInTimeOrderAndEachBouncyPressIsOnePress) {
  PressScript script;
  Result<std::unique_ptr<EdgeRig>> made = GetParam().make(script);
  ASSERT_TRUE(made.is_ok()) << GetParam().variable << ": " << made.status().to_string();
  std::unique_ptr<EdgeRig> rig = std::move(*made);
  if (!rig) GTEST_SKIP() << GetParam().name << ": no device (" << GetParam().variable << " names one)";
  // Raw edges: kinds alternate, timestamps never go back.
  hal::Nanos last{0};
  hal::Edge last_kind = rig->active_low() ? hal::Edge::kRising : hal::Edge::kFalling;
  int edges = 0;
  while (true) {
    Result<hal::EdgeEvent> e = rig->input().wait_edge(milliseconds(600));
    if (!e.is_ok()) {
      EXPECT_EQ(e.status().code(), ErrorCode::kTimeout);
      break;
    }
    EXPECT_GE(e->timestamp, last);
    EXPECT_NE(e->edge, last_kind) << "edge " << edges;
    last = e->timestamp;
    last_kind = e->edge;
    ++edges;
  }
  // Each transition plus its bounce toggles.
  EXPECT_EQ(edges, script.presses * 2 * (1 + script.bounces));

  // Through the debouncer: exactly one press per physical press.
  rig.reset();
  Result<std::unique_ptr<EdgeRig>> made_again = GetParam().make(script);
  ASSERT_TRUE(made_again.is_ok()) << made_again.status().to_string();
  std::unique_ptr<EdgeRig> again = std::move(*made_again);
  ASSERT_TRUE(again);
  acquisition::PressDetectorConfig pc;
  pc.active_low = again->active_low();
  if (debounce_broken_on_purpose()) pc.confirm = pc.hold_off = hal::Nanos::zero();
  acquisition::PressDetector presses(again->input(), again->clock(), pc);
  int n = 0;
  while (presses.wait_press(milliseconds(800)).is_ok()) ++n;
  EXPECT_EQ(n, script.presses);
}

INSTANTIATE_TEST_SUITE_P(Backends, EdgeConformance, ::testing::ValuesIn(edge_backends()),
                         [](const auto& info) { return info.param.name; });

// --- Output line ------------------------------------------------------------
class OutputConformance : public ::testing::TestWithParam<OutputBackend> {};

TEST_P(OutputConformance, APulseIsSeenOnTheLineWithItsWidthAndTheLineEndsReleased) {
  Result<std::unique_ptr<OutputRig>> made = GetParam().make();
  ASSERT_TRUE(made.is_ok()) << GetParam().variable << ": " << made.status().to_string();
  std::unique_ptr<OutputRig> rig = std::move(*made);
  if (!rig) GTEST_SKIP() << GetParam().name << ": no device (" << GetParam().variable << " names one)";
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(rig->line().pulse(milliseconds(20)).is_ok());
  EXPECT_FALSE(rig->line().level());
  const std::vector<hal::Nanos> seen = rig->observed_pulses();
  ASSERT_EQ(seen.size(), 3u);
  for (const hal::Nanos w : seen) {
    EXPECT_GE(w, milliseconds(20));
    EXPECT_LE(w, milliseconds(25));  // within 5 ms of the request
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, OutputConformance, ::testing::ValuesIn(output_backends()),
                         [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace wood3d::conformance
