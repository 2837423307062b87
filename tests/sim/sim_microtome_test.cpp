// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_microtome.h"

#include <gtest/gtest.h>

#include "wood3d/sim/sim_step_sensor.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::sim {
namespace {

using namespace std::chrono_literals;
using hal::Edge;
using hal::EdgeEvent;
using hal::Nanos;

struct Rig {
  VirtualClock clock;
  Stage stage{clock};
  SimMicrotome microtome{stage};  // 400 ms step, 1 ms minimum pulse
};

TEST(SimMicrotome, EveryPulseCompletesOneStepAfterStepTime) {
  Rig rig;
  std::vector<Nanos> asserted;
  for (int i = 0; i < 5; ++i) {
    rig.clock.sleep_until(i * 1s);
    asserted.push_back(rig.clock.now());
    ASSERT_TRUE(rig.microtome.pulse(10ms).is_ok());
    EXPECT_TRUE(rig.stage.is_stepping());
    EXPECT_EQ(rig.stage.completed_steps(), i);
    // The step started at assert + 1 ms and takes 400 ms.
    rig.clock.sleep_until(asserted.back() + 401ms - 1ns);
    EXPECT_EQ(rig.stage.completed_steps(), i);
    rig.clock.sleep_until(asserted.back() + 401ms);
    EXPECT_EQ(rig.stage.completed_steps(), i + 1);
    EXPECT_FALSE(rig.stage.is_stepping());
  }
  EXPECT_EQ(rig.microtome.pulse_count(), 5);
  EXPECT_EQ(rig.microtome.rejected_pulses(), 0);
  EXPECT_EQ(rig.microtome.pulse_widths(), std::vector<Nanos>(5, 10ms));
  std::vector<Nanos> want;
  for (const Nanos a : asserted) want.push_back(a + 401ms);
  EXPECT_EQ(rig.stage.completion_times(), want);
  // Section index on the slide = completed steps - 1.
  EXPECT_EQ(rig.stage.completed_steps() - 1, 4);
}

TEST(SimMicrotome, APulseShorterThanTheMinimumDoesNotStep) {
  Rig rig;
  ASSERT_TRUE(rig.microtome.pulse(500us).is_ok());
  rig.clock.advance(2s);
  EXPECT_EQ(rig.microtome.pulse_count(), 1);
  EXPECT_EQ(rig.microtome.rejected_pulses(), 1);
  EXPECT_EQ(rig.microtome.pulse_widths(), std::vector<Nanos>{500us});
  EXPECT_TRUE(rig.stage.completion_times().empty());
  EXPECT_EQ(rig.stage.completed_steps(), 0);
  EXPECT_EQ(rig.stage.completed_steps() - 1, -1) << "still an empty slide";

  // Exactly the minimum is accepted.
  ASSERT_TRUE(rig.microtome.pulse(1ms).is_ok());
  rig.clock.advance(1s);
  EXPECT_EQ(rig.stage.completed_steps(), 1);
}

TEST(SimMicrotome, ALongPulseStillStartsItsStepAtAssertPlusMinimum) {
  Rig rig;
  ASSERT_TRUE(rig.microtome.pulse(100ms).is_ok());
  EXPECT_EQ(rig.stage.completion_times(), std::vector<Nanos>{401ms});
}

TEST(SimMicrotome, RepeatedLevelsAreOnePulse) {
  Rig rig;
  ASSERT_TRUE(rig.microtome.set_level(true).is_ok());
  rig.clock.advance(3ms);
  ASSERT_TRUE(rig.microtome.set_level(true).is_ok());
  rig.clock.advance(2ms);
  ASSERT_TRUE(rig.microtome.set_level(false).is_ok());
  ASSERT_TRUE(rig.microtome.set_level(false).is_ok());
  EXPECT_EQ(rig.microtome.pulse_count(), 1);
  EXPECT_EQ(rig.microtome.pulse_widths(), std::vector<Nanos>{5ms});
  EXPECT_EQ(rig.stage.completion_times().size(), 1u);
}

TEST(SimStepSensor, ReportsARisingEdgeAtEachCompletionAndFallsFiveMsLater) {
  Rig rig;
  SimStepSensor sensor(rig.stage);
  for (int i = 0; i < 3; ++i) {
    rig.clock.sleep_until(i * 1s);
    ASSERT_TRUE(rig.microtome.pulse(10ms).is_ok());
    const Nanos done = i * 1s + 401ms;
    Result<EdgeEvent> rise = sensor.wait_edge(1s);
    ASSERT_TRUE(rise.is_ok()) << rise.status().to_string();
    EXPECT_EQ(*rise, (EdgeEvent{Edge::kRising, done}));
    EXPECT_EQ(rig.clock.now(), done) << "the wait ends at the completion";
    EXPECT_TRUE(*sensor.read_level());
    Result<EdgeEvent> fall = sensor.wait_edge(1s);
    ASSERT_TRUE(fall.is_ok());
    EXPECT_EQ(*fall, (EdgeEvent{Edge::kFalling, done + 5ms}));
    EXPECT_FALSE(*sensor.read_level());
  }
  EXPECT_EQ(sensor.edges().size(), 6u);
}

TEST(SimStepSensor, TimesOutAfterExactlyTheTimeoutWithoutAStep) {
  Rig rig;
  SimStepSensor sensor(rig.stage);
  rig.clock.advance(123ms);
  const Result<EdgeEvent> e = sensor.wait_edge(750ms);
  EXPECT_EQ(e.status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(rig.clock.now(), 873ms);
}

TEST(SimStepSensor, QueuedCompletionsAreReturnedInOrder) {
  Rig rig;
  SimStepSensor sensor(rig.stage);
  ASSERT_TRUE(rig.microtome.pulse(10ms).is_ok());
  rig.clock.sleep_until(1s);
  ASSERT_TRUE(rig.microtome.pulse(10ms).is_ok());
  rig.clock.sleep_until(5s);
  std::vector<EdgeEvent> got;
  for (Result<EdgeEvent> e = sensor.wait_edge(0ms); e.is_ok(); e = sensor.wait_edge(0ms)) got.push_back(*e);
  const std::vector<EdgeEvent> want = {{Edge::kRising, 401ms}, {Edge::kFalling, 406ms},
                                       {Edge::kRising, 1401ms}, {Edge::kFalling, 1406ms}};
  EXPECT_EQ(got, want);
  EXPECT_EQ(rig.clock.now(), 5s);
}

TEST(SimStepSensor, CloseCompletionsMergeAndEarlierOnesAreNotReported) {
  VirtualClock clock;
  Stage stage(clock);
  stage.schedule_step(0ms);  // before the sensor exists
  clock.advance(100ms);
  SimStepSensor sensor(stage);
  stage.schedule_step(200ms);
  stage.schedule_step(202ms);  // still high from the first
  const std::vector<EdgeEvent> want = {{Edge::kRising, 200ms}, {Edge::kFalling, 207ms}};
  EXPECT_EQ(sensor.edges(), want);
}

}  // namespace
}  // namespace wood3d::sim
