// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d process`: a directory of section images (a simulated session, or a
// real one) through pipeline::SectionPipeline, into
//   OUT/registered/NNNN.png   each section warped into the reference frame (RGB)
//   OUT/masks/NNNN.png        its segmentation in the reference frame and ROI, 255 = wall
//   OUT/transforms.json       per section its map input pixels -> reference pixels
//   OUT/volume.nrrd           the label volume (0 lumen, 1 wall), spacing in µm
//   OUT/report.json           per-section numbers and timings, a summary, skipped files
//   OUT/preview/              PNGs to look at: overlays before/after registration,
//                             lumen contours, confidence and threshold over the stack
// NNNN is the push index (0000, 0001, ...): skipped files take no number.
// OUT appears complete or not at all, and an existing OUT is only replaced
// with `force`. SIGINT/SIGTERM stop the run between sections and leave no OUT.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/report/skipped_file.h"

namespace wood3d::cli {

struct ProcessOptions {
  std::filesystem::path input;
  std::filesystem::path output;
  bool force = false;      // replace an existing OUT
  bool skip_bad = false;   // skip unreadable files and size mismatches (recorded in the report) instead of failing
  // Images declaring more pixels are refused (skipped with skip_bad) before they are decoded.
  std::uint64_t max_pixels = pipeline::kDefaultMaxImagePixels;
  pipeline::PipelineConfig pipeline{};
  // --elastic global: a first pass registers the whole stack, the stack's
  // shape is the mean over all its sections (pipeline::global_fields), and
  // the second pass resamples every section through its re-centred map.
  bool elastic_global = false;
  bool progress = false;   // a progress bar on stderr
  // Called after each section is written with (sections done, files listed).
  // A seam for tests (and a GUI later); it may raise SIGINT.
  std::function<void(int, int)> on_section;
};

using report::SkippedFile;

// What a finished run did, for the caller's one-line message.
struct ProcessSummary {
  int sections = 0;  // pushed
  int ok = 0, low_confidence = 0, failed = 0;
  std::vector<SkippedFile> skipped;
  int volume_width = 0, volume_height = 0, volume_depth = 0;
};

// "x,y,w,h" in reference pixels (w, h > 0; x, y >= 0).
Result<pipeline::Roi> parse_roi(const std::string& text);
// "sx,sy,sz" in µm, all positive: the input pixel size and the section thickness.
Result<pipeline::Spacing> parse_spacing(const std::string& text);

// The command line as typed, before it is checked.
struct ProcessArgs {
  ProcessOptions options;  // the pipeline's modes and the ROI come from the text below
  std::string colour = "stain", threshold = "otsu", motion = "affine", deformation = "elastic", elastic = "incremental";
  std::string roi, spacing;             // empty: the whole frame, the default spacing
  std::optional<double> th1, th2, k;    // the binary filter's settings, when given
  bool no_prefilter = false;
};

// The options the arguments give, or the error that names the argument.
Result<ProcessOptions> process_options(const ProcessArgs& args);

Status run_process(const ProcessOptions& options, ProcessSummary* summary = nullptr);

}  // namespace wood3d::cli
