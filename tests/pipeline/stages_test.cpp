// SPDX-License-Identifier: AGPL-3.0-or-later
// SectionPipeline's stages one at a time (pipeline/src/stages/, and the
// units they call that live with the anomalies and the thresholds), on
// images drawn here whose answer is known exactly.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <optional>
#include <random>

#include <opencv2/imgproc.hpp>

#include "stages/append.h"
#include "stages/continuity.h"
#include "stages/register.h"
#include "stages/resample.h"
#include "stages/segment.h"
#include "wood3d/pipeline/anomalies.h"
#include "wood3d/pipeline/threshold.h"

namespace wood3d::pipeline {
namespace {

// -- The thresholds: a clipped section's cut matched to its neighbour's walls.

cv::Mat random_density8(cv::Size size, unsigned seed) {
  cv::Mat d(size, CV_8U);
  std::mt19937 rng(seed);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) d.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(rng() % 255);
  return d;
}

TEST(CutForWallShare, FindsTheCutThatGivesTheOtherMasksWallShare) {
  const cv::Mat d = random_density8({256, 192}, 1);
  const cv::Mat everywhere(d.size(), CV_8U, cv::Scalar(255));
  for (const int cut : {60, 120, 200}) {
    const std::optional<int> found = cut_for_wall_share(d, everywhere, d > cut);
    ASSERT_TRUE(found.has_value());
    EXPECT_EQ(*found, cut);
  }
}

TEST(CutForWallShare, ATearInOneTileDoesNotMoveTheMatch) {
  const cv::Mat d = random_density8({256, 192}, 2);
  const cv::Mat everywhere(d.size(), CV_8U, cv::Scalar(255));
  cv::Mat wall = d > 120;
  wall(cv::Rect(0, 0, 64, 48)).setTo(0);      // a tear: no wall in one tile of 16
  wall(cv::Rect(192, 144, 64, 48)).setTo(255);  // a fold: all wall in another
  EXPECT_EQ(cut_for_wall_share(d, everywhere, wall), std::optional<int>(120));
  // Without the tiles' trimming the whole image's share would move it.
  const cv::Mat whole_tear = cv::Mat::zeros(d.size(), CV_8U);
  EXPECT_GT(*cut_for_wall_share(d, everywhere, whole_tear), 200);
}

TEST(CutForWallShare, IsEmptyWhenTooLittleOverlaps) {
  const cv::Mat d = random_density8({256, 192}, 3);
  cv::Mat where = cv::Mat::zeros(d.size(), CV_8U);
  where(cv::Rect(0, 0, 70, 100)).setTo(255);  // two tiles, and slivers of four others
  EXPECT_FALSE(cut_for_wall_share(d, where, d > 120).has_value());
}

// -- The tear test (anomalies.h), on a lattice of square lumens.

// 255 = wall, 0 = lumen: 40 x 40 lumens every 64 px from (12, 12). Block
// aligned (multiples of 4), so that the quarter images are exact.
cv::Mat lattice(cv::Size size) {
  cv::Mat m(size, CV_8U, cv::Scalar(255));
  for (int y = 12; y + 40 <= size.height; y += 64)
    for (int x = 12; x + 40 <= size.width; x += 64) m(cv::Rect(x, y, 40, 40)).setTo(0);
  return m;
}

TEST(TearTest, TwoLumensRunTogetherAreAMergeWithTheWallBetweenThemLost) {
  const cv::Mat prev = lattice({384, 256});
  cv::Mat cur = prev.clone();
  cur(cv::Rect(52, 76, 24, 40)).setTo(0);  // the wall between the lumens at (12,76) and (76,76)
  const LumenMerge m = lumen_merge_as_captured(quarter_wall(cur), quarter_wall(prev), Affine2::identity(), Affine2::identity());
  EXPECT_EQ(m.lumens, 2);
  EXPECT_EQ(m.lost_wall_px, 24 * 40);
  // A sound section: nothing merges.
  const LumenMerge sound = lumen_merge_as_captured(quarter_wall(prev), quarter_wall(prev), Affine2::identity(), Affine2::identity());
  EXPECT_EQ(sound.lumens, 0);
  EXPECT_EQ(sound.lost_wall_px, 0);
}

TEST(TearTest, ComparesTheSectionsAsCapturedThroughTheirMaps) {
  const cv::Mat prev = lattice({384, 256});
  cv::Mat torn = prev.clone();
  torn(cv::Rect(180, 76, 24, 40)).setTo(0);  // between the lumens at (140,76) and (204,76)
  // This section's image is the previous one moved 16 px left and 8 up: its
  // pixel p lies at p + (16, 8) of the reference frame.
  const cv::Mat cur = torn(cv::Rect(16, 8, 368, 248)).clone();
  const Affine2 cur_to_ref = Affine2::translation(16, 8);
  cv::Mat cur_full(prev.size(), CV_8U, cv::Scalar(255));
  cur.copyTo(cur_full(cv::Rect(0, 0, 368, 248)));
  const LumenMerge m = lumen_merge_as_captured(quarter_wall(cur_full), quarter_wall(prev), cur_to_ref, Affine2::identity());
  EXPECT_EQ(m.lumens, 2);
  EXPECT_EQ(m.lost_wall_px, 24 * 40);
}

// A field that moves every reference pixel by (dx, dy): reference pixel r
// shows the section's pixel r + (dx, dy) (the B-spline's weights sum to 1).
DisplacementField uniform_field(cv::Size size, float dx, float dy) {
  DisplacementField f(size.width, size.height, 32);
  std::fill(f.cx().begin(), f.cx().end(), dx);
  std::fill(f.cy().begin(), f.cy().end(), dy);
  return f;
}

TEST(TearTest, ComparesTheSectionsThroughTheirWholeMapsWithFields) {
  const cv::Mat prev_truth = lattice({384, 256});
  cv::Mat torn = prev_truth.clone();
  torn(cv::Rect(180, 76, 24, 40)).setTo(0);
  // Both sections distorted: the previous one's tissue 8 px right and 4 down
  // of where its affine (the identity) puts it, this one's 16 px left and 8
  // up; with A = identity, r shows pixel r + v(r), so prev(p) = truth(p - (8, 4)).
  cv::Mat prev(prev_truth.size(), CV_8U, cv::Scalar(255)), cur(torn.size(), CV_8U, cv::Scalar(255)), sound(torn.size(), CV_8U, cv::Scalar(255));
  prev_truth(cv::Rect(0, 0, 376, 252)).copyTo(prev(cv::Rect(8, 4, 376, 252)));
  torn(cv::Rect(16, 8, 368, 248)).copyTo(cur(cv::Rect(0, 0, 368, 248)));
  prev_truth(cv::Rect(16, 8, 368, 248)).copyTo(sound(cv::Rect(0, 0, 368, 248)));
  const DisplacementField prev_field = uniform_field(prev.size(), 8, 4), cur_field = uniform_field(cur.size(), -16, -8);
  const Affine2 id = Affine2::identity();
  const LumenMerge m = lumen_merge_as_captured(quarter_wall(cur), quarter_wall(prev), id, id, &cur_field, &prev_field);
  EXPECT_EQ(m.lumens, 2);
  EXPECT_EQ(m.lost_wall_px, 24 * 40);
  const LumenMerge ok = lumen_merge_as_captured(quarter_wall(sound), quarter_wall(prev), id, id, &cur_field, &prev_field);
  EXPECT_EQ(ok.lumens, 0);
  // The affines alone see the lattices 24 x 12 px apart: the torn wall is
  // not where the previous section's was, and what merges is not the tear.
  const LumenMerge affine_only = lumen_merge_as_captured(quarter_wall(cur), quarter_wall(prev), id, id);
  EXPECT_NE(affine_only.lost_wall_px, 24 * 40);
  // Empty fields are the affine path.
  const DisplacementField none;
  const LumenMerge empty = lumen_merge_as_captured(quarter_wall(cur), quarter_wall(prev), id, id, &none, &none);
  EXPECT_EQ(empty.lumens, affine_only.lumens);
  EXPECT_EQ(empty.lost_wall_px, affine_only.lost_wall_px);
}

TEST(TearTest, TheLargestDisagreementIsCountedInFullResolutionPixels) {
  const cv::Mat a = lattice({384, 256});
  const cv::Mat common(a.size(), CV_8U, cv::Scalar(255));
  EXPECT_EQ(largest_disagreement_px(a, a, common), 0);
  cv::Mat b = a.clone();
  cv::Mat patch = b(cv::Rect(100, 60, 120, 100));
  cv::bitwise_not(patch, patch);  // a fold: wall where there was lumen and back
  // The opening (a 3 x 3 disc: a cross) takes the patch's four corner blocks.
  EXPECT_EQ(largest_disagreement_px(a, b, common), 120 * 100 - 4 * 16);
  // Outside what both sections show it does not count.
  cv::Mat elsewhere = cv::Mat::zeros(a.size(), CV_8U);
  elsewhere(cv::Rect(0, 0, 80, 256)).setTo(255);
  EXPECT_EQ(largest_disagreement_px(a, b, elsewhere), 0);
}

// -- Continuity: the lumen IoU.

TEST(LumenIou, IsTheSharedLumenOverEitherLumenWithinTheRegion) {
  cv::Mat a(100, 200, CV_8U, cv::Scalar(255)), b = a.clone();
  a(cv::Rect(0, 0, 100, 100)).setTo(0);  // lumen in the left half
  b(cv::Rect(0, 0, 50, 100)).setTo(0);   // in the left quarter
  EXPECT_DOUBLE_EQ(stages::lumen_iou(a, b, cv::Mat()), 0.5);
  cv::Mat where = cv::Mat::zeros(a.size(), CV_8U);
  where(cv::Rect(0, 0, 50, 100)).setTo(255);
  EXPECT_DOUBLE_EQ(stages::lumen_iou(a, b, where), 1.0);
  const cv::Mat walls(100, 200, CV_8U, cv::Scalar(255));
  EXPECT_DOUBLE_EQ(stages::lumen_iou(walls, walls, cv::Mat()), 1.0) << "no lumen in either";
}

// -- Register: what counts as a plausible motion between two sections.

TEST(PlausibleMotion, AllowsSlideMotionsAndRefusesWildFits) {
  const cv::Size size(1280, 1024);
  EXPECT_TRUE(stages::plausible_motion(Affine2::identity(), size));
  EXPECT_TRUE(stages::plausible_motion(Affine2::translation(700, -600), size));
  EXPECT_TRUE(stages::plausible_motion(Affine2::similarity(0.95, 0.15, 0, 0), size));  // 9 degrees, 5 % smaller
  EXPECT_FALSE(stages::plausible_motion(Affine2::translation(850, 0), size));
  EXPECT_FALSE(stages::plausible_motion(Affine2::similarity(1.0, 0.2, 0, 0), size));  // 11 degrees
  EXPECT_FALSE(stages::plausible_motion(Affine2::similarity(1.15, 0, 0, 0), size));
}

// -- Resample, segment, append.

TEST(Resampler, CoversWhereTheSectionsImageLiesAndWarpsItThere) {
  SectionResult r;
  r.to_reference = Affine2::translation(10, 0);
  stages::Resampler rs;
  const cv::Size size(64, 48);
  rs.set(r, size);
  EXPECT_EQ(cv::countNonZero(rs.coverage), (64 - 10) * 48);
  EXPECT_EQ(rs.coverage.at<std::uint8_t>(0, 9), 0);
  EXPECT_EQ(rs.coverage.at<std::uint8_t>(47, 10), 255);
  cv::Mat image(size, CV_8U, cv::Scalar(0)), out;
  image.at<std::uint8_t>(20, 5) = 200;
  rs.warp(image, out);
  EXPECT_EQ(out.at<std::uint8_t>(20, 15), 200);
  EXPECT_EQ(cv::countNonZero(out), 1);
}

TEST(SegmentReference, CutsAboveTheThresholdAndCountsPorosityWhereTheSectionIsShown) {
  cv::Mat warped8(40, 100, CV_8U);
  for (int x = 0; x < 100; ++x) warped8.col(x).setTo(2 * x);  // density 0 .. 1.98 along x
  cv::Mat coverage = cv::Mat::zeros(warped8.size(), CV_8U);
  coverage(cv::Rect(0, 0, 80, 40)).setTo(255);
  const Thresholder thresholder(ThresholdConfig{});
  const cv::Rect whole(0, 0, 100, 40);
  // Otsu's cut at density 1.0 (100 in hundredths): wall where 2x > 100, x >= 51.
  const stages::Segmentation s =
      stages::segment_reference(warped8, coverage, whole, ThresholdMethod::kOtsu, 100, 1.0, thresholder);
  EXPECT_EQ(cv::countNonZero(s.mask), 49 * 40);
  EXPECT_DOUBLE_EQ(s.porosity, 51.0 / 80.0) << "lumen share of the 80 columns shown";
  // A ROI: the mask is its part only.
  const stages::Segmentation roi = stages::segment_reference(warped8, coverage(cv::Rect(40, 0, 60, 40)),
                                                             cv::Rect(40, 0, 60, 40), ThresholdMethod::kOtsu, 100,
                                                             1.0, thresholder);
  EXPECT_EQ(roi.mask.size(), cv::Size(60, 40));
  EXPECT_EQ(cv::countNonZero(roi.mask), 49 * 40);
  EXPECT_DOUBLE_EQ(roi.porosity, 11.0 / 40.0);
}

TEST(VolumeSlice, BinsByTheAreaMeanWallWhereMoreThanHalfIsWall) {
  cv::Mat mask = cv::Mat::zeros(2, 8, CV_8U);
  mask(cv::Rect(0, 0, 2, 2)).setTo(255);       // 4 of 4: wall
  mask.at<std::uint8_t>(0, 2) = 255;           // 1 of 4: lumen
  mask(cv::Rect(4, 0, 2, 1)).setTo(255);       // 2 of 4: lumen (not more than half)
  mask(cv::Rect(6, 0, 2, 2)).setTo(255);
  mask.at<std::uint8_t>(1, 7) = 0;             // 3 of 4: wall
  const cv::Mat slice = stages::volume_slice(mask, 2, cv::Size(4, 1));
  ASSERT_EQ(slice.size(), cv::Size(4, 1));
  EXPECT_EQ(slice.at<std::uint8_t>(0, 0), 255);
  EXPECT_EQ(slice.at<std::uint8_t>(0, 1), 0);
  EXPECT_EQ(slice.at<std::uint8_t>(0, 2), 0);
  EXPECT_EQ(slice.at<std::uint8_t>(0, 3), 255);
  EXPECT_EQ(stages::volume_slice(mask, 1, cv::Size(8, 2)).data, mask.data) << "bin 1: the mask itself";
}

}  // namespace
}  // namespace wood3d::pipeline
