// SPDX-License-Identifier: AGPL-3.0-or-later
// The rendered sections against their ground truth, and every disturbance
// switched off and on.

#include "wood3d/sim/section_renderer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../support/render_helpers.h"
#include "wood3d/sim/section_plan.h"

namespace wood3d::sim {
namespace {

constexpr int kW = 1280, kH = 1024;

// Fraction of pixels where "green channel below the midpoint of wall and
// lumen" agrees with the true label, outside any defect.
double agreement(const RenderedSection& r) {
  double wall_g = 0, lumen_g = 0, nw = 0, nl = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double g = r.rgb.at(x, y, 1);
      if (r.labels.at(x, y)) wall_g += g, ++nw;
      else lumen_g += g, ++nl;
    }
  const double mid = 0.5 * (wall_g / nw + lumen_g / nl);
  double agree = 0, n = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      if (r.defect_mask.at(x, y)) continue;
      agree += (r.rgb.at(x, y, 1) < mid) == (r.labels.at(x, y) != 0);
      ++n;
    }
  return agree / n;
}

TEST(Renderer, WallsAreRedAndLumensNearWhite) {
  const auto specimen = make_specimen(Species::kSpruce, 1);
  const RenderedSection r = testing::render_plain(*specimen, SectionConditions{});
  double wall[3] = {0, 0, 0}, lumen[3] = {0, 0, 0}, nw = 0, nl = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      for (int c = 0; c < 3; ++c) {
        (r.labels.at(x, y) ? wall : lumen)[c] += r.rgb.at(x, y, c);
        if (c == 0) (r.labels.at(x, y) ? nw : nl) += 1;
      }
  for (int c = 0; c < 3; ++c) wall[c] /= nw, lumen[c] /= nl;
  // Safranin: red well above green and blue in walls; lumens bright and grey.
  EXPECT_GT(wall[0], wall[1] + 80);
  EXPECT_GT(wall[0], wall[2] + 30);
  for (int c = 0; c < 3; ++c) EXPECT_GT(lumen[c], 200);
  EXPECT_LT(std::fabs(lumen[0] - lumen[1]), 10);
}

TEST(Renderer, WithoutNoiseAndDefectsTheImageAgreesWithTheLabels) {
  Disturbances d;  // everything on ...
  d.noise = false;
  d.defects = false;  // ... but noise and defects
  for (Species s : {Species::kSpruce, Species::kWalnut, Species::kHoneycomb}) {
    const auto specimen = make_specimen(s, 4);
    SectionPlanner planner(9, d, kW, kH);
    for (int slide : {0, 7}) {
      const RenderedSection r = testing::render_plain(*specimen, planner.at(slide));
      EXPECT_GE(agreement(r), 0.985) << species_name(s) << " slide " << slide;
    }
  }
}

TEST(Renderer, WithEverythingOnTheLabelsStillExplainTheImageOutsideDefects) {
  const auto specimen = make_specimen(Species::kSpruce, 4);
  SectionPlanner planner(9, Disturbances{}, kW, kH);
  const RenderedSection r = testing::render_plain(*specimen, planner.at(3), /*noise=*/true, 5);
  EXPECT_GE(agreement(r), 0.95);
}

// Honeycomb cell centres and wall midpoints are known exactly in specimen
// coordinates; the ground-truth transform must put them where the image
// shows a lumen and a wall.
TEST(Renderer, GroundTruthTransformMapsKnownFeaturesToWhereTheyAppear) {
  const HoneycombParams p;
  const auto specimen = make_honeycomb(p);
  Disturbances d = Disturbances::none();
  d.motion = true;
  SectionPlanner planner(21, d, kW, kH);
  const double a = p.apothem_um, row = std::sqrt(3.0) * a;
  for (int slide = 0; slide < 6; ++slide) {
    const SectionConditions c = planner.at(slide);
    const RenderedSection r = testing::render_plain(*specimen, c);
    const Affine2 m = r.specimen_to_image;
    int centres = 0, walls = 0, checked = 0;
    for (int j = -6; j <= 6; ++j)
      for (int i = -8; i <= 8; ++i) {
        const double cx = i * 2 * a + ((j % 2 != 0) ? a : 0.0), cy = j * row;
        const Point2 centre = m.apply({cx, cy});
        const Point2 wall = m.apply({cx + a, cy});  // middle of the wall to the right neighbour
        if (centre.x < 2 || centre.y < 2 || centre.x > kW - 3 || centre.y > kH - 3) continue;
        if (wall.x < 2 || wall.y < 2 || wall.x > kW - 3 || wall.y > kH - 3) continue;
        ++checked;
        const int ux = static_cast<int>(std::lround(centre.x)), uy = static_cast<int>(std::lround(centre.y));
        const int wx = static_cast<int>(std::lround(wall.x)), wy = static_cast<int>(std::lround(wall.y));
        centres += r.labels.at(ux, uy) == 0 && r.rgb.at(ux, uy, 1) > 180;
        walls += r.labels.at(wx, wy) == 255 && r.rgb.at(wx, wy, 1) < 120;
      }
    ASSERT_GE(checked, 100);
    EXPECT_EQ(centres, checked) << "slide " << slide;
    EXPECT_EQ(walls, checked) << "slide " << slide;
  }
}

TEST(Renderer, SameConditionsAndNoiseSeedGiveIdenticalPixels) {
  const auto specimen = make_specimen(Species::kWalnut, 8);
  SectionPlanner planner(3, Disturbances{}, kW, kH);
  const SectionConditions c = planner.at(2);
  const RenderedSection a = testing::render_plain(*specimen, c, true, 77);
  const RenderedSection b = testing::render_plain(*specimen, c, true, 77);
  const RenderedSection n = testing::render_plain(*specimen, c, true, 78);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_NE(a.rgb, n.rgb);
  EXPECT_EQ(a.labels, n.labels);  // noise never moves the truth
}

TEST(SectionPlanner, NeighboursStayWithinTheMotionLimits) {
  SectionPlanner planner(5, Disturbances{}, kW, kH);
  double max_shift = 0, max_step = 0, max_rot = 0;
  for (int k = 0; k < 300; ++k) {
    const SectionConditions c = planner.at(k);
    max_shift = std::max(max_shift, std::hypot(c.pose.shift_x_px, c.pose.shift_y_px));
    max_rot = std::max(max_rot, std::fabs(c.pose.rotation_deg));
    EXPECT_GE(c.pose.scale, 0.98);
    EXPECT_LE(c.pose.scale, 1.02);
    if (k > 0) {
      const SectionConditions p = planner.at(k - 1);
      max_step = std::max(max_step, std::hypot(c.pose.shift_x_px - p.pose.shift_x_px, c.pose.shift_y_px - p.pose.shift_y_px));
      EXPECT_LE(std::fabs(c.pose.rotation_deg - p.pose.rotation_deg), 3.0);
    }
  }
  EXPECT_LE(max_shift, 100.0);
  EXPECT_LE(max_step, 100.0);
  EXPECT_GT(max_step, 60.0) << "large steps must actually occur";
  EXPECT_GT(max_rot, 2.5);
}

TEST(SectionPlanner, MissingAndRepeatedSectionsShowInThePhysicalIndex) {
  Disturbances d;
  d.missing_rate = 0.1;
  d.repeated_rate = 0.1;
  SectionPlanner planner(6, d, kW, kH);
  int missing = 0, repeated = 0;
  for (int k = 1; k < 200; ++k) {
    const SectionConditions c = planner.at(k), p = planner.at(k - 1);
    const int step = c.physical - p.physical;
    EXPECT_EQ(step, c.repeated ? 0 : c.skipped_one ? 2 : 1);
    EXPECT_DOUBLE_EQ(c.z_um, c.physical * kSectionThicknessUm);
    missing += c.skipped_one;
    repeated += c.repeated;
  }
  EXPECT_GT(missing, 5);
  EXPECT_GT(repeated, 5);
}

// Each switch, alone off, changes exactly its own part of the conditions
// and leaves the others' draws where they were.
TEST(Disturbances, EachSwitchTurnsOffOnlyItsOwnEffect) {
  const auto specimen = make_specimen(Species::kSpruce, 2);
  Disturbances all;
  all.torn_rate = all.fold_rate = all.dust_rate = all.bubble_rate = 1.0;  // make defects certain
  SectionPlanner on(4, all, kW, kH);
  const SectionConditions ref = on.at(1);
  struct Case {
    const char* name;
    void (*off)(Disturbances&);
    bool (*is_off)(const SectionConditions&);
  };
  const Case cases[] = {
      {"motion", [](Disturbances& d) { d.motion = false; },
       [](const SectionConditions& c) { return c.pose.shift_x_px == 0 && c.pose.rotation_deg == 0 && c.pose.scale == 1; }},
      {"illumination", [](Disturbances& d) { d.illumination = false; },
       [](const SectionConditions& c) { return c.illumination_gain == 1; }},
      {"stain", [](Disturbances& d) { d.stain = false; }, [](const SectionConditions& c) { return c.stain_intensity == 1; }},
      {"white_balance", [](Disturbances& d) { d.white_balance = false; },
       [](const SectionConditions& c) { return c.white_balance[0] == 1 && c.white_balance[2] == 1; }},
      {"vignetting", [](Disturbances& d) { d.vignetting = false; },
       [](const SectionConditions& c) { return c.vignetting_corner_loss == 0; }},
      {"defocus", [](Disturbances& d) { d.defocus = false; }, [](const SectionConditions& c) { return c.defocus_sigma_px == 0; }},
      {"defects", [](Disturbances& d) { d.defects = false; }, [](const SectionConditions& c) { return c.defects.empty(); }},
  };
  const RenderedSection ref_image = testing::render_plain(*specimen, ref);
  for (const Case& k : cases) {
    EXPECT_FALSE(k.is_off(ref)) << k.name << " should be on by default";
    Disturbances d = all;
    k.off(d);
    SectionPlanner off(4, d, kW, kH);
    const SectionConditions c = off.at(1);
    EXPECT_TRUE(k.is_off(c)) << k.name;
    for (const Case& other : cases)
      if (&other != &k) {
        EXPECT_FALSE(other.is_off(c)) << k.name << " also turned off " << other.name;
      }
    EXPECT_NE(testing::render_plain(*specimen, c).rgb, ref_image.rgb) << k.name << " made no difference";
  }
  // Noise is the sensor's: on and off with the same conditions.
  EXPECT_NE(testing::render_plain(*specimen, ref, true, 1).rgb, ref_image.rgb);
}

TEST(Renderer, DefectsAreMarkedInTheDefectMask) {
  const auto specimen = make_specimen(Species::kSpruce, 2);
  Disturbances d = Disturbances::none();
  d.defects = true;
  d.torn_rate = 1.0;
  SectionPlanner planner(4, d, kW, kH);
  const SectionConditions c = planner.at(0);
  ASSERT_EQ(c.defects.size(), 1u);
  const RenderedSection r = testing::render_plain(*specimen, c);
  const Defect& tear = c.defects[0];
  const int x = static_cast<int>(tear.cx), y = static_cast<int>(tear.cy);
  EXPECT_EQ(r.defect_mask.at(x, y), 255);
  // Torn away: bare glass, bright in every channel whatever the label says.
  for (int ch = 0; ch < 3; ++ch) EXPECT_GT(r.rgb.at(x, y, ch), 200);
  double marked = 0;
  for (std::uint8_t v : r.defect_mask.pixels) marked += v != 0;
  const double expected = 3.14159 * tear.radius * tear.radius;
  EXPECT_GT(marked, 0.3 * expected);  // the blob may be clipped by the image edge
  EXPECT_LT(marked, 1.6 * expected);
}

}  // namespace
}  // namespace wood3d::sim
