// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/output_line.h"

#include <gtest/gtest.h>

#include <vector>

namespace wood3d::hal {
namespace {

// A clock that only moves when slept on, and a line that records levels.
class TickClock final : public Clock {
 public:
  Nanos now() const override { return t; }
  void sleep_until(Nanos d) override { if (d > t) t = d; }
  Nanos t{0};
};

class RecordingLine final : public OutputLine {
 public:
  explicit RecordingLine(Clock& c) : OutputLine(c), clock_(c) {}
  std::string name() const override { return "recording"; }
  std::vector<std::pair<Nanos, bool>> log;
  int fail_assert = 0;

 protected:
  Status do_set_level(bool level) override {
    if (level && fail_assert > 0) {
      --fail_assert;
      return device_error("line busy");
    }
    log.emplace_back(clock_.now(), level);
    return Status::ok();
  }

 private:
  Clock& clock_;
};

TEST(OutputLine, PulseAssertsForTheWidthThenReleases) {
  TickClock clock;
  RecordingLine line(clock);
  ASSERT_TRUE(line.pulse(std::chrono::milliseconds(15)).is_ok());
  ASSERT_EQ(line.log.size(), 2u);
  EXPECT_TRUE(line.log[0].second);
  EXPECT_FALSE(line.log[1].second);
  EXPECT_EQ(line.log[1].first - line.log[0].first, std::chrono::milliseconds(15));
  EXPECT_FALSE(line.level());
}

TEST(OutputLine, FailedAssertStillLeavesTheLineReleased) {
  TickClock clock;
  RecordingLine line(clock);
  line.fail_assert = 1;
  const Status s = line.pulse(std::chrono::milliseconds(10));
  EXPECT_EQ(s.code(), ErrorCode::kDevice);
  EXPECT_NE(s.message().find("recording"), std::string::npos);
  ASSERT_EQ(line.log.size(), 1u);
  EXPECT_FALSE(line.log[0].second);
  EXPECT_FALSE(line.level());
}

TEST(OutputLine, RejectsNonPositiveWidth) {
  TickClock clock;
  RecordingLine line(clock);
  EXPECT_EQ(line.pulse(Nanos::zero()).code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(line.log.empty());
}

}  // namespace
}  // namespace wood3d::hal
