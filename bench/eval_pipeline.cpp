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
// Usage: eval_pipeline SPECIES SECTIONS SEED [REPORT.json]
// Environment, for looking into single sections (stderr): EVAL_VERBOSE,
// EVAL_ANOMALIES, EVAL_CONTINUITY, EVAL_POROSITY (per-section porosity error
// with the section's conditions), EVAL_LUMENS (tracked lumen ids and areas),
// EVAL_DUMP=K (writes section K as captured
// to /tmp/eval_dump_K.png).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

using namespace wood3d;

namespace {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * (static_cast<double>(v.size()) - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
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

  const auto specimen = sim::make_specimen(*species, seed);
  sim::SectionPlanner planner(seed, sim::Disturbances{}, w, h);
  const sim::SectionRenderer renderer(*specimen);
  const hal::CameraSettings settings;
  pipeline::PipelineConfig config;
  config.keep_registered_rgb = false;
  config.keep_lumen_labels = false;  // as the daemon runs it
  if (const char* r = std::getenv("EVAL_CLEANUP")) config.threshold.cleanup_radius_px = std::atoi(r);
  pipeline::SectionPipeline pipe(config);

  std::vector<double> errors, dice, porosity_error, cont_reg, cont_unreg, total_ms, stage_ms[7];
  std::vector<int> flagged_with_defect, flagged_clean, missed_defect;
  int ok = 0, low = 0, failed = 0, defect_sections = 0, repeated = 0, repeated_flagged = 0;
  const sim::SectionConditions first = planner.at(0);
  const Affine2 ref_from_specimen = first.specimen_to_image(w, h);
  double last_error = 0;
  // The stack's porosity: wall pixels over compared pixels, summed over the sections.
  double stack_true_wall = 0, stack_found_wall = 0, stack_compared = 0;
  for (int k = 0; k < sections; ++k) {
    const sim::SectionConditions c = planner.at(k);
    sim::RenderedSection shot;
    sim::RenderOptions options;
    options.noise_seed = static_cast<std::uint64_t>(k) + 1000;
    renderer.render(c, settings, options, &shot);
    if (const char* dump = std::getenv("EVAL_DUMP"); dump != nullptr && std::atoi(dump) == k)
      (void)pipeline::write_png("/tmp/eval_dump_" + std::to_string(k) + ".png", shot.rgb);
    Result<pipeline::SectionResult> r = pipe.push(pipeline::as_mat(shot.rgb), "slide " + std::to_string(k));
    if (!r.is_ok()) {
      std::fprintf(stderr, "%s\n", r.status().to_string().c_str());
      return 1;
    }
    const Affine2 truth = ref_from_specimen * shot.specimen_to_image.inverse();
    const double err = mean_corner_distance(r->to_reference, truth, w, h);
    errors.push_back(err);
    last_error = err;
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
    }

    // True labels of this section's z, drawn in the reference frame.
    sim::SectionConditions in_ref = first;
    in_ref.z_um = c.z_um;
    in_ref.defects.clear();
    sim::RenderedSection truth_ref;
    sim::RenderOptions quiet;
    quiet.noise = false;
    renderer.render(in_ref, settings, quiet, &truth_ref);
    // Where this section's image covered the reference frame, outside defects.
    cv::Mat valid(h, w, CV_8U, cv::Scalar(255)), defects_ref;
    cv::Mat covered;
    const cv::Matx23d m(truth.m[0][0], truth.m[0][1], truth.m[0][2], truth.m[1][0], truth.m[1][1], truth.m[1][2]);
    cv::warpAffine(valid, covered, m, cv::Size(w, h), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    cv::erode(covered, covered, cv::Mat(), cv::Point(-1, -1), 3);
    cv::warpAffine(pipeline::as_mat(shot.defect_mask), defects_ref, m, cv::Size(w, h), cv::INTER_NEAREST,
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
    const double parts[7] = {st.normalise_ms, st.inspect_ms, st.threshold_ms, st.register_ms, st.segment_ms, st.label_ms, st.append_ms};
    for (int i = 0; i < 7; ++i) stage_ms[i].push_back(parts[i]);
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
    if (std::getenv("EVAL_VERBOSE") != nullptr || k % 10 == 0 || err > 2)
      std::fprintf(stderr, "section %3d  error %.3f px  confidence %.3f  %.1f ms (register %.1f)  %s %s\n", k, err,
                   r->confidence, r->timings.total_ms(), r->timings.register_ms, pipeline::verdict_name(r->verdict),
                   r->note.c_str());
  }

  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / static_cast<double>(v.size());
  };
  const char* names[7] = {"normalise", "inspect", "threshold", "register", "segment", "label", "append"};
  char buf[4096];
  int len = std::snprintf(
      buf, sizeof buf,
      "{\n  \"species\": \"%s\", \"sections\": %d, \"seed\": %llu,\n"
      "  \"registration_error_px\": {\"median\": %.4f, \"p99\": %.4f, \"max\": %.4f, \"last\": %.4f,"
      " \"over_5px\": %d},\n"
      "  \"dice_wall\": {\"mean\": %.4f, \"min\": %.4f},\n"
      "  \"porosity_error_points\": {\"mean\": %.3f, \"max\": %.3f, \"stack\": %.3f, \"stack_true_porosity\": %.4f},\n"
      "  \"continuity\": {\"registered\": %.4f, \"unregistered\": %.4f},\n"
      "  \"verdicts\": {\"ok\": %d, \"low_confidence\": %d, \"failed\": %d},\n"
      "  \"defects\": {\"sections_with_tear_fold_or_bubble\": %d, \"flagged\": %zu, \"missed\": %zu,"
      " \"clean_sections_flagged\": %zu, \"repeated\": %d, \"repeated_flagged\": %d},\n"
      "  \"time_ms\": {\"median\": %.2f, \"p95\": %.2f",
      sim::species_name(*species), sections, static_cast<unsigned long long>(seed), quantile(errors, 0.5),
      quantile(errors, 0.99), quantile(errors, 1.0), last_error,
      static_cast<int>(std::count_if(errors.begin(), errors.end(), [](double e) { return e > 5; })), mean(dice),
      dice.empty() ? NAN : *std::min_element(dice.begin(), dice.end()), mean(porosity_error),
      porosity_error.empty() ? NAN : *std::max_element(porosity_error.begin(), porosity_error.end()),
      stack_compared > 0 ? 100.0 * std::fabs(stack_true_wall - stack_found_wall) / stack_compared : NAN,
      stack_compared > 0 ? 1.0 - stack_true_wall / stack_compared : NAN, mean(cont_reg),
      mean(cont_unreg), ok, low, failed, defect_sections, flagged_with_defect.size(), missed_defect.size(),
      flagged_clean.size(), repeated, repeated_flagged, quantile(total_ms, 0.5), quantile(total_ms, 0.95));
  for (int i = 0; i < 7; ++i)
    len += std::snprintf(buf + len, sizeof buf - static_cast<std::size_t>(len), ", \"%s_median\": %.2f", names[i],
                         quantile(stage_ms[i], 0.5));
  len += std::snprintf(buf + len, sizeof buf - static_cast<std::size_t>(len), "},\n  \"volume_bytes\": %zu\n}\n",
                       pipe.volume()->bytes());
  std::fputs(buf, stdout);
  if (argc > 4) std::ofstream(argv[4]) << buf;
  return 0;
}
