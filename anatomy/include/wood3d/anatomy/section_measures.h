// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The per-section (2D) measures of quantitative wood anatomy on a wall mask,
// in the terms ROXAS uses for the same quantities (docs/anatomy.md):
// porosity, lumen count and cell density, the lumen area distribution, lumen
// radial and tangential diameters (DRAD, DTAN), double wall thickness between
// neighbouring lumens radially and tangentially (2 x CWTRAD, 2 x CWTTAN),
// local wall thickness (the largest inscribed disc, as BoneJ's Thickness),
// Mork's index per cell and the earlywood/latewood boundaries, and vessels
// told from fibres by lumen size (cut ones also by the length of their cut).
//
// Lumens that touch the image border or the edge of the coverage mask are
// cut: they count (as half a cell) in the densities and in porosity, but are
// left out of every per-lumen statistic.
//
// Thread-safety: measure_section() is a pure function of its arguments.

#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/status.h"

namespace wood3d::anatomy {

enum class RadialAxis { kX, kY, kAuto };
Result<RadialAxis> parse_radial_axis(std::string_view text);
const char* radial_axis_name(RadialAxis axis);

struct MeasureOptions {
  double pixel_um = 0.47;  // square pixels
  // kAuto: the axis along which the mean lumen area of tracheids/fibres
  // varies most between 50 µm bands (the growth ring runs radially);
  // x when neither axis stands out (ratio below 1.2).
  RadialAxis radial_axis = RadialAxis::kAuto;
  double min_lumen_area_um2 = 2.0;        // smaller lumen components are noise, counted as wall
  // Equivalent-circle lumen diameter from which a lumen is a vessel; a cut
  // lumen is one also when its cut is this long and it is a rounded lumen's
  // piece (fills < 0.9 of its bounding box), not a long narrow cell.
  double vessel_min_diameter_um = 45.0;
  double profile_bin_um = 10.0;           // radial bins of the earlywood/latewood profile
  // The local thickness distribution from every n-th pixel of every n-th row
  // (1, 2, 4, 8 or 16; 2: a quarter of the wall pixels), or 0: not measured
  // (it costs ~90 % of a section's time; bench_anatomy).
  int thickness_stride = 2;
  bool box_counting = true;  // the 2D box-counting dimension of the wall (box_counting.h)
};

// One complete lumen (not cut by the border). NaN where a measure has no
// sample (no neighbouring lumen across the wall on its central lines).
struct LumenMeasures {
  double area_um2 = 0;
  double cx_px = 0, cy_px = 0;       // centroid in pixels
  double radial_px = 0;              // centroid's coordinate along the radial axis
  double drad_um = 0, dtan_um = 0;   // lumen diameter along the axis: its longest central chords
  double dwt_rad_um = 0, dwt_tan_um = 0;  // double wall to the next lumens: the shortest central runs, mean of both sides
  double mork = 0;                   // 2 dwt_rad / drad  (= 4 CWTRAD / DRAD); >= 1: latewood
  bool vessel = false;
};

// A place along the radial axis where the smoothed latewood fraction of the
// tracheids crosses 1/2, going towards larger coordinates.
struct WoodBoundary {
  double position_px = 0;   // along the radial axis, image pixels
  bool to_latewood = false; // true: earlywood -> latewood (the transition); false: latewood -> earlywood (ring boundary)
};

struct Distribution {
  double mean = 0, median = 0, p10 = 0, p90 = 0, sd = 0, max = 0;
  int n = 0;
};

struct SectionMeasures {
  RadialAxis radial_axis = RadialAxis::kX;  // the axis used (never kAuto)
  double axis_evidence = 1;  // auto: variance ratio of banded lumen area, chosen / other axis
  double covered_mm2 = 0;
  double porosity = 0;       // lumen area / covered area
  int lumens_complete = 0, lumens_cut = 0;
  double cell_density_per_mm2 = 0;  // (complete + cut / 2) / covered area
  Distribution lumen_area_um2;      // complete lumens, vessels included
  // Tracheids / fibres (complete lumens that are not vessels): means.
  int fibres = 0;
  double drad_um = 0, dtan_um = 0, dwt_rad_um = 0, dwt_tan_um = 0;  // NaN when nothing measured
  Distribution local_thickness_um;  // sampled wall pixels whose largest inscribed disc lies inside the coverage
  double latewood_fraction = 0;     // of the fibres with a Mork's index, those with mork >= 1
  std::vector<WoodBoundary> boundaries;
  int vessels = 0;                  // complete vessels
  double vessel_density_per_mm2 = 0;  // (complete + cut / 2) vessels / covered area
  double vessel_area_um2 = 0;       // mean lumen area of complete vessels (NaN: none)
  double vessel_lumen_fraction = 0; // lumen area of complete vessels / covered area
  double box_dimension = 0;         // of the wall pixels (boxes 2 .. largest power of 2 below the shorter side); NaN: not measured
  double box_dimension_r2 = 0;
  std::vector<LumenMeasures> lumens;  // the complete ones
};

// `wall`: CV_8UC1, nonzero = cell wall, 0 = lumen. `coverage`: empty (the
// whole image) or CV_8UC1 of the same size, nonzero where the section is.
// kInvalidArgument for wrong types or sizes, a non-positive pixel size or no
// covered pixel.
Result<SectionMeasures> measure_section(const cv::Mat& wall, const cv::Mat& coverage, const MeasureOptions& options);

}  // namespace wood3d::anatomy
