// SPDX-License-Identifier: AGPL-3.0-or-later
// The capture cycle driving the whole simulated station through the hal
// interfaces: presses in, steps and frames out, with faults.

#include "wood3d/acquisition/capture_cycle.h"

#include <gtest/gtest.h>

#include "wood3d/sim/faults.h"
#include "wood3d/sim/sim_station.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::acquisition {
namespace {

using std::chrono::milliseconds;

sim::SimStationConfig small_station(int presses) {
  sim::SimStationConfig c;
  c.seed = 5;
  c.width = 256;
  c.height = 200;
  c.pedal = sim::PedalScript::regular(presses, std::chrono::seconds(2), 9);
  return c;
}

hal::CameraSettings small_settings() {
  hal::CameraSettings s;
  s.width = 256;
  s.height = 200;
  return s;
}

TEST(CaptureCycle, EveryBouncyPressGivesOneStepAndOneFrameOfTheNextSection) {
  sim::VirtualClock clock;
  sim::SimStation station(small_station(12), clock);
  PressDetector presses(station.pedal(), clock);
  CaptureCycle cycle(presses, station.microtome(), station.camera(), clock, &station.step_sensor());
  ASSERT_TRUE(station.camera().configure(small_settings()).is_ok());
  ASSERT_TRUE(station.camera().start().is_ok());
  const std::vector<hal::Nanos> pressed = station.pedal().press_times();
  for (int k = 0; k < 12; ++k) {
    Result<CycleOutcome> out = cycle.run_once(std::chrono::seconds(5));
    ASSERT_TRUE(out.is_ok()) << out.status().to_string();
    EXPECT_EQ(out->press.timestamp, pressed[static_cast<std::size_t>(k)]);
    EXPECT_EQ(out->frame.metadata.sequence, static_cast<std::uint64_t>(k));
    EXPECT_GE(out->step_done_at - out->step_at, milliseconds(400)) << "captured before the step completed";
    EXPECT_EQ(station.camera().last_truth()->conditions.slide, k);
  }
  EXPECT_EQ(station.microtome().pulse_count(), 12);
  EXPECT_EQ(station.stage().completed_steps(), 12);
  EXPECT_GT(presses.discarded_edges(), 12u) << "the pedal bounced";
  Result<CycleOutcome> none = cycle.run_once(std::chrono::seconds(5));
  EXPECT_EQ(none.status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(station.microtome().pulse_count(), 12) << "no press, no step";
}

TEST(CaptureCycle, CameraTimeoutsAreRetriedAfterARestartThenGiveUp) {
  sim::VirtualClock clock;
  sim::SimStation station(small_station(2), clock);
  sim::FaultyCamera camera(station.camera(), clock);
  PressDetector presses(station.pedal(), clock);
  CaptureCycleConfig config;
  config.capture_attempts = 3;
  CaptureCycle cycle(presses, station.microtome(), camera, clock, &station.step_sensor(), config);
  ASSERT_TRUE(camera.configure(small_settings()).is_ok());
  ASSERT_TRUE(camera.start().is_ok());

  camera.timeout_next(2);
  Result<CycleOutcome> ok = cycle.run_once(std::chrono::seconds(5));
  ASSERT_TRUE(ok.is_ok()) << ok.status().to_string();
  EXPECT_EQ(ok->attempts, 3);

  camera.timeout_next(3);
  Result<CycleOutcome> failed = cycle.run_once(std::chrono::seconds(5));
  ASSERT_FALSE(failed.is_ok());
  EXPECT_EQ(failed.status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(camera.timeouts_fired(), 5);
  EXPECT_EQ(station.microtome().pulse_count(), 2) << "the section was cut even though it was not imaged";
  EXPECT_EQ(cycle.last_stage(), CaptureCycle::Stage::kCapture);
}

TEST(CaptureCycle, TheStageThatFailedIsKnownWithoutReadingTheMessage) {
  sim::VirtualClock clock;
  sim::SimStation station(small_station(2), clock);
  sim::FaultyOutputLine microtome(station.microtome(), clock);
  PressDetector presses(station.pedal(), clock);
  CaptureCycle cycle(presses, microtome, station.camera(), clock, &station.step_sensor());
  ASSERT_TRUE(station.camera().configure(small_settings()).is_ok());
  ASSERT_TRUE(station.camera().start().is_ok());
  microtome.fail_next(1);
  Result<CycleOutcome> out = cycle.run_once(std::chrono::seconds(5));
  ASSERT_FALSE(out.is_ok());
  EXPECT_EQ(out.status().code(), ErrorCode::kDevice);
  EXPECT_EQ(cycle.last_stage(), CaptureCycle::Stage::kStep);
  out = cycle.run_once(std::chrono::seconds(5));
  ASSERT_TRUE(out.is_ok()) << out.status().to_string();
  EXPECT_EQ(cycle.last_stage(), CaptureCycle::Stage::kDone);
}

TEST(CaptureCycle, AStepThatNeverCompletesIsATimeoutNotACapture) {
  sim::VirtualClock clock;
  sim::SimStation station(small_station(1), clock);
  sim::FaultyOutputLine microtome(station.microtome(), clock);
  microtome.swallow_pulses(true);
  PressDetector presses(station.pedal(), clock);
  CaptureCycle cycle(presses, microtome, station.camera(), clock, &station.step_sensor());
  ASSERT_TRUE(station.camera().configure(small_settings()).is_ok());
  ASSERT_TRUE(station.camera().start().is_ok());
  Result<CycleOutcome> out = cycle.run_once(std::chrono::seconds(5));
  ASSERT_FALSE(out.is_ok());
  EXPECT_EQ(out.status().code(), ErrorCode::kTimeout);
  EXPECT_NE(out.status().message().find("step-complete"), std::string::npos);
  EXPECT_EQ(cycle.last_stage(), CaptureCycle::Stage::kStepComplete);
  EXPECT_EQ(station.stage().completed_steps(), 0);
  EXPECT_FALSE(station.camera().last_truth().has_value()) << "nothing was captured";
}

}  // namespace
}  // namespace wood3d::acquisition
