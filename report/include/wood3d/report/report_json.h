// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// transforms.json and report.json: written by `wood3d process` and, the
// transforms, by the daemon's pipeline worker.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/report/skipped_file.h"

namespace wood3d::report {

// What the run keeps of each section (a few numbers; no images).
struct SectionRecord {
  int index = 0;
  std::string file;
  Affine2 to_reference;
  std::string field_file;           // the displacement field beyond the affine, relative to the output; "": none
  pipeline::FieldStats field_stats;
  double affine_confidence = 0;
  double confidence = 0;
  pipeline::Verdict verdict = pipeline::Verdict::kOk;
  std::string note;
  std::vector<pipeline::Anomaly> anomalies;  // in the section's own pixels
  double threshold = 0, raw_threshold = 0;
  double saturated_share = 0;     // pixels at the white point
  bool threshold_matched = false;  // saturated: cut matched to the last good section
  double porosity = 0;
  double continuity_registered = 0, continuity_unregistered = 0;
  int lumens = 0;
  pipeline::StageTimings timings;
  double read_ms = 0, write_ms = 0;  // the command's own I/O around the pipeline
};

struct VolumeFacts {
  int width = 0, height = 0, depth = 0;
  std::size_t bytes = 0;       // voxels, one byte each
  std::size_t file_bytes = 0;  // volume.nrrd with its header
  pipeline::Spacing spacing{};
};

struct RunFacts {
  std::filesystem::path input, output;
  const pipeline::PipelineConfig* config = nullptr;
  const std::vector<SectionRecord>* sections = nullptr;
  const std::vector<SkippedFile>* skipped = nullptr;
  VolumeFacts volume;
  double wall_time_s = 0;
  bool elastic_global = false;  // process --elastic global
};

const char* threshold_method_name(pipeline::ThresholdMethod m);
const char* colour_mode_name(pipeline::ColourMode m);

// Statistics of the summary. Median: middle value (mean of the two middle
// ones for an even count); p95: nearest rank. NaN for no values.
double median(std::vector<double> values);
double percentile_nearest_rank(std::vector<double> values, double p);

// {"reference": 0, "field_format", "sections": [{"index", "file", "matrix", "field", "confidence", "verdict"}]}
// What a run keeps of a pipeline result: index and file as the caller
// names them; the command's own read and write times stay 0.
SectionRecord section_record(const pipeline::SectionResult& r, int index, std::string file);

nlohmann::ordered_json transforms_json(const std::vector<SectionRecord>& sections);
nlohmann::ordered_json report_json(const RunFacts& run);

}  // namespace wood3d::report
