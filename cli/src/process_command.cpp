// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/process_command.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>

#include "command_line.h"

#include "wood3d/acquisition/session_store.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/interrupt_guard.h"
#include "wood3d/base/staged_directory.h"
#include "wood3d/base/text.h"
#include "wood3d/cli/input_listing.h"
#include "wood3d/hal/clock.h"
#include "wood3d/pipeline/elastic.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/volume.h"
#include "wood3d/report/previews.h"
#include "wood3d/report/report_json.h"

namespace wood3d::cli {
namespace {

using report::RunFacts;
using report::SectionRecord;
using report::StackPoint;
using report::WallPair;
using report::as_captured_walls;
using report::colour_mode_name;
using report::common_coverage;
using report::field_image;
using report::image_from_mat;
using report::overlay_image;
using report::report_json;
using report::section_record;
using report::segmentation_image;
using report::stack_plot_image;
using report::threshold_method_name;
using report::transforms_json;
using report::wall_iou;

// The registration's pyramid and the thresholds' windows need this much image.
constexpr int kMinSide = 32;

// One section to read: a file, or one page of a multi-page TIFF ("stack.tif[3]").
struct SectionInput {
  std::filesystem::path path;
  int page = 0;
  std::string name;
};

// Each listed file is a section; a multi-page TIFF (a Fiji stack) is one per
// page, in page order. A TIFF whose pages cannot be counted stays one entry:
// reading it reports why.
std::vector<SectionInput> expand_pages(const std::vector<std::filesystem::path>& files) {
  std::vector<SectionInput> out;
  for (const std::filesystem::path& f : files) {
    std::string ext = f.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const Result<std::vector<pipeline::ImageSize>> pages =
        ext == ".tif" || ext == ".tiff" ? pipeline::read_image_sizes(f) : Result<std::vector<pipeline::ImageSize>>(std::vector<pipeline::ImageSize>(1));
    const int n = pages.is_ok() ? static_cast<int>(pages->size()) : 1;
    for (int p = 0; p < n; ++p)
      out.push_back({f, p, f.filename().string() + (n > 1 ? "[" + std::to_string(p) + "]" : std::string())});
  }
  return out;
}

namespace fs = std::filesystem;

// NNNN, as the sections are named everywhere (acquisition::SessionStore).
std::string index_name(int index) { return acquisition::SessionStore::section_stem(index); }

std::string fixed(double v, int digits = 3) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string shortest(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

Status validate(const ProcessOptions& o) {
  const pipeline::PipelineConfig& c = o.pipeline;
  if (o.input.empty()) return invalid_argument("--input: a directory is required");
  if (o.output.empty()) return invalid_argument("--output: a directory is required");
  if (c.bin < 1 || c.bin > 64) return invalid_argument("--bin = " + std::to_string(c.bin) + ": must be in 1..64");
  if (c.keyframe_interval < 1 || c.keyframe_interval > 100000)
    return invalid_argument("--keyframe-interval = " + std::to_string(c.keyframe_interval) + ": must be in 1..100000");
  if (!std::isfinite(c.unmoved_px) || c.unmoved_px < 0 || c.unmoved_px > 50)
    return invalid_argument("--unmoved-px = " + shortest(c.unmoved_px) + ": must be in 0..50 (0: off)");
  for (double v : {c.spacing.x_um, c.spacing.y_um, c.spacing.z_um})
    if (!std::isfinite(v) || v <= 0) return invalid_argument("--spacing: every spacing must be a positive number of um");
  if (!c.roi.whole() && (c.roi.x < 0 || c.roi.y < 0))
    return invalid_argument("--roi: x and y must not be negative");
  if (!c.roi.whole() && (c.roi.width < c.bin || c.roi.height < c.bin))
    return invalid_argument("--roi: " + std::to_string(c.roi.width) + "x" + std::to_string(c.roi.height) +
                            " is smaller than one bin of " + std::to_string(c.bin) + " px");
  if (c.threshold.th1 && !std::isfinite(*c.threshold.th1)) return invalid_argument("--th1: must be a finite number");
  if (c.threshold.th2 && !std::isfinite(*c.threshold.th2)) return invalid_argument("--th2: must be a finite number");
  if (c.threshold.th1 && c.threshold.th2 && *c.threshold.th1 >= *c.threshold.th2)
    return invalid_argument("--th1 = " + shortest(*c.threshold.th1) + " must be below --th2 = " +
                            shortest(*c.threshold.th2));
  if (!std::isfinite(c.threshold.k)) return invalid_argument("--k: must be a finite number");
  const pipeline::ElasticConfig& e = c.elastic;
  if (!std::isfinite(e.grid_spacing_px) || e.grid_spacing_px < 8 || e.grid_spacing_px > 1024)
    return invalid_argument("--grid-spacing = " + shortest(e.grid_spacing_px) + ": must be in 8..1024 px");
  if (!std::isfinite(e.regularisation) || e.regularisation < 0 || e.regularisation > 1e6)
    return invalid_argument("--regularisation = " + shortest(e.regularisation) + ": must be in 0..1e6");
  if (e.window_sections < 1 || e.window_sections > 64)
    return invalid_argument("--window = " + std::to_string(e.window_sections) + ": must be in 1..64");
  if (!std::isfinite(e.max_displacement_px) || e.max_displacement_px <= 0 || e.max_displacement_px > 1000)
    return invalid_argument("--max-distortion-px = " + shortest(e.max_displacement_px) + ": must be in (0, 1000]");
  return Status::ok();
}

// Refuse an OUT that is the input or holds it: --force would replace the input.
Status check_separate(const fs::path& input, const fs::path& output) {
  std::error_code ec;
  fs::path in = fs::weakly_canonical(input, ec);
  if (ec) return Status::ok();  // the listing has already shown that the input exists
  fs::path out = fs::weakly_canonical(output, ec);
  if (ec) return Status::ok();
  if (in.filename().empty()) in = in.parent_path();
  if (out.filename().empty()) out = out.parent_path();
  const auto [o, i] = std::mismatch(out.begin(), out.end(), in.begin(), in.end());
  if (o == out.end())
    return invalid_argument("--output " + output.string() + (i == in.end() ? " is" : " contains") +
                            " the input directory; choose another output");
  return Status::ok();
}

Status cancelled(const fs::path& output) {
  return Status(ErrorCode::kCancelled, "interrupted; nothing was written to " + output.string());
}

double ms_between(hal::Nanos a, hal::Nanos b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

void draw_progress(int done, int total, const std::string& last, double seconds) {
  constexpr int kWidth = 30;
  const int filled = total > 0 ? done * kWidth / total : kWidth;
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  const double left = done > 0 ? seconds / done * (total - done) : 0;
  std::fprintf(stderr, "\rprocess [%s] %d/%d %s, %.0f s left   ", bar.c_str(), done, total, last.c_str(), left);
  std::fflush(stderr);
}

// The first section of a preview pair, kept until its successor arrives.
struct HeldSection {
  int index = -1;
  ImageU8 raw;
  cv::Mat mask;
  double threshold = 0;
  std::string file;
  Affine2 to_reference;
};

Status write_preview(const fs::path& path, const Result<ImageU8>& image) {
  if (!image.is_ok()) return image.status().with_context(path.filename().string());
  return pipeline::write_png(path, *image);
}

// preview/field_NNNN.png: a section's field beyond the affine.
Status write_field_preview(const fs::path& dir, const pipeline::SectionResult& r, const std::string& file) {
  const double scale = std::max(1.0, r.field_stats.max_px);
  return write_preview(
      dir / ("field_" + index_name(r.index) + ".png"),
      field_image(r.field, scale,
                  {"section " + std::to_string(r.index) + " (" + file + "): displacement beyond the affine, 0 (dark) to " +
                       fixed(scale, 1) + " px (yellow); arrows 10x",
                   "mean " + fixed(r.field_stats.mean_px, 2) + " px, max " + fixed(r.field_stats.max_px, 2) +
                       " px; Jacobian of the map >= " + fixed(r.field_stats.min_jacobian, 3)}));
}

Status write_pair_previews(const fs::path& dir, const HeldSection& first, const ImageU8& raw_second,
                           const pipeline::SectionResult& second, const std::string& second_file,
                           const pipeline::PipelineConfig& config, const cv::Rect& roi) {
  const std::string a = std::to_string(first.index), b = std::to_string(second.index);
  const std::string tag = index_name(first.index);
  Result<WallPair> raw = as_captured_walls(pipeline::as_mat(first.raw), first.threshold, pipeline::as_mat(raw_second),
                                           second.threshold, config);
  if (!raw.is_ok()) return raw.status();
  WOOD3D_RETURN_IF_ERROR(write_preview(
      dir / ("overlay_before_" + tag + ".png"),
      overlay_image(raw->first, raw->second, cv::Mat(),
                    {"sections " + a + " (magenta) and " + b + " (green) as captured: " + first.file + ", " +
                         second_file,
                     "walls by the pipeline's colour normalisation and each section's threshold; white = both wall",
                     "wall IoU " + fixed(wall_iou(raw->first, raw->second)) + ", lumen continuity " +
                         fixed(second.continuity_unregistered)})));
  Result<cv::Mat> covered = common_coverage(cv::Size(raw_second.width, raw_second.height), first.to_reference,
                                            second.to_reference, roi);
  if (!covered.is_ok()) return covered.status();
  if (covered->size() != second.mask.size()) *covered = cv::Mat();  // a mask at another scale: no shading
  return write_preview(
      dir / ("overlay_after_" + tag + ".png"),
      overlay_image(first.mask, second.mask, *covered,
                    {"sections " + a + " (magenta) and " + b + " (green) registered: the pipeline's masks in the ROI",
                     "grey: not covered by both sections; wall IoU " +
                         fixed(wall_iou(first.mask, second.mask, *covered)) + " where both are, lumen continuity " +
                         fixed(second.continuity_registered) + ", confidence " + fixed(second.confidence) + " (" +
                         pipeline::verdict_name(second.verdict) + ")"}));
}

pipeline::NrrdProvenance provenance(const ProcessOptions& o, const pipeline::Volume& v,
                                    const std::vector<SectionRecord>& records, std::size_t skipped) {
  const pipeline::PipelineConfig& c = o.pipeline;
  int ok = 0, low = 0, failed = 0;
  double threshold_sum = 0;
  for (const SectionRecord& r : records) {
    threshold_sum += r.threshold;
    (r.verdict == pipeline::Verdict::kOk ? ok : r.verdict == pipeline::Verdict::kLowConfidence ? low : failed)++;
  }
  pipeline::NrrdProvenance p;
  p.fields = {
      {"software", "wood3d process"},
      {"input", o.input.string()},
      {"sections", std::to_string(records.size())},
      {"skipped files", std::to_string(skipped)},
      {"voxel spacing um (x y z)",
       shortest(v.spacing().x_um) + " " + shortest(v.spacing().y_um) + " " + shortest(v.spacing().z_um)},
      {"pixel spacing um (x y z, before binning)",
       shortest(c.spacing.x_um) + " " + shortest(c.spacing.y_um) + " " + shortest(c.spacing.z_um)},
      {"roi (x y w h, reference pixels)",
       c.roi.whole() ? std::string("whole image")
                     : std::to_string(c.roi.x) + " " + std::to_string(c.roi.y) + " " + std::to_string(c.roi.width) +
                           " " + std::to_string(c.roi.height)},
      {"bin", std::to_string(c.bin)},
      {"colour", colour_mode_name(c.colour)},
      {"threshold method", threshold_method_name(c.threshold.method)},
      {"mean threshold", records.empty() ? "none" : shortest(threshold_sum / static_cast<double>(records.size()))},
      {"prefilter", c.prefilter ? "on" : "off"},
      {"motion model", pipeline::motion_model_name(c.motion)},
      {"keyframe interval", std::to_string(c.keyframe_interval)},
      {"verdicts", "ok " + std::to_string(ok) + ", low_confidence " + std::to_string(low) + ", failed " +
                       std::to_string(failed)},
  };
  return p;
}

// One listed input, read and checked against the first section's size;
// the error (which --skip-bad may skip) names the file.
Result<ImageU8> read_section(const SectionInput& input, const ProcessOptions& o, const std::optional<cv::Size>& size,
                             const std::string& first_file) {
  const fs::path& path = input.path;
  Result<ImageU8> image = pipeline::read_image(path, 3, o.max_pixels, input.page);
  if (!image.is_ok()) return image.status();
  if (image->width < kMinSide || image->height < kMinSide)
    return invalid_argument(path.string() + ": image is " + std::to_string(image->width) + "x" +
                            std::to_string(image->height) + ", sections must be at least " + std::to_string(kMinSide) +
                            "x" + std::to_string(kMinSide) + " pixels");
  if (size && (image->width != size->width || image->height != size->height))
    return invalid_argument(path.string() + ": image is " + std::to_string(image->width) + "x" +
                            std::to_string(image->height) + ", but the first section (" + first_file + ") is " +
                            std::to_string(size->width) + "x" + std::to_string(size->height));
  return image;
}

// --elastic global's first pass: every usable section registered (the
// files the second pass skips are skipped here too), then each one's field
// re-centred on the whole stack's mean shape. Only the maps and verdicts
// are kept.
Result<std::vector<pipeline::SectionResult>> register_whole_stack(const std::vector<SectionInput>& files,
                                                                  const ProcessOptions& o,
                                                                  const InterruptGuard& interrupts) {
  pipeline::PipelineConfig config = o.pipeline;
  config.keep_registered_rgb = false;
  config.keep_lumen_labels = false;
  pipeline::SectionPipeline pipe(config);
  std::vector<pipeline::SectionResult> maps;
  std::optional<cv::Size> size;
  std::string first_file;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (interrupts.interrupted()) return Status(ErrorCode::kCancelled, "interrupted");
    Result<ImageU8> image = read_section(files[i], o, size, first_file);
    if (!image.is_ok()) continue;  // the second pass reports it (or stops on it)
    if (!size) size = cv::Size(image->width, image->height), first_file = files[i].name;
    Result<pipeline::SectionResult> r = pipe.push(pipeline::as_mat(*image), files[i].name);
    if (!r.is_ok()) return r.status();
    r->mask = cv::Mat();
    r->contours.clear();
    maps.push_back(std::move(*r));
    if (o.progress)
      draw_progress(static_cast<int>(i + 1), static_cast<int>(files.size()), "first pass: " + files[i].name, 0);
  }
  std::vector<const pipeline::DisplacementField*> relatives;
  std::vector<bool> good;
  for (const pipeline::SectionResult& r : maps) {
    relatives.push_back(&r.relative_field);
    good.push_back(r.verdict == pipeline::Verdict::kOk);
  }
  std::vector<pipeline::DisplacementField> fields = pipeline::global_fields(relatives, good);
  for (std::size_t k = 0; k < maps.size(); ++k) {
    if (fields[k].empty()) continue;
    maps[k].field = std::move(fields[k]);
    maps[k].field_stats = maps[k].field.stats();
  }
  return maps;
}

}  // namespace

Result<pipeline::Roi> parse_roi(const std::string& text) {
  const std::optional<std::vector<double>> v = parse_number_list(text, 4);
  if (!v) return invalid_argument("--roi '" + text + "': expected x,y,w,h (four integers)");
  for (double x : *v)
    if (x != std::floor(x) || std::fabs(x) > 1e6) return invalid_argument("--roi '" + text + "': expected integers");
  pipeline::Roi r{static_cast<int>((*v)[0]), static_cast<int>((*v)[1]), static_cast<int>((*v)[2]),
                  static_cast<int>((*v)[3])};
  if (r.x < 0 || r.y < 0) return invalid_argument("--roi '" + text + "': x and y must not be negative");
  if (r.width <= 0 || r.height <= 0) return invalid_argument("--roi '" + text + "': width and height must be positive");
  return r;
}

Result<pipeline::Spacing> parse_spacing(const std::string& text) {
  const std::optional<std::vector<double>> v = parse_number_list(text, 3);
  if (!v) return invalid_argument("--spacing '" + text + "': expected sx,sy,sz in um (three numbers)");
  for (double x : *v)
    if (x <= 0) return invalid_argument("--spacing '" + text + "': spacings must be positive");
  return pipeline::Spacing{(*v)[0], (*v)[1], (*v)[2]};
}

namespace {

// OUT, staged beside where it will be, with the folders every section writes into.
Result<StagedDirectory> open_output(const ProcessOptions& o) {
  WOOD3D_RETURN_IF_ERROR(check_separate(o.input, o.output));
  Result<StagedDirectory> staged = StagedDirectory::create(o.output, o.force);
  if (!staged.is_ok()) return staged.status().with_context("--output");
  const fs::path dir = staged->path();
  for (const char* sub : {"registered", "masks", "coverage", "fields", "preview"}) {
    std::error_code ec;
    if (!fs::create_directory(dir / sub, ec)) return errno_status("create directory", dir / sub, ec.value());
  }
  return staged;
}

// One run over the listed sections: what the loop gathers (records, skipped
// files, the stack plot's points) and what it holds from one section to the next.
struct ProcessRun {
  ProcessRun(const ProcessOptions& options, const std::vector<SectionInput>& inputs, fs::path out)
      : o(options), files(inputs), dir(std::move(out)), started(clock.now()) {
    config.keep_registered_rgb = true;
    config.keep_lumen_labels = false;  // lumens are drawn and counted from their contours
  }
  // Previews: the first pair and the middle one (by listed file: skipped
  // files shift them a little), the first and the middle section.
  int total() const { return static_cast<int>(files.size()); }
  int middle() const { return (total() - 1) / 2; }
  bool starts_pair(int k) const { return (k == 0 || k == middle()) && k + 1 < total(); }
  double seconds() { return std::chrono::duration<double>(clock.now() - started).count(); }

  const ProcessOptions& o;
  const std::vector<SectionInput>& files;
  const fs::path dir;
  pipeline::PipelineConfig config = o.pipeline;
  hal::SteadyClock clock;
  const hal::Nanos started;
  std::vector<pipeline::SectionResult> first_pass;  // --elastic global: the maps to replay
  std::vector<SectionRecord> records;
  std::vector<SkippedFile> skipped;
  std::vector<StackPoint> plot;
  std::optional<cv::Size> size;  // of the first section read
  std::string first_file;
  cv::Rect roi;  // in reference pixels
  HeldSection held;
};

// registered/NNNN.png, masks/NNNN.png, coverage/NNNN.png (255 where the
// section's image reaches in its mask, 0 the void around it) and
// fields/NNNN.nrrd (when there is a field); returns the field's file,
// relative to the output ("" if none).
Result<std::string> write_section_files(const fs::path& dir, const pipeline::SectionResult& r) {
  const std::string name = index_name(r.index) + ".png";
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(dir / "registered" / name, image_from_mat(r.registered_rgb)));
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(dir / "coverage" / name, image_from_mat(r.coverage), PngCompression::kRuns));
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(dir / "masks" / name, image_from_mat(r.mask)));
  const std::string field_file = r.field.empty() ? std::string() : "fields/" + index_name(r.index) + ".nrrd";
  if (!field_file.empty()) WOOD3D_RETURN_IF_ERROR(pipeline::write_field((dir / field_file).string(), r.field));
  return field_file;
}

// preview/segmentation_NNNN.png: the registered section with its lumens' contours.
Status write_segmentation_preview(const fs::path& dir, const pipeline::SectionResult& r, const std::string& file,
                                  const cv::Rect& roi) {
  const int k = r.index;
  return write_preview(
      dir / ("segmentation_" + index_name(k) + ".png"),
      segmentation_image(r.registered_rgb, roi, r.mask.size(), r.contours,
                         {"section " + std::to_string(k) + " (" + file +
                              ") registered; lumen contours coloured by tracked id; ROI in yellow",
                          std::to_string(r.contours.size()) + " lumens, porosity " + fixed(r.porosity) +
                              ", threshold " + fixed(r.threshold) + ", confidence " + fixed(r.confidence) + " (" +
                              pipeline::verdict_name(r.verdict) + ")"}));
}

// The previews section k takes part in; the first of a pair is held (image
// and all) until its successor arrives.
Status write_section_previews(ProcessRun& run, ImageU8& image, const pipeline::SectionResult& r,
                              const std::string& file) {
  const int k = r.index;
  const fs::path preview = run.dir / "preview";
  if (run.held.index >= 0 && run.held.index + 1 == k) {
    WOOD3D_RETURN_IF_ERROR(write_pair_previews(preview, run.held, image, r, file, run.config, run.roi));
    run.held = HeldSection{};
  }
  if (k == 0 || k == run.middle()) WOOD3D_RETURN_IF_ERROR(write_segmentation_preview(preview, r, file, run.roi));
  if (!r.field.empty()) WOOD3D_RETURN_IF_ERROR(write_field_preview(preview, r, file));
  if (run.starts_pair(k)) run.held = HeldSection{k, std::move(image), r.mask, r.threshold, file, r.to_reference};
  return Status::ok();
}

// One listed input: read (or skipped, with --skip-bad), through the
// pipeline (or replayed from the first pass), its files and previews
// written, its record kept.
Status process_section(ProcessRun& run, pipeline::SectionPipeline& pipe, const SectionInput& input) {
  const ProcessOptions& o = run.o;
  const std::string& file = input.name;
  const hal::Nanos t0 = run.clock.now();
  Result<ImageU8> image = read_section(input, o, run.size, run.first_file);
  if (!image.is_ok()) {
    if (!o.skip_bad) return Status(image.status().code(), image.status().message() + " (--skip-bad skips such files)");
    run.skipped.push_back({file, image.status().message()});
    return Status::ok();
  }
  if (!run.size) run.size = cv::Size(image->width, image->height), run.first_file = file;
  const hal::Nanos t1 = run.clock.now();

  if (o.elastic_global && run.records.size() >= run.first_pass.size())
    return internal_error(file + ": the first pass registered fewer sections than the second reads");
  Result<pipeline::SectionResult> pushed =
      o.elastic_global ? pipe.replay(pipeline::as_mat(*image), file, run.first_pass[run.records.size()])
                       : pipe.push(pipeline::as_mat(*image), file);
  if (!pushed.is_ok()) return pushed.status();
  const pipeline::SectionResult& r = *pushed;
  const pipeline::Roi& roi = run.config.roi;
  if (r.index == 0)
    run.roi = roi.whole() ? cv::Rect(0, 0, run.size->width, run.size->height) : cv::Rect(roi.x, roi.y, roi.width, roi.height);

  const hal::Nanos t2 = run.clock.now();
  Result<std::string> field_file = write_section_files(run.dir, r);
  if (!field_file.is_ok()) return field_file.status();
  const hal::Nanos t3 = run.clock.now();
  WOOD3D_RETURN_IF_ERROR(write_section_previews(run, *image, r, file));

  SectionRecord rec = section_record(r, r.index, file);
  rec.field_file = *field_file;
  rec.read_ms = ms_between(t0, t1);
  rec.write_ms = ms_between(t2, t3);
  run.records.push_back(std::move(rec));
  run.plot.push_back({r.confidence, r.threshold, r.raw_threshold, r.verdict});
  if (o.progress)
    draw_progress(static_cast<int>(run.records.size() + run.skipped.size()), run.total(),
                  file + " " + pipeline::verdict_name(r.verdict), run.seconds());
  if (o.on_section) o.on_section(static_cast<int>(run.records.size()), run.total());
  return Status::ok();
}

// What describes the whole stack: transforms.json, volume.nrrd, the stack
// plot and report.json (last, with the run's wall time).
Status write_stack_outputs(ProcessRun& run, const pipeline::Volume& volume, const fs::path& final_path) {
  const fs::path& dir = run.dir;
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(dir / "transforms.json", transforms_json(run.records).dump(2) + "\n"));
  WOOD3D_RETURN_IF_ERROR(
      pipeline::write_nrrd(dir / "volume.nrrd", volume, provenance(run.o, volume, run.records, run.skipped.size())));
  const std::string threshold_label =
      std::string("threshold (") + threshold_method_name(run.config.threshold.method) + ")";
  WOOD3D_RETURN_IF_ERROR(write_preview(dir / "preview" / "stack_plot.png",
                                       stack_plot_image(run.plot, run.config.low_confidence,
                                                        run.config.failed_confidence, threshold_label)));
  std::error_code ec;
  RunFacts facts;
  facts.input = run.o.input;
  facts.output = final_path;
  facts.config = &run.config;
  facts.elastic_global = run.o.elastic_global;
  facts.sections = &run.records;
  facts.skipped = &run.skipped;
  facts.volume = {volume.width(), volume.height(), volume.depth(), volume.bytes(),
                  static_cast<std::size_t>(fs::file_size(dir / "volume.nrrd", ec)), volume.spacing()};
  facts.wall_time_s = run.seconds();
  return write_file_atomically(dir / "report.json", report_json(facts).dump(2) + "\n");
}

ProcessSummary summarise(const std::vector<SectionRecord>& records, std::vector<SkippedFile> skipped,
                         const pipeline::Volume& volume) {
  ProcessSummary summary;
  summary.sections = static_cast<int>(records.size());
  for (const SectionRecord& r : records)
    (r.verdict == pipeline::Verdict::kOk                ? summary.ok
     : r.verdict == pipeline::Verdict::kLowConfidence ? summary.low_confidence
                                                      : summary.failed)++;
  summary.skipped = std::move(skipped);
  summary.volume_width = volume.width();
  summary.volume_height = volume.height();
  summary.volume_depth = volume.depth();
  return summary;
}

}  // namespace

Status run_process(const ProcessOptions& o, ProcessSummary* summary) {
  WOOD3D_RETURN_IF_ERROR(validate(o));
  Result<std::vector<fs::path>> listed = list_section_images(o.input);
  if (!listed.is_ok()) return listed.status().with_context("--input");
  const std::vector<SectionInput> files = expand_pages(*listed);
  Result<StagedDirectory> staged = open_output(o);
  if (!staged.is_ok()) return staged.status();
  InterruptGuard interrupts;
  ProcessRun run(o, files, staged->path());
  if (o.elastic_global) {
    Result<std::vector<pipeline::SectionResult>> maps = register_whole_stack(files, o, interrupts);
    if (!maps.is_ok()) return maps.status().code() == ErrorCode::kCancelled ? cancelled(o.output) : maps.status();
    run.first_pass = std::move(*maps);
  }
  pipeline::SectionPipeline pipe(run.config);
  for (const SectionInput& input : files) {
    if (interrupts.interrupted()) return cancelled(o.output);
    WOOD3D_RETURN_IF_ERROR(process_section(run, pipe, input));
  }
  if (o.progress) std::fprintf(stderr, "\n");
  if (run.records.empty())
    return not_found(o.input.string() + ": none of the " + std::to_string(run.total()) +
                     " section images could be used; the first: " + run.skipped.front().reason);
  if (interrupts.interrupted()) return cancelled(o.output);

  const pipeline::Volume* volume = pipe.volume();
  if (volume == nullptr) return internal_error("the pipeline took sections but has no volume");
  WOOD3D_RETURN_IF_ERROR(write_stack_outputs(run, *volume, staged->final_path()));
  if (interrupts.interrupted()) return cancelled(o.output);
  WOOD3D_RETURN_IF_ERROR(staged->commit());
  if (summary != nullptr) *summary = summarise(run.records, std::move(run.skipped), *volume);
  return Status::ok();
}

Result<ProcessOptions> process_options(const ProcessArgs& a) {
  ProcessOptions o = a.options;
  pipeline::PipelineConfig& c = o.pipeline;
  WOOD3D_RETURN_IF_ERROR(parse_into(pipeline::parse_colour_mode(a.colour), "--colour", c.colour));
  WOOD3D_RETURN_IF_ERROR(parse_into(pipeline::parse_threshold_method(a.threshold), "--threshold", c.threshold.method));
  if ((a.th1 || a.th2 || a.k) && c.threshold.method != pipeline::ThresholdMethod::kBinary)
    return invalid_argument("--th1, --th2 and --k set the binary filter: use them with --threshold binary");
  if (a.th1) c.threshold.th1 = *a.th1;
  if (a.th2) c.threshold.th2 = *a.th2;
  if (a.k) c.threshold.k = *a.k;
  WOOD3D_RETURN_IF_ERROR(parse_into(pipeline::parse_motion_model(a.motion), "--motion", c.motion));
  WOOD3D_RETURN_IF_ERROR(parse_into(pipeline::parse_deformation(a.deformation), "--deformation", c.elastic.mode));
  if (a.elastic != "incremental" && a.elastic != "global")
    return invalid_argument("--elastic '" + a.elastic + "': expected incremental or global");
  o.elastic_global = a.elastic == "global";
  if (o.elastic_global && c.elastic.mode == pipeline::Deformation::kNone)
    return invalid_argument("--elastic global needs the elastic stage: not with --deformation none");
  c.prefilter = !a.no_prefilter;
  if (!a.roi.empty()) WOOD3D_RETURN_IF_ERROR(parse_into(parse_roi(a.roi), "", c.roi));
  if (!a.spacing.empty()) WOOD3D_RETURN_IF_ERROR(parse_into(parse_spacing(a.spacing), "", c.spacing));
  WOOD3D_RETURN_IF_ERROR(validate(o));
  return o;
}

namespace {

void add_pipeline_options(CLI::App* c, ProcessArgs& a) {
  pipeline::PipelineConfig& p = a.options.pipeline;
  c->add_option("--colour", a.colour, "stain | grey: stain density (default) or the plain grey conversion")->capture_default_str();
  c->add_option("--input-gamma", p.input_gamma, "Gamma the camera encoded the images with (Table I: 0.6; 1 for linear images)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 5.0));
  c->add_option("--threshold", a.threshold, "otsu | binary | sauvola")->capture_default_str();
  c->add_option("--th1", a.th1, "Binary filter: lower limit (default 0)");
  c->add_option("--th2", a.th2, "Binary filter: upper limit (default mean + k sigma)");
  c->add_option("--k", a.k, "Binary filter: k of th2 = mean + k sigma (default 1)");
  c->add_flag("--no-prefilter", a.no_prefilter, "Register the density image instead of the thresholded one");
  c->add_option("--motion", a.motion, "translation | rigid | similarity | affine")->capture_default_str();
  c->add_option("--deformation", a.deformation, "none | elastic: a smooth field beyond the affine against the last good sections")
      ->capture_default_str();
  c->add_option("--elastic", a.elastic,
                "incremental | global: global registers the whole stack first and centres every section's "
                "field on the mean shape of all sections (two passes)")
      ->capture_default_str();
  c->add_option("--grid-spacing", p.elastic.grid_spacing_px, "Elastic: control point spacing, px")->capture_default_str();
  c->add_option("--regularisation", p.elastic.regularisation, "Elastic: bending weight relative to the data (larger: smoother)")
      ->capture_default_str();
  c->add_option("--window", p.elastic.window_sections, "Elastic: the reference is the mean of this many last good sections")
      ->capture_default_str();
  c->add_option("--max-distortion-px", p.elastic.max_displacement_px,
                "Elastic: a larger field beyond the affine is flagged as implausible")
      ->capture_default_str();
  c->add_option("--roi", a.roi, "x,y,w,h: region of the reference frame in the volume (default: all)");
  c->add_option("--bin", p.bin, "In-plane binning of the volume")->capture_default_str();
  c->add_option("--spacing", a.spacing, "sx,sy,sz: pixel size and section thickness in um (default 0.47,0.47,15)");
  c->add_option("--keyframe-interval", p.keyframe_interval, "Sections between registration keyframes")->capture_default_str();
  c->add_option("--unmoved-px", p.unmoved_px,
                "Flag a section that moved less than this against the previous one (the same slide again; 0: off)")
      ->capture_default_str();
}

void print_process_summary(const ProcessOptions& o, const ProcessSummary& done) {
  std::printf("processed %d sections (%d ok, %d low confidence, %d failed; %zu files skipped) into %s: volume %dx%dx%d\n",
              done.sections, done.ok, done.low_confidence, done.failed, done.skipped.size(), o.output.c_str(),
              done.volume_width, done.volume_height, done.volume_depth);
}

}  // namespace

Command add_process(CLI::App& app) {
  auto a = std::make_shared<ProcessArgs>();
  ProcessOptions& o = a->options;
  CLI::App* c = app.add_subcommand("process", "Register and segment a directory of sections into a volume");
  c->add_option("--input", o.input, "Directory of section images (png, tif, jpg, bmp; natural order)")->required();
  c->add_option("--output", o.output, "Output directory (created; must not exist unless --force)")->required();
  c->add_flag("--force", o.force, "Replace an existing output directory");
  c->add_flag("--skip-bad", o.skip_bad, "Skip unreadable images and size mismatches (listed in report.json)");
  c->add_option("--max-pixels", o.max_pixels, "Largest image accepted, in pixels, decided from its header before decoding")
      ->capture_default_str()
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40));
  add_pipeline_options(c, *a);
  return {c, [a] {
            Result<ProcessOptions> options = process_options(*a);
            if (!options.is_ok()) return options.status();
            options->progress = ::isatty(STDERR_FILENO) != 0;
            return run_and_print(*options, run_process, print_process_summary);
          }};
}

}  // namespace wood3d::cli
