// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/faults.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "wood3d/sim/sim_microtome.h"
#include "wood3d/sim/sim_pedal.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::sim {
namespace {

using namespace std::chrono_literals;
using hal::Edge;
using hal::EdgeEvent;
using hal::Nanos;

std::vector<EdgeEvent> drain(hal::EdgeInput& in, Nanos timeout = 10s) {
  std::vector<EdgeEvent> out;
  for (Result<EdgeEvent> e = in.wait_edge(timeout); e.is_ok(); e = in.wait_edge(timeout)) out.push_back(*e);
  return out;
}

// ---- FaultyEdgeInput -------------------------------------------------------

TEST(FaultyEdgeInput, AllSwitchesOffIsTransparent) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(5, 1s, 9), clock);
  FaultyEdgeInput faulty(pedal, clock);
  EXPECT_TRUE(*faulty.read_level());
  EXPECT_EQ(drain(faulty), pedal.edges());
  EXPECT_EQ(faulty.edges_lost_while_stuck() + faulty.releases_dropped() + faulty.failures_fired(), 0);
}

TEST(FaultyEdgeInput, AStuckLineTimesOutFreezesItsLevelAndLosesEdges) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(3, 1s), clock);  // presses at 0.5, 1.5, 2.5 s
  FaultyEdgeInput faulty(pedal, clock);
  faulty.stuck(true);  // idle: high
  EXPECT_EQ(faulty.wait_edge(600ms).status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(clock.now(), 600ms) << "a stuck line still waits the whole timeout";
  EXPECT_FALSE(*pedal.read_level()) << "the pedal is pressed now";
  EXPECT_TRUE(*faulty.read_level()) << "but the stuck line still reads high";
  EXPECT_EQ(faulty.wait_edge(1400ms).status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(clock.now(), 2s);
  faulty.stuck(false);
  const auto& all = pedal.edges();
  const auto before = std::count_if(all.begin(), all.end(), [](const EdgeEvent& e) { return e.timestamp <= 2s; });
  EXPECT_EQ(faulty.edges_lost_while_stuck(), before);
  // Unstuck: the third press comes through and nothing from before.
  const Result<EdgeEvent> next = faulty.wait_edge(1s);
  ASSERT_TRUE(next.is_ok());
  EXPECT_EQ(next->timestamp, 2500ms);
  EXPECT_EQ(next->edge, Edge::kFalling);
}

TEST(FaultyEdgeInput, DroppedReleasesLookLikeAPedalHeldDown) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(3, 1s), clock);
  FaultyEdgeInput faulty(pedal, clock);
  faulty.drop_releases(true);
  const std::vector<EdgeEvent> got = drain(faulty, 1500ms);
  const auto& all = pedal.edges();
  const auto falling = std::count_if(all.begin(), all.end(), [](const EdgeEvent& e) { return e.edge == Edge::kFalling; });
  EXPECT_EQ(static_cast<long>(got.size()), falling);
  EXPECT_TRUE(std::all_of(got.begin(), got.end(), [](const EdgeEvent& e) { return e.edge == Edge::kFalling; }));
  EXPECT_EQ(faulty.releases_dropped(), static_cast<int>(all.size()) - falling);
  EXPECT_TRUE(*pedal.read_level()) << "the pedal itself is idle after its script";
  EXPECT_FALSE(*faulty.read_level()) << "through the fault it is held down";
  // Letting go: one release edge now, then transparent again.
  const Nanos now = clock.now();
  faulty.drop_releases(false);
  const Result<EdgeEvent> let_go = faulty.wait_edge(1s);
  ASSERT_TRUE(let_go.is_ok());
  EXPECT_EQ(*let_go, (EdgeEvent{Edge::kRising, now}));
  EXPECT_TRUE(*faulty.read_level());
}

TEST(FaultyEdgeInput, FailNextFailsExactlyThatManyCallsAtOnce) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(1, 1s), clock);
  FaultyEdgeInput faulty(pedal, clock);
  faulty.fail_next(3, ErrorCode::kIo);
  EXPECT_EQ(faulty.wait_edge(1s).status().code(), ErrorCode::kIo);
  EXPECT_EQ(faulty.read_level().status().code(), ErrorCode::kIo);
  EXPECT_EQ(faulty.wait_edge(1s).status().code(), ErrorCode::kIo);
  EXPECT_EQ(clock.now(), 0ms) << "a GPIO error returns at once";
  EXPECT_EQ(faulty.failures_fired(), 3);
  const Result<EdgeEvent> first = faulty.wait_edge(1s);
  ASSERT_TRUE(first.is_ok()) << "no edge was consumed by the failures";
  EXPECT_EQ(first->timestamp, 500ms);
}

// ---- FaultyOutputLine ------------------------------------------------------

struct LineRig {
  VirtualClock clock;
  Stage stage{clock};
  SimMicrotome microtome{stage};
  FaultyOutputLine line{microtome, clock};
};

TEST(FaultyOutputLine, TransparentWhenOff) {
  LineRig rig;
  for (int i = 0; i < 3; ++i) {
    rig.clock.sleep_until(i * 1s);
    ASSERT_TRUE(rig.line.pulse(10ms).is_ok());
  }
  rig.clock.advance(1s);
  EXPECT_EQ(rig.microtome.pulse_count(), 3);
  EXPECT_EQ(rig.stage.completed_steps(), 3);
}

TEST(FaultyOutputLine, SwallowedPulsesLookDrivenButNeverStep) {
  LineRig rig;
  rig.line.swallow_pulses(true);
  ASSERT_TRUE(rig.line.set_level(true).is_ok());
  EXPECT_TRUE(rig.line.level()) << "the line looks asserted";
  EXPECT_FALSE(rig.microtome.level());
  ASSERT_TRUE(rig.line.set_level(false).is_ok());
  ASSERT_TRUE(rig.line.pulse(10ms).is_ok());
  ASSERT_TRUE(rig.line.pulse(10ms).is_ok());
  rig.clock.advance(2s);
  EXPECT_EQ(rig.line.pulses_swallowed(), 3);
  EXPECT_EQ(rig.microtome.pulse_count(), 0);
  EXPECT_EQ(rig.stage.completed_steps(), 0) << "a step that never completes";
  rig.line.swallow_pulses(false);
  ASSERT_TRUE(rig.line.pulse(10ms).is_ok());
  rig.clock.advance(1s);
  EXPECT_EQ(rig.stage.completed_steps(), 1);
}

TEST(FaultyOutputLine, FailNextFailsTheAssertAndStillReleases) {
  LineRig rig;
  rig.line.fail_next(1);
  const Status s = rig.line.pulse(10ms);
  EXPECT_EQ(s.code(), ErrorCode::kDevice);
  EXPECT_FALSE(rig.line.level());
  EXPECT_FALSE(rig.microtome.level());
  EXPECT_EQ(rig.line.failures_fired(), 1);
  rig.clock.advance(1s);
  EXPECT_EQ(rig.stage.completed_steps(), 0);
  ASSERT_TRUE(rig.line.pulse(10ms).is_ok());
  rig.clock.advance(1s);
  EXPECT_EQ(rig.stage.completed_steps(), 1);
}

// ---- FaultyCamera ----------------------------------------------------------

// A tiny camera: each frame is filled with its sequence number, and taking
// one costs the configured exposure on the clock.
class CountingCamera final : public hal::Camera {
 public:
  explicit CountingCamera(hal::Clock& clock) : clock_(clock) {}
  std::string name() const override { return "test:counting"; }
  int captures = 0;

 protected:
  Status do_configure(const hal::CameraSettings& s) override {
    settings_ = s;
    return Status::ok();
  }
  Status do_start() override { return Status::ok(); }
  void do_stop() override {}
  Result<hal::Frame> do_capture(Nanos) override {
    hal::Frame f;
    f.metadata.sequence = sequence_++;
    f.metadata.timestamp = clock_.now();
    f.metadata.applied = settings_;
    f.rgb = ImageU8(settings_.width, settings_.height, 3, static_cast<std::uint8_t>(f.metadata.sequence * 10));
    clock_.sleep_for(std::chrono::microseconds(settings_.exposure_us));
    ++captures;
    return f;
  }

 private:
  hal::Clock& clock_;
  hal::CameraSettings settings_;
  std::uint64_t sequence_ = 0;
};

struct CameraRig {
  VirtualClock clock;
  CountingCamera inner{clock};
  FaultyCamera camera{inner, clock};
  CameraRig() {
    hal::CameraSettings s;
    s.width = 8;
    s.height = 6;
    s.exposure_us = 250000;
    EXPECT_TRUE(camera.configure(s).is_ok());
    EXPECT_TRUE(camera.start().is_ok());
  }
  std::uint64_t sequence() {
    Result<hal::Frame> f = camera.capture(1s);
    EXPECT_TRUE(f.is_ok()) << f.status().to_string();
    return f.is_ok() ? f->metadata.sequence : ~0ull;
  }
};

TEST(FaultyCamera, TransparentWhenOff) {
  CameraRig rig;
  EXPECT_TRUE(rig.inner.is_started()) << "start() reached the inner camera";
  EXPECT_EQ(rig.sequence(), 0u);
  EXPECT_EQ(rig.sequence(), 1u);
  EXPECT_EQ(rig.sequence(), 2u);
  EXPECT_EQ(rig.clock.now(), 750ms);
  EXPECT_EQ(rig.camera.timeouts_fired() + rig.camera.drops_fired() + rig.camera.freezes_fired(), 0);
}

// A station's bounded retry: capture, and on a timeout restart and try again.
Result<hal::Frame> capture_with_retries(hal::Camera& camera, int attempts) {
  Result<hal::Frame> f = camera.capture(500ms);
  for (int i = 1; i < attempts && !f.is_ok() && f.status().code() == ErrorCode::kTimeout; ++i) {
    if (Status s = camera.restart(); !s.is_ok()) return s;
    f = camera.capture(500ms);
  }
  return f;
}

TEST(FaultyCamera, TimeoutsSurviveRestartSoBoundedRetriesSucceedOrFail) {
  CameraRig rig;
  rig.camera.timeout_next(2);
  const Result<hal::Frame> ok = capture_with_retries(rig.camera, 3);
  ASSERT_TRUE(ok.is_ok());
  EXPECT_EQ(ok->metadata.sequence, 0u);
  EXPECT_EQ(rig.camera.timeouts_fired(), 2);
  EXPECT_EQ(rig.clock.now(), 2 * 500ms + 250ms) << "each timeout waited its 500 ms";

  rig.camera.timeout_next(5);
  const Result<hal::Frame> fail = capture_with_retries(rig.camera, 3);
  EXPECT_EQ(fail.status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(rig.camera.timeouts_fired(), 5);
  EXPECT_EQ(rig.inner.captures, 1) << "a timed-out capture never reached the camera";
  rig.camera.timeout_next(0);
  EXPECT_EQ(rig.sequence(), 1u);
}

TEST(FaultyCamera, ADroppedFrameShowsAsASequenceGap) {
  CameraRig rig;
  EXPECT_EQ(rig.sequence(), 0u);
  rig.camera.drop_next(1);
  EXPECT_EQ(rig.sequence(), 2u);
  EXPECT_EQ(rig.sequence(), 3u);
  EXPECT_EQ(rig.camera.drops_fired(), 1);
  EXPECT_EQ(rig.inner.captures, 4);
}

TEST(FaultyCamera, AFrozenFrameRepeatsThePreviousOneExactly) {
  CameraRig rig;
  rig.camera.freeze_next(1);  // nothing delivered yet: waits
  Result<hal::Frame> a = rig.camera.capture(1s);
  ASSERT_TRUE(a.is_ok());
  EXPECT_EQ(rig.camera.freezes_fired(), 0);
  Result<hal::Frame> b = rig.camera.capture(1s);
  ASSERT_TRUE(b.is_ok());
  EXPECT_EQ(rig.camera.freezes_fired(), 1);
  EXPECT_EQ(b->rgb, a->rgb);
  EXPECT_EQ(b->metadata.sequence, a->metadata.sequence);
  EXPECT_EQ(b->metadata.timestamp, a->metadata.timestamp);
  EXPECT_EQ(rig.clock.now(), 500ms) << "a frozen frame still takes an exposure";
  Result<hal::Frame> c = rig.camera.capture(1s);
  ASSERT_TRUE(c.is_ok());
  EXPECT_EQ(c->metadata.sequence, 1u);
  EXPECT_NE(c->rgb, a->rgb);
}

}  // namespace
}  // namespace wood3d::sim
