// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/anatomy_command.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "anatomy_input.h"
#include "anatomy_plots.h"
#include "anatomy_stack.h"
#include "command_line.h"

#include "wood3d/anatomy/coverage.h"
#include "wood3d/anatomy/section_measures.h"
#include "wood3d/anatomy/volume_measures.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/staged_directory.h"
#include "wood3d/base/text.h"
#include "wood3d/cli/process_command.h"

namespace wood3d::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kLumenProfiles = 12;  // drawn in lumens.png

// One column of sections.csv (and its mean in anatomy.json).
struct Column {
  const char* name;
  const char* unit;
  std::function<double(const anatomy::SectionMeasures&)> get;
};

double first_boundary(const anatomy::SectionMeasures& m, bool to_latewood, double um) {
  for (const anatomy::WoodBoundary& b : m.boundaries)
    if (b.to_latewood == to_latewood) return b.position_px * um;
  return kNaN;
}

std::vector<Column> columns(double um) {
  using M = anatomy::SectionMeasures;
  return {
      {"covered_mm2", "mm2", [](const M& m) { return m.covered_mm2; }},
      {"porosity", "1", [](const M& m) { return m.porosity; }},
      {"lumens_complete", "count", [](const M& m) { return m.lumens_complete; }},
      {"lumens_cut", "count", [](const M& m) { return m.lumens_cut; }},
      {"cell_density_per_mm2", "1/mm2", [](const M& m) { return m.cell_density_per_mm2; }},
      {"lumen_area_mean_um2", "um2", [](const M& m) { return m.lumen_area_um2.mean; }},
      {"lumen_area_median_um2", "um2", [](const M& m) { return m.lumen_area_um2.median; }},
      {"lumen_area_p10_um2", "um2", [](const M& m) { return m.lumen_area_um2.p10; }},
      {"lumen_area_p90_um2", "um2", [](const M& m) { return m.lumen_area_um2.p90; }},
      {"fibres", "count", [](const M& m) { return m.fibres; }},
      {"drad_um", "um", [](const M& m) { return m.drad_um; }},
      {"dtan_um", "um", [](const M& m) { return m.dtan_um; }},
      {"dwt_rad_um", "um", [](const M& m) { return m.dwt_rad_um; }},
      {"dwt_tan_um", "um", [](const M& m) { return m.dwt_tan_um; }},
      {"cwt_rad_um", "um", [](const M& m) { return m.dwt_rad_um / 2; }},
      {"cwt_tan_um", "um", [](const M& m) { return m.dwt_tan_um / 2; }},
      {"local_thickness_mean_um", "um", [](const M& m) { return m.local_thickness_um.mean; }},
      {"local_thickness_sd_um", "um", [](const M& m) { return m.local_thickness_um.sd; }},
      {"local_thickness_median_um", "um", [](const M& m) { return m.local_thickness_um.median; }},
      {"local_thickness_max_um", "um", [](const M& m) { return m.local_thickness_um.max; }},
      {"latewood_fraction", "1", [](const M& m) { return m.latewood_fraction; }},
      {"ew_lw_boundary_um", "um", [um](const M& m) { return first_boundary(m, true, um); }},
      {"lw_ew_boundary_um", "um", [um](const M& m) { return first_boundary(m, false, um); }},
      {"vessels", "count", [](const M& m) { return m.vessels; }},
      {"vessel_density_per_mm2", "1/mm2", [](const M& m) { return m.vessel_density_per_mm2; }},
      {"vessel_area_mean_um2", "um2", [](const M& m) { return m.vessel_area_um2; }},
      {"vessel_lumen_fraction", "1", [](const M& m) { return m.vessel_lumen_fraction; }},
      {"box_dimension_2d", "1", [](const M& m) { return m.box_dimension; }},
      {"box_dimension_2d_r2", "1", [](const M& m) { return m.box_dimension_r2; }},
  };
}

struct Row {
  std::string name;
  bool imaged = true;  // false: cut, not imaged (no measures)
  std::optional<anatomy::SectionMeasures> measures;  // none: no wall in the section (void), or not imaged
  std::uint64_t wall_px = 0;
  double ms = 0;
};

// The section within the ROI (checked against the first section's size).
Result<cv::Mat> crop(const cv::Mat& wall, const std::optional<pipeline::Roi>& roi, const std::string& where) {
  if (!roi) return wall;
  if (roi->x + roi->width > wall.cols || roi->y + roi->height > wall.rows)
    return invalid_argument("--roi " + std::to_string(roi->x) + "," + std::to_string(roi->y) + "," +
                            std::to_string(roi->width) + "," + std::to_string(roi->height) + ": outside the " +
                            std::to_string(wall.cols) + "x" + std::to_string(wall.rows) + " section " + where);
  return wall(cv::Rect(roi->x, roi->y, roi->width, roi->height));
}

// What the stack-level measures take of every section (the cropped wall and
// its coverage; an all-zero coverage for a void section).
using SectionSink = std::function<void(const cv::Mat& wall, const cv::Mat& coverage)>;

// Where the section is within the (cropped) wall: its coverage/NNNN.png
// (empty where it covers everything, as section_coverage says), else guessed.
Result<cv::Mat> coverage_of(const Stack& stack, int k, const cv::Mat& wall, const std::optional<pipeline::Roi>& roi,
                            const std::string& where, double pixel_um) {
  if (!stack.load_coverage) return anatomy::section_coverage(wall, pixel_um);
  Result<cv::Mat> loaded = stack.load_coverage(k);
  if (!loaded.is_ok()) return loaded.status();
  Result<cv::Mat> coverage = crop(*loaded, roi, where + " (its coverage)");
  if (!coverage.is_ok()) return coverage.status();
  if (cv::countNonZero(*coverage) == static_cast<int>(coverage->total())) return cv::Mat();
  return *coverage;
}

Result<Row> measure_one(const Stack& stack, int k, const std::optional<pipeline::Roi>& roi,
                        const anatomy::MeasureOptions& o, std::optional<cv::Size>& size, const SectionSink& sink = {}) {
  Row row;
  row.name = stack.name(k);
  const std::string where = stack.source.string() + " " + row.name;
  try {
    Result<cv::Mat> loaded = stack.load(k);
    if (!loaded.is_ok()) return loaded.status();
    if (size && loaded->size() != *size)
      return invalid_argument(where + ": " + std::to_string(loaded->cols) + "x" + std::to_string(loaded->rows) +
                              ", the sections before it are " + std::to_string(size->width) + "x" +
                              std::to_string(size->height));
    size = loaded->size();
    const auto t0 = std::chrono::steady_clock::now();
    Result<cv::Mat> wall = crop(*loaded, roi, where);
    if (!wall.is_ok()) return wall.status();
    row.wall_px = static_cast<std::uint64_t>(cv::countNonZero(*wall));
    if (row.wall_px == 0) {  // void: nothing of a section here
      if (sink) sink(*wall, cv::Mat::zeros(wall->size(), CV_8U));
      return row;
    }
    Result<cv::Mat> coverage = coverage_of(stack, k, *wall, roi, where, o.pixel_um);
    if (!coverage.is_ok()) return coverage.status();
    Result<anatomy::SectionMeasures> m = anatomy::measure_section(*wall, *coverage, o);
    if (!m.is_ok()) return m.status().with_context(where);
    row.measures = std::move(*m);
    row.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (sink) sink(*wall, *coverage);
  } catch (const cv::Exception& e) {
    return internal_error(where + ": OpenCV: " + e.what());
  }
  return row;
}

std::string csv_text(const std::vector<Row>& rows, const std::vector<Column>& cols) {
  std::string out = "section,source";
  for (const Column& c : cols) out += std::string(",") + c.name;
  out += ",ms\n";
  for (std::size_t k = 0; k < rows.size(); ++k) {
    out += std::to_string(k) + "," + rows[k].name;
    for (const Column& c : cols) {
      const double v = rows[k].measures ? c.get(*rows[k].measures) : kNaN;
      out += "," + csv_field(v);
    }
    out += "," + (rows[k].imaged ? csv_field(rows[k].ms) : std::string()) + "\n";
  }
  return out;
}

ordered_json summary_json(const AnatomyOptions& o, const Stack& stack, const std::vector<Row>& rows,
                          const std::vector<Column>& cols, const anatomy::SectionMeasures& axis_from, int axis_section) {
  ordered_json j;
  j["format"] = "wood3d-anatomy", j["version"] = 1;
  j["input"] = {{"path", o.input.string()}, {"kind", stack.kind}, {"sections", stack.count}, {"coverage", stack.coverage},
                {"not_imaged", stack.not_imaged}};
  j["pixel_um"] = stack.pixel_um;
  j["roi"] = o.roi.empty() ? ordered_json(nullptr) : ordered_json(o.roi);
  j["radial_axis"] = {{"requested", o.radial_axis},
                      {"used", anatomy::radial_axis_name(axis_from.radial_axis)},
                      {"decided_on_section", o.radial_axis == "auto" ? ordered_json(axis_section) : ordered_json(nullptr)},
                      {"evidence", o.radial_axis == "auto" ? ordered_json(axis_from.axis_evidence) : ordered_json(nullptr)}};
  j["options"] = {{"vessel_min_diameter_um", o.vessel_min_diameter_um},
                  {"min_void_um2", stack.load_coverage ? ordered_json(nullptr) : ordered_json(anatomy::kDefaultMinVoidUm2)},
                  {"cut_lumens", "lumens touching the image, ROI or coverage border count as half a cell in the "
                                 "densities and in porosity, and are left out of every per-lumen measure"}};
  int measured = 0, not_imaged = 0;
  for (const Row& r : rows) measured += r.measures ? 1 : 0, not_imaged += r.imaged ? 0 : 1;
  j["sections_measured"] = measured;
  j["sections_void"] = static_cast<int>(rows.size()) - measured - not_imaged;
  j["sections_not_imaged"] = not_imaged;
  ordered_json means = ordered_json::object();
  for (const Column& c : cols) {
    double sum = 0;
    int n = 0;
    for (const Row& r : rows)
      if (r.measures && std::isfinite(c.get(*r.measures))) sum += c.get(*r.measures), ++n;
    means[c.name] = {{"mean", n > 0 ? ordered_json(sum / n) : ordered_json(nullptr)}, {"unit", c.unit}, {"sections", n}};
  }
  j["mean_over_sections"] = std::move(means);
  j["files"] = {{"sections.csv", "one row per section, the same columns (docs/anatomy.md)"}};
  return j;
}

Status check_options(const AnatomyOptions& o, std::optional<pipeline::Roi>* roi, anatomy::RadialAxis* axis) {
  if (o.output.empty()) return invalid_argument("--output: required");
  Result<anatomy::RadialAxis> a = anatomy::parse_radial_axis(o.radial_axis);
  if (!a.is_ok()) return a.status().with_context("--radial-axis");
  *axis = *a;
  if (!std::isfinite(o.vessel_min_diameter_um) || o.vessel_min_diameter_um <= 0)
    return invalid_argument("--vessel-min-diameter " + format_number(o.vessel_min_diameter_um) + ": must be a positive number of um");
  if (!o.roi.empty()) {
    Result<pipeline::Roi> r = parse_roi(o.roi);
    if (!r.is_ok()) return r.status();
    *roi = *r;
  }
  return Status::ok();
}

// With --radial-axis auto the axis is decided once, on the middle section
// (or the nearest one after it with wall), so every row uses the same axis.
Result<int> decide_axis(const Stack& stack, const std::optional<pipeline::Roi>& roi, anatomy::MeasureOptions& o,
                        anatomy::SectionMeasures* decided) {
  std::optional<cv::Size> size;
  for (int k = stack.count / 2, tried = 0; tried < stack.count; ++tried, k = (k + 1) % stack.count) {
    if (!stack.is_imaged(k)) continue;
    Result<Row> r = measure_one(stack, k, roi, o, size);
    if (!r.is_ok()) return r.status();
    if (!r->measures) continue;
    *decided = *r->measures;
    if (o.radial_axis == anatomy::RadialAxis::kAuto) o.radial_axis = decided->radial_axis;
    return k;
  }
  return invalid_argument(stack.source.string() + ": no wall in any section (an empty volume)");
}

// Every section measured, and fed to the volume and the lumen paths.
struct Measured {
  std::vector<Row> rows;
  VolumeBuilder volume;
  LumenPaths lumens;
};

// A section cut but not imaged gets a row without measures, and the volume
// and the lumen paths the section before it again (as the daemon's volume
// repeats its slice), so that the sections after it keep their depth.
Status measure_stack(const Stack& stack, const std::optional<pipeline::Roi>& roi, const anatomy::MeasureOptions& mo,
                     Measured& out) {
  std::optional<cv::Size> size;
  bool any_lumen = false;  // inside a section (the void around it is no lumen)
  cv::Mat last_wall, last_coverage;  // what the section before gave the sink
  for (int k = 0; k < stack.count; ++k) {
    const SectionSink sink = [&](const cv::Mat& wall, const cv::Mat& coverage) {
      out.volume.add(wall, coverage);
      out.lumens.add(k, wall, coverage);
      last_wall = wall, last_coverage = coverage;
    };
    if (!stack.is_imaged(k)) {  // never section 0 (Stack::imaged)
      Row gap;
      gap.name = stack.name(k), gap.imaged = false;
      sink(last_wall, last_coverage);
      out.rows.push_back(std::move(gap));
      continue;
    }
    Result<Row> r = measure_one(stack, k, roi, mo, size, sink);
    if (!r.is_ok()) return r.status();
    any_lumen = any_lumen || (r->measures && r->measures->porosity > 0);
    out.rows.push_back(std::move(*r));
  }
  if (!any_lumen) return invalid_argument(stack.source.string() + ": no lumen in any section (all wall)");
  return Status::ok();
}

// sections.png (a few columns along the stack), thickness_3d.png and lumens.png.
Status write_plots(const fs::path& dir, const std::vector<Row>& rows, const std::vector<Column>& cols,
                   const anatomy::VolumeMeasures& v, const LumenStats& lumens) {
  std::vector<PlotSeries> series;
  for (const std::string name : {"porosity", "cell_density_per_mm2", "lumen_area_mean_um2", "local_thickness_mean_um",
                                 "latewood_fraction", "box_dimension_2d"})
    for (const Column& c : cols) {
      if (name != c.name) continue;
      PlotSeries s{name + " (" + c.unit + ") along the stack", {}};
      for (const Row& r : rows) s.values.push_back(r.measures ? c.get(*r.measures) : kNaN);
      series.push_back(std::move(s));
    }
  WOOD3D_RETURN_IF_ERROR(write_series_plot(dir / "sections.png", series));
  WOOD3D_RETURN_IF_ERROR(write_histogram_plot(dir / "thickness_3d.png", "3D local thickness: wall voxels per bin (um)", v.thickness_histogram));
  return write_lumens_plot(dir / "lumens.png", lumens);
}

Status check_spacing_3d(const Stack& stack, int bin) {
  if (!std::isfinite(stack.z_um) || stack.z_um <= 0)
    return invalid_argument(stack.source.string() + ": no section spacing (" +
                            (stack.kind == "process output" ? "report.json config.pixel_spacing_um.z" : "the volume's z spacing") +
                            "): the 3D measures need it");
  if (bin < 1 || bin > 64) return invalid_argument("--bin " + std::to_string(bin) + ": must be 1 to 64");
  return Status::ok();
}

void fill_summary(const ordered_json& j, const Measured& m, const anatomy::VolumeMeasures& v, AnatomySummary* summary) {
  if (summary == nullptr) return;
  const ordered_json& means = j["mean_over_sections"];
  summary->sections = static_cast<int>(m.rows.size());
  summary->radial_axis = j["radial_axis"]["used"].get<std::string>();
  summary->porosity_mean = means["porosity"]["mean"].is_number() ? means["porosity"]["mean"].get<double>() : kNaN;
  summary->cell_density_mean_per_mm2 =
      means["cell_density_per_mm2"]["mean"].is_number() ? means["cell_density_per_mm2"]["mean"].get<double>() : kNaN;
  double ms = 0;
  int imaged = 0;
  for (const Row& r : m.rows) ms += r.ms, imaged += r.imaged ? 1 : 0;
  summary->sections_not_imaged = static_cast<int>(m.rows.size()) - imaged;
  summary->ms_per_section = ms / static_cast<double>(imaged);
  summary->porosity_3d = v.porosity;
  summary->box_dimension_3d = v.box_counting.dimension;
  summary->lumens_tracked = j["lumens"]["tracked"].get<int>();
}

}  // namespace

Status run_anatomy(const AnatomyOptions& options, AnatomySummary* summary) {
  std::optional<pipeline::Roi> roi;
  anatomy::MeasureOptions mo;
  WOOD3D_RETURN_IF_ERROR(check_options(options, &roi, &mo.radial_axis));
  mo.vessel_min_diameter_um = options.vessel_min_diameter_um;
  Result<Stack> stack = open_input(options.input);
  if (!stack.is_ok()) return stack.status().with_context("--input");
  WOOD3D_RETURN_IF_ERROR(check_spacing_3d(*stack, options.bin));
  mo.pixel_um = stack->pixel_um;
  anatomy::SectionMeasures decided;
  Result<int> axis_section = decide_axis(*stack, roi, mo, &decided);
  if (!axis_section.is_ok()) return axis_section.status();
  Measured m{{}, VolumeBuilder(options.bin, stack->pixel_um, stack->z_um), LumenPaths(stack->pixel_um, stack->z_um)};
  WOOD3D_RETURN_IF_ERROR(measure_stack(*stack, roi, mo, m));
  Result<anatomy::VolumeMeasures> v = anatomy::measure_volume(m.volume.volume());
  if (!v.is_ok()) return v.status().with_context(stack->source.string() + " (3D measures, binned " + std::to_string(options.bin) + ")");

  const std::vector<Column> cols = columns(mo.pixel_um);
  ordered_json j = summary_json(options, *stack, m.rows, cols, decided, *axis_section);
  j["volume"] = volume_json(*v, m.volume.volume(), options.bin);
  const LumenStats lumens = m.lumens.stats(stack->count, kLumenProfiles);
  j["lumens"] = lumens_json(lumens);
  j["files"]["lumens.csv"] = "one row per lumen followed through the stack (docs/anatomy.md)";
  j["files"]["sections.png"] = "porosity, cell density, lumen area, local thickness, latewood fraction, 2D box dimension along the stack";
  j["files"]["thickness_3d.png"] = "histogram of the 3D local thickness";
  j["files"]["lumens.png"] = "area and centroid drift of the lumens followed longest, their lengths, tortuosity and taper";
  Result<StagedDirectory> staged = StagedDirectory::create(options.output, options.force);
  if (!staged.is_ok()) return staged.status().with_context("--output");
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(staged->path() / "sections.csv", csv_text(m.rows, cols)));
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(staged->path() / "lumens.csv", m.lumens.csv(stack->count)));
  WOOD3D_RETURN_IF_ERROR(write_plots(staged->path(), m.rows, cols, *v, lumens));
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(staged->path() / "anatomy.json", j.dump(2) + "\n"));
  WOOD3D_RETURN_IF_ERROR(staged->commit());
  fill_summary(j, m, *v, summary);
  return Status::ok();
}


namespace {

void print_anatomy_summary(const AnatomyOptions& o, const AnatomySummary& done) {
  const std::string gaps =
      done.sections_not_imaged > 0 ? " (" + std::to_string(done.sections_not_imaged) + " cut, not imaged: the slice before repeated)" : "";
  std::printf("measured %d sections%s (radial axis %s): porosity %.3f, %.0f cells/mm^2 (means), %.1f ms per section; "
              "3D: porosity %.3f, box-counting D %.3f, %d lumens tracked; wrote %s\n",
              done.sections, gaps.c_str(), done.radial_axis.c_str(), done.porosity_mean, done.cell_density_mean_per_mm2,
              done.ms_per_section, done.porosity_3d, done.box_dimension_3d, done.lumens_tracked, o.output.c_str());
}

}  // namespace

Command add_anatomy(CLI::App& app) {
  auto o = std::make_shared<AnatomyOptions>();
  CLI::App* c = app.add_subcommand("anatomy", "Wood anatomy per section: porosity, cells, walls, Mork, vessels");
  c->add_option("--input", o->input, "A `wood3d process` output, a daemon session's pipeline/ or a label NRRD")->required();
  c->add_option("--output", o->output, "Directory for anatomy.json and sections.csv (created)")->required();
  c->add_option("--roi", o->roi, "x,y,w,h in section pixels (default: the whole section)");
  c->add_option("--radial-axis", o->radial_axis, "x | y | auto (decided on the middle section)")->capture_default_str();
  c->add_option("--vessel-min-diameter", o->vessel_min_diameter_um,
                "Lumens of this equal-area diameter (um) and more are vessels (cut ones also with a cut this long)")
      ->capture_default_str();
  c->add_option("--bin", o->bin, "The 3D measures on bin x bin pixels per voxel")->capture_default_str();
  c->add_flag("--force", o->force, "Replace an existing output directory");
  return {c, [o] { return run_and_print(*o, run_anatomy, print_anatomy_summary); }};
}

}  // namespace wood3d::cli
