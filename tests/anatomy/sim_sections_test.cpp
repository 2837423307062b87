// SPDX-License-Identifier: AGPL-3.0-or-later
// The per-section measures on the simulator's true labels against what its
// generators put there (sim/src/spruce.cpp, walnut.cpp, lattice_builder.cpp):
// spruce tracheids of 36 µm radially with 2.5 µm walls in earlywood, 13 µm
// with 4.8 µm walls in latewood, in files 34 µm wide; walnut fibres 15 µm
// radially in files 16 µm wide with 3.5 µm walls; walnut vessels against the
// ellipses the generator placed in the same windows (Specimen::vessel_lumens).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "wood3d/anatomy/section_measures.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"
#include "wood3d/sim/truth_volume.h"

namespace wood3d::anatomy {
namespace {

constexpr int kW = 1280, kH = 1024;

double described(const std::string& text, const std::string& key) {
  const auto at = text.find(key + "=");
  EXPECT_NE(at, std::string::npos) << key << " in " << text;
  return at == std::string::npos ? NAN : std::stod(text.substr(at + key.size() + 1));
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

struct Spruce {
  cv::Mat wall;
  double boundary_um = 0, width_um = 0;
  Affine2 to_image;
};

// A clean section (no motion or distortion): image x runs along specimen x, the radial axis.
Spruce render_spruce(std::uint64_t seed) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, seed);
  sim::SectionPlanner planner(seed, sim::Disturbances::none(), kW, kH);
  sim::RenderedSection shot;
  sim::RenderOptions o;
  o.noise = false;
  sim::SectionRenderer(*spruce).render(planner.at(0), hal::CameraSettings{}, o, &shot);
  Spruce s;
  s.wall = cv::Mat(kH, kW, CV_8U, shot.labels.pixels.data()).clone();
  s.boundary_um = described(spruce->describe(), "ring_boundary_x_um");
  s.width_um = described(spruce->describe(), "ring_width_um");
  s.to_image = shot.specimen_to_image;
  return s;
}

double ring_fraction(const Spruce& s, double image_x) {
  const double x_um = s.to_image.inverse().apply({image_x, 0.5 * (kH - 1)}).x;
  const double f = std::fmod(x_um - s.boundary_um, s.width_um) / s.width_um;
  return f < 0 ? f + 1 : f;
}

// Prints every comparison (the validation table of docs/anatomy.md is made from these lines).
void expect_within(double measured, double known, double rel, const char* what) {
  std::printf("validation | %s | %.4g | %.4g | %+.2f %% |\n", what, known, measured, 100 * (measured - known) / known);
  EXPECT_NEAR(measured, known, rel * known) << what << ": known " << known << ", measured " << measured << " ("
                                            << 100 * (measured - known) / known << " %)";
}

TEST(AnatomySim, SpruceTracheidsMeasureAsGrown) {
  const Spruce s = render_spruce(3);
  MeasureOptions o;
  o.pixel_um = sim::kPixelSizeUm;
  Result<SectionMeasures> r = measure_section(s.wall, {}, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->radial_axis, RadialAxis::kX) << "auto, evidence " << r->axis_evidence;
  EXPECT_EQ(r->vessels, 0);
  // Tracheids (not ray cells, whose lumens are < 12 µm wide) of pure earlywood
  // (ring fraction 0.1-0.45) and pure latewood (0.88-0.98).
  std::vector<double> ew_pitch_r, ew_dwt_r, ew_pitch_t, ew_dwt_t, lw_pitch_r, lw_dwt_r;
  for (const LumenMeasures& l : r->lumens) {
    if (!(l.dtan_um > 15) || !std::isfinite(l.dwt_rad_um) || !std::isfinite(l.dwt_tan_um)) continue;
    const double f = ring_fraction(s, l.cx_px);
    if (f > 0.1 && f < 0.45) {
      ew_pitch_r.push_back(l.drad_um + l.dwt_rad_um), ew_dwt_r.push_back(l.dwt_rad_um);
      ew_pitch_t.push_back(l.dtan_um + l.dwt_tan_um), ew_dwt_t.push_back(l.dwt_tan_um);
    } else if (f > 0.88 && f < 0.98) {
      lw_pitch_r.push_back(l.drad_um + l.dwt_rad_um), lw_dwt_r.push_back(l.dwt_rad_um);
    }
  }
  ASSERT_GT(ew_pitch_r.size(), 40u);
  ASSERT_GT(lw_pitch_r.size(), 20u);
  expect_within(mean_of(ew_pitch_r), 36.0, 0.05, "earlywood radial cell size");
  expect_within(mean_of(ew_dwt_r), 2 * 2.5, 0.05, "earlywood radial double wall");
  expect_within(mean_of(ew_pitch_t), 34.0, 0.05, "earlywood tangential cell size");
  expect_within(mean_of(ew_dwt_t), 2 * 2.5, 0.05, "earlywood tangential double wall");
  expect_within(mean_of(lw_pitch_r), 13.0, 0.05, "latewood radial cell size");
  expect_within(mean_of(lw_dwt_r), 2 * 4.8, 0.05, "latewood radial double wall");
}

// Where Mork's index of the mean cell reaches 1: the earlywood-latewood
// transition; and the ring boundary itself (latewood to earlywood).
TEST(AnatomySim, SpruceEarlywoodLatewoodBoundariesWhereTheGeneratorPutThem) {
  for (std::uint64_t seed : {3u, 4u, 5u}) {
    const Spruce s = render_spruce(seed);
    MeasureOptions o;
    o.pixel_um = sim::kPixelSizeUm;
    o.radial_axis = RadialAxis::kX;
    Result<SectionMeasures> r = measure_section(s.wall, {}, o);
    ASSERT_TRUE(r.is_ok());
    // The mean cell at lateness L is 36 - 23 L wide with 2.5 + 2.3 L walls:
    // 4 wall = lumen at L = 21 / 36.8; lateness is a half cosine over ring
    // fractions 0.55-0.85.
    const double lateness = 21.0 / 36.8;
    const double f_late = 0.55 + 0.30 * std::acos(1 - 2 * lateness) / 3.141592653589793;
    const double px = 1 / sim::kPixelSizeUm;
    int transitions = 0, rings = 0;
    for (const WoodBoundary& b : r->boundaries) {
      const double f = ring_fraction(s, b.position_px);
      const double off_um = b.to_latewood ? (f - f_late) * s.width_um : (f > 0.5 ? f - 1 : f) * s.width_um;
      // +-1 cell: the cell at the transition (36 - 23 L µm), the first earlywood cell (36 µm).
      const double cell_um = b.to_latewood ? 36 - 23 * lateness : 36;
      EXPECT_LT(std::fabs(off_um), cell_um) << "seed " << seed << (b.to_latewood ? " transition" : " ring boundary")
                                            << " at x = " << b.position_px << " px, " << off_um << " um off";
      std::printf("seed %d %s at %.1f px (ring fraction %.3f), %.1f um off\n", static_cast<int>(seed),
                  b.to_latewood ? "transition" : "ring boundary", b.position_px, f, off_um);
      (b.to_latewood ? transitions : rings) += 1;
    }
    // Every transition and ring boundary the generator put two cells or more
    // inside the field of view is found (within a cell, as checked above).
    for (int k = -3; k <= 3; ++k)
      for (bool to_latewood : {true, false}) {
        const double x_um = s.boundary_um + (k + (to_latewood ? f_late : 0.0)) * s.width_um;
        const double x = s.to_image.apply({x_um, 0}).x;
        if (x < 72 * px || x > kW - 72 * px) continue;
        const double cell_px = (to_latewood ? 36 - 23 * lateness : 36) * px;
        bool found = false;
        for (const WoodBoundary& b : r->boundaries)
          found = found || (b.to_latewood == to_latewood && std::fabs(b.position_px - x) < cell_px);
        EXPECT_TRUE(found) << "seed " << seed << (to_latewood ? " transition" : " ring boundary") << " at x = " << x;
        (to_latewood ? transitions : rings) -= 1;
      }
    EXPECT_LE(transitions + rings, 1) << "seed " << seed << ": more boundaries than the generator made";
  }
}

// The vessels the generator placed in a truth grid's first slice, counted as
// the measure counts them (minus sampling): 1 for a vessel whose lumen lies
// wholly inside the window, 1/2 for one the window cuts (a lumen pixel in the
// border rows or columns), from its own ellipses at the pixel centres.
struct PlacedVessels {
  double count = 0;           // complete + cut / 2
  int complete = 0;
  double complete_area_um2 = 0;  // summed over the complete ones: pi ax ay
};

PlacedVessels placed_vessels(const sim::Specimen& specimen, const sim::TruthGrid& g) {
  PlacedVessels p;
  for (const sim::VesselLumen& v : specimen.vessel_lumens(g.origin_z_um + 0.5 * g.voxel_z_um)) {
    auto pixel = [](double c, double o, double step) { return (c - o) / step - 0.5; };  // pixel-centre coordinate
    const double cx = pixel(v.cx_um, g.origin_x_um, g.voxel_x_um), cy = pixel(v.cy_um, g.origin_y_um, g.voxel_y_um);
    const double rx = v.ax_um / g.voxel_x_um, ry = v.ay_um / g.voxel_y_um;
    int inside = 0;
    bool on_border = false;
    const int x0 = std::max(0, static_cast<int>(cx - rx)), x1 = std::min(g.nx - 1, static_cast<int>(cx + rx) + 1);
    const int y0 = std::max(0, static_cast<int>(cy - ry)), y1 = std::min(g.ny - 1, static_cast<int>(cy + ry) + 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        if (std::pow((x - cx) / rx, 2) + std::pow((y - cy) / ry, 2) >= 1) continue;
        ++inside;
        on_border = on_border || x == 0 || y == 0 || x == g.nx - 1 || y == g.ny - 1;
      }
    if (inside == 0) continue;
    if (on_border) {
      p.count += 0.5;
    } else {
      p.count += 1, ++p.complete;
      p.complete_area_um2 += 3.141592653589793 * v.ax_um * v.ay_um;
    }
  }
  return p;
}

// Walnut's exact labels over 1.5 mm square (the simulator's truth grid, at
// the camera's pixel size): fibres, and vessels against those the generator
// placed in the same windows.
TEST(AnatomySim, WalnutFibresAndVesselsMeasureAsGenerated) {
  constexpr int kSide = 3200;
  std::vector<double> fibre_pitch_r, fibre_pitch_t, fibre_dwt_r, fibre_dwt_t;
  double vessels = 0, vessel_area_sum = 0;
  int complete_vessels = 0;
  PlacedVessels placed;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto walnut = sim::make_specimen(sim::Species::kWalnut, seed);
    const sim::TruthGrid grid = sim::centred_grid(kSide, kSide, 1, sim::kPixelSizeUm, sim::kPixelSizeUm, 15);
    std::vector<std::uint8_t> labels = sim::sample_labels(*walnut, grid);
    const cv::Mat wall = cv::Mat(kSide, kSide, CV_8U, labels.data()) * 255;
    MeasureOptions o;
    o.pixel_um = sim::kPixelSizeUm;
    o.radial_axis = RadialAxis::kX;
    Result<SectionMeasures> r = measure_section(wall, {}, o);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    std::vector<cv::Point2d> vessel_at;
    for (const LumenMeasures& l : r->lumens)
      if (l.vessel) vessel_at.push_back({l.cx_px, l.cy_px});
    for (const LumenMeasures& l : r->lumens) {
      // Fibres: not ray cells (radially long, > 16 µm) and not beside a vessel (within 120 µm of its centre).
      if (l.vessel || !(l.drad_um < 16) || !std::isfinite(l.dwt_rad_um) || !std::isfinite(l.dtan_um)) continue;
      bool near = false;
      for (cv::Point2d v : vessel_at) near = near || std::hypot(v.x - l.cx_px, v.y - l.cy_px) < 120 / sim::kPixelSizeUm;
      if (near) continue;
      fibre_pitch_r.push_back(l.drad_um + l.dwt_rad_um);
      fibre_pitch_t.push_back(l.dtan_um + l.dwt_tan_um);
      fibre_dwt_r.push_back(l.dwt_rad_um), fibre_dwt_t.push_back(l.dwt_tan_um);
    }
    const PlacedVessels p = placed_vessels(*walnut, grid);
    std::printf("walnut seed %d: vessels %.1f measured, %.1f placed; complete %d measured, %d placed\n",
                static_cast<int>(seed), r->vessel_density_per_mm2 * r->covered_mm2, p.count, r->vessels, p.complete);
    vessels += r->vessel_density_per_mm2 * r->covered_mm2;
    complete_vessels += r->vessels;
    vessel_area_sum += r->vessels * r->vessel_area_um2;
    placed.count += p.count, placed.complete += p.complete, placed.complete_area_um2 += p.complete_area_um2;
  }
  ASSERT_GT(fibre_pitch_r.size(), 3000u);
  expect_within(median_of(fibre_pitch_r), 15.0, 0.05, "walnut fibre radial cell size");
  expect_within(median_of(fibre_dwt_r), 2 * 3.5, 0.05, "walnut fibre radial double wall");
  // Tangentially the files are staggered and the small fibre lumens nearly
  // round: only the runs into the lumen straight across count (not those
  // lengthwise through a neighbour's wall, longer than the lumen itself).
  expect_within(median_of(fibre_pitch_t), 16.0, 0.05, "walnut fibre tangential cell size");
  expect_within(median_of(fibre_dwt_t), 2 * 3.5, 0.05, "walnut fibre tangential double wall");
  // Every vessel wholly inside a window is found whole and no fibre is taken
  // for one. Cut vessels with less than a vessel's area visible and a cut
  // shorter than a vessel's width count as fibres: 7 of the 45 cut.
  std::printf("validation | walnut complete vessels (3 windows) | %d | %d | %+d |\n", placed.complete, complete_vessels,
              complete_vessels - placed.complete);
  EXPECT_EQ(complete_vessels, placed.complete);
  expect_within(vessels, placed.count, 0.05, "walnut vessels (complete + cut / 2, 3 windows)");
  // The rendered lumens' pixel areas against the ellipses' areas: a count of
  // pixel centres misses an ellipse's area by 5 px on average, either way (at
  // most 26 px, 0.12 %, of these 156); a fibre among the vessels would move
  // the mean by 0.6 %, a vessel left out by more.
  ASSERT_GT(complete_vessels, 0);
  std::printf("walnut mean vessel area %.3f um2 measured, %.3f placed\n", vessel_area_sum / complete_vessels,
              placed.complete_area_um2 / placed.complete);
  expect_within(vessel_area_sum / complete_vessels, placed.complete_area_um2 / placed.complete, 0.001,
                "walnut mean vessel area (complete vessels, 3 windows)");
}

// Spruce has no vessels, whole or cut, over the same windows: its earlywood
// tracheids' lumens are narrower than a vessel (along a cut, too).
TEST(AnatomySim, SpruceHasNoVessels) {
  constexpr int kSide = 3200;
  double vessels = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto spruce = sim::make_specimen(sim::Species::kSpruce, seed);
    EXPECT_TRUE(spruce->vessel_lumens(7.5).empty());
    const sim::TruthGrid grid = sim::centred_grid(kSide, kSide, 1, sim::kPixelSizeUm, sim::kPixelSizeUm, 15);
    std::vector<std::uint8_t> labels = sim::sample_labels(*spruce, grid);
    const cv::Mat wall = cv::Mat(kSide, kSide, CV_8U, labels.data()) * 255;
    MeasureOptions o;
    o.pixel_um = sim::kPixelSizeUm;
    o.thickness_stride = 0;
    Result<SectionMeasures> r = measure_section(wall, {}, o);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    ASSERT_GT(r->lumens_cut, 100) << "seed " << seed;
    EXPECT_EQ(r->vessels, 0) << "seed " << seed;
    EXPECT_EQ(r->vessel_density_per_mm2, 0) << "seed " << seed;
    vessels += r->vessel_density_per_mm2 * r->covered_mm2;
  }
  std::printf("validation | spruce vessels (complete + cut / 2, 3 windows) | 0 | %g | %+g |\n", vessels, vessels);
}

}  // namespace
}  // namespace wood3d::anatomy
