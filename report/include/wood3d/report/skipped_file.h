// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// An input a run passed over (`process --skip-bad`), as its report lists it.

#include <string>

namespace wood3d::report {

struct SkippedFile {
  std::string file;    // name in the input directory
  std::string reason;  // the error that made it skipped
};

}  // namespace wood3d::report
