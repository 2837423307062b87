// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/threshold.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

namespace wood3d::pipeline {
namespace {

// Bins 0..7 with counts 1 3 6 3 1 | 2 8 2. By hand, sigma_b^2(t) =
// p1 p2 (mu1 - mu2)^2 for splits after bin t = 0..6 is
// 0.5917, 1.7429, 3.4403, 4.0000, 3.9763, 3.4629, 0.8289: the maximum is
// after bin 3 (class 1 = bins 0-3: w1 = 13, mu1 = 24/13; class 2: w2 = 13,
// mu2 = 76/13; (13/26)(13/26)(52/13)^2 = 4).
TEST(Otsu, MatchesTheHandComputedHistogram) {
  const std::vector<double> counts = {1, 3, 6, 3, 1, 2, 8, 2};
  std::vector<double> index = {0, 1, 2, 3, 4, 5, 6, 7};
  EXPECT_EQ(otsu_split(counts, index), 3);
  // Over [0, 8) one unit per bin: the threshold is the upper edge of bin 3.
  EXPECT_DOUBLE_EQ(otsu_threshold_from_histogram(counts, 0.0, 8.0), 4.0);
  // From raw values: the same histogram spelled out.
  std::vector<float> values;
  for (int b = 0; b < 8; ++b)
    for (int i = 0; i < static_cast<int>(counts[static_cast<std::size_t>(b)]); ++i) values.push_back(b + 0.5f);
  EXPECT_DOUBLE_EQ(otsu_threshold(values, 0.0, 8.0, 8), 4.0);
}

TEST(BinaryFilter, AutomaticLimitsAreMeanPlusKSigmaOfTheIntensity) {
  // Intensity (1 - density) takes 0.4 and 0.8 in equal parts: mean 0.6,
  // standard deviation (1/N inside the root) 0.2.
  cv::Mat density(10, 10, CV_32F);
  for (int i = 0; i < 100; ++i) density.at<float>(i / 10, i % 10) = i % 2 ? 0.6f : 0.2f;
  BinaryLimits l = binary_limits(density, std::nullopt, std::nullopt, 1.0);
  EXPECT_DOUBLE_EQ(l.th1, 0.0);
  EXPECT_NEAR(l.th2, 0.8, 1e-6);
  l = binary_limits(density, std::nullopt, std::nullopt, -0.5);
  EXPECT_NEAR(l.th2, 0.5, 1e-6);
  l = binary_limits(density, 0.1, 0.7, 1.0);  // manual limits win
  EXPECT_DOUBLE_EQ(l.th1, 0.1);
  EXPECT_DOUBLE_EQ(l.th2, 0.7);
}

TEST(BinaryFilter, StructureIsBetweenTheLimits) {
  ThresholdConfig c;
  c.method = ThresholdMethod::kBinary;
  c.th1 = 0.1;
  c.th2 = 0.5;
  c.cleanup_radius_px = 0;
  const Thresholder t(c);
  cv::Mat density = (cv::Mat_<float>(1, 4) << 0.95f, 0.7f, 0.3f, 0.0f);  // intensity 0.05 0.3 0.7 1.0
  const cv::Mat mask = t.apply_fixed(density, 0.5);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 0), 0);    // below th1
  EXPECT_EQ(mask.at<std::uint8_t>(0, 1), 255);  // between
  EXPECT_EQ(mask.at<std::uint8_t>(0, 2), 0);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 3), 0);
}

TEST(Thresholder, SmoothsThresholdsOverConsecutiveSections) {
  ThresholdConfig c;
  c.method = ThresholdMethod::kBinary;  // Th2 = mean + sigma moves with the wall level
  c.smoothing_sections = 3;
  Thresholder t(c);
  // Two populations whose statistics move: the applied threshold follows the
  // running mean of the last three raw ones.
  auto section = [](float wall) {
    cv::Mat d(64, 64, CV_32F, cv::Scalar(0.05f));
    d(cv::Rect(0, 0, 16, 64)).setTo(wall);  // a quarter wall
    return d;
  };
  const auto a = t.apply(section(0.5f));
  const auto b = t.apply(section(0.7f));
  const auto c3 = t.apply(section(0.9f));
  EXPECT_LT(a.raw, b.raw);
  EXPECT_LT(b.raw, c3.raw);
  EXPECT_NEAR(c3.smoothed, (a.raw + b.raw + c3.raw) / 3, 1e-9);
  EXPECT_NEAR(b.smoothed, (a.raw + b.raw) / 2, 1e-9);
}

}  // namespace
}  // namespace wood3d::pipeline
