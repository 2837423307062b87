// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What `wood3d anatomy --input` names, opened as a stack of sections
// (anatomy_command.cpp measures it): a `wood3d process` output or a daemon
// session's pipeline/ folder (masks/NNNN.png, with coverage/NNNN.png beside
// them when the pipeline wrote it), or a label NRRD. Everything about the
// input that can be checked before a section is measured is checked here.
//
// A daemon session's pipeline/ has a hole in its masks for every cut that
// was never imaged; its volume.nrrd names them (header comment
// `cut_not_imaged`) and repeats the slice before each one. Those holes, and
// only those, are accepted: the stack runs from the first mask to the last,
// a declared hole inside it a section not imaged (no mask; the measures
// repeat the slice before, as the volume does), the declared ones before
// the first mask left out.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/status.h"

namespace wood3d::cli {

struct Stack {
  std::string kind;  // "process output" | "daemon pipeline" | "label volume"
  std::filesystem::path source;  // what errors name
  double pixel_um = 0;
  double z_um = 0;  // section spacing; 0: unknown (the 3D measures refuse)
  int count = 0;  // sections, the not imaged ones among them
  // kCoverageFromPipeline: coverage/NNNN.png beside every mask, each of its
  // mask's size (checked on opening); else the void beside a section is
  // guessed from its mask (anatomy::section_coverage).
  std::string coverage;
  std::function<std::string(int)> name;      // of section k, for errors and the CSV
  std::function<Result<cv::Mat>(int)> load;  // CV_8UC1, nonzero = wall
  // CV_8UC1, nonzero = covered, the size of load(k); empty when guessed.
  std::function<Result<cv::Mat>(int)> load_coverage;
  // Section k was cut but not imaged when imaged[k] is false (then neither
  // load nor load_coverage may be called for it; section 0 is always
  // imaged); empty: every section was.
  std::vector<bool> imaged;
  // Every section the input declares not imaged ("0003"), those before the
  // first image too.
  std::vector<std::string> not_imaged;
  bool is_imaged(int k) const { return imaged.empty() || imaged[static_cast<std::size_t>(k)]; }
};

inline constexpr const char* kCoverageFromPipeline = "pipeline";
inline constexpr const char* kCoverageGuessed = "guessed from the masks";

// A directory (process output or daemon pipeline/) or a .nrrd/.nhdr file.
Result<Stack> open_input(const std::filesystem::path& input);

}  // namespace wood3d::cli
