// SPDX-License-Identifier: AGPL-3.0-or-later
// The section pipeline against the simulator's ground truth: every section
// of a simulated stack (all disturbances on) is pushed through
// SectionPipeline, and the figures the pipeline issue asks for are measured:
//   registration error of the composed transform (mean displacement of the
//   four image corners against the true image->reference map): median, p99,
//   max, drift over the stack; Dice of the wall phase and porosity error
//   against the true labels (rendered exactly in the reference frame, outside
//   defects and outside what the section's image covered); continuity
//   (lumen IoU of consecutive sections) registered and as captured;
//   per-section time, median and p95.
//   With the sections distorted (the simulator's default), the registration
//   error is that of the whole map (affine and field) on a 32 px grid of
//   reference pixels, against the true map through the block: reference
//   pixel -> the block point section 0 shows there with its pose and
//   compression but without its waves, wrinkles and stretches (the
//   specimen's shape; the reference frame may be any affine of it) ->
//   section k's image. "beyond shape" is a section's residual less the
//   stack's mean residual there (the good sections within 10 either side):
//   how well sections agree with each other. The drift is the stack's mean
//   residual over a window of 20 sections, the largest along the stack.
//   The same against section 0 as imaged (its distortion included) is
//   reported as section0_*: a stack that kept section 0's distortion in every
//   section would score well there and badly on the drift.
//   The oracle: the same measure for each section's true map relative to
//   section 0 (its affine part in the matrix), centred on the stack's shape
//   estimated from the true maps as StackShape (last 256 good sections and
//   the section itself) and global_fields (all good sections) do: what a
//   perfect fit of every section scores under this design. "fit relative to
//   section 0" is each section's relative_field map against the true one.
//   --oracle-only: the oracle alone (no rendering, no pipeline, every
//   section good, every grid point inside the frame), in seconds.
// Usage: eval_pipeline SPECIES SECTIONS SEED [REPORT.json] [--no-distortion] [--oracle-only]
//        [--deformation none|elastic] [--spacing PX] [--regularisation W]
//        [--window N] [--shape N] [--min-field-gain G] [--motion MODEL] [--max-compression C] [--max-wave-px PX]
// Environment, for looking into single sections (stderr): EVAL_VERBOSE,
// EVAL_ANOMALIES, EVAL_CONTINUITY, EVAL_POROSITY (per-section porosity error
// with the section's conditions), EVAL_LUMENS (tracked lumen ids and areas),
// EVAL_POINTS (grid points of the whole map off by more than 4 px),
// EVAL_DRIFT (the drift at every section), EVAL_DUMP=K (writes section K as captured
// to /tmp/eval_dump_K.png).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/elastic.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

using namespace wood3d;

namespace {

// Where reference pixel r lies in the image of section c, truly: through
// the block, from section 0's image (the reference frame) to section c's.
Point2 true_source(const sim::SectionConditions& first, const sim::SectionConditions& c, Point2 r, int w, int h) {
  return c.block_to_image(first.image_to_block(r, w, h), w, h);
}

// The same for every reference pixel, exact on an 8 px grid and bilinear in
// between (the map is smooth over tens of pixels), for masks.
cv::Mat true_source_map(const sim::SectionConditions& first, const sim::SectionConditions& c, int w, int h) {
  constexpr int kStep = 8;
  const int gx = w / kStep + 2, gy = h / kStep + 2;
  std::vector<Point2> grid(static_cast<std::size_t>(gx * gy));
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i) grid[static_cast<std::size_t>(j * gx + i)] = true_source(first, c, {i * 8.0, j * 8.0}, w, h);
  cv::Mat map(h, w, CV_32FC2);
  for (int y = 0; y < h; ++y) {
    const int j = y / kStep;
    const double fy = (y - j * kStep) / static_cast<double>(kStep);
    float* m = map.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const int i = x / kStep;
      const double fx = (x - i * kStep) / static_cast<double>(kStep);
      const Point2& a = grid[static_cast<std::size_t>(j * gx + i)];
      const Point2& b = grid[static_cast<std::size_t>(j * gx + i + 1)];
      const Point2& c2 = grid[static_cast<std::size_t>((j + 1) * gx + i)];
      const Point2& d = grid[static_cast<std::size_t>((j + 1) * gx + i + 1)];
      m[2 * x] = static_cast<float>((a.x * (1 - fx) + b.x * fx) * (1 - fy) + (c2.x * (1 - fx) + d.x * fx) * fy);
      m[2 * x + 1] = static_cast<float>((a.y * (1 - fx) + b.y * fx) * (1 - fy) + (c2.y * (1 - fx) + d.y * fx) * fy);
    }
  }
  return map;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * (static_cast<double>(v.size()) - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

// The stack's mean residual over the `window` sections before `end` (per
// grid point, where at least half of them compared it), averaged over the points.
double window_drift(const std::vector<std::vector<Point2>>& residuals, std::size_t end, int window) {
  const std::size_t points = residuals[end - 1].size();
  double magnitude = 0;
  int used = 0;
  for (std::size_t g = 0; g < points; ++g) {
    double mx = 0, my = 0;
    int n = 0;
    for (std::size_t j = end - static_cast<std::size_t>(window); j < end; ++j) {
      const Point2 q = residuals[j][g];
      if (!std::isnan(q.x)) mx += q.x, my += q.y, ++n;
    }
    if (n >= window / 2) magnitude += std::hypot(mx / n, my / n), ++used;
  }
  return used > 0 ? magnitude / used : 0.0;
}

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

// Each section's error beyond the stack's shape there: its residual less
// the mean residual of the good sections within 10 either side.
std::vector<double> beyond_shape(const std::vector<std::vector<Point2>>& residuals) {
  std::vector<double> errors;
  for (std::size_t k = 0; k < residuals.size(); ++k)
    for (std::size_t g = 0; g < residuals[k].size(); ++g) {
      const Point2 q = residuals[k][g];
      if (std::isnan(q.x)) continue;
      double mx = 0, my = 0;
      int n = 0;
      for (std::size_t j = k < 10 ? 0 : k - 10; j < std::min(residuals.size(), k + 10); ++j)
        if (!std::isnan(residuals[j][g].x)) mx += residuals[j][g].x, my += residuals[j][g].y, ++n;
      if (n >= 10) errors.push_back(std::hypot(q.x - mx / n, q.y - my / n));
    }
  return errors;
}


// The least-squares affine part of v over the points p: v ~ L(p), L's
// coefficients per component (a x + b y + c) in lx, ly. False if singular.
bool affine_part(const std::vector<Point2>& p, const std::vector<Point2>& v, double lx[3], double ly[3]) {
  double s[3][3] = {}, bx[3] = {}, by[3] = {};
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (std::isnan(v[k].x)) continue;
    const double f[3] = {p[k].x, p[k].y, 1.0};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) s[i][j] += f[i] * f[j];
      bx[i] += f[i] * v[k].x, by[i] += f[i] * v[k].y;
    }
  }
  auto det3 = [](const double m[3][3]) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  };
  const double d = det3(s);
  if (!(std::fabs(d) > 0)) return false;
  for (int c = 0; c < 3; ++c) {
    double mx[3][3], my[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) mx[i][j] = j == c ? bx[i] : s[i][j], my[i][j] = j == c ? by[i] : s[i][j];
    lx[c] = det3(mx) / d, ly[c] = det3(my) / d;
  }
  return true;
}

// The oracle: a section's true map relative to section 0 as imaged, held as
// the elastic stage holds a perfect fit: a matrix and a field (here exact at
// each grid point of the frame) whose least-squares affine part went into the
// matrix (DisplacementField::absorb_affine). Reference pixel r shows the
// section's pixel to_reference^-1 (r + field(r)) = true_source(first, c, r).
struct TrueMap {
  Affine2 to_reference;
  std::vector<Point2> field;
};

TrueMap true_relative_map(const sim::SectionConditions& first, const sim::SectionConditions& c,
                          const std::vector<Point2>& grid, int w, int h) {
  const Affine2 truth = first.specimen_to_image(w, h) * c.specimen_to_image(w, h).inverse();
  std::vector<Point2> v(grid.size());
  for (std::size_t g = 0; g < grid.size(); ++g) {
    const Point2 t = truth.apply(true_source(first, c, grid[g], w, h));
    v[g] = {t.x - grid[g].x, t.y - grid[g].y};
  }
  double lx[3] = {}, ly[3] = {};
  (void)affine_part(grid, v, lx, ly);
  const Affine2 g_map{{{{1 + lx[0], lx[1], lx[2]}, {ly[0], 1 + ly[1], ly[2]}}}};
  const Affine2 m_inv = Affine2{{{{g_map.m[0][0], g_map.m[0][1], 0}, {g_map.m[1][0], g_map.m[1][1], 0}}}}.inverse();
  TrueMap out{g_map.inverse() * truth, {}};
  out.field.resize(grid.size());
  for (std::size_t g = 0; g < grid.size(); ++g) {
    const Point2 rest{v[g].x - (lx[0] * grid[g].x + lx[1] * grid[g].y + lx[2]),
                      v[g].y - (ly[0] * grid[g].x + ly[1] * grid[g].y + ly[2])};
    out.field[g] = m_inv.apply(rest);
  }
  return out;
}

// The stack's shape the design would estimate from the true maps: per
// section, the mean relative field of the last `shape` good sections before
// it (section 0 counted as zero) and its own (StackShape::centred), or with
// `global`, of all good sections (global_fields). Section 0 is given none in
// the incremental pass.
std::vector<std::vector<Point2>> oracle_shapes(const std::vector<TrueMap>& maps, const std::vector<bool>& good,
                                               int shape, bool global) {
  const std::size_t n = maps.size(), points = maps.empty() ? 0 : maps[0].field.size();
  std::vector<std::vector<Point2>> out(n, std::vector<Point2>(points, Point2{0, 0}));
  if (global) {
    std::vector<Point2> sum(points, Point2{0, 0});
    int count = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (!good[k]) continue;
      ++count;
      for (std::size_t g = 0; g < points; ++g) sum[g].x += maps[k].field[g].x, sum[g].y += maps[k].field[g].y;
    }
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t g = 0; g < points; ++g) out[k][g] = {sum[g].x / count, sum[g].y / count};
    return out;
  }
  std::deque<std::size_t> window;  // the good sections in the shape
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0)
      for (std::size_t g = 0; g < points; ++g) {
        double sx = maps[k].field[g].x, sy = maps[k].field[g].y;
        for (std::size_t j : window) sx += maps[j].field[g].x, sy += maps[j].field[g].y;
        const double m = static_cast<double>(window.size()) + 1.0;
        out[k][g] = {sx / m, sy / m};
      }
    else out[k] = maps[k].field;  // given none: the shape is its own field (zero)
    if (!good[k]) continue;
    window.push_back(k);
    if (static_cast<int>(window.size()) > shape) window.pop_front();
  }
  return out;
}

// The oracle's residual at each compared point (truths: NaN where not).
std::vector<std::vector<Point2>> oracle_residuals(const std::vector<TrueMap>& maps,
                                                  const std::vector<std::vector<Point2>>& shapes,
                                                  const std::vector<std::vector<Point2>>& truths,
                                                  const std::vector<Point2>& grid) {
  std::vector<std::vector<Point2>> out(maps.size());
  for (std::size_t k = 0; k < maps.size(); ++k) {
    const Affine2 back = maps[k].to_reference.inverse();
    out[k].assign(grid.size(), Point2{NAN, NAN});
    for (std::size_t g = 0; g < grid.size(); ++g) {
      const Point2 t = truths[k][g];
      if (std::isnan(t.x)) continue;
      const Point2 f{maps[k].field[g].x - shapes[k][g].x, maps[k].field[g].y - shapes[k][g].y};
      const Point2 e = back.apply({grid[g].x + f.x, grid[g].y + f.y});
      out[k][g] = {e.x - t.x, e.y - t.y};
    }
  }
  return out;
}

std::vector<double> magnitudes(const std::vector<std::vector<Point2>>& residuals) {
  std::vector<double> out;
  for (const std::vector<Point2>& r : residuals)
    for (const Point2& q : r)
      if (!std::isnan(q.x)) out.push_back(std::hypot(q.x, q.y));
  return out;
}

// Each section's residual less its own least-squares affine part: what of
// the error no affine of the section holds.
std::vector<double> beyond_affine(const std::vector<std::vector<Point2>>& residuals, const std::vector<Point2>& grid) {
  std::vector<double> out;
  for (const std::vector<Point2>& r : residuals) {
    double lx[3], ly[3];
    if (!affine_part(grid, r, lx, ly)) continue;
    for (std::size_t g = 0; g < r.size(); ++g)
      if (!std::isnan(r[g].x))
        out.push_back(std::hypot(r[g].x - (lx[0] * grid[g].x + lx[1] * grid[g].y + lx[2]),
                                 r[g].y - (ly[0] * grid[g].x + ly[1] * grid[g].y + ly[2])));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s spruce|walnut|honeycomb SECTIONS SEED [REPORT.json]\n", argv[0]);
    return 2;
  }
  const Result<sim::Species> species = sim::parse_species(argv[1]);
  if (!species.is_ok()) {
    std::fprintf(stderr, "%s\n", species.status().to_string().c_str());
    return 2;
  }
  const int sections = std::atoi(argv[2]);
  const std::uint64_t seed = std::strtoull(argv[3], nullptr, 10);
  const int w = 1280, h = 1024;

  sim::Disturbances disturbances;
  pipeline::PipelineConfig config;
  config.keep_registered_rgb = false;
  config.keep_lumen_labels = false;  // as the daemon runs it
  const char* report_path = nullptr;
  bool oracle_only = false;  // the oracle alone: no rendering, no pipeline, every section good
  for (int i = 4; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--no-distortion") disturbances.distortion = false;
    else if (a == "--oracle-only") oracle_only = true;
    else if (a == "--max-compression" && has_value) disturbances.max_compression = std::atof(argv[++i]);
    else if (a == "--max-wave-px" && has_value) disturbances.max_wave_amplitude_px = std::atof(argv[++i]);
    else if (a == "--deformation" && has_value) config.elastic.mode = *pipeline::parse_deformation(argv[++i]);
    else if (a == "--spacing" && has_value) config.elastic.grid_spacing_px = std::atof(argv[++i]);
    else if (a == "--regularisation" && has_value) config.elastic.regularisation = std::atof(argv[++i]);
    else if (a == "--window" && has_value) config.elastic.window_sections = std::atoi(argv[++i]);
    else if (a == "--shape" && has_value) config.elastic.shape_sections = std::atoi(argv[++i]);
    else if (a == "--min-field-gain" && has_value) config.elastic.min_field_gain = std::atof(argv[++i]);
    else if (a == "--motion" && has_value) config.motion = *pipeline::parse_motion_model(argv[++i]);
    else if (a.rfind("--", 0) != 0 && report_path == nullptr) report_path = argv[i];
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  const auto specimen = sim::make_specimen(*species, seed);
  sim::SectionPlanner planner(seed, disturbances, w, h);
  const sim::SectionRenderer renderer(*specimen);
  const hal::CameraSettings settings;
  if (const char* r = std::getenv("EVAL_CLEANUP")) config.threshold.cleanup_radius_px = std::atoi(r);
  pipeline::SectionPipeline pipe(config);

  std::vector<double> errors, point_errors, corner_errors, dice, porosity_error, cont_reg, cont_unreg, total_ms, stage_ms[8];
  std::vector<double> field_mean, field_max, field_min_jacobian;
  std::vector<double> cpu_ms;  // the thread's CPU time per section: robust to a shared core
  // The stack's mean residual per grid point over the last kDriftWindow sections.
  constexpr int kGrid = 32, kDriftWindow = 20;
  const int grid_n = (w / kGrid) * (h / kGrid);
  std::vector<std::vector<Point2>> residuals;  // per section, per grid point (NaN: not compared)
  std::vector<std::vector<Point2>> residuals_section0;  // the same against the specimen's shape
  double drift = 0, section0_drift = 0;
  std::vector<int> flagged_with_defect, flagged_clean, missed_defect;
  int ok = 0, low = 0, failed = 0, defect_sections = 0, repeated = 0, repeated_flagged = 0;
  const sim::SectionConditions first = planner.at(0);
  // The truth: the specimen's own shape, in section 0's pose and with its
  // compression (an affine, as the reference frame may be), but without its
  // waves, wrinkles and stretches. Against section 0 as imaged (`first`) a
  // stack that keeps section 0's distortion in every section would score 0.
  sim::SectionConditions frame = first;
  frame.distortion.waves.clear();
  frame.distortion.wrinkles.clear();
  frame.distortion.stretches.clear();
  std::vector<double> section0_errors;
  // For the offline pass: each section's affine, field given, field relative
  // to section 0, whether it is good, and the true source of each grid point.
  std::vector<Affine2> affines;
  std::vector<pipeline::DisplacementField> finals, relatives;
  std::vector<bool> good;
  std::vector<std::vector<Point2>> truths;
  const Affine2 ref_from_specimen = first.specimen_to_image(w, h);
  double last_error = 0;
  // The stack's porosity: wall pixels over compared pixels, summed over the sections.
  double stack_true_wall = 0, stack_found_wall = 0, stack_compared = 0;
  std::vector<Point2> grid;  // the reference pixels compared, row-major
  for (int gy = 0; gy < h / kGrid; ++gy)
    for (int gx = 0; gx < w / kGrid; ++gx) grid.push_back({gx * kGrid + kGrid / 2.0, gy * kGrid + kGrid / 2.0});
  std::vector<TrueMap> true_maps;
  std::vector<double> fit_errors;  // the fitted map relative to section 0 against the true one
  for (int k = 0; k < sections; ++k) {
    const sim::SectionConditions c = planner.at(k);
    true_maps.push_back(true_relative_map(first, c, grid, w, h));
    if (oracle_only) {
      std::vector<Point2> t(grid.size(), Point2{NAN, NAN});
      for (std::size_t g = 0; g < grid.size(); ++g) {
        const Point2 p = true_source(frame, c, grid[g], w, h);
        if (p.x >= 2 && p.y >= 2 && p.x <= w - 3 && p.y <= h - 3) t[g] = p;
      }
      truths.push_back(std::move(t));
      good.push_back(true);
      continue;
    }
    sim::RenderedSection shot;
    sim::RenderOptions options;
    options.noise_seed = static_cast<std::uint64_t>(k) + 1000;
    renderer.render(c, settings, options, &shot);
    if (const char* dump = std::getenv("EVAL_DUMP"); dump != nullptr && std::atoi(dump) == k)
      (void)pipeline::write_png("/tmp/eval_dump_" + std::to_string(k) + ".png", shot.rgb);
    const double cpu_before = thread_cpu_ms();
    Result<pipeline::SectionResult> r = pipe.push(pipeline::as_mat(shot.rgb), "slide " + std::to_string(k));
    cpu_ms.push_back(thread_cpu_ms() - cpu_before);
    if (!r.is_ok()) {
      std::fprintf(stderr, "%s\n", r.status().to_string().c_str());
      return 1;
    }
    const Affine2 truth = ref_from_specimen * shot.specimen_to_image.inverse();
    corner_errors.push_back(mean_corner_distance(r->to_reference, truth, w, h));
    // The whole map against the true one on a grid of reference pixels that
    // this section's image shows outside its defects.
    std::vector<Point2> res(static_cast<std::size_t>(grid_n), Point2{NAN, NAN});
    std::vector<Point2> res_section0 = res;
    std::vector<Point2> truth_points = res;
    double sum = 0, section0_sum = 0;
    int used = 0;
    const Affine2 back = r->to_reference.inverse();
    for (int gy = 0; gy < h / kGrid; ++gy)
      for (int gx = 0; gx < w / kGrid; ++gx) {
        const Point2 ref{gx * kGrid + kGrid / 2.0, gy * kGrid + kGrid / 2.0};
        const Point2 t = true_source(frame, c, ref, w, h);
        if (t.x < 2 || t.y < 2 || t.x > w - 3 || t.y > h - 3) continue;
        if (shot.defect_mask.at(static_cast<int>(t.x), static_cast<int>(t.y)) != 0) continue;
        truth_points[static_cast<std::size_t>(gy * (w / kGrid) + gx)] = t;
        const Point2 v = r->field.at(ref);
        const Point2 e = back.apply({ref.x + v.x, ref.y + v.y});
        res[static_cast<std::size_t>(gy * (w / kGrid) + gx)] = {e.x - t.x, e.y - t.y};
        const double d = std::hypot(e.x - t.x, e.y - t.y);
        point_errors.push_back(d);
        const Point2 tb = true_source(first, c, ref, w, h);
        res_section0[static_cast<std::size_t>(gy * (w / kGrid) + gx)] = {e.x - tb.x, e.y - tb.y};
        section0_errors.push_back(std::hypot(e.x - tb.x, e.y - tb.y));
        section0_sum += section0_errors.back();
        if (d > 4 && std::getenv("EVAL_POINTS") != nullptr)
          std::fprintf(stderr, "point %d %.0f %.0f err %.2f %s\n", k, ref.x, ref.y, d, pipeline::verdict_name(r->verdict));
        sum += d;
        ++used;
        if (!r->relative_field.empty()) {
          const Point2 u = r->relative_field.at(ref);
          const Point2 f = back.apply({ref.x + u.x, ref.y + u.y});
          fit_errors.push_back(std::hypot(f.x - tb.x, f.y - tb.y));
        }
      }
    affines.push_back(r->to_reference);
    finals.push_back(r->field);
    relatives.push_back(r->relative_field);
    good.push_back(r->verdict == pipeline::Verdict::kOk);
    truths.push_back(std::move(truth_points));
    const double err = used > 0 ? sum / used : NAN;
    const double section0_err = used > 0 ? section0_sum / used : NAN;
    errors.push_back(err);
    last_error = err;
    // The drift is the shape the stack keeps: flagged sections (left out of
    // the window reference too) do not count.
    if (r->verdict != pipeline::Verdict::kOk) std::fill(res.begin(), res.end(), Point2{NAN, NAN});
    residuals.push_back(std::move(res));
    if (r->verdict != pipeline::Verdict::kOk) std::fill(res_section0.begin(), res_section0.end(), Point2{NAN, NAN});
    residuals_section0.push_back(std::move(res_section0));
    if (k + 1 >= kDriftWindow) {
      drift = std::max(drift, window_drift(residuals, residuals.size(), kDriftWindow));
      section0_drift = std::max(section0_drift, window_drift(residuals_section0, residuals_section0.size(), kDriftWindow));
      if (std::getenv("EVAL_DRIFT") != nullptr) std::fprintf(stderr, "drift %d %.3f against section 0 %.3f\n", k, window_drift(residuals, residuals.size(), kDriftWindow), window_drift(residuals_section0, residuals_section0.size(), kDriftWindow));
    }
    if (!r->field.empty()) {
      field_mean.push_back(r->field_stats.mean_px);
      field_max.push_back(r->field_stats.max_px);
      field_min_jacobian.push_back(r->field_stats.min_jacobian);
    }
    switch (r->verdict) {
      case pipeline::Verdict::kOk: ++ok; break;
      case pipeline::Verdict::kLowConfidence: ++low; break;
      case pipeline::Verdict::kFailed: ++failed; break;
    }
    const bool has_defect = !c.defects.empty() || c.repeated || c.skipped_one;
    const bool big_defect = std::any_of(c.defects.begin(), c.defects.end(), [](const sim::Defect& d) {
      return d.kind == sim::DefectKind::kTorn || d.kind == sim::DefectKind::kFold || d.kind == sim::DefectKind::kBubble;
    });
    if (c.repeated) {
      ++repeated;
      if (r->verdict != pipeline::Verdict::kOk) ++repeated_flagged;
    }
    if (big_defect) {
      ++defect_sections;
      if (r->verdict != pipeline::Verdict::kOk) flagged_with_defect.push_back(k);
      else missed_defect.push_back(k);
      if (std::getenv("EVAL_VERBOSE") != nullptr)
        for (const sim::Defect& d : c.defects)
          std::fprintf(stderr, "  defect %s radius %.0f at %.0f,%.0f: verdict %s\n", sim::defect_name(d.kind), d.radius,
                       d.cx, d.cy, pipeline::verdict_name(r->verdict));
    } else if (r->verdict != pipeline::Verdict::kOk && !has_defect) {
      flagged_clean.push_back(k);
      std::fprintf(stderr, "clean section %d flagged: %s\n", k, r->note.c_str());
    }

    // True labels of this section's z, drawn in the reference frame.
    sim::SectionConditions in_ref = frame;
    in_ref.z_um = c.z_um;
    in_ref.defects.clear();
    sim::RenderedSection truth_ref;
    sim::RenderOptions quiet;
    quiet.noise = false;
    renderer.render(in_ref, settings, quiet, &truth_ref);
    // Where this section's image covered the reference frame, outside defects.
    cv::Mat valid(h, w, CV_8U, cv::Scalar(255)), defects_ref;
    cv::Mat covered;
    const cv::Mat source = true_source_map(frame, c, w, h);
    cv::remap(valid, covered, source, cv::noArray(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    cv::erode(covered, covered, cv::Mat(), cv::Point(-1, -1), 3);
    cv::remap(pipeline::as_mat(shot.defect_mask), defects_ref, source, cv::noArray(), cv::INTER_NEAREST,
              cv::BORDER_CONSTANT, 0);
    cv::dilate(defects_ref, defects_ref, cv::Mat(), cv::Point(-1, -1), 3);
    cv::Mat use = covered & ~defects_ref;
    const cv::Mat t = pipeline::as_mat(truth_ref.labels);
    const cv::Mat& e = r->mask;
    cv::Mat tw = (t > 0) & use, ew = (e > 0) & use, both = tw & ew;
    const double n_t = cv::countNonZero(tw), n_e = cv::countNonZero(ew), n_both = cv::countNonZero(both);
    const double n_use = cv::countNonZero(use);
    if (n_use > 0.2 * w * h) {
      dice.push_back(2 * n_both / (n_t + n_e));
      porosity_error.push_back(100.0 * std::fabs(n_t - n_e) / n_use);
      stack_true_wall += n_t;
      stack_found_wall += n_e;
      stack_compared += n_use;
      if (std::getenv("EVAL_VERBOSE") != nullptr) std::fprintf(stderr, "  wall fraction true %.4f found %.4f dice %.4f\n", n_t / n_use, n_e / n_use, 2 * n_both / (n_t + n_e));
      if (std::getenv("EVAL_POROSITY") != nullptr)
        std::fprintf(stderr, "porosity %3d err %+.3f dice %.4f defocus %.2f gain %.3f stain %.3f wb %.3f %.3f %.3f covered %.3f z %.0f true_wall %.4f saturated %.4f matched %d threshold %.3f raw %.3f segment_ms %.2f total_ms %.2f\n", k,
                     100.0 * (n_t - n_e) / n_use, 2 * n_both / (n_t + n_e), c.defocus_sigma_px, c.illumination_gain,
                     c.stain_intensity, c.white_balance[0], c.white_balance[1], c.white_balance[2], n_use / (w * h), c.z_um, n_t / n_use, r->saturated_share, r->threshold_matched ? 1 : 0, r->threshold, r->raw_threshold, r->timings.segment_ms, r->timings.total_ms());
    }
    if (k > 0) {
      cont_reg.push_back(r->continuity_registered);
      cont_unreg.push_back(r->continuity_unregistered);
    }
    const pipeline::StageTimings& st = r->timings;
    total_ms.push_back(st.total_ms());
    const double parts[8] = {st.normalise_ms, st.inspect_ms, st.threshold_ms, st.register_ms, st.elastic_ms,
                             st.segment_ms, st.label_ms, st.append_ms};
    for (int i = 0; i < 8; ++i) stage_ms[i].push_back(parts[i]);
    if (std::getenv("EVAL_CONTINUITY") != nullptr)
      std::fprintf(stderr, "continuity %3d %.4f %.4f %s%s\n", k, r->continuity_registered, r->confidence, c.repeated ? "repeated" : "",
                   c.skipped_one ? "skipped" : "");
    if (std::getenv("EVAL_LUMENS") != nullptr) {
      std::fprintf(stderr, "lumens %d %d %d %s", k, c.skipped_one ? 1 : 0, c.repeated ? 1 : 0, pipeline::verdict_name(r->verdict));
      for (const pipeline::LumenContour& l : r->contours) std::fprintf(stderr, " %d:%.0f", l.label, l.area_px);
      std::fprintf(stderr, "\n");
    }
    if (std::getenv("EVAL_ANOMALIES") != nullptr && (!r->anomalies.empty() || !c.defects.empty())) {
      std::string truth;
      for (const sim::Defect& d : c.defects)
        truth += std::string(sim::defect_name(d.kind)) + "(r " + std::to_string(static_cast<int>(d.radius)) + ") ";
      std::fprintf(stderr, "anomalies %3d  truth [%s]  found [%s]  %s\n", k, truth.c_str(),
                   pipeline::AnomalyDetector::describe(r->anomalies).c_str(), pipeline::verdict_name(r->verdict));
    }
    if (std::getenv("EVAL_VERBOSE") != nullptr || k % 10 == 0 || err > 2 )
      std::fprintf(stderr, "section %3d  error %.3f px (against section 0 as imaged %.3f)  confidence %.4f (affine %.3f, without the field %.4f, gain %.3f)  field %.1f/%.1f px  %.1f ms (register %.1f elastic %.1f)  %s %s\n", k, err, section0_err,
                   r->confidence, r->affine_confidence, r->field_free_confidence, r->field_gain, r->field_stats.mean_px, r->field_stats.max_px, r->timings.total_ms(), r->timings.register_ms, r->timings.elastic_ms, pipeline::verdict_name(r->verdict),
                   r->note.c_str());
  }

  // The oracle: the true maps, the stack's shape estimated from them as the
  // design does; what a perfect fit of every section would score.
  const std::vector<std::vector<Point2>> oracle_incremental =
      oracle_residuals(true_maps, oracle_shapes(true_maps, good, config.elastic.shape_sections, false), truths, grid);
  const std::vector<std::vector<Point2>> oracle_global =
      oracle_residuals(true_maps, oracle_shapes(true_maps, good, 0, true), truths, grid);
  double oracle_drift = 0, oracle_global_drift = 0;
  for (std::size_t k = kDriftWindow; k <= oracle_incremental.size(); ++k) {
    oracle_drift = std::max(oracle_drift, window_drift(oracle_incremental, k, kDriftWindow));
    oracle_global_drift = std::max(oracle_global_drift, window_drift(oracle_global, k, kDriftWindow));
  }
  double oracle_figures[4];
  {
    const std::vector<double> inc = magnitudes(oracle_incremental), glo = magnitudes(oracle_global);
    oracle_figures[0] = quantile(inc, 0.5), oracle_figures[1] = quantile(inc, 0.99);
    oracle_figures[2] = quantile(glo, 0.5), oracle_figures[3] = quantile(glo, 0.99);
    const std::vector<double> inc_rest = beyond_affine(oracle_incremental, grid), glo_rest = beyond_affine(oracle_global, grid);
    std::fprintf(stderr,
                 "oracle: incremental points median %.3f p99 %.3f drift %.3f (beyond each section's affine: median %.3f p99 %.3f); "
                 "global median %.3f p99 %.3f drift %.3f (beyond the affine %.3f, %.3f); fit relative to section 0: median %.3f p99 %.3f\n",
                 quantile(inc, 0.5), quantile(inc, 0.99), oracle_drift, quantile(inc_rest, 0.5), quantile(inc_rest, 0.99),
                 quantile(glo, 0.5), quantile(glo, 0.99), oracle_global_drift, quantile(glo_rest, 0.5),
                 quantile(glo_rest, 0.99), quantile(fit_errors, 0.5), quantile(fit_errors, 0.99));
    if (oracle_only) return 0;
  }
  const std::vector<double> relative_errors = beyond_shape(residuals);
  // The offline pass (process --elastic global): the same maps with the
  // fields re-centred on the whole stack's mean shape.
  std::vector<const pipeline::DisplacementField*> relative_ptrs;
  for (const pipeline::DisplacementField& f : relatives) relative_ptrs.push_back(&f);
  const std::vector<pipeline::DisplacementField> global = pipeline::global_fields(relative_ptrs, good);
  std::vector<std::vector<Point2>> global_residuals(residuals.size());
  std::vector<double> global_errors;
  for (std::size_t k = 0; k < residuals.size(); ++k) {
    const bool refitted = !global[k].empty();
    const Affine2 back = affines[k].inverse();
    global_residuals[k].assign(truths[k].size(), Point2{NAN, NAN});
    for (std::size_t g = 0; g < truths[k].size(); ++g) {
      const Point2 t = truths[k][g];
      if (std::isnan(t.x)) continue;
      const Point2 ref{(g % (w / kGrid)) * kGrid + kGrid / 2.0, (g / (w / kGrid)) * kGrid + kGrid / 2.0};
      const Point2 v = refitted ? global[k].at(ref) : finals[k].at(ref);
      const Point2 e = back.apply({ref.x + v.x, ref.y + v.y});
      global_errors.push_back(std::hypot(e.x - t.x, e.y - t.y));
      if (good[k]) global_residuals[k][g] = {e.x - t.x, e.y - t.y};
    }
  }
  const std::vector<double> global_beyond = beyond_shape(global_residuals);
  double global_drift = 0;
  for (std::size_t k = kDriftWindow; k <= global_residuals.size(); ++k)
    global_drift = std::max(global_drift, window_drift(global_residuals, k, kDriftWindow));

  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / static_cast<double>(v.size());
  };
  const char* names[8] = {"normalise", "inspect", "threshold", "register", "elastic", "segment", "label", "append"};
  char buf[4096];
  int len = std::snprintf(
      buf, sizeof buf,
      "{\n  \"species\": \"%s\", \"sections\": %d, \"seed\": %llu,\n"
      "  \"distortion\": %s, \"deformation\": \"%s\", \"spacing_px\": %.0f, \"regularisation\": %.3f,\n"
      "  \"registration_error_px\": {\"points_median\": %.4f, \"points_p99\": %.4f, \"section_median\": %.4f,"
      " \"section_max\": %.4f, \"last\": %.4f, \"sections_over_5px\": %d, \"drift\": %.4f,"
      " \"affine_corners_median\": %.4f, \"affine_corners_p99\": %.4f,"
      " \"beyond_shape_median\": %.4f, \"beyond_shape_p99\": %.4f, \"global_points_median\": %.4f, \"global_points_p99\": %.4f, \"global_beyond_shape_median\": %.4f, \"global_beyond_shape_p99\": %.4f, \"global_drift\": %.4f, \"section0_points_median\": %.4f, \"section0_points_p99\": %.4f, \"section0_drift\": %.4f},\n"
      "  \"field\": {\"mean_px\": %.3f, \"max_px\": %.3f, \"min_jacobian\": %.3f},\n"
      "  \"dice_wall\": {\"mean\": %.4f, \"min\": %.4f},\n"
      "  \"porosity_error_points\": {\"mean\": %.3f, \"max\": %.3f, \"stack\": %.3f, \"stack_true_porosity\": %.4f},\n"
      "  \"continuity\": {\"registered\": %.4f, \"unregistered\": %.4f},\n"
      "  \"verdicts\": {\"ok\": %d, \"low_confidence\": %d, \"failed\": %d},\n"
      "  \"defects\": {\"sections_with_tear_fold_or_bubble\": %d, \"flagged\": %zu, \"missed\": %zu,"
      " \"clean_sections_flagged\": %zu, \"repeated\": %d, \"repeated_flagged\": %d},\n"
      "  \"time_ms\": {\"median\": %.2f, \"p95\": %.2f, \"cpu_median\": %.2f, \"cpu_p95\": %.2f",
      sim::species_name(*species), sections, static_cast<unsigned long long>(seed),
      disturbances.distortion ? "true" : "false", pipeline::deformation_name(config.elastic.mode),
      config.elastic.grid_spacing_px, config.elastic.regularisation, quantile(point_errors, 0.5),
      quantile(point_errors, 0.99), quantile(errors, 0.5), quantile(errors, 1.0), last_error,
      static_cast<int>(std::count_if(errors.begin(), errors.end(), [](double e) { return e > 5; })), drift,
      quantile(corner_errors, 0.5), quantile(corner_errors, 0.99), quantile(relative_errors, 0.5), quantile(relative_errors, 0.99), quantile(global_errors, 0.5), quantile(global_errors, 0.99),
      quantile(global_beyond, 0.5), quantile(global_beyond, 0.99), global_drift, quantile(section0_errors, 0.5),
      quantile(section0_errors, 0.99), section0_drift, mean(field_mean), quantile(field_max, 1.0),
      field_min_jacobian.empty() ? NAN : *std::min_element(field_min_jacobian.begin(), field_min_jacobian.end()), mean(dice),
      dice.empty() ? NAN : *std::min_element(dice.begin(), dice.end()), mean(porosity_error),
      porosity_error.empty() ? NAN : *std::max_element(porosity_error.begin(), porosity_error.end()),
      stack_compared > 0 ? 100.0 * std::fabs(stack_true_wall - stack_found_wall) / stack_compared : NAN,
      stack_compared > 0 ? 1.0 - stack_true_wall / stack_compared : NAN, mean(cont_reg),
      mean(cont_unreg), ok, low, failed, defect_sections, flagged_with_defect.size(), missed_defect.size(),
      flagged_clean.size(), repeated, repeated_flagged, quantile(total_ms, 0.5), quantile(total_ms, 0.95), quantile(cpu_ms, 0.5), quantile(cpu_ms, 0.95));
  for (int i = 0; i < 8; ++i)
    len += std::snprintf(buf + len, sizeof buf - static_cast<std::size_t>(len), ", \"%s_median\": %.2f", names[i],
                         quantile(stage_ms[i], 0.5));
  len += std::snprintf(buf + len, sizeof buf - static_cast<std::size_t>(len),
                       "},\n  \"oracle\": {\"points_median\": %.4f, \"points_p99\": %.4f, \"drift\": %.4f,"
                       " \"global_points_median\": %.4f, \"global_points_p99\": %.4f, \"global_drift\": %.4f},\n"
                       "  \"fit_relative_to_section0\": {\"median\": %.4f, \"p99\": %.4f", oracle_figures[0],
                       oracle_figures[1], oracle_drift, oracle_figures[2], oracle_figures[3], oracle_global_drift,
                       quantile(fit_errors, 0.5), quantile(fit_errors, 0.99));
  len += std::snprintf(buf + len, sizeof buf - static_cast<std::size_t>(len), "},\n  \"volume_bytes\": %zu\n}\n",
                       pipe.volume()->bytes());
  // A figure with nothing to measure (no good section) is null, as JSON has no NaN.
  std::string json = buf;
  for (const std::string nan : {"-nan", "nan"})
    for (std::size_t at = json.find(": " + nan); at != std::string::npos; at = json.find(": " + nan, at))
      json.replace(at + 2, nan.size(), "null");
  std::fputs(json.c_str(), stdout);
  if (report_path != nullptr) std::ofstream(report_path) << json;
  return 0;
}
