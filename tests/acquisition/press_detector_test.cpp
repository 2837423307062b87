// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/acquisition/press_detector.h"

#include <gtest/gtest.h>

#include "wood3d/sim/faults.h"
#include "wood3d/sim/sim_pedal.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::acquisition {
namespace {

using namespace std::chrono_literals;
using hal::Nanos;

struct Outcome {
  std::vector<Press> presses;
  int stuck_reports = 0;
  Status last;  // what ended the run
};

// Calls wait_press until the clock passes `until` or an error other than a
// timeout or a stuck report ends the run.
Outcome run(PressDetector& detector, hal::Clock& clock, Nanos until, Nanos timeout = 1s) {
  Outcome out;
  while (clock.now() < until) {
    Result<Press> p = detector.wait_press(timeout);
    if (p.is_ok()) {
      out.presses.push_back(*p);
      continue;
    }
    out.last = p.status();
    if (p.status().code() == ErrorCode::kUnavailable) {
      ++out.stuck_reports;
    } else if (p.status().code() != ErrorCode::kTimeout) {
      break;
    }
  }
  return out;
}

// A simulated pedal whose releases are lost: held down from its first press
// until `faulty.drop_releases(false)`.
struct HeldPedal {
  HeldPedal(const sim::PedalScript& s, sim::VirtualClock& clock) : pedal(s, clock), faulty(pedal, clock) {
    faulty.drop_releases(true);
  }
  sim::SimPedal pedal;
  sim::FaultyEdgeInput faulty;
};

sim::PedalScript bouncy_script(std::uint64_t seed) {
  sim::PedalScript s = sim::PedalScript::regular(20, 1s, seed);
  s.interval_jitter = 200ms;
  s.bounce_min = 2;
  s.bounce_max = 5;
  s.bounce_window = 3ms;
  return s;
}

TEST(PressDetector, TwentyBouncyPressesAreExactlyTwentyPresses) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    sim::VirtualClock clock;
    sim::SimPedal pedal(bouncy_script(seed), clock);
    ASSERT_TRUE(pedal.status().is_ok());
    PressDetector detector(pedal, clock);
    const Outcome out = run(detector, clock, 25s);
    const auto scripted = pedal.press_times();
    ASSERT_EQ(out.presses.size(), 20u);
    for (std::size_t i = 0; i < 20; ++i) {
      EXPECT_LE(std::chrono::abs(out.presses[i].timestamp - scripted[i]), 3ms) << "press " << i;
      EXPECT_GE(out.presses[i].confirmed_at - out.presses[i].timestamp, 20ms);
      EXPECT_LE(out.presses[i].confirmed_at - out.presses[i].timestamp, 25ms);
    }
    EXPECT_EQ(out.stuck_reports, 0);
    // Every edge but the 20 presses and 20 releases was thrown away.
    EXPECT_EQ(detector.discarded_edges(), pedal.edges().size() - 40);
    EXPECT_GT(detector.discarded_edges(), 80u);
  }
}

TEST(PressDetector, WithoutDebounceTheBounceCountsAsPresses) {
  sim::VirtualClock clock;
  sim::SimPedal pedal(bouncy_script(1), clock);
  PressDetector detector(pedal, clock, {.active_low = true, .confirm = 0ms, .hold_off = 0ms});
  const Outcome out = run(detector, clock, 25s);
  EXPECT_GT(out.presses.size(), 20u) << "a broken debounce must be visible";
}

TEST(PressDetector, PressesQueuedWhileBusyAreFoundWithTheirOwnTimestamps) {
  sim::VirtualClock clock;
  sim::SimPedal pedal(bouncy_script(3), clock);
  PressDetector detector(pedal, clock);
  clock.advance(10s);  // the station was busy; the kernel kept the edges
  const Outcome out = run(detector, clock, 25s);
  const auto scripted = pedal.press_times();
  ASSERT_EQ(out.presses.size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(out.presses[i].timestamp, scripted[i]);
  EXPECT_GE(out.presses[0].confirmed_at, 10s);
}

TEST(PressDetector, AGlitchShorterThanTheConfirmTimeIsNotAPress) {
  sim::VirtualClock clock;
  sim::PedalScript s;
  s.presses = {{100ms, 5ms}, {500ms, 150ms}};
  s.bounce_min = s.bounce_max = 0;
  s.bounce_window = 0ms;
  sim::SimPedal pedal(s, clock);
  PressDetector detector(pedal, clock);
  const Outcome out = run(detector, clock, 2s);
  ASSERT_EQ(out.presses.size(), 1u);
  EXPECT_EQ(out.presses[0].timestamp, 500ms);
  EXPECT_EQ(out.presses[0].confirmed_at, 520ms);
  EXPECT_EQ(detector.discarded_edges(), 2u);
}

TEST(PressDetector, AHeldPedalIsReportedStuckNotAsMorePresses) {
  sim::VirtualClock clock;
  sim::PedalScript s = sim::PedalScript::regular(5, 2s, 8);  // presses at 0.5 .. 8.5 s
  HeldPedal held(s, clock);
  PressDetector detector(held.faulty, clock);
  const Outcome out = run(detector, clock, 20s);
  ASSERT_EQ(out.presses.size(), 1u);
  EXPECT_EQ(out.presses[0].timestamp, 500ms);
  EXPECT_EQ(out.stuck_reports, 1) << "reported once, not every wait";
  EXPECT_TRUE(detector.stuck());
  EXPECT_EQ(out.last.code(), ErrorCode::kTimeout);
}

TEST(PressDetector, AfterAStuckPedalIsLetGoPressesCountAgain) {
  sim::VirtualClock clock;
  sim::PedalScript s;
  s.presses = {{500ms, 150ms}, {12s, 150ms}};
  HeldPedal pedal(s, clock);
  PressDetector detector(pedal.faulty, clock);
  const Outcome held = run(detector, clock, 8s);
  EXPECT_EQ(held.presses.size(), 1u);
  EXPECT_EQ(held.stuck_reports, 1);
  pedal.faulty.drop_releases(false);
  const Outcome after = run(detector, clock, 15s);
  EXPECT_FALSE(detector.stuck());
  ASSERT_EQ(after.presses.size(), 1u);
  EXPECT_EQ(after.presses[0].timestamp, 12s);
}

TEST(PressDetector, APedalHeldAtStartIsNotAPress) {
  sim::VirtualClock clock;
  sim::PedalScript s;
  s.presses = {{0ms, 1s}, {2s, 150ms}};
  sim::SimPedal pedal(s, clock);
  PressDetector detector(pedal, clock);
  const Outcome out = run(detector, clock, 4s);
  ASSERT_EQ(out.presses.size(), 1u);
  EXPECT_EQ(out.presses[0].timestamp, 2s);
}

TEST(PressDetector, TimesOutAfterExactlyTheTimeout) {
  sim::VirtualClock clock;
  sim::SimPedal pedal(sim::PedalScript::regular(0, 1s), clock);
  PressDetector detector(pedal, clock);
  EXPECT_EQ(detector.wait_press(750ms).status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(clock.now(), 750ms);
}

TEST(PressDetector, InputErrorsArePassedOnAndDoNotCostPresses) {
  sim::VirtualClock clock;
  sim::SimPedal pedal(sim::PedalScript::regular(2, 1s), clock);
  sim::FaultyEdgeInput faulty(pedal, clock);
  PressDetector detector(faulty, clock);
  faulty.fail_next(1, ErrorCode::kDevice);
  EXPECT_EQ(detector.wait_press(1s).status().code(), ErrorCode::kDevice);
  const Outcome out = run(detector, clock, 5s);
  ASSERT_EQ(out.presses.size(), 2u);
  EXPECT_EQ(out.presses[1].timestamp, 1500ms);
}

TEST(PressDetector, ActiveHighPedal) {
  sim::VirtualClock clock;
  sim::PedalScript s = bouncy_script(5);
  s.active_low = false;
  sim::SimPedal pedal(s, clock);
  PressDetector detector(pedal, clock, {.active_low = false});
  const Outcome out = run(detector, clock, 25s);
  EXPECT_EQ(out.presses.size(), 20u);
}

}  // namespace
}  // namespace wood3d::acquisition
