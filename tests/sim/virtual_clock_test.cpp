// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/virtual_clock.h"

#include <gtest/gtest.h>

#include "wood3d/sim/random.h"

namespace wood3d::sim {
namespace {

using std::chrono::milliseconds;

TEST(VirtualClock, SleepAdvancesExactlyAndNeverBackwards) {
  VirtualClock clock;
  clock.sleep_for(milliseconds(250));
  EXPECT_EQ(clock.now(), milliseconds(250));
  clock.sleep_until(milliseconds(100));  // in the past: no change
  EXPECT_EQ(clock.now(), milliseconds(250));
  clock.advance(milliseconds(5));
  EXPECT_EQ(clock.now(), milliseconds(255));
}

TEST(Rng, SameSeedSameStreamAndMomentsAreRight) {
  Rng a(7), b(7), c(8);
  EXPECT_EQ(a.next(), b.next());
  EXPECT_NE(a.next(), c.next());
  Rng r(1);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.02);
  double u = 0;
  for (int i = 0; i < n; ++i) u += r.uniform();
  EXPECT_NEAR(u / n, 0.5, 0.005);
}

}  // namespace
}  // namespace wood3d::sim
