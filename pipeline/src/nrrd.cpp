// SPDX-License-Identifier: AGPL-3.0-or-later
// Writing NRRD 0004 with an attached header and raw uint8 data (the format
// is defined at teem.sourceforge.net/nrrd/format.html); nrrd_reader.cpp
// reads it and what other tools write.

#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include "wood3d/base/file_util.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::pipeline {
namespace {

std::string number(double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

// A provenance line must stay one comment line, whatever the caller put in it.
std::string one_line(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  return s;
}

}  // namespace

Status write_nrrd(const std::filesystem::path& path, const Volume& volume, const NrrdProvenance& provenance) {
  if (volume.depth() == 0 || volume.width() <= 0 || volume.height() <= 0)
    return failed_precondition(path.string() + ": the volume is empty; NRRD sizes must be at least 1");
  const Spacing& s = volume.spacing();
  for (double v : {s.x_um, s.y_um, s.z_um})
    if (!std::isfinite(v) || v <= 0)
      return invalid_argument(path.string() + ": voxel spacing must be positive, got " + number(s.x_um) + ", " +
                              number(s.y_um) + ", " + number(s.z_um) + " um");
  std::string h = "NRRD0004\n";
  h += "# wood3d label volume: 0 = lumen or void, 1 = cell wall; x fastest, then y, then z (section)\n";
  for (const auto& [key, value] : provenance.fields) h += "# " + one_line(key) + ": " + one_line(value) + "\n";
  h += "type: uint8\n";
  h += "dimension: 3\n";
  h += "space dimension: 3\n";
  h += "sizes: " + std::to_string(volume.width()) + " " + std::to_string(volume.height()) + " " +
       std::to_string(volume.depth()) + "\n";
  h += "space directions: (" + number(s.x_um) + ",0,0) (0," + number(s.y_um) + ",0) (0,0," + number(s.z_um) + ")\n";
  h += "space units: \"um\" \"um\" \"um\"\n";
  h += "space origin: (0,0,0)\n";
  h += "kinds: domain domain domain\n";
  h += "encoding: raw\n";
  h += "endian: little\n";
  h += "\n";
  // Header and one piece per slice: no second copy of the volume.
  std::vector<std::span<const std::uint8_t>> parts;
  parts.reserve(static_cast<std::size_t>(volume.depth()) + 1);
  parts.emplace_back(reinterpret_cast<const std::uint8_t*>(h.data()), h.size());
  for (int z = 0; z < volume.depth(); ++z) parts.emplace_back(volume.slice(z).data(), volume.slice(z).size());
  return write_parts_atomically(path, parts);
}

}  // namespace wood3d::pipeline
