// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Which files of an input directory are sections, and in what order.
// Sections are the regular files (symbolic links followed) whose extension is
// png, tif, tiff, jpg, jpeg or bmp in any case; hidden files (".name", e.g.
// macOS "._0001.png" resource forks), other files (manifest.json) and
// subdirectories (a simulated session's truth/) are not sections. The order
// is natural: digit runs compare as numbers, so 2.png < 10.png.

#include <filesystem>
#include <string_view>
#include <vector>

#include "wood3d/base/status.h"

namespace wood3d::cli {

// Natural order: runs of digits by value (leading zeros ignored), other
// characters case-insensitively; names equal under that compare byte-wise, so
// the order is total and the same on every machine.
bool natural_less(std::string_view a, std::string_view b);

// True for a name that would be taken as a section image.
bool is_section_image_name(std::string_view file_name);

// The section images of `dir` in natural order. A missing directory, a
// non-directory or a directory without any section image is an error naming it.
Result<std::vector<std::filesystem::path>> list_section_images(const std::filesystem::path& dir);

}  // namespace wood3d::cli
