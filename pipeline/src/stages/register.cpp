// SPDX-License-Identifier: AGPL-3.0-or-later
// The register stage of SectionPipeline: the affine match with the previous
// good section and the keyframe, the elastic field against the window of
// last good sections, and the verdicts that need the map.
#include "stages/register.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "stages/pipeline_state.h"
#include "stages/stage_support.h"

namespace wood3d::pipeline {

using stages::Clock;
using stages::fixed;
using stages::ms_since;

bool stages::plausible_motion(const Affine2& a, cv::Size size) {
  const double sx = std::hypot(a.m[0][0], a.m[1][0]), sy = std::hypot(a.m[0][1], a.m[1][1]);
  const double angle = std::atan2(a.m[1][0], a.m[0][0]) * 180.0 / 3.141592653589793;
  return sx > 0.9 && sx < 1.1 && sy > 0.9 && sy < 1.1 && std::fabs(angle) < 10 &&
         std::fabs(a.m[0][2]) < 0.5 * size.width + 200 && std::fabs(a.m[1][2]) < 0.5 * size.height + 200;
}

// The register stage as process() runs it: the registration image (not on
// a replay: its map is given), the map, and the resampling tables for it.
// The elastic stage and its window work in 8 bits (a density of 1.5, the
// registration image's cap, as 255): that image is returned, for
// keep_as_template(). Sets register_ms (preparing the image and the affine
// part) and elastic_ms (the rest) from `t`.
cv::Mat SectionPipeline::align(const cv::Mat& density, const cv::Mat& prefiltered, SectionResult& out,
                               std::chrono::steady_clock::time_point& t) {
  State& s = *state_;
  cv::Mat reg, reg8;
  if (given_ == nullptr) {
    reg = registration_image(config_.prefilter ? prefiltered : density, config_.prefilter);
    reg8 = reg;
    if (reg.depth() != CV_8U) reg.convertTo(reg8, CV_8U, 255.0 / 1.5);
  }
  const double prepared_ms = ms_since(t);
  register_section(reg, reg8, out);
  s.resample.set(out, s.size);
  out.timings.elastic_ms = ms_since(t) - out.timings.register_ms;
  out.timings.register_ms += prepared_ms;
  return reg8;
}

// Registration (affine, elastic) and the verdicts that need the map; on a
// replay, the given map and verdict.
// Times the affine part into out.timings.register_ms.
void SectionPipeline::register_section(const cv::Mat& reg, const cv::Mat& reg8, SectionResult& out) {
  State& s = *state_;
  auto t = Clock::now();
  if (given_ != nullptr) {
    out.to_reference = given_->to_reference;
    out.field = given_->field;
    out.field_stats = given_->field_stats;
    out.relative_field = given_->relative_field;
    out.affine_confidence = given_->affine_confidence;
    out.confidence = given_->confidence;
    out.verdict = given_->verdict;
    out.note = given_->note;
    out.timings.register_ms = ms_since(t);
    return;
  }
  // Built before matching: most sections become the next template, and
  // the match reuses its image levels.
  auto self = std::make_shared<RegistrationTemplate>(reg, config_.motion);
  if (s.pushed == 0) {
    out.to_reference = Affine2::identity();
    out.confidence = out.affine_confidence = 1.0;
  } else {
    register_affine(*self, out);
  }
  s.candidate = std::move(self);
  out.timings.register_ms = ms_since(t);
  register_elastic(reg8, out);
  if (s.pushed > 0) judge(out);
}


// The affine stage: a match with the previous good section, checked against
// the keyframe; the verdict of a failed or doubtful match.
void SectionPipeline::register_affine(const RegistrationTemplate& self, SectionResult& out) {
  State& s = *state_;
  const Registration to_prev = s.previous->align(self);
  const Affine2 chained = s.previous_to_ref * to_prev.moving_to_fixed;
  // Match the keyframe too, starting from the chained estimate: the
  // keyframe path has no error accumulated since the keyframe.
  const Registration to_key = s.keyframe->refine(self, s.keyframe_to_ref.inverse() * chained);
  // The keyframe's match is taken whenever it is trustworthy and agrees
  // with the chain to within a couple of pixels; its correlation is
  // naturally lower (the wood changes along the fibre), so it is not
  // compared with the previous section's.
  const Affine2 via_key = s.keyframe_to_ref * to_key.moving_to_fixed;
  if (to_key.confidence >= config_.failed_confidence && mean_corner_distance(via_key, chained, s.size.width, s.size.height) < 2.0) {
    out.to_reference = via_key;
    out.confidence = std::max(to_key.confidence, to_prev.confidence);
  } else {
    out.to_reference = chained;
    out.confidence = to_prev.confidence;
    out.note = "matched the previous section only";
  }
  out.affine_confidence = out.confidence;
  // With the elastic stage to come, a weak affine match is not yet a failed
  // one: a distorted section matches well only with its field (judge()).
  const bool weak = config_.elastic.mode == Deformation::kNone && out.confidence < config_.failed_confidence;
  if (!stages::plausible_motion(out.to_reference.inverse() * s.previous_to_ref, s.size) || weak) {
    out.verdict = Verdict::kFailed;
    out.note = "no reliable match with section " + std::string(to_prev.converged ? "(converged)" : "(did not converge)") +
               "; kept with the transform of the last good section";
    out.to_reference = s.previous_to_ref;
  }
}

// The elastic stage, against the window of last good sections. The
// confidence of the whole map replaces the affine one: a sound section that
// the knife compressed or the mounting waved matches well only now.
void SectionPipeline::register_elastic(const cv::Mat& reg, SectionResult& out) {
  State& s = *state_;
  const ElasticConfig& e = config_.elastic;
  if (e.mode == Deformation::kNone || out.verdict == Verdict::kFailed || s.window.empty()) return;
  s.window.mean(&s.window_mean, &s.window_valid);
  if (!s.elastic) s.elastic = std::make_unique<ElasticTemplate>(ElasticParams{e.grid_spacing_px, e.regularisation});
  ElasticTemplate& tmpl = *s.elastic;
  tmpl.reset(s.window_mean, s.window_valid);
  ElasticFit fit = fit_field(reg, out.to_reference);
  if (!fit.plausible) {
    // The affine match with the previous section can lock a cell off where
    // a distortion bends the section; matched afresh against the window
    // (the mean the field is fitted to), it usually does not.
    cv::Mat mean8;
    s.window_mean.convertTo(mean8, CV_8U, 255.0);
    const RegistrationTemplate window(mean8, config_.motion);
    RegistrationLimits limits;
    limits.scales = {0.94, 0.97, 1.0, 1.03, 1.06};  // the knife compresses sections by 0-8 %
    const Registration again = window.align(reg, limits);
    if (stages::plausible_motion(again.moving_to_fixed.inverse() * s.previous_to_ref, s.size)) {
      ElasticFit second = fit_field(reg, again.moving_to_fixed);
      if (second.plausible) fit = std::move(second);
    }
  }
  // Where the affine alone matches as a sound section does and the field
  // explains little more, the field is fit noise and the anatomy's change
  // along the fibre, not a distortion: the section keeps the window's
  // shape (a zero fit) and the affine stage's matrix (the field's affine
  // part follows the same noise). Otherwise every such field would move the
  // window, and the next fits would follow it.
  // "As a sound section does": undistorted sections match their affine
  // alone with NCC 0.8-0.94 (0.7 with a bubble), distorted ones with
  // 0.06-0.55 (spruce and walnut seeds 1 and 2).
  constexpr double kAffineMatches = 0.7;
  const double gain = field_gain(fit.confidence, fit.field_free_confidence);
  if (fit.plausible && fit.field_free_confidence >= kAffineMatches && gain < e.min_field_gain) {
    fit.field = DisplacementField(fit.field.width(), fit.field.height(), fit.field.spacing());
    fit.confidence = fit.field_free_confidence;
    if (const double stage = tmpl.confidence(out.to_reference, DisplacementField()); stage >= kAffineMatches)
      fit.affine = out.to_reference, fit.confidence = stage;
  }
  // The field the section is given: its distortion less the stack's mean
  // one (StackShape); it must not fold either.
  DisplacementField relative, given;
  FieldStats given_stats;
  if (fit.plausible) {
    relative = s.shape.relative(fit.field);
    given = s.shape.centred(relative);
    given_stats = given.stats();
    if (given_stats.min_jacobian <= 0) fit.stats = given_stats, fit.plausible = false;
  }
  if (!fit.plausible) {
    out.verdict = Verdict::kLowConfidence;
    out.note = fit.stats.min_jacobian <= 0
                   ? "the section's field folds (least Jacobian " + fixed(fit.stats.min_jacobian, 2) + "): left affine"
                   : "a distortion of " + fixed(fit.stats.max_px, 1) + " px beyond the affine (plausible: up to " +
                         fixed(e.max_displacement_px, 1) + "): left affine";
    return;
  }
  out.to_reference = fit.affine;
  out.relative_field = std::move(relative);
  out.field = std::move(given);
  out.field_stats = given_stats;
  out.confidence = fit.confidence;
  out.field_free_confidence = fit.field_free_confidence;
  out.field_gain = gain;
}

// One elastic fit from an affine estimate. The matrix becomes the best
// affine of the whole map, and the limit applies to what no affine holds
// (not to what the affine stage missed).
SectionPipeline::ElasticFit SectionPipeline::fit_field(const cv::Mat& reg, const Affine2& to_reference) {
  ElasticResult r = state_->elastic->estimate(reg, to_reference);
  ElasticFit fit;
  fit.affine = to_reference;
  r.field.absorb_affine(&fit.affine);
  fit.stats = r.field.stats();
  fit.plausible = fit.stats.min_jacobian > 0 && fit.stats.max_px <= config_.elastic.max_displacement_px;
  fit.field = std::move(r.field);
  fit.confidence = r.confidence;
  fit.field_free_confidence = state_->elastic->confidence(fit.affine, DisplacementField());
  return fit;
}

// Verdicts that need the registered section: a weak match, the same slide
// imaged again, a bubble, dust or a fold.
void SectionPipeline::judge(SectionResult& out) {
  State& s = *state_;
  if (out.verdict != Verdict::kOk) return;
  if (out.confidence < config_.failed_confidence) {
    out.verdict = Verdict::kFailed;
    out.note = "no reliable match after the elastic stage (confidence " + fixed(out.confidence, 2) +
               "); kept with the transform of the last good section";
    out.to_reference = s.previous_to_ref;
    out.field = DisplacementField();
    out.relative_field = DisplacementField();  // nor does the global pass give it one
    out.field_stats = {};
    return;
  }
  if (out.confidence < config_.low_confidence) {
    out.verdict = Verdict::kLowConfidence;
    out.note = "weak match";
    return;
  }
  if (config_.unmoved_px > 0) {
    const double moved = mean_corner_distance(out.to_reference, s.previous_to_ref, s.size.width, s.size.height);
    if (moved < config_.unmoved_px) {
      out.verdict = Verdict::kLowConfidence;
      out.note = "moved " + fixed(moved, 2) + " px against the previous section: the same slide imaged again?";
      return;
    }
  }
  // Dust, a bubble or a fold on the section: registered and kept, but it
  // must not become the template the next section is matched against.
  std::vector<Anomaly> serious;
  for (const Anomaly& a : out.anomalies)
    if (a.serious) serious.push_back(a);
  if (!serious.empty()) {
    out.verdict = Verdict::kLowConfidence;
    out.note = "not stained wood: " + AnomalyDetector::describe(serious) + " (a bubble, dust or a fold?)";
  }
}

}  // namespace wood3d::pipeline
