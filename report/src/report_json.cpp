// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/report/report_json.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "wood3d/report/json_forms.h"

namespace wood3d::report {

using nlohmann::ordered_json;

const char* threshold_method_name(pipeline::ThresholdMethod m) {
  switch (m) {
    case pipeline::ThresholdMethod::kOtsu: return "otsu";
    case pipeline::ThresholdMethod::kBinary: return "binary";
    case pipeline::ThresholdMethod::kSauvola: return "sauvola";
  }
  return "unknown";
}

const char* colour_mode_name(pipeline::ColourMode m) {
  switch (m) {
    case pipeline::ColourMode::kStainDensity: return "stain";
    case pipeline::ColourMode::kGrey: return "grey";
  }
  return "unknown";
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double percentile_nearest_rank(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double rank = std::ceil(p / 100.0 * static_cast<double>(v.size()));
  const std::size_t r = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(v.size())));
  return v[r - 1];
}

namespace {

double mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

ordered_json number_or_null(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

ordered_json config_json(const pipeline::PipelineConfig& c) {
  ordered_json j;
  j["colour"] = colour_mode_name(c.colour);
  ordered_json t;
  t["method"] = threshold_method_name(c.threshold.method);
  t["th1"] = c.threshold.th1 ? ordered_json(*c.threshold.th1) : ordered_json(nullptr);
  t["th2"] = c.threshold.th2 ? ordered_json(*c.threshold.th2) : ordered_json(nullptr);
  t["k"] = c.threshold.k;
  t["smoothing_sections"] = c.threshold.smoothing_sections;
  t["cleanup_radius_px"] = c.threshold.cleanup_radius_px;
  j["threshold"] = std::move(t);
  j["prefilter"] = c.prefilter;
  j["motion"] = pipeline::motion_model_name(c.motion);
  j["keyframe_interval"] = c.keyframe_interval;
  j["unmoved_px"] = c.unmoved_px;
  j["confidence_limits"] = {{"low", c.low_confidence}, {"failed", c.failed_confidence}};
  j["roi"] = c.roi.whole() ? ordered_json(nullptr)
                           : ordered_json::array({c.roi.x, c.roi.y, c.roi.width, c.roi.height});
  j["deformation"] = {{"mode", pipeline::deformation_name(c.elastic.mode)},
                      {"grid_spacing_px", c.elastic.grid_spacing_px},
                      {"regularisation", c.elastic.regularisation},
                      {"window_sections", c.elastic.window_sections},
                      {"shape_sections", c.elastic.shape_sections},
                      {"max_displacement_px", c.elastic.max_displacement_px}};
  j["bin"] = c.bin;
  j["pixel_spacing_um"] = {{"x", c.spacing.x_um}, {"y", c.spacing.y_um}, {"z", c.spacing.z_um}};
  return j;
}

}  // namespace

SectionRecord section_record(const pipeline::SectionResult& r, int index, std::string file) {
  SectionRecord rec;
  rec.index = index;
  rec.file = std::move(file);
  rec.to_reference = r.to_reference;
  rec.field_stats = r.field_stats;
  rec.affine_confidence = r.affine_confidence;
  rec.confidence = r.confidence;
  rec.verdict = r.verdict;
  rec.note = r.note;
  rec.anomalies = r.anomalies;
  rec.threshold = r.threshold;
  rec.raw_threshold = r.raw_threshold;
  rec.saturated_share = r.saturated_share;
  rec.threshold_matched = r.threshold_matched;
  rec.porosity = r.porosity;
  rec.continuity_registered = r.continuity_registered;
  rec.continuity_unregistered = r.continuity_unregistered;
  rec.lumens = static_cast<int>(r.contours.size());
  rec.timings = r.timings;
  return rec;
}

ordered_json transforms_json(const std::vector<SectionRecord>& sections) {
  ordered_json j;
  j["reference"] = 0;
  j["field_format"] =
      "matrix: section pixels -> reference pixels (affine). field: a file of the displacement v beyond it, "
      "reference pixel r showing section pixel matrix^-1 (r + v(r)); NRRD float 2 x nx x ny, cubic B-spline "
      "coefficients, control point (i, j) at ((i - 1) h, (j - 1) h) with h = spacing_px (docs/pipeline.md)";
  ordered_json list = ordered_json::array();
  for (const SectionRecord& s : sections) {
    ordered_json e;
    e["index"] = s.index;
    e["file"] = s.file;
    e["matrix"] = affine_json(s.to_reference);
    e["field"] = s.field_file.empty() ? ordered_json(nullptr) : ordered_json(s.field_file);
    e["confidence"] = s.confidence;
    e["verdict"] = pipeline::verdict_name(s.verdict);
    list.push_back(std::move(e));
  }
  j["sections"] = std::move(list);
  return j;
}

namespace {

// One section's entry in report.json: verdict, anomalies, confidences,
// field, threshold, segmentation and stage times.
ordered_json section_report(const SectionRecord& s) {
  ordered_json e;
  e["index"] = s.index;
  e["file"] = s.file;
  e["verdict"] = pipeline::verdict_name(s.verdict);
  e["note"] = s.note;
  ordered_json anomalies = ordered_json::array();
  for (const pipeline::Anomaly& a : s.anomalies)
    anomalies.push_back({{"kind", pipeline::anomaly_name(a.kind)},
                         {"area_px", a.area_px},
                         {"pieces", a.parts},
                         {"box", {a.box.x, a.box.y, a.box.width, a.box.height}},
                         {"serious", a.serious}});
  e["anomalies"] = std::move(anomalies);
  e["confidence"] = s.confidence;
  e["affine_confidence"] = s.affine_confidence;
  e["field"] = s.field_file.empty()
                   ? ordered_json(nullptr)
                   : ordered_json{{"file", s.field_file},
                                  {"mean_px", s.field_stats.mean_px},
                                  {"max_px", s.field_stats.max_px},
                                  {"min_jacobian", s.field_stats.min_jacobian}};
  e["threshold"] = {{"raw", s.raw_threshold}, {"smoothed", s.threshold}, {"matched_to_previous", s.threshold_matched}};
  e["saturated_share"] = s.saturated_share;
  e["porosity"] = s.porosity;
  e["lumens"] = s.lumens;
  // The first section has no previous one to be continuous with.
  e["continuity"] = s.index == 0 ? ordered_json{{"registered", nullptr}, {"unregistered", nullptr}}
                                 : ordered_json{{"registered", s.continuity_registered},
                                                {"unregistered", s.continuity_unregistered}};
  const pipeline::StageTimings& t = s.timings;
  e["timings_ms"] = {{"read", s.read_ms},         {"normalise", t.normalise_ms}, {"inspect", t.inspect_ms}, {"threshold", t.threshold_ms},
                     {"register", t.register_ms}, {"elastic", t.elastic_ms}, {"segment", t.segment_ms},     {"label", t.label_ms},
                     {"append", t.append_ms},     {"pipeline", t.total_ms()},    {"write", s.write_ms}};
  return e;
}

// The sections' figures the summary reduces: times, continuities,
// thresholds and the verdicts' counts.
struct SectionSeries {
  explicit SectionSeries(const std::vector<SectionRecord>& sections) {
    for (const SectionRecord& s : sections) {
      const double total = s.timings.total_ms();
      pipeline_ms.push_back(total);
      section_ms.push_back(s.read_ms + total + s.write_ms);
      thresholds.push_back(s.threshold);
      if (s.index > 0) cont_reg.push_back(s.continuity_registered), cont_unreg.push_back(s.continuity_unregistered);
      if (s.verdict == pipeline::Verdict::kOk) ++ok;
      else if (s.verdict == pipeline::Verdict::kLowConfidence) ++low;
      else ++failed;
    }
  }
  std::vector<double> pipeline_ms, section_ms, cont_reg, cont_unreg, thresholds;
  int ok = 0, low = 0, failed = 0;
};

ordered_json summary_json(const RunFacts& run) {
  const SectionSeries series(*run.sections);
  ordered_json s;
  s["sections"] = run.sections->size();
  s["skipped_files"] = run.skipped->size();
  s["verdicts"] = {{"ok", series.ok}, {"low_confidence", series.low}, {"failed", series.failed}};
  s["pipeline_ms_per_section"] = {{"median", number_or_null(median(series.pipeline_ms))},
                                  {"p95", number_or_null(percentile_nearest_rank(series.pipeline_ms, 95))}};
  s["total_ms_per_section"] = {{"median", number_or_null(median(series.section_ms))},
                               {"p95", number_or_null(percentile_nearest_rank(series.section_ms, 95))},
                               {"includes", "read + pipeline + write of registered and mask PNGs"}};
  s["continuity_mean"] = {{"registered", number_or_null(mean(series.cont_reg))},
                          {"unregistered", number_or_null(mean(series.cont_unreg))},
                          {"pairs", series.cont_reg.size()}};
  s["threshold_mean"] = number_or_null(mean(series.thresholds));
  const VolumeFacts& v = run.volume;
  s["volume"] = {{"file", "volume.nrrd"},
                 {"sizes", {v.width, v.height, v.depth}},
                 {"voxels", static_cast<std::size_t>(v.width) * static_cast<std::size_t>(v.height) *
                                static_cast<std::size_t>(v.depth)},
                 {"bytes", v.bytes},
                 {"file_bytes", v.file_bytes},
                 {"spacing_um", {v.spacing.x_um, v.spacing.y_um, v.spacing.z_um}}};
  s["wall_time_s"] = run.wall_time_s;
  return s;
}

}  // namespace

ordered_json report_json(const RunFacts& run) {
  ordered_json j;
  j["format"] = "wood3d-process-report";
  j["version"] = 1;
  j["input"] = run.input.string();
  j["output"] = run.output.string();
  j["config"] = config_json(*run.config);
  j["config"]["deformation"]["pass"] = run.elastic_global ? "global" : "incremental";
  ordered_json list = ordered_json::array();
  for (const SectionRecord& s : *run.sections) list.push_back(section_report(s));
  j["sections"] = std::move(list);
  ordered_json skipped = ordered_json::array();
  for (const SkippedFile& f : *run.skipped) skipped.push_back({{"file", f.file}, {"reason", f.reason}});
  j["skipped"] = std::move(skipped);
  j["summary"] = summary_json(run);
  return j;
}

}  // namespace wood3d::report
