// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/stage.h"

#include <gtest/gtest.h>

#include "wood3d/sim/virtual_clock.h"

namespace wood3d::sim {
namespace {

using std::chrono::milliseconds;

TEST(Stage, StepsCompleteInOrderAtTheirTimes) {
  VirtualClock clock;
  Stage stage(clock);
  EXPECT_EQ(stage.completed_steps(), 0);
  stage.schedule_step(milliseconds(400));
  stage.schedule_step(milliseconds(300));  // cannot overtake the first
  EXPECT_TRUE(stage.is_stepping());
  clock.sleep_until(milliseconds(399));
  EXPECT_EQ(stage.completed_steps(), 0);
  clock.sleep_until(milliseconds(400));
  EXPECT_EQ(stage.completed_steps(), 2);
  EXPECT_FALSE(stage.is_stepping());
  const auto times = stage.completion_times();
  ASSERT_EQ(times.size(), 2u);
  EXPECT_EQ(times[1], milliseconds(400));
}

}  // namespace
}  // namespace wood3d::sim
