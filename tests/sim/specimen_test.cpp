// SPDX-License-Identifier: AGPL-3.0-or-later
// The procedural specimens measured the way an anatomist would: cell sizes
// and wall thicknesses from their own label images, in µm.

#include "wood3d/sim/specimen.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "../support/render_helpers.h"
#include "wood3d/sim/section_plan.h"

namespace wood3d::sim {
namespace {

using testing::find_lumens;
using testing::Lumen;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

double fraction_within(const std::vector<double>& v, double lo, double hi) {
  if (v.empty()) return 0;
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double x) { return x >= lo && x <= hi; })) /
         static_cast<double>(v.size());
}

SectionConditions straight(double z_um = 0) {
  SectionConditions c;
  c.z_um = z_um;
  return c;
}

// For each lumen, the next lumen radially (+x) in the same file.
struct RadialPair {
  double pitch_um;  // centre to centre: the cell's radial size
  double wall_um;   // lumen to lumen: the compound wall (two single walls)
  double height_um; // tangential lumen size of the first
};

std::vector<RadialPair> radial_pairs(const std::vector<Lumen>& lumens) {
  std::vector<RadialPair> out;
  for (const Lumen& a : lumens) {
    if (a.touches_border || a.area < 6) continue;
    const Lumen* best = nullptr;
    for (const Lumen& b : lumens) {
      if (&a == &b || b.touches_border || b.x0 <= a.x0 + a.w - 1) continue;
      const int overlap = std::min(a.y0 + a.h, b.y0 + b.h) - std::max(a.y0, b.y0);
      if (overlap < 0.6 * std::min(a.h, b.h)) continue;
      if (best == nullptr || b.x0 < best->x0) best = &b;
    }
    if (best == nullptr) continue;
    out.push_back({(best->cx - a.cx) * kPixelSizeUm, (best->x0 - (a.x0 + a.w)) * kPixelSizeUm, a.h * kPixelSizeUm});
  }
  return out;
}

TEST(Specimen, ParsesSpeciesNamesAndRejectsOthers) {
  EXPECT_EQ(*parse_species("walnut"), Species::kWalnut);
  const Result<Species> bad = parse_species("oak");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("'oak'"), std::string::npos);
}

TEST(Honeycomb, SolidFractionOfTheLabelsIsTheExactOne) {
  const HoneycombParams p;
  const double exact = honeycomb_solid_fraction(p);
  EXPECT_NEAR(exact, 1.0 - 0.9 * 0.9, 1e-12);  // apothem 20, wall 4: lumen apothem 18
  const auto specimen = make_honeycomb(p);
  ASSERT_TRUE(specimen->exact_solid_fraction().has_value());
  const RenderedSection r = testing::render_plain(*specimen, straight());
  double wall = 0;
  for (std::uint8_t v : r.labels.pixels) wall += v != 0;
  // Over 1280x1024 px (about 400 cells) the sampled fraction is within 0.3 percentage points.
  EXPECT_NEAR(wall / static_cast<double>(r.labels.pixels.size()), exact, 0.003);
}

TEST(Honeycomb, IsAnExactPrismAlongTheStack) {
  const auto specimen = make_specimen(Species::kHoneycomb, 1);
  const RenderedSection a = testing::render_plain(*specimen, straight(0));
  const RenderedSection b = testing::render_plain(*specimen, straight(1500));
  EXPECT_EQ(a.labels, b.labels);
}

TEST(Spruce, EarlywoodAndLatewoodTracheidsHaveThePapersDimensions) {
  const auto specimen = make_specimen(Species::kSpruce, 3);
  const RenderedSection r = testing::render_plain(*specimen, straight());
  const std::vector<RadialPair> pairs = radial_pairs(find_lumens(r.labels));
  std::vector<double> early_pitch, early_wall, early_width, late_pitch, late_wall;
  for (const RadialPair& p : pairs) {
    if (p.height_um < 15) continue;  // ray cells: narrow files
    if (p.pitch_um >= 28) {
      early_pitch.push_back(p.pitch_um);
      early_width.push_back(p.height_um);
      // Pairs in the transition zone mix two wall thicknesses; judge walls
      // on clearly earlywood pairs.
      if (p.pitch_um >= 32) early_wall.push_back(0.5 * p.wall_um);
    } else if (p.pitch_um <= 16) {
      late_pitch.push_back(p.pitch_um);
      late_wall.push_back(0.5 * p.wall_um);
    }
  }
  ASSERT_GE(early_pitch.size(), 100u);
  ASSERT_GE(late_pitch.size(), 50u);
  // Earlywood: about 30-40 µm across with 2-3 µm walls.
  EXPECT_GE(median(early_pitch), 32.0);
  EXPECT_LE(median(early_pitch), 40.0);
  // Walls vary (lumens sit off centre and drift), so judge the median and
  // the bulk of the distribution.
  EXPECT_GE(median(early_wall), 2.0);
  EXPECT_LE(median(early_wall), 3.0);
  EXPECT_GE(fraction_within(early_wall, 1.8, 3.3), 0.85);
  EXPECT_GE(median(early_width) + 2 * median(early_wall), 28.0);  // tangential cell size
  // Latewood: radially flattened, 10-15 µm, with 4-7 µm walls.
  EXPECT_GE(median(late_pitch), 10.0);
  EXPECT_LE(median(late_pitch), 15.0);
  EXPECT_GE(median(late_wall), 4.0);
  EXPECT_LE(median(late_wall), 7.0);
  EXPECT_GE(fraction_within(late_wall, 3.8, 7.2), 0.85);
}

TEST(Spruce, ShowsAnAnnualRingBoundaryAndUniseriateRays) {
  const auto specimen = make_specimen(Species::kSpruce, 3);
  const RenderedSection r = testing::render_plain(*specimen, straight());
  const std::vector<Lumen> lumens = find_lumens(r.labels);
  // Latewood meeting next year's earlywood: a flattened cell followed radially by a wide one.
  int jumps = 0;
  for (const Lumen& a : lumens) {
    if (a.touches_border || a.h < 30) continue;
    for (const Lumen& b : lumens) {
      if (b.touches_border || b.x0 < a.x0 + a.w || b.x0 > a.x0 + a.w + 45) continue;
      const int overlap = std::min(a.y0 + a.h, b.y0 + b.h) - std::max(a.y0, b.y0);
      if (overlap < 0.6 * std::min(a.h, b.h)) continue;
      if (a.w * kPixelSizeUm < 9 && b.w * kPixelSizeUm > 20) ++jumps;
    }
  }
  EXPECT_GE(jumps, 10) << "files crossing the ring boundary";
  // Rays: radially long (>= 35 µm), tangentially thin (<= 12 µm) lumens.
  int ray_cells = 0;
  for (const Lumen& l : lumens)
    if (l.w * kPixelSizeUm >= 35 && l.h * kPixelSizeUm <= 12 && l.h >= 4) ++ray_cells;
  EXPECT_GE(ray_cells, 5);
}

TEST(Spruce, CellsDriftAlongTheStackWithZeroMean) {
  const auto specimen = make_specimen(Species::kSpruce, 5);
  const std::vector<Lumen> a = find_lumens(testing::render_plain(*specimen, straight(0)).labels);
  const std::vector<Lumen> b = find_lumens(testing::render_plain(*specimen, straight(750)).labels);
  // Match each big lumen at z = 0 to the nearest one 50 sections further.
  double sx = 0, sy = 0, s2 = 0;
  int n = 0;
  for (const Lumen& la : a) {
    if (la.touches_border || la.area < 1500) continue;
    const Lumen* best = nullptr;
    double best_d = 1e9;
    for (const Lumen& lb : b) {
      const double d = std::hypot(lb.cx - la.cx, lb.cy - la.cy);
      if (d < best_d) best_d = d, best = &lb;
    }
    if (best == nullptr || best_d > 10 || std::abs(best->area - la.area) > 0.3 * la.area) continue;
    const double dx = (best->cx - la.cx) * kPixelSizeUm, dy = (best->cy - la.cy) * kPixelSizeUm;
    sx += dx, sy += dy, s2 += dx * dx + dy * dy;
    ++n;
  }
  ASSERT_GE(n, 150);
  const double rms = std::sqrt(s2 / n);
  EXPECT_GT(rms, 0.1) << "cells must drift individually";
  EXPECT_LT(rms, 3.0);
  EXPECT_LT(std::hypot(sx / n, sy / n), 0.25 * rms) << "the block as a whole must not move";
  EXPECT_LT(std::hypot(sx / n, sy / n), 0.1) << "mean drift of the field of view, µm";
}

TEST(Walnut, HasLargeVesselsInAFibreMatrix) {
  const auto specimen = make_specimen(Species::kWalnut, 2);
  const RenderedSection r = testing::render_plain(*specimen, straight());
  const std::vector<Lumen> lumens = find_lumens(r.labels);
  std::vector<double> vessel_d, fibre_d;
  for (const Lumen& l : lumens) {
    const double d = 2 * std::sqrt(l.area / 3.141592653589793) * kPixelSizeUm;  // equivalent diameter
    if (d >= 45) {
      if (!l.touches_border) vessel_d.push_back(d);
    } else if (!l.touches_border) {
      fibre_d.push_back(d);
    }
  }
  ASSERT_GE(vessel_d.size(), 3u);
  EXPECT_LE(*std::max_element(vessel_d.begin(), vessel_d.end()), 205.0);
  EXPECT_GE(fibre_d.size(), 300u);
  EXPECT_LT(median(fibre_d), 14.0);
}

// The vessel lumens the generator reports are the lumens its slices draw:
// lumen just inside each ellipse, wall 1 µm beyond it (vessel walls are 3-4
// µm), at two depths (the vessels drift along z).
TEST(Walnut, VesselLumensAreWhereItsSlicesDrawThem) {
  const auto specimen = make_specimen(Species::kWalnut, 2);
  EXPECT_TRUE(make_specimen(Species::kSpruce, 2)->vessel_lumens(0).empty());
  for (double z : {0.0, 900.0}) {
    const std::vector<VesselLumen> vessels = specimen->vessel_lumens(z);
    const std::string described = specimen->describe();
    EXPECT_EQ(vessels.size(), std::stoul(described.substr(described.find("vessels=") + 8))) << described;
    const auto slice = specimen->slice(z);
    int checked = 0;
    for (const VesselLumen& v : vessels) {
      if (std::fabs(v.cx_um) > 700 || std::fabs(v.cy_um) > 700) continue;
      ++checked;
      EXPECT_LT(slice->wall_distance(v.cx_um, v.cy_um), 0);
      for (double sx : {-1.0, 1.0}) {
        EXPECT_LT(slice->wall_distance(v.cx_um + sx * (v.ax_um - 0.2), v.cy_um), 0) << z << " " << v.cx_um;
        EXPECT_GT(slice->wall_distance(v.cx_um + sx * (v.ax_um + 1), v.cy_um), 0) << z << " " << v.cx_um;
        EXPECT_LT(slice->wall_distance(v.cx_um, v.cy_um + sx * (v.ay_um - 0.2)), 0) << z << " " << v.cx_um;
        EXPECT_GT(slice->wall_distance(v.cx_um, v.cy_um + sx * (v.ay_um + 1)), 0) << z << " " << v.cx_um;
      }
    }
    EXPECT_GT(checked, 40);
  }
}

TEST(Specimen, SameSeedSameBlockDifferentSeedDifferentBlock) {
  const auto a = make_specimen(Species::kSpruce, 11);
  const auto b = make_specimen(Species::kSpruce, 11);
  const auto c = make_specimen(Species::kSpruce, 12);
  const auto sa = a->slice(30), sb = b->slice(30), sc = c->slice(30);
  int same_ab = 0, same_ac = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = -300 + 0.6 * i, y = 17.3 + 0.2 * i;
    same_ab += sa->wall_distance(x, y) == sb->wall_distance(x, y);
    same_ac += std::fabs(sa->wall_distance(x, y) - sc->wall_distance(x, y)) < 1e-4f;
  }
  EXPECT_EQ(same_ab, 1000);
  EXPECT_LT(same_ac, 900);
}

}  // namespace
}  // namespace wood3d::sim
