// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What `wood3d anatomy --input` names, opened as a stack of sections
// (anatomy_command.cpp measures it): a `wood3d process` output or a daemon
// session's pipeline/ folder (masks/NNNN.png, with coverage/NNNN.png beside
// them when the pipeline wrote it), or a label NRRD. Everything about the
// input that can be checked before a section is measured is checked here.

#include <filesystem>
#include <functional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/status.h"

namespace wood3d::cli {

struct Stack {
  std::string kind;  // "process output" | "daemon pipeline" | "label volume"
  std::filesystem::path source;  // what errors name
  double pixel_um = 0;
  double z_um = 0;  // section spacing; 0: unknown (the 3D measures refuse)
  int count = 0;
  // kCoverageFromPipeline: coverage/NNNN.png beside every mask, each of its
  // mask's size (checked on opening); else the void beside a section is
  // guessed from its mask (anatomy::section_coverage).
  std::string coverage;
  std::function<std::string(int)> name;      // of section k, for errors and the CSV
  std::function<Result<cv::Mat>(int)> load;  // CV_8UC1, nonzero = wall
  // CV_8UC1, nonzero = covered, the size of load(k); empty when guessed.
  std::function<Result<cv::Mat>(int)> load_coverage;
};

inline constexpr const char* kCoverageFromPipeline = "pipeline";
inline constexpr const char* kCoverageGuessed = "guessed from the masks";

// A directory (process output or daemon pipeline/) or a .nrrd/.nhdr file.
Result<Stack> open_input(const std::filesystem::path& input);

}  // namespace wood3d::cli
