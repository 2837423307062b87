// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/anatomy/section_measures.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/core.hpp>

#include "lumen_scan.h"
#include "ring_profile.h"
#include "wood3d/anatomy/box_counting.h"
#include "wood3d/anatomy/local_thickness.h"

namespace wood3d::anatomy {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.141592653589793;

Distribution distribution_of(std::vector<double> v) {
  Distribution d;
  d.n = static_cast<int>(v.size());
  if (v.empty()) {
    d.mean = d.median = d.p10 = d.p90 = d.sd = d.max = kNaN;
    return d;
  }
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least p of the values at or below it.
  auto rank = [&](double p) { return v[static_cast<std::size_t>(std::max(0.0, std::ceil(p * d.n) - 1))]; };
  double sum = 0, sum2 = 0;
  for (double x : v) sum += x, sum2 += x * x;
  d.mean = sum / d.n;
  d.sd = std::sqrt(std::max(0.0, sum2 / d.n - d.mean * d.mean));
  d.median = rank(0.5), d.p10 = rank(0.1), d.p90 = rank(0.9), d.max = v.back();
  return d;
}

// The local thickness over measured pixels, from a histogram in sixteenths of a
// pixel (a section has ~10^6 wall pixels: no sort).
Distribution thickness_distribution(const cv::Mat& lt, double um) {
  constexpr double kBinsPerPx = 16;
  std::vector<std::uint64_t> hist;
  double sum = 0, sum2 = 0, max = 0;
  std::uint64_t n = 0;
  for (int y = 0; y < lt.rows; ++y) {
    const float* row = lt.ptr<float>(y);
    for (int x = 0; x < lt.cols; ++x) {
      const double v = row[x];
      if (v <= 0) continue;
      const auto b = static_cast<std::size_t>(v * kBinsPerPx);
      if (b >= hist.size()) hist.resize(b + 1, 0);
      ++hist[b], ++n, sum += v, sum2 += v * v, max = std::max(max, v);
    }
  }
  if (n == 0) return distribution_of({});
  Distribution d;
  d.n = static_cast<int>(std::min<std::uint64_t>(n, INT32_MAX));
  d.mean = sum / static_cast<double>(n) * um;
  d.sd = std::sqrt(std::max(0.0, sum2 / static_cast<double>(n) - std::pow(sum / static_cast<double>(n), 2))) * um;
  d.max = max * um;
  auto rank = [&](double p) {
    const auto need = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(n)));
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < hist.size(); ++b)
      if ((seen += hist[b]) >= need) return (static_cast<double>(b) + 0.5) / kBinsPerPx * um;
    return max * um;
  };
  d.median = rank(0.5), d.p10 = rank(0.1), d.p90 = rank(0.9);
  return d;
}

// Complete lumens with their x- and y-measures; the radial assignment comes later.
struct Raw {
  LumenMeasures m;
  double chord_x = kNaN, chord_y = kNaN, wall_x = kNaN, wall_y = kNaN;
};

std::vector<Raw> complete_lumens(const LumenLabels& l, const AxisMeasures& ax, const AxisMeasures& ay, const MeasureOptions& o) {
  std::vector<Raw> out;
  const double px2 = o.pixel_um * o.pixel_um;
  for (int i = 1; i < l.count; ++i) {
    const int area = l.area[static_cast<std::size_t>(i)];
    if (area == 0 || l.cut[static_cast<std::size_t>(i)]) continue;
    Raw r;
    r.m.area_um2 = area * px2;
    r.m.cx_px = l.cx[static_cast<std::size_t>(i)], r.m.cy_px = l.cy[static_cast<std::size_t>(i)];
    r.m.vessel = 2 * std::sqrt(r.m.area_um2 / kPi) >= o.vessel_min_diameter_um;
    const auto k = static_cast<std::size_t>(i);
    r.chord_x = ax.chord[k], r.chord_y = ay.chord[k];
    r.wall_x = ax.double_wall[k], r.wall_y = ay.double_wall[k];
    out.push_back(r);
  }
  return out;
}

void assign_axis(std::vector<Raw>& raw, RadialAxis axis, double um) {
  const bool x = axis == RadialAxis::kX;
  for (Raw& r : raw) {
    LumenMeasures& m = r.m;
    m.radial_px = x ? m.cx_px : m.cy_px;
    m.drad_um = (x ? r.chord_x : r.chord_y) * um, m.dtan_um = (x ? r.chord_y : r.chord_x) * um;
    m.dwt_rad_um = (x ? r.wall_x : r.wall_y) * um, m.dwt_tan_um = (x ? r.wall_y : r.wall_x) * um;
    m.mork = m.drad_um > 0 ? 2 * m.dwt_rad_um / m.drad_um : kNaN;
  }
}

double finite_mean(const std::vector<LumenMeasures>& ls, double LumenMeasures::*field) {
  double sum = 0;
  int n = 0;
  for (const LumenMeasures& l : ls)
    if (!l.vessel && std::isfinite(l.*field)) sum += l.*field, ++n;
  return n > 0 ? sum / n : kNaN;
}

// A cut lumen is a vessel when what is visible of it is a vessel's area, or
// when its cut is a vessel's width long (a convex lumen is at least as wide
// as any chord) and it is a rounded lumen's piece, not a long narrow cell cut
// lengthwise (a ray cell along the border): a piece of a circle or an
// ellipse cut by a line fills at most 0.84 of its bounding box (cut at 1.5
// radii; 2/3 for a sliver), a ray cell's lumen cut along its length 0.98-0.99
// (walnut; docs/anatomy.md).
bool cut_vessel(const LumenLabels& l, std::size_t i, const MeasureOptions& o) {
  constexpr double kRoundedFill = 0.9;
  const double min_px = o.vessel_min_diameter_um / o.pixel_um;
  const double area = l.area[i];
  if (area >= kPi / 4 * min_px * min_px) return true;
  const double box = static_cast<double>(l.right[i] - l.left[i] + 1) * (l.bottom[i] - l.top[i] + 1);
  return l.cut_length[i] >= min_px && area < kRoundedFill * box;
}

// Counts, densities, the area distribution and the fibre means.
void summarise_lumens(const LumenLabels& l, const MeasureOptions& o, SectionMeasures& s) {
  int cut = 0, cut_vessels = 0, late = 0, with_mork = 0;
  for (int i = 1; i < l.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (l.area[k] == 0 || !l.cut[k]) continue;
    ++cut;
    if (cut_vessel(l, k, o)) ++cut_vessels;
  }
  std::vector<double> areas;
  double vessel_sum = 0;
  for (const LumenMeasures& m : s.lumens) {
    areas.push_back(m.area_um2);
    if (m.vessel) ++s.vessels, vessel_sum += m.area_um2;
    if (!m.vessel && std::isfinite(m.mork)) ++with_mork, late += m.mork >= 1 ? 1 : 0;
  }
  s.lumens_complete = static_cast<int>(s.lumens.size());
  s.lumens_cut = cut;
  s.fibres = s.lumens_complete - s.vessels;
  s.cell_density_per_mm2 = (s.lumens_complete + 0.5 * cut) / s.covered_mm2;
  s.vessel_density_per_mm2 = (s.vessels + 0.5 * cut_vessels) / s.covered_mm2;
  s.vessel_area_um2 = s.vessels > 0 ? vessel_sum / s.vessels : kNaN;
  s.vessel_lumen_fraction = vessel_sum * 1e-6 / s.covered_mm2;
  s.lumen_area_um2 = distribution_of(std::move(areas));
  s.latewood_fraction = with_mork > 0 ? static_cast<double>(late) / with_mork : kNaN;
  s.drad_um = finite_mean(s.lumens, &LumenMeasures::drad_um);
  s.dtan_um = finite_mean(s.lumens, &LumenMeasures::dtan_um);
  s.dwt_rad_um = finite_mean(s.lumens, &LumenMeasures::dwt_rad_um);
  s.dwt_tan_um = finite_mean(s.lumens, &LumenMeasures::dwt_tan_um);
}

Status check(const cv::Mat& wall, const cv::Mat& coverage, const MeasureOptions& o) {
  if (wall.empty() || wall.type() != CV_8UC1) return invalid_argument("wall mask: expected a non-empty 8-bit single-channel image");
  if (!coverage.empty() && (coverage.type() != CV_8UC1 || coverage.size() != wall.size()))
    return invalid_argument("coverage mask: expected an 8-bit single-channel image of the wall mask's size");
  if (!std::isfinite(o.pixel_um) || o.pixel_um <= 0)
    return invalid_argument("pixel size " + std::to_string(o.pixel_um) + " um: must be a positive number");
  if (!coverage.empty() && cv::countNonZero(coverage) == 0) return invalid_argument("coverage mask: no covered pixel");
  if (o.thickness_stride < 0 || o.thickness_stride > 16 || (o.thickness_stride & (o.thickness_stride - 1)) != 0)
    return invalid_argument("thickness stride " + std::to_string(o.thickness_stride) + ": must be 0, 1, 2, 4, 8 or 16");
  if (o.radial_axis != RadialAxis::kX && o.radial_axis != RadialAxis::kY && o.radial_axis != RadialAxis::kAuto)
    return invalid_argument("radial axis: not x, y or auto");
  return Status::ok();
}

SectionMeasures measure(const cv::Mat& wall, const cv::Mat& coverage, const MeasureOptions& o) {
  SectionMeasures s;
  const int min_area_px = static_cast<int>(std::ceil(o.min_lumen_area_um2 / (o.pixel_um * o.pixel_um)));
  const LumenLabels l = label_lumens(wall, coverage, min_area_px);
  s.covered_mm2 = static_cast<double>(l.covered_px) * o.pixel_um * o.pixel_um * 1e-6;
  s.porosity = static_cast<double>(l.lumen_px) / static_cast<double>(l.covered_px);
  std::vector<Raw> raw = complete_lumens(l, scan_along_x(l), scan_along_y(l), o);
  s.radial_axis = o.radial_axis;
  if (o.radial_axis == RadialAxis::kAuto) {
    std::vector<LumenMeasures> plain;
    for (const Raw& r : raw) plain.push_back(r.m);
    const AxisChoice c = choose_radial_axis(plain, 50.0 / o.pixel_um);
    s.radial_axis = c.axis, s.axis_evidence = c.evidence;
  }
  assign_axis(raw, s.radial_axis, o.pixel_um);
  for (const Raw& r : raw) s.lumens.push_back(r.m);
  summarise_lumens(l, o, s);
  if (o.thickness_stride > 0) {
    thread_local cv::Mat lt;  // reused: a fresh section-sized buffer costs its page faults
    local_thickness(wall, coverage, o.thickness_stride, lt);
    s.local_thickness_um = thickness_distribution(lt, o.pixel_um);
  } else {
    s.local_thickness_um = distribution_of({});
  }
  s.box_dimension = s.box_dimension_r2 = kNaN;
  if (o.box_counting) {
    const BoxCounting b = box_counting_2d(wall);
    s.box_dimension = b.dimension, s.box_dimension_r2 = b.r2;
  }
  if (s.vessels == 0) {
    const int extent = s.radial_axis == RadialAxis::kX ? wall.cols : wall.rows;
    s.boundaries = find_boundaries(s.lumens, o.profile_bin_um / o.pixel_um, extent);
  }
  return s;
}

}  // namespace

Result<RadialAxis> parse_radial_axis(std::string_view text) {
  if (text == "x") return RadialAxis::kX;
  if (text == "y") return RadialAxis::kY;
  if (text == "auto") return RadialAxis::kAuto;
  return invalid_argument("radial axis '" + std::string(text) + "': expected x, y or auto");
}

const char* radial_axis_name(RadialAxis axis) {
  switch (axis) {
    case RadialAxis::kX: return "x";
    case RadialAxis::kY: return "y";
    case RadialAxis::kAuto: return "auto";
  }
  return "?";
}

Result<SectionMeasures> measure_section(const cv::Mat& wall, const cv::Mat& coverage, const MeasureOptions& options) {
  WOOD3D_RETURN_IF_ERROR(check(wall, coverage, options));
  try {
    return measure(wall, coverage, options);
  } catch (const cv::Exception& e) {
    return internal_error(std::string("anatomy: OpenCV failed: ") + e.what());
  }
}

}  // namespace wood3d::anatomy
