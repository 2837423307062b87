// SPDX-License-Identifier: AGPL-3.0-or-later
#include "anatomy_stack.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "wood3d/base/text.h"

namespace wood3d::cli {
namespace {

using nlohmann::ordered_json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.141592653589793;

ordered_json maybe(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  return v[(v.size() - 1) / 2];
}

}  // namespace

std::string csv_field(double v) { return std::isfinite(v) ? format_number(v) : std::string(); }

VolumeBuilder::VolumeBuilder(int bin, double pixel_um, double z_um) : bin_(std::max(1, bin)) {
  volume_.x_um = volume_.y_um = pixel_um * bin_;
  volume_.z_um = z_um;
}

void VolumeBuilder::add(const cv::Mat& wall, const cv::Mat& coverage) {
  // Sizes are checked by the caller (every section the size of the first).
  (void)anatomy::append_binned_section(volume_, wall, coverage, bin_);
}

void LumenPaths::add(int section, const cv::Mat& wall, const cv::Mat& coverage) {
  const cv::Mat mask = wall != 0;
  const pipeline::LumenTracker::Outcome out = tracker_.track(mask, false, true);
  struct Acc {
    double n = 0, sx = 0, sy = 0;
    bool is_void = false, cut = false;
  };
  std::vector<Acc> acc;
  for (int y = 0; y < out.labels.rows; ++y) {
    const int* row = out.labels.ptr<int>(y);
    const std::uint8_t* cr = coverage.empty() ? nullptr : coverage.ptr<std::uint8_t>(y);
    for (int x = 0; x < out.labels.cols; ++x) {
      const int id = row[x];
      if (id <= 0) continue;
      if (static_cast<std::size_t>(id) >= acc.size()) acc.resize(static_cast<std::size_t>(id) + 1);
      Acc& a = acc[static_cast<std::size_t>(id)];
      a.n += 1, a.sx += x, a.sy += y;
      a.is_void = a.is_void || (cr != nullptr && cr[x] == 0);
      a.cut = a.cut || x == 0 || y == 0 || x + 1 == out.labels.cols || y + 1 == out.labels.rows;
    }
  }
  const double min_px = 2.0 / (pixel_um_ * pixel_um_);  // as the section measures' noise limit (2 um^2)
  for (std::size_t id = 1; id < acc.size(); ++id) {
    const Acc& a = acc[id];
    if (a.n < min_px || a.is_void) continue;
    lumens_[static_cast<int>(id)].push_back({section, a.n, a.sx / a.n, a.sy / a.n, a.cut});
  }
}

namespace {

struct PathStats {
  double area_mean = 0, area_min = 0, area_max = 0, d_first = 0, d_last = 0;
  double path_um = 0, straight_um = 0, tortuosity = kNaN, taper = kNaN;
  bool cut = false;
};

template <typename Seen>
PathStats path_stats(const std::vector<Seen>& s, double px_um, double z_um) {
  PathStats p;
  const double a_um2 = px_um * px_um;
  p.area_min = INFINITY, p.area_max = 0;
  double sz = 0, sd = 0, szz = 0, szd = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double area = s[i].area_px * a_um2, d = 2 * std::sqrt(area / kPi), z = s[i].z * z_um * 1e-3;  // mm
    p.area_mean += area / static_cast<double>(s.size());
    p.area_min = std::min(p.area_min, area), p.area_max = std::max(p.area_max, area);
    sz += z, sd += d, szz += z * z, szd += z * d;
    p.cut = p.cut || s[i].cut;
    if (i > 0) {
      const double dx = (s[i].cx - s[i - 1].cx) * px_um, dy = (s[i].cy - s[i - 1].cy) * px_um, dz = (s[i].z - s[i - 1].z) * z_um;
      p.path_um += std::sqrt(dx * dx + dy * dy + dz * dz);
    }
  }
  p.d_first = 2 * std::sqrt(s.front().area_px * a_um2 / kPi), p.d_last = 2 * std::sqrt(s.back().area_px * a_um2 / kPi);
  const double dx = (s.back().cx - s.front().cx) * px_um, dy = (s.back().cy - s.front().cy) * px_um,
               dz = (s.back().z - s.front().z) * z_um;
  p.straight_um = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double n = static_cast<double>(s.size());
  if (s.size() >= 2) {
    p.tortuosity = p.path_um / p.straight_um;
    p.taper = (n * szd - sz * sd) / (n * szz - sz * sz);  // um of diameter per mm along the stack
  }
  return p;
}

}  // namespace

std::string LumenPaths::csv(int sections) const {
  std::string out =
      "id,z_first,z_last,sections,starts_inside,ends_inside,cut,area_mean_um2,area_min_um2,area_max_um2,"
      "diameter_first_um,diameter_last_um,path_um,straight_um,tortuosity,taper_um_per_mm\n";
  for (const auto& [id, seen] : lumens_) {
    const PathStats p = path_stats(seen, pixel_um_, z_um_);
    out += std::to_string(id) + "," + std::to_string(seen.front().z) + "," + std::to_string(seen.back().z) + "," +
           std::to_string(seen.size()) + "," + (seen.front().z > 0 ? "1" : "0") + "," +
           (seen.back().z + 1 < sections ? "1" : "0") + "," + (p.cut ? "1" : "0");
    for (double v : {p.area_mean, p.area_min, p.area_max, p.d_first, p.d_last, p.path_um, p.straight_um, p.tortuosity, p.taper})
      out += "," + csv_field(v);
    out += "\n";
  }
  return out;
}

namespace {

// `count` of `candidates` (sorted by mean area) spread evenly over their sizes.
std::vector<LumenProfile> spread_by_area(std::vector<LumenProfile> candidates, std::size_t count) {
  std::sort(candidates.begin(), candidates.end(),
            [](const LumenProfile& a, const LumenProfile& b) { return a.area_mean_um2 < b.area_mean_um2; });
  if (candidates.size() <= count) return candidates;
  std::vector<LumenProfile> out;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t k = count == 1 ? candidates.size() / 2 : (i * (candidates.size() - 1) + (count - 1) / 2) / (count - 1);
    out.push_back(std::move(candidates[k]));
  }
  return out;
}

}  // namespace

// The profiles drawn: of the uncut lumens seen in two sections or more, those
// seen in as many sections as the `profiles`-th longest or more, and of them
// `profiles` spread evenly over their mean areas (earlywood and latewood
// lumens both, rather than the first ids of one file).
LumenStats LumenPaths::stats(int sections, std::size_t profiles) const {
  LumenStats st;
  st.sections = sections, st.z_um = z_um_;
  st.tracked = static_cast<int>(lumens_.size());
  std::vector<std::pair<std::size_t, int>> long_ids;  // (sections seen, id) of the uncut seen twice or more
  for (const auto& [id, seen] : lumens_) {
    const bool s = seen.front().z > 0, e = seen.back().z + 1 < sections;
    st.start_inside += s, st.end_inside += e, st.through += !s && !e;
    const PathStats p = path_stats(seen, pixel_um_, z_um_);
    st.cut += p.cut;
    if (p.cut) continue;
    st.sections_seen.push_back(static_cast<double>(seen.size()));
    if (std::isfinite(p.tortuosity)) st.tortuosity.push_back(p.tortuosity), st.taper_um_per_mm.push_back(p.taper);
    if (seen.size() >= 2) long_ids.emplace_back(seen.size(), id);
  }
  std::sort(long_ids.begin(), long_ids.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  const std::size_t shortest = long_ids.size() >= profiles && profiles > 0 ? long_ids[profiles - 1].first : 0;
  std::vector<LumenProfile> candidates;
  for (const auto& [n, id] : long_ids) {
    if (profiles == 0 || n < shortest) break;
    const std::vector<Seen>& seen = lumens_.at(id);
    LumenProfile lp;
    for (const Seen& v : seen) {
      lp.depth_um.push_back(v.z * z_um_);
      lp.area_um2.push_back(v.area_px * pixel_um_ * pixel_um_);
      lp.drift_um.push_back(std::hypot(v.cx - seen.front().cx, v.cy - seen.front().cy) * pixel_um_);
      lp.area_mean_um2 += lp.area_um2.back() / static_cast<double>(seen.size());
    }
    candidates.push_back(std::move(lp));
  }
  st.longest = spread_by_area(std::move(candidates), profiles);
  return st;
}

ordered_json lumens_json(const LumenStats& s) {
  return {{"tracked", s.tracked},
          {"start_inside", s.start_inside},
          {"end_inside", s.end_inside},
          {"through_the_stack", s.through},
          {"cut_by_the_border", s.cut},
          {"median_sections", maybe(median(s.sections_seen))},
          {"median_tortuosity", maybe(median(s.tortuosity))},
          {"median_taper_um_per_mm", maybe(median(s.taper_um_per_mm))},
          {"of", "lumens not cut by the border; tortuosity and taper of those seen in two sections or more"}};
}

ordered_json volume_json(const anatomy::VolumeMeasures& m, const anatomy::VoxelVolume& v, int bin) {
  const anatomy::BoxCounting& b = m.box_counting;
  ordered_json boxes = ordered_json::array();
  for (std::size_t i = 0; i < b.sizes.size(); ++i) boxes.push_back({{"size", b.sizes[i]}, {"count", b.counts[i]}});
  const anatomy::Anisotropy& a = m.anisotropy;
  const anatomy::Distribution& t = m.thickness_um;
  return {
      {"voxels", {{"size", {v.width, v.height, v.depth}}, {"spacing_um", {v.x_um, v.y_um, v.z_um}}, {"bin", bin},
                  {"binning", "bin x bin pixels per voxel: void if half or more outside the coverage, else wall if half or "
                              "more of the covered pixels are wall, else lumen"}}},
      {"wall_voxels", m.wall_voxels}, {"lumen_voxels", m.lumen_voxels}, {"void_voxels", m.void_voxels},
      {"sample_mm3", m.sample_mm3},
      {"porosity", m.porosity},
      {"surface", {{"mm2", m.surface_mm2}, {"per_volume_per_mm", m.surface_per_volume_per_mm},
                   {"per_wall_volume_per_mm", m.surface_per_wall_per_mm},
                   {"method", "Cauchy-Crofton over the 13 lattice directions, Voronoi weights for the spacing"}}},
      {"local_thickness_um", {{"mean", maybe(t.mean)}, {"sd", maybe(t.sd)}, {"median", maybe(t.median)}, {"p10", maybe(t.p10)},
                              {"p90", maybe(t.p90)}, {"max", maybe(t.max)}, {"voxels", t.n},
                              {"histogram", {{"bin_um", m.thickness_histogram.bin_um}, {"counts", m.thickness_histogram.counts}}}}},
      {"euler_characteristic", {{"wall_26", m.euler.wall_26}, {"lumen_6", m.euler.lumen_6},
                                {"wall_contribution", m.euler_contribution},
                                {"connectivity", 1 - m.euler_contribution},
                                {"connectivity_density_per_mm3", m.connectivity_density_per_mm3},
                                {"contribution_method", "Odgaard-Gundersen: each cell of the wall's complex weighted by "
                                                        "the fraction of its voxels in the sample (BoneJ's delta chi)"}}},
      {"anisotropy", {{"degree", a.degree}, {"main_direction", a.main_direction},
                      {"mil_um", {maybe(a.mil_um[0]), maybe(a.mil_um[1]), maybe(a.mil_um[2])}},
                      {"method", "mean intercept length in 13 directions, ellipsoid fit; DA = 1 - MIL_min / MIL_max"}}},
      {"box_counting", {{"dimension", maybe(b.dimension)}, {"r2", maybe(b.r2)}, {"fit_min", b.fit_min}, {"fit_max", b.fit_max},
                        {"boxes", boxes}, {"of", "the wall voxels, cubic boxes in voxels"}}},
      {"ms", {{"surface_anisotropy", m.ms_surface}, {"thickness", m.ms_thickness}, {"euler", m.ms_euler},
              {"box_counting", m.ms_box_counting}}},
  };
}

}  // namespace wood3d::cli
