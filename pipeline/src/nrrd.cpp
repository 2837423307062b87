// SPDX-License-Identifier: AGPL-3.0-or-later
// NRRD 0004 with an attached header and raw uint8 data (the format is
// defined at teem.sourceforge.net/nrrd/format.html). We write one exact form
// and read that form plus the common variations other tools write: the older
// `spacings:` field, `units`, CRLF lines, `line skip` / `byte skip`, unknown
// fields and key:=value pairs (ignored). Compressed or detached data is
// refused with a message that says so.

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

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> words(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

std::optional<double> parse_double(std::string_view s) {
  s = trim(s);
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<long long> parse_int(std::string_view s) {
  s = trim(s);
  long long v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

// The quoted strings of `space units: "um" "um" "um"`; nullopt if malformed.
std::optional<std::vector<std::string>> quoted_list(std::string_view s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (true) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    if (i == s.size()) return out;
    if (s[i] != '"') return std::nullopt;
    const std::size_t close = s.find('"', i + 1);
    if (close == std::string_view::npos) return std::nullopt;
    out.emplace_back(s.substr(i + 1, close - i - 1));
    i = close + 1;
  }
}

// The vectors of `space directions: (a,b,c) (d,e,f) none`; an empty inner
// vector stands for "none". nullopt if malformed.
std::optional<std::vector<std::vector<double>>> vector_list(std::string_view s) {
  std::vector<std::vector<double>> out;
  std::size_t i = 0;
  while (true) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    if (i == s.size()) return out;
    if (s.substr(i, 4) == "none") {
      out.emplace_back();
      i += 4;
      continue;
    }
    if (s[i] != '(') return std::nullopt;
    const std::size_t close = s.find(')', i);
    if (close == std::string_view::npos) return std::nullopt;
    std::string_view inner = s.substr(i + 1, close - i - 1);
    std::vector<double> v;
    while (true) {
      const std::size_t comma = inner.find(',');
      const std::optional<double> x = parse_double(inner.substr(0, comma));
      if (!x) return std::nullopt;
      v.push_back(*x);
      if (comma == std::string_view::npos) break;
      inner.remove_prefix(comma + 1);
    }
    out.push_back(std::move(v));
    i = close + 1;
  }
}

// Micrometres per unit; nullopt for a unit we do not know. An empty unit
// means the writer did not say; wood3d's unit (µm) is assumed.
std::optional<double> micrometres_per(const std::string& unit) {
  const std::string u = lower(unit);
  if (u.empty() || u == "um" || u == "µm" || u == "micron" || u == "microns" || u == "micrometer" ||
      u == "micrometre")
    return 1.0;
  if (u == "nm") return 1e-3;
  if (u == "mm") return 1e3;
  if (u == "cm") return 1e4;
  if (u == "m") return 1e6;
  return std::nullopt;
}

struct Header {
  std::string type;
  std::optional<long long> dimension;
  std::vector<long long> sizes;
  std::string encoding;
  std::optional<std::vector<std::vector<double>>> directions;
  std::optional<std::vector<double>> spacings;
  std::vector<std::string> units;  // from `space units` or `units`
  long long line_skip = 0, byte_skip = 0;
};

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

Result<Volume> read_nrrd(const std::filesystem::path& path) {
  Result<std::string> file = read_file(path);
  if (!file.is_ok()) return file.status();
  const std::string_view bytes = *file;
  const std::string name = path.string();
  auto corrupt = [&](const std::string& why) { return Status(ErrorCode::kCorrupt, name + ": " + why); };
  auto bad_field = [&](std::string_view field, std::string_view value, const std::string& want) {
    return corrupt("field '" + std::string(field) + "': " + want + ", got '" + std::string(value) + "'");
  };

  if (bytes.substr(0, 7) != "NRRD000" || bytes.size() < 8 || bytes[7] < '1' || bytes[7] > '9')
    return corrupt("not a NRRD file (it does not start with the magic NRRD000N)");

  // Header: one field per line up to the first empty line.
  Header hd;
  std::size_t pos = bytes.find('\n');
  if (pos == std::string_view::npos) return corrupt("header ends after the magic line");
  ++pos;
  bool ended = false;
  while (pos < bytes.size()) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) {
      ended = true;
      break;
    }
    if (line.front() == '#') continue;
    if (line.find(":=") != std::string_view::npos) continue;  // key/value pair: not ours to interpret
    const std::size_t colon = line.find(": ");
    if (colon == std::string_view::npos)
      return corrupt("header line '" + std::string(line) + "' is neither a field ('name: value') nor a comment");
    const std::string field = lower(trim(line.substr(0, colon)));
    const std::string_view value = trim(line.substr(colon + 2));
    if (field == "type") {
      hd.type = lower(value);
    } else if (field == "dimension") {
      hd.dimension = parse_int(value);
      if (!hd.dimension) return bad_field(field, value, "expected an integer");
    } else if (field == "sizes") {
      for (std::string_view w : words(value)) {
        const std::optional<long long> n = parse_int(w);
        if (!n || *n < 1 || *n > std::numeric_limits<int>::max())
          return bad_field(field, value, "expected positive integers");
        hd.sizes.push_back(*n);
      }
    } else if (field == "encoding") {
      hd.encoding = lower(value);
    } else if (field == "space directions") {
      hd.directions = vector_list(value);
      if (!hd.directions) return bad_field(field, value, "expected vectors like (0.47,0,0)");
    } else if (field == "spacings") {
      std::vector<double> v;
      for (std::string_view w : words(value)) {
        const std::optional<double> x = parse_double(w);
        if (!x) return bad_field(field, value, "expected numbers");
        v.push_back(*x);
      }
      hd.spacings = std::move(v);
    } else if (field == "space units" || field == "units") {
      std::optional<std::vector<std::string>> u = quoted_list(value);
      if (!u) return bad_field(field, value, "expected quoted strings like \"um\"");
      hd.units = std::move(*u);
    } else if (field == "line skip" || field == "lineskip") {
      const std::optional<long long> n = parse_int(value);
      if (!n || *n < 0) return bad_field(field, value, "expected a non-negative integer");
      hd.line_skip = *n;
    } else if (field == "byte skip" || field == "byteskip") {
      const std::optional<long long> n = parse_int(value);
      if (!n || *n < -1) return bad_field(field, value, "expected a non-negative integer or -1");
      hd.byte_skip = *n;
    } else if (field == "data file" || field == "datafile") {
      return corrupt("field 'data file': detached data is not supported; keep header and data in one .nrrd");
    } else if (field == "space dimension") {
      const std::optional<long long> n = parse_int(value);
      if (!n || *n != 3) return bad_field(field, value, "expected 3");
    }
    // Everything else (space, space origin, kinds, content, endian, ...) does
    // not change how uint8 voxels are laid out or how far apart they are.
  }
  if (!ended) return corrupt("header never ends: no empty line before the data (truncated file?)");

  if (hd.type.empty()) return corrupt("field 'type' is missing");
  if (hd.type != "uint8" && hd.type != "uchar" && hd.type != "unsigned char" && hd.type != "uint8_t")
    return bad_field("type", hd.type, "only uint8 is supported");
  if (!hd.dimension) return corrupt("field 'dimension' is missing");
  if (*hd.dimension != 3) return bad_field("dimension", std::to_string(*hd.dimension), "only 3 is supported");
  if (hd.sizes.empty()) return corrupt("field 'sizes' is missing");
  if (hd.sizes.size() != 3)
    return corrupt("field 'sizes': expected 3 sizes for dimension 3, got " + std::to_string(hd.sizes.size()));
  if (hd.encoding.empty()) return corrupt("field 'encoding' is missing");
  if (hd.encoding != "raw") return bad_field("encoding", hd.encoding, "only raw is supported");

  // Spacing in µm, from the axis vectors (their lengths) or the old spacings.
  std::array<double, 3> spacing{};
  if (hd.directions) {
    if (hd.directions->size() != 3)
      return corrupt("field 'space directions': expected 3 vectors, got " + std::to_string(hd.directions->size()));
    for (std::size_t a = 0; a < 3; ++a) {
      const std::vector<double>& v = (*hd.directions)[a];
      if (v.size() != 3) return corrupt("field 'space directions': axis " + std::to_string(a) + " is not a 3-vector");
      spacing[a] = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
  } else if (hd.spacings) {
    if (hd.spacings->size() != 3)
      return corrupt("field 'spacings': expected 3 numbers, got " + std::to_string(hd.spacings->size()));
    for (std::size_t a = 0; a < 3; ++a) spacing[a] = (*hd.spacings)[a];
  } else {
    return corrupt("no voxel spacing: neither 'space directions' nor 'spacings' is given");
  }
  for (std::size_t a = 0; a < 3; ++a)
    if (!std::isfinite(spacing[a]) || spacing[a] <= 0)
      return corrupt(std::string(hd.directions ? "field 'space directions'" : "field 'spacings'") + ": axis " +
                     std::to_string(a) + " has no positive finite spacing");
  if (!hd.units.empty() && hd.units.size() != 3)
    return corrupt("field 'space units': expected 3 units, got " + std::to_string(hd.units.size()));
  for (std::size_t a = 0; a < hd.units.size(); ++a) {
    const std::optional<double> f = micrometres_per(hd.units[a]);
    if (!f) return bad_field("space units", hd.units[a], "expected a length unit (um, nm, mm, cm, m)");
    spacing[a] *= *f;
  }

  // The data: after the blank line, minus any skipped lines and bytes.
  for (long long i = 0; i < hd.line_skip; ++i) {
    const std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) return corrupt("field 'line skip': the file has fewer lines than it skips");
    pos = eol + 1;
  }
  const std::size_t w = static_cast<std::size_t>(hd.sizes[0]), h = static_cast<std::size_t>(hd.sizes[1]),
                    d = static_cast<std::size_t>(hd.sizes[2]);
  if (w * h > bytes.size() || (w * h) * d > bytes.size())  // also rules out overflow (each size < 2^31)
    return corrupt("data is truncated: the file has " + std::to_string(bytes.size()) + " bytes, sizes " +
                   std::to_string(w) + " " + std::to_string(h) + " " + std::to_string(d) + " need " +
                   std::to_string(w * h * d) + " bytes of data");
  const std::size_t need = w * h * d;
  if (hd.byte_skip == -1) {
    if (bytes.size() - pos < need)
      return corrupt("data is truncated: " + std::to_string(bytes.size() - pos) + " bytes after the header, sizes need " +
                     std::to_string(need));
    pos = bytes.size() - need;
  } else {
    pos += static_cast<std::size_t>(hd.byte_skip);
    const std::size_t have = pos <= bytes.size() ? bytes.size() - pos : 0;
    if (have < need)
      return corrupt("data is truncated: " + std::to_string(have) + " bytes after the header, sizes " +
                     std::to_string(w) + " " + std::to_string(h) + " " + std::to_string(d) + " need " +
                     std::to_string(need));
    if (have > need)
      return corrupt(std::to_string(have) + " bytes after the header, but sizes " + std::to_string(w) + " " +
                     std::to_string(h) + " " + std::to_string(d) + " need " + std::to_string(need) +
                     " (wrong sizes or trailing data)");
  }

  Volume volume(static_cast<int>(w), static_cast<int>(h), Spacing{spacing[0], spacing[1], spacing[2]});
  try {
    for (std::size_t z = 0; z < d; ++z) {
      const cv::Mat slice(static_cast<int>(h), static_cast<int>(w), CV_8UC1,
                          const_cast<char*>(bytes.data() + pos + z * w * h));
      WOOD3D_RETURN_IF_ERROR(volume.append(slice));
    }
  } catch (const cv::Exception& e) {
    return corrupt(std::string("cannot take the slices: ") + e.what());
  }
  return volume;
}

}  // namespace wood3d::pipeline
