// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A label NRRD's header alone (the data is not read): for a caller that
// needs the spacing, the sizes or the provenance of a volume it does not load.

#include <filesystem>

#include "wood3d/base/status.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::pipeline {

struct NrrdHeader {
  Spacing spacing;
  long long width = 0, height = 0, depth = 0;  // `sizes`
  // Every comment line of the form `# key: value`, in order: what write_nrrd
  // wrote from its NrrdProvenance (keys and values trimmed).
  NrrdProvenance provenance;
  // The value of the first comment `key`, or null.
  const std::string* comment(const std::string& key) const;
};

// The header read_nrrd would accept, checked as it checks it; errors name
// the file and the field.
Result<NrrdHeader> read_nrrd_header(const std::filesystem::path& path);
Result<Spacing> read_nrrd_spacing(const std::filesystem::path& path);  // read_nrrd_header(path)->spacing

}  // namespace wood3d::pipeline
