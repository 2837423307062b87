// SPDX-License-Identifier: AGPL-3.0-or-later
// The libgpiod backend where no GPIO chip is needed (bad names, bad lines,
// bias names), and on a real chip when there is one: this machine has none
// (the QEMU guest with gpio-sim runs that part; see the real-drivers work).

#include "wood3d/hal/gpiod/gpiod_lines.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "wood3d/hal/clock.h"

namespace wood3d::hal::gpiod {
namespace {

std::string first_chip() {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec))
    if (e.path().filename().string().rfind("gpiochip", 0) == 0) return e.path().string();
  return {};
}

TEST(Gpiod, AChipThatIsNotThereIsNotFoundByName) {
  Result<std::shared_ptr<Chip>> chip = Chip::open("wood3d-no-such-chip");
  ASSERT_FALSE(chip.is_ok());
  EXPECT_EQ(chip.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(chip.status().message().find("wood3d-no-such-chip"), std::string::npos) << chip.status().message();
}

TEST(Gpiod, BiasNamesParseAndAWrongOneIsNamed) {
  EXPECT_EQ(*parse_bias("pull-up"), Bias::kPullUp);
  EXPECT_EQ(*parse_bias("pull-down"), Bias::kPullDown);
  EXPECT_EQ(*parse_bias("disabled"), Bias::kDisabled);
  EXPECT_EQ(*parse_bias("as-is"), Bias::kAsIs);
  const Result<Bias> bad = parse_bias("up");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("'up'"), std::string::npos);
}

TEST(Gpiod, OnARealChipALineOutOfRangeIsRefusedAndAnOutputStartsReleased) {
  const std::string path = first_chip();
  if (path.empty()) GTEST_SKIP() << "no /dev/gpiochip* on this machine: needs a GPIO chip (gpio-sim in the QEMU guest)";
  Result<std::shared_ptr<Chip>> chip = Chip::open(path);
  ASSERT_TRUE(chip.is_ok()) << chip.status().to_string();
  const int n = (*chip)->lines();
  Result<std::unique_ptr<GpiodEdgeInput>> bad = GpiodEdgeInput::open(*chip, n, Bias::kPullUp, "wood3d-test");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().code(), ErrorCode::kInvalidArgument);
  SteadyClock clock;
  Result<std::unique_ptr<GpiodOutputLine>> out = GpiodOutputLine::open(*chip, 0, false, "wood3d-test", clock);
  ASSERT_TRUE(out.is_ok()) << out.status().to_string();
  EXPECT_FALSE((*out)->level());
  EXPECT_TRUE((*out)->pulse(std::chrono::milliseconds(2)).is_ok());
}

}  // namespace
}  // namespace wood3d::hal::gpiod
