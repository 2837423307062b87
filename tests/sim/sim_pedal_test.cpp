// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_pedal.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "wood3d/sim/virtual_clock.h"

namespace wood3d::sim {
namespace {

using namespace std::chrono_literals;
using hal::Edge;
using hal::EdgeEvent;
using hal::Nanos;

// Clean transition instants, press and release interleaved, in time order.
std::vector<Nanos> transitions(const SimPedal& pedal) {
  std::vector<Nanos> t;
  const auto p = pedal.press_times();
  const auto r = pedal.release_times();
  for (std::size_t i = 0; i < p.size(); ++i) {
    t.push_back(p[i]);
    t.push_back(r[i]);
  }
  return t;
}

void expect_alternating_and_increasing(const std::vector<EdgeEvent>& edges, bool idle_high) {
  bool level = idle_high;
  for (std::size_t i = 0; i < edges.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(edges[i - 1].timestamp, edges[i].timestamp) << "edge " << i;
    }
    EXPECT_EQ(edges[i].edge, level ? Edge::kFalling : Edge::kRising) << "edge " << i;
    level = !level;
  }
  EXPECT_EQ(level, idle_high) << "the line must end idle";
}

TEST(SimPedal, RegularScriptProducesExactlyTheScriptedPresses) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(20, 1s, 7), clock);
  ASSERT_TRUE(pedal.status().is_ok()) << pedal.status().to_string();
  const auto presses = pedal.press_times();
  const auto releases = pedal.release_times();
  ASSERT_EQ(presses.size(), 20u);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(presses[i], 500ms + i * 1s);
    EXPECT_EQ(releases[i], 500ms + i * 1s + 150ms);
  }
  expect_alternating_and_increasing(pedal.edges(), true);
}

TEST(SimPedal, BounceTogglesLieInTheWindowAndAddUp) {
  VirtualClock clock;
  PedalScript script = PedalScript::regular(20, 1s, 11);
  script.bounce_min = 2;
  script.bounce_max = 5;
  script.bounce_window = 3ms;
  SimPedal pedal(script, clock);
  const auto& edges = pedal.edges();
  const auto clean = transitions(pedal);

  // Every edge is a clean transition or a bounce toggle in (T, T + 3 ms].
  std::size_t e = 0;
  int total_bounce = 0;
  for (std::size_t k = 0; k < clean.size(); ++k) {
    ASSERT_LT(e, edges.size());
    ASSERT_EQ(edges[e].timestamp, clean[k]) << "transition " << k;
    ++e;
    int bounce = 0;
    while (e < edges.size() && (k + 1 == clean.size() || edges[e].timestamp < clean[k + 1])) {
      EXPECT_GT(edges[e].timestamp, clean[k]);
      EXPECT_LE(edges[e].timestamp, clean[k] + 3ms) << "bounce outside the window after transition " << k;
      ++bounce;
      ++e;
    }
    EXPECT_TRUE(bounce == 2 || bounce == 4) << "transition " << k << ": " << bounce << " toggles";
    total_bounce += bounce;
  }
  EXPECT_EQ(e, edges.size());
  EXPECT_EQ(edges.size(), 2u * 20u + static_cast<std::size_t>(total_bounce));
  EXPECT_GE(total_bounce, 2 * 40);
  EXPECT_LE(total_bounce, 4 * 40);
  EXPECT_GT(total_bounce, 2 * 40) << "2..5 should sometimes draw 4";
}

TEST(SimPedal, SameSeedSameEdgesDifferentSeedDifferentEdges) {
  VirtualClock clock;
  PedalScript a = PedalScript::regular(10, 700ms, 3);
  a.interval_jitter = 100ms;
  PedalScript b = a;
  PedalScript c = a;
  c.seed = 4;
  const SimPedal pa(a, clock), pb(b, clock), pc(c, clock);
  EXPECT_EQ(pa.edges(), pb.edges());
  EXPECT_NE(pa.edges(), pc.edges());
  EXPECT_NE(pa.press_times(), pc.press_times());
}

TEST(SimPedal, JitterStaysWithinItsBound) {
  VirtualClock clock;
  PedalScript s = PedalScript::regular(50, 1s, 5);
  s.interval_jitter = 200ms;
  const SimPedal pedal(s, clock);
  ASSERT_TRUE(pedal.status().is_ok());
  int moved = 0;
  const auto presses = pedal.press_times();
  for (int i = 0; i < 50; ++i) {
    const Nanos nominal = 500ms + i * 1s;
    EXPECT_LE(std::chrono::abs(presses[i] - nominal), 200ms);
    if (presses[i] != nominal) ++moved;
  }
  EXPECT_GE(moved, 45);
}

TEST(SimPedal, ExplicitPressesWithoutBounceAreTwoEdgesEach) {
  VirtualClock clock;
  PedalScript s;
  s.presses = {{100ms, 50ms}, {400ms, 200ms}, {1000ms, 5ms}};
  s.bounce_min = s.bounce_max = 0;
  s.bounce_window = 0ms;
  const SimPedal pedal(s, clock);
  ASSERT_TRUE(pedal.status().is_ok()) << pedal.status().to_string();
  const std::vector<EdgeEvent> want = {{Edge::kFalling, 100ms}, {Edge::kRising, 150ms},
                                       {Edge::kFalling, 400ms}, {Edge::kRising, 600ms},
                                       {Edge::kFalling, 1000ms}, {Edge::kRising, 1005ms}};
  EXPECT_EQ(pedal.edges(), want);
}

TEST(SimPedal, ActiveHighPedalStartsWithARisingEdge) {
  VirtualClock clock;
  PedalScript s = PedalScript::regular(3, 1s);
  s.active_low = false;
  SimPedal pedal(s, clock);
  EXPECT_EQ(pedal.edges().front().edge, Edge::kRising);
  expect_alternating_and_increasing(pedal.edges(), false);
  EXPECT_FALSE(*pedal.read_level());
}

TEST(SimPedal, WaitEdgeTimeoutAdvancesVirtualTimeByExactlyTheTimeout) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(2, 1s), clock);
  const Result<EdgeEvent> none = pedal.wait_edge(100ms);
  ASSERT_FALSE(none.is_ok());
  EXPECT_EQ(none.status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(clock.now(), 100ms);
  // The first edge is 400 ms away: waiting 1 s stops at the edge, not later.
  const Result<EdgeEvent> first = pedal.wait_edge(1s);
  ASSERT_TRUE(first.is_ok());
  EXPECT_EQ(first->timestamp, 500ms);
  EXPECT_EQ(first->edge, Edge::kFalling);
  EXPECT_EQ(clock.now(), 500ms);
  // Exactly at the deadline still counts.
  const Nanos next = pedal.edges()[1].timestamp;
  const Result<EdgeEvent> second = pedal.wait_edge(next - clock.now());
  ASSERT_TRUE(second.is_ok());
  EXPECT_EQ(second->timestamp, next);
}

TEST(SimPedal, PastEdgesAreQueuedAndReturnedAtOnce) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(3, 1s), clock);
  clock.advance(2s);
  std::vector<EdgeEvent> got;
  while (true) {
    Result<EdgeEvent> e = pedal.wait_edge(0ms);
    if (!e.is_ok()) break;
    got.push_back(*e);
  }
  EXPECT_EQ(clock.now(), 2s) << "queued edges cost no time";
  const auto& all = pedal.edges();
  const auto n = std::count_if(all.begin(), all.end(), [](const EdgeEvent& e) { return e.timestamp <= 2s; });
  ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
  EXPECT_TRUE(std::equal(got.begin(), got.end(), all.begin()));
}

TEST(SimPedal, ReadLevelFollowsTheEdges) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(1, 1s), clock);
  EXPECT_TRUE(*pedal.read_level());  // idle high
  clock.sleep_until(500ms);
  EXPECT_FALSE(*pedal.read_level());  // the clean contact
  clock.sleep_until(510ms);
  EXPECT_FALSE(*pedal.read_level());  // bounce over, held
  clock.sleep_until(650ms);
  EXPECT_TRUE(*pedal.read_level());  // released
  clock.sleep_until(660ms);
  EXPECT_TRUE(*pedal.read_level());
}

TEST(SimPedal, OriginIsTheClockAtConstruction) {
  VirtualClock clock(10s);
  SimPedal pedal(PedalScript::regular(2, 1s), clock);
  EXPECT_EQ(pedal.press_times(), (std::vector<Nanos>{10500ms, 11500ms}));
  EXPECT_EQ(pedal.edges().front().timestamp, 10500ms);
}

TEST(SimPedal, InvalidScriptsAreRefused) {
  VirtualClock clock;
  PedalScript overlap;
  overlap.presses = {{100ms, 50ms}, {140ms, 50ms}};
  SimPedal pedal(overlap, clock);
  EXPECT_EQ(pedal.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(pedal.edges().empty());
  EXPECT_EQ(pedal.wait_edge(1s).status().code(), ErrorCode::kInvalidArgument);

  PedalScript short_hold = PedalScript::regular(2, 1s);
  short_hold.hold = 2ms;  // shorter than the 3 ms bounce window
  EXPECT_EQ(validate(short_hold).code(), ErrorCode::kInvalidArgument);
  PedalScript odd = PedalScript::regular(2, 1s);
  odd.bounce_min = odd.bounce_max = 3;  // bounce must end at the settled level
  EXPECT_EQ(validate(odd).code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(validate(PedalScript::regular(2, 1s)).is_ok());
}

TEST(SimPedal, RunsOnTheSteadyClock) {
  hal::SteadyClock clock;
  PedalScript s = PedalScript::regular(2, 30ms);
  s.first_press = 10ms;
  s.hold = 10ms;
  SimPedal pedal(s, clock);
  std::vector<EdgeEvent> got;
  while (true) {
    Result<EdgeEvent> e = pedal.wait_edge(100ms);
    if (!e.is_ok()) break;
    EXPECT_GE(clock.now(), e->timestamp) << "returned before the edge happened";
    got.push_back(*e);
  }
  EXPECT_EQ(got, pedal.edges());
}

TEST(SimPedal, AddedPressComesAfterTheScriptAndIsClean) {
  VirtualClock clock;
  SimPedal pedal(PedalScript::regular(1, 1s), clock);  // one press at 0.5 s
  const std::size_t scripted = pedal.edges().size();
  EXPECT_EQ(pedal.add_press(Nanos(500ms), 100ms).code(), ErrorCode::kFailedPrecondition);  // not after the last edge
  EXPECT_EQ(pedal.add_press(3s, 0ms).code(), ErrorCode::kInvalidArgument);
  ASSERT_TRUE(pedal.add_press(3s, 100ms).is_ok());
  ASSERT_EQ(pedal.edges().size(), scripted + 2);
  EXPECT_EQ(pedal.edges()[scripted], (EdgeEvent{Edge::kFalling, Nanos(3s)}));  // active low: pressed is low
  EXPECT_EQ(pedal.edges()[scripted + 1], (EdgeEvent{Edge::kRising, Nanos(3100ms)}));
  ASSERT_EQ(pedal.press_times().size(), 2u);
  EXPECT_EQ(pedal.press_times()[1], Nanos(3s));
  std::size_t seen = 0;
  while (pedal.wait_edge(5s).is_ok()) ++seen;
  EXPECT_EQ(seen, scripted + 2);
}

}  // namespace
}  // namespace wood3d::sim
