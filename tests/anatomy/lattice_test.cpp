// SPDX-License-Identifier: AGPL-3.0-or-later
// The per-section measures on lattices drawn here, whose answers follow from
// how they are drawn: a rectangular lattice of wall t and cell size s, a
// lattice whose walls thicken along x into latewood and fall back into
// earlywood, and vessels of known size among fibres.

#include "wood3d/anatomy/section_measures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "wood3d/anatomy/coverage.h"
#include "wood3d/anatomy/local_thickness.h"

namespace wood3d::anatomy {
namespace {

constexpr double kUm = 0.5;  // pixel size of the drawn lattices

// Cells along one axis: cell i spans [start_i, start_i + size_i); its wall
// (size t_i) comes first, then its lumen; a last wall of `closing` closes it.
struct Cells {
  std::vector<int> size, wall;
  int closing = 0;
  int extent() const {
    int e = closing;
    for (int s : size) e += s;
    return e;
  }
};

Cells uniform(int n, int s, int t) { return {std::vector<int>(static_cast<std::size_t>(n), s), std::vector<int>(static_cast<std::size_t>(n), t), t}; }

cv::Mat draw(const Cells& along_x, const Cells& along_y) {
  cv::Mat wall(along_y.extent(), along_x.extent(), CV_8U, cv::Scalar(255));
  int y = 0;
  for (std::size_t j = 0; j < along_y.size.size(); ++j) {
    int x = 0;
    for (std::size_t i = 0; i < along_x.size.size(); ++i) {
      wall(cv::Rect(x + along_x.wall[i], y + along_y.wall[j], along_x.size[i] - along_x.wall[i],
                    along_y.size[j] - along_y.wall[j])).setTo(0);
      x += along_x.size[i];
    }
    y += along_y.size[j];
  }
  return wall;
}

MeasureOptions options(RadialAxis axis = RadialAxis::kX) {
  MeasureOptions o;
  o.pixel_um = kUm;
  o.radial_axis = axis;
  return o;
}

TEST(AnatomyLattice, UniformLatticeMeasuresExactly) {
  constexpr int n = 10, s = 40, t = 7;
  const cv::Mat wall = draw(uniform(n, s, t), uniform(n, s, t));
  Result<SectionMeasures> r = measure_section(wall, {}, options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  const double side = n * s + t;
  EXPECT_EQ(r->lumens_complete, n * n);
  EXPECT_EQ(r->lumens_cut, 0);
  EXPECT_DOUBLE_EQ(r->porosity, n * n * (s - t) * (s - t) / (side * side));
  const double lumen_um2 = (s - t) * (s - t) * kUm * kUm;
  EXPECT_DOUBLE_EQ(r->lumen_area_um2.mean, lumen_um2);
  EXPECT_DOUBLE_EQ(r->lumen_area_um2.p10, lumen_um2);
  EXPECT_DOUBLE_EQ(r->lumen_area_um2.p90, lumen_um2);
  EXPECT_DOUBLE_EQ(r->drad_um, (s - t) * kUm);
  EXPECT_DOUBLE_EQ(r->dtan_um, (s - t) * kUm);
  EXPECT_DOUBLE_EQ(r->dwt_rad_um, t * kUm);
  EXPECT_DOUBLE_EQ(r->dwt_tan_um, t * kUm);
  EXPECT_NEAR(r->cell_density_per_mm2, n * n / (side * side * kUm * kUm * 1e-6), 1e-9);
  // Straight walls: the largest inscribed disc is the wall (t odd: exact);
  // at a crossing it reaches the four lumen corners: 2 sqrt(2) (t + 1) / 2 - 1.
  EXPECT_NEAR(r->local_thickness_um.median, t * kUm, 1.0 / 16 * kUm);
  EXPECT_NEAR(r->local_thickness_um.max, (std::sqrt(2.0) * (t + 1) - 1) * kUm, 1e-4);
  EXPECT_EQ(r->vessels, 0);
  for (const LumenMeasures& l : r->lumens) EXPECT_NEAR(l.mork, 2.0 * t / (s - t), 1e-12);
}

TEST(AnatomyLattice, EvenWallsAndCutLumensAtTheBorder) {
  constexpr int n = 9, s = 36, t = 8;
  const cv::Mat full = draw(uniform(n, s, t), uniform(n, s, t));
  // Cropped through the middle of the first and last rows and columns of cells.
  const cv::Mat wall = full(cv::Rect(s / 2 + t, s / 2 + t, (n - 1) * s, (n - 1) * s)).clone();
  Result<SectionMeasures> r = measure_section(wall, {}, options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  // (n-2)^2 whole cells inside, 4 (n-2) cut along the sides, 4 corners.
  EXPECT_EQ(r->lumens_complete, (n - 2) * (n - 2));
  EXPECT_EQ(r->lumens_cut, 4 * (n - 2) + 4);
  EXPECT_DOUBLE_EQ(r->dwt_rad_um, t * kUm);
  EXPECT_DOUBLE_EQ(r->drad_um, (s - t) * kUm);
  // t even: the disc through the pixel centres of a t-pixel wall is t - 1 across.
  EXPECT_NEAR(r->local_thickness_um.median, (t - 1) * kUm, 1.0 / 16 * kUm);
  // A window of (n - 1) s square holds (n - 1)^2 cells; the half-weighted count is within a few %.
  const double known = 1.0 / (s * s * kUm * kUm * 1e-6);
  EXPECT_NEAR(r->cell_density_per_mm2, known, 0.05 * known);
}

// Graded walls along x (earlywood to latewood), then an abrupt return to
// earlywood: the ring boundary. Lumen i's double wall is the mean of the
// walls either side of it; Mork's index 2 dwt / drad is >= 1 from cell 7
// (drad 19 px, walls 11 and 12) to cell 11, earlywood again from cell 12.
Cells graded() {
  Cells c;
  for (int i = 0; i < 12; ++i) c.size.push_back(44 - 2 * i), c.wall.push_back(4 + i);
  for (int i = 0; i < 8; ++i) c.size.push_back(44), c.wall.push_back(4);
  c.closing = 4;
  return c;
}

double cell_start(const Cells& c, std::size_t i) {
  double x = 0;
  for (std::size_t k = 0; k < i; ++k) x += c.size[k];
  return x;
}

TEST(AnatomyLattice, LatewoodBoundariesWhereTheWallsSayTheyAre) {
  const Cells x = graded();
  const cv::Mat wall = draw(x, uniform(12, 40, 6));
  MeasureOptions o = options(RadialAxis::kAuto);
  o.profile_bin_um = 5;
  Result<SectionMeasures> r = measure_section(wall, {}, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->radial_axis, RadialAxis::kX);
  EXPECT_GT(r->axis_evidence, 3);
  int late = 0;
  for (const LumenMeasures& l : r->lumens) {
    std::size_t cell = 0;
    while (cell + 1 < x.size.size() && cell_start(x, cell + 1) <= l.cx_px) ++cell;
    // The first lumen has no lumen before it: its one wall is the one after it.
    const double next_wall = cell + 1 < x.size.size() ? x.wall[cell + 1] : x.closing;
    const double dwt = cell == 0 ? next_wall : 0.5 * (x.wall[cell] + next_wall);
    const double drad = x.size[cell] - x.wall[cell];
    EXPECT_NEAR(l.mork, 2 * dwt / drad, 1e-12) << "cell " << cell;
    late += l.mork >= 1;
  }
  EXPECT_EQ(late, 5 * 12);  // cells 7..11 in each of 12 files
  EXPECT_NEAR(r->latewood_fraction, 5.0 / 20, 1e-12);
  ASSERT_EQ(r->boundaries.size(), 2u);
  EXPECT_TRUE(r->boundaries[0].to_latewood);
  EXPECT_NEAR(r->boundaries[0].position_px, cell_start(x, 7), x.size[7]);   // +-1 cell
  EXPECT_FALSE(r->boundaries[1].to_latewood);
  EXPECT_NEAR(r->boundaries[1].position_px, cell_start(x, 12), x.size[11]);

  // The same wood turned by 90 degrees: auto finds y radial, the same answers.
  cv::Mat turned;
  cv::transpose(wall, turned);
  Result<SectionMeasures> t = measure_section(turned, {}, o);
  ASSERT_TRUE(t.is_ok());
  EXPECT_EQ(t->radial_axis, RadialAxis::kY);
  EXPECT_NEAR(t->dwt_rad_um, r->dwt_rad_um, 1e-9);
  EXPECT_NEAR(t->drad_um, r->drad_um, 1e-9);
  EXPECT_NEAR(t->dtan_um, r->dtan_um, 1e-9);
  EXPECT_DOUBLE_EQ(t->latewood_fraction, r->latewood_fraction);
  ASSERT_EQ(t->boundaries.size(), 2u);
  EXPECT_NEAR(t->boundaries[0].position_px, r->boundaries[0].position_px, 1e-9);
  EXPECT_NEAR(t->boundaries[1].position_px, r->boundaries[1].position_px, 1e-9);
}

TEST(AnatomyLattice, VesselsOfKnownSizeAmongFibres) {
  constexpr int s = 20, t = 6, n = 40, r_px = 60, vessel_wall = 6;
  cv::Mat wall = draw(uniform(n, s, t), uniform(n, s, t));
  const std::vector<cv::Point> centres = {{150, 150}, {600, 170}, {200, 600}, {580, 560}};
  for (cv::Point c : centres) cv::circle(wall, c, r_px + vessel_wall, cv::Scalar(255), cv::FILLED);
  for (cv::Point c : centres) cv::circle(wall, c, r_px, cv::Scalar(0), cv::FILLED);
  cv::Mat one = cv::Mat::zeros(wall.size(), CV_8U);
  cv::circle(one, centres[0], r_px, cv::Scalar(255), cv::FILLED);
  const double vessel_um2 = cv::countNonZero(one) * kUm * kUm;
  Result<SectionMeasures> r = measure_section(wall, {}, options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->vessels, 4);
  EXPECT_DOUBLE_EQ(r->vessel_area_um2, vessel_um2);
  const double covered_mm2 = wall.total() * kUm * kUm * 1e-6;
  EXPECT_DOUBLE_EQ(r->vessel_density_per_mm2, 4 / covered_mm2);
  EXPECT_DOUBLE_EQ(r->vessel_lumen_fraction, 4 * vessel_um2 * 1e-6 / covered_mm2);
  // Fibres away from the vessels keep the lattice's measures.
  int whole = 0;
  for (const LumenMeasures& l : r->lumens) {
    if (l.vessel || l.area_um2 != (s - t) * (s - t) * kUm * kUm) continue;
    ++whole;
  }
  // About 55 cells per vessel are covered or clipped by its lumen and wall.
  EXPECT_GT(whole, n * n - 4 * 70);
  EXPECT_LT(whole, n * n - 4 * 30);
  EXPECT_EQ(r->fibres + r->vessels, r->lumens_complete);
  EXPECT_TRUE(r->boundaries.empty());  // a hardwood: no earlywood/latewood boundaries
}

// Cut vessels of which less than a vessel's area is visible count by their
// cut, a vessel's width long; a long narrow cell cut lengthwise along the
// border (a ray cell) does not, although its cut is as long.
TEST(AnatomyLattice, CutVesselsKnownByTheirCut) {
  constexpr int s = 20, t = 6, n = 40, vessel_wall = 6;
  cv::Mat wall = draw(uniform(n, s, t), uniform(n, s, t));
  const int w = wall.cols, h = wall.rows;
  // 12 px of a disc of r 100 px (100 µm) beyond the top border: a cut of 95 px
  // (47.5 µm), 192 µm² visible (an equal-area circle of 15.6 µm); 40 px of one
  // of r 60 px beyond the left border: 56.6 µm cut, 825 µm² (32.4 µm).
  const struct { cv::Point centre; int r; } discs[] = {{{300, 12 - 100}, 100}, {{40 - 60, 400}, 60}};
  for (const auto& d : discs) cv::circle(wall, d.centre, d.r + vessel_wall, cv::Scalar(255), cv::FILLED);
  for (const auto& d : discs) cv::circle(wall, d.centre, d.r, cv::Scalar(0), cv::FILLED);
  // A lumen 100 x 6 px (50 x 3 µm) along the bottom border.
  wall(cv::Rect(490, h - 16, 120, 16)).setTo(255);
  wall(cv::Rect(500, h - 6, 100, 6)).setTo(0);
  Result<SectionMeasures> r = measure_section(wall, {}, options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->vessels, 0);
  EXPECT_EQ(r->lumens_cut, 3);
  const double covered_mm2 = static_cast<double>(w) * h * kUm * kUm * 1e-6;
  EXPECT_DOUBLE_EQ(r->vessel_density_per_mm2 * covered_mm2, 2 * 0.5);
}

// A small wall around four lumens of different shapes and sizes.
cv::Mat irregular_wall() {
  cv::Mat wall(90, 110, CV_8U, cv::Scalar(255));
  cv::ellipse(wall, {30, 30}, {18, 11}, 20, 0, 360, cv::Scalar(0), cv::FILLED);
  cv::ellipse(wall, {75, 35}, {15, 20}, -30, 0, 360, cv::Scalar(0), cv::FILLED);
  cv::ellipse(wall, {45, 70}, {25, 9}, 5, 0, 360, cv::Scalar(0), cv::FILLED);
  cv::circle(wall, {95, 75}, 8, cv::Scalar(0), cv::FILLED);
  return wall;
}

// The local thickness map against its definition, computed by brute force
// on a small irregular wall: every disc inside the wall, no ridge shortcut.
TEST(AnatomyLocalThickness, MatchesBruteForceOnIrregularWalls) {
  const cv::Mat wall = irregular_wall();
  const cv::Mat lt = local_thickness(wall, {});
  std::vector<cv::Point> lumen, solid;
  for (int y = 0; y < wall.rows; ++y)
    for (int x = 0; x < wall.cols; ++x) (wall.at<std::uint8_t>(y, x) ? solid : lumen).push_back({x, y});
  cv::Mat brute = cv::Mat::zeros(wall.size(), CV_32F), tainted = cv::Mat::zeros(wall.size(), CV_8U);
  for (cv::Point q : solid) {
    double d2 = 1e18;
    for (cv::Point l : lumen) d2 = std::min(d2, double((l - q).dot(l - q)));
    const double d = std::sqrt(d2);
    const double edge = std::min({q.x + 1, q.y + 1, wall.cols - q.x, wall.rows - q.y});
    for (cv::Point p : solid) {
      if ((p - q).dot(p - q) >= d2) continue;
      if (d > edge) tainted.at<std::uint8_t>(p) = 1;
      else brute.at<float>(p) = std::max(brute.at<float>(p), static_cast<float>(2 * d - 1));
    }
  }
  brute.setTo(0, tainted);
  int measured = 0, differ = 0;
  for (cv::Point p : solid) {
    measured += brute.at<float>(p) > 0;
    differ += std::fabs(brute.at<float>(p) - lt.at<float>(p)) > 1e-3f;
  }
  EXPECT_GT(measured, 1000);  // the rest lies within reach of the border
  EXPECT_EQ(differ, 0) << "of " << measured << " measured pixels";
  // Sampled at every other pixel of every other row: the full map's values there.
  const cv::Mat half = local_thickness(wall, {}, 2);
  ASSERT_EQ(half.size(), cv::Size((wall.cols + 1) / 2, (wall.rows + 1) / 2));
  int sampled_differ = 0;
  for (int y = 0; y < half.rows; ++y)
    for (int x = 0; x < half.cols; ++x) sampled_differ += half.at<float>(y, x) != lt.at<float>(2 * y, 2 * x);
  EXPECT_EQ(sampled_differ, 0);
}

// The sampled maps (every s-th pixel of every s-th row) against the full
// map, which the tests above hold to brute force: on walls around random
// ellipses, half of them with a partial coverage, at every stride. A
// sampled map leaves out discs that hold no sampled centre another does not
// (SampleHeldTable); the values left must be the full map's exactly.
TEST(AnatomyLocalThickness, SampledMapsHoldTheFullMapsValues) {
  cv::RNG rng(17);
  int measured = 0;
  for (int i = 0; i < 8; ++i) {
    const int w = 200 + rng.uniform(0, 200), h = 150 + rng.uniform(0, 150);
    cv::Mat wall(h, w, CV_8U, cv::Scalar(255));
    for (int j = rng.uniform(20, 80); j > 0; --j)
      cv::ellipse(wall, {rng.uniform(0, w), rng.uniform(0, h)}, {rng.uniform(2, 30), rng.uniform(2, 20)}, rng.uniform(0, 180),
                  0, 360, cv::Scalar(0), cv::FILLED);
    cv::Mat coverage;
    if (i % 2 == 1) {
      coverage = cv::Mat(h, w, CV_8U, cv::Scalar(255));
      cv::circle(coverage, {rng.uniform(0, w), rng.uniform(0, h)}, rng.uniform(10, 60), cv::Scalar(0), cv::FILLED);
      cv::rectangle(coverage, {0, 0}, {rng.uniform(0, 20), h}, cv::Scalar(0), cv::FILLED);
    }
    const cv::Mat full = local_thickness(wall, coverage);
    for (int stride : {2, 4, 8, 16}) {
      const cv::Mat sampled = local_thickness(wall, coverage, stride);
      ASSERT_EQ(sampled.size(), cv::Size((w + stride - 1) / stride, (h + stride - 1) / stride));
      int differ = 0;
      for (int y = 0; y < sampled.rows; ++y)
        for (int x = 0; x < sampled.cols; ++x) {
          const float v = sampled.at<float>(y, x);
          differ += v != full.at<float>(stride * y, stride * x);
          measured += v > 0;
        }
      EXPECT_EQ(differ, 0) << "wall " << i << ", stride " << stride;
    }
  }
  EXPECT_GT(measured, 20000);
}

// The same against brute force with a partial, irregular coverage (a
// section's edge, as a registered section leaves it): the wall goes on
// outside it, and a disc holding an uncovered or outside centre taints
// every pixel it holds. The band of discs painted outside the coverage
// (local_thickness.h) may leave a pixel at its edge measured where brute
// force taints it: none on this wall.
TEST(AnatomyLocalThickness, MatchesBruteForceWithPartialCoverage) {
  const cv::Mat wall = irregular_wall();
  cv::Mat coverage(wall.size(), CV_8U, cv::Scalar(255));
  const std::vector<cv::Point> edge = {{0, 0}, {60, 0}, {20, 40}, {35, 89}, {0, 89}};
  cv::fillPoly(coverage, std::vector<std::vector<cv::Point>>{edge}, cv::Scalar(0));
  cv::circle(coverage, {100, 10}, 14, cv::Scalar(0), cv::FILLED);
  const cv::Mat lt = local_thickness(wall, coverage);
  std::vector<cv::Point> lumen, solid, uncovered;
  for (int y = 0; y < wall.rows; ++y)
    for (int x = 0; x < wall.cols; ++x) {
      const bool covered = coverage.at<std::uint8_t>(y, x) != 0;
      if (!covered) uncovered.push_back({x, y});
      (covered && wall.at<std::uint8_t>(y, x) == 0 ? lumen : solid).push_back({x, y});
    }
  cv::Mat brute = cv::Mat::zeros(wall.size(), CV_32F), tainted = cv::Mat::zeros(wall.size(), CV_8U);
  for (cv::Point q : solid) {
    double d2 = 1e18, e2 = 1e18;
    for (cv::Point l : lumen) d2 = std::min(d2, double((l - q).dot(l - q)));
    for (cv::Point u : uncovered) e2 = std::min(e2, double((u - q).dot(u - q)));
    const double d = std::sqrt(d2);
    const double edge_px = std::min({q.x + 1, q.y + 1, wall.cols - q.x, wall.rows - q.y});
    for (cv::Point p : solid) {
      if ((p - q).dot(p - q) >= d2) continue;
      if (d > edge_px || e2 < d2) tainted.at<std::uint8_t>(p) = 1;
      else brute.at<float>(p) = std::max(brute.at<float>(p), static_cast<float>(2 * d - 1));
    }
  }
  brute.setTo(0, tainted);
  brute.setTo(0, coverage == 0);
  int measured = 0, differ = 0;
  for (cv::Point p : solid) {
    measured += brute.at<float>(p) > 0;
    differ += std::fabs(brute.at<float>(p) - lt.at<float>(p)) > 1e-3f;
  }
  EXPECT_GT(measured, 800);
  EXPECT_EQ(differ, 0) << "of " << measured << " measured pixels";
}

TEST(AnatomyInput, RefusesWhatCannotBeMeasured) {
  const cv::Mat wall(50, 50, CV_8U, cv::Scalar(255));
  EXPECT_EQ(measure_section(cv::Mat(), {}, options()).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(measure_section(cv::Mat(50, 50, CV_32F), {}, options()).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(measure_section(wall, cv::Mat::zeros(50, 50, CV_8U), options()).status().code(),
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(measure_section(wall, cv::Mat::zeros(40, 50, CV_8U), options()).status().code(),
            ErrorCode::kInvalidArgument);
  MeasureOptions bad = options();
  bad.pixel_um = 0;
  EXPECT_EQ(measure_section(wall, {}, bad).status().code(), ErrorCode::kInvalidArgument);
  EXPECT_FALSE(parse_radial_axis("z").is_ok());
  EXPECT_EQ(*parse_radial_axis("y"), RadialAxis::kY);
}

// A coverage mask: what lies outside it is neither wall nor lumen, and the
// lumens it cuts are left out like those at the border.
TEST(AnatomyInput, CoverageMaskCutsLumensAndPorosity) {
  constexpr int n = 10, s = 40, t = 7;
  const cv::Mat wall = draw(uniform(n, s, t), uniform(n, s, t));
  cv::Mat coverage = cv::Mat::zeros(wall.size(), CV_8U);
  coverage(cv::Rect(0, 0, 5 * s + t, wall.rows)).setTo(255);  // the left half of the cells, and one wall
  Result<SectionMeasures> r = measure_section(wall, coverage, options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->lumens_complete, 5 * n);
  EXPECT_EQ(r->lumens_cut, 0);
  EXPECT_DOUBLE_EQ(r->porosity, 5 * n * (s - t) * (s - t) / double((5 * s + t) * wall.rows));
  coverage(cv::Rect(0, 0, 5 * s + t + 10, wall.rows)).setTo(255);  // now into the sixth column of lumens
  r = measure_section(wall, coverage, options());
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->lumens_complete, 5 * n);
  EXPECT_EQ(r->lumens_cut, n);
}

// A registered mask stores the void around the section as lumen: the void is
// found (large lumen touching the border), and the measures are those of the
// section alone.
TEST(AnatomyInput, VoidAroundTheSectionIsNotLumen) {
  constexpr int n = 10, s = 40, t = 7;
  const cv::Mat section = draw(uniform(n, s, t), uniform(n, s, t));
  cv::Mat mounted = cv::Mat::zeros(section.rows + 300, section.cols + 200, CV_8U);
  section.copyTo(mounted(cv::Rect(100, 150, section.cols, section.rows)));
  const cv::Mat coverage = section_coverage(mounted, kUm, 0.02e6);
  ASSERT_FALSE(coverage.empty());
  EXPECT_EQ(cv::countNonZero(coverage), section.rows * section.cols);
  EXPECT_TRUE(section_coverage(section, kUm, 0.02e6).empty());  // nothing void: the whole image
  Result<SectionMeasures> whole = measure_section(section, {}, options());
  Result<SectionMeasures> r = measure_section(mounted, coverage, options());
  ASSERT_TRUE(r.is_ok() && whole.is_ok());
  EXPECT_DOUBLE_EQ(r->porosity, whole->porosity);
  EXPECT_EQ(r->lumens_complete, n * n);
  EXPECT_DOUBLE_EQ(r->dwt_rad_um, t * kUm);
}

}  // namespace
}  // namespace wood3d::anatomy
