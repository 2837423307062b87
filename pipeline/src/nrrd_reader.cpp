// SPDX-License-Identifier: AGPL-3.0-or-later
// Reading NRRD label volumes (teem.sourceforge.net/nrrd/format.html) as the
// tools around wood3d write them: what write_nrrd writes, 3D Slicer's gzip
// default and its `space directions`, teem's `unu` (raw, gzip, bzip2,
// detached `.nhdr` headers, `line skip` / `byte skip`), the older `spacings:`
// field, `units`, CRLF lines; uint8, int8, uint16 and int16 voxels of either
// endianness. Unknown fields and key:=value pairs are ignored. The data is
// decoded one slice at a time into the volume, so that memory is the
// volume's own, and its size is checked against the caller's limit before
// anything is allocated. Why this reader and not teem's libnrrd:
// docs/meshes.md ("Reading volumes").

#include <bzlib.h>
#include <zlib.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "wood3d/base/file_util.h"
#include "wood3d/base/text.h"
#include "wood3d/pipeline/nrrd_spacing.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kMaxHeaderBytes = 1 << 20;

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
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

template <typename T>
std::optional<T> parse_number(std::string_view s) {
  s = trim(s);
  T v{};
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
      const std::optional<double> x = parse_number<double>(inner.substr(0, comma));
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
  if (u.empty() || u == "um" || u == "µm" || u == "micron" || u == "microns" || u == "micrometer" || u == "micrometre")
    return 1.0;
  if (u == "nm") return 1e-3;
  if (u == "mm") return 1e3;
  if (u == "cm") return 1e4;
  if (u == "m") return 1e6;
  return std::nullopt;
}

std::string gib(double bytes) {
  char text[32];
  if (bytes >= double(1ull << 30)) std::snprintf(text, sizeof text, "%.1f GiB", bytes / double(1ull << 30));
  else if (bytes >= double(1ull << 20)) std::snprintf(text, sizeof text, "%.1f MiB", bytes / double(1ull << 20));
  else std::snprintf(text, sizeof text, "%.1f kB", bytes / 1024.0);
  return text;
}

enum class Encoding { kRaw, kGzip, kBzip2 };

struct Header {
  std::string type;
  int voxel_bytes = 0;
  bool is_signed = false;
  bool big_endian = false;
  std::optional<long long> dimension;
  std::vector<long long> sizes;
  std::string encoding_name;
  Encoding encoding = Encoding::kRaw;
  std::optional<std::vector<std::vector<double>>> directions;
  std::optional<std::vector<double>> spacings;
  std::vector<std::string> units;  // from `space units` or `units`
  long long line_skip = 0, byte_skip = 0;
  std::optional<fs::path> data_file;  // detached data
  std::uint64_t data_offset = 0;      // where the data (or its line skip) starts in the data file
  std::vector<std::pair<std::string, std::string>> comments;  // `# key: value`
};

// The error of a file: "FILE: field 'x': want, got 'v'".
struct Complaint {
  std::string name;
  Status corrupt(const std::string& why) const { return Status(ErrorCode::kCorrupt, name + ": " + why); }
  Status bad_field(std::string_view field, std::string_view value, const std::string& want) const {
    return corrupt("field '" + std::string(field) + "': " + want + ", got '" + std::string(value) + "'");
  }
};

Status set_type(Header& hd, std::string_view value, const Complaint& c) {
  const std::string t = lower(value);
  hd.type = t;
  if (t == "uint8" || t == "uchar" || t == "unsigned char" || t == "uint8_t") hd.voxel_bytes = 1;
  else if (t == "int8" || t == "signed char" || t == "int8_t") hd.voxel_bytes = 1, hd.is_signed = true;
  else if (t == "uint16" || t == "ushort" || t == "unsigned short" || t == "unsigned short int" || t == "uint16_t")
    hd.voxel_bytes = 2;
  else if (t == "int16" || t == "short" || t == "short int" || t == "signed short" || t == "signed short int" || t == "int16_t")
    hd.voxel_bytes = 2, hd.is_signed = true;
  else return c.bad_field("type", value, "expected a label type: uint8, int8, uint16 or int16");
  return Status::ok();
}

Status set_encoding(Header& hd, std::string_view value, const Complaint& c) {
  hd.encoding_name = lower(value);
  if (hd.encoding_name == "raw") hd.encoding = Encoding::kRaw;
  else if (hd.encoding_name == "gzip" || hd.encoding_name == "gz") hd.encoding = Encoding::kGzip;
  else if (hd.encoding_name == "bzip2" || hd.encoding_name == "bz2") hd.encoding = Encoding::kBzip2;
  else return c.bad_field("encoding", value, "expected raw, gzip or bzip2 (text and hex are not read)");
  return Status::ok();
}

// One "name: value" line of the header.
Status parse_field(Header& hd, const std::string& field, std::string_view value, const fs::path& header_path,
                   const Complaint& c) {
  if (field == "type") return set_type(hd, value, c);
  if (field == "encoding") return set_encoding(hd, value, c);
  if (field == "dimension") {
    hd.dimension = parse_number<long long>(value);
    if (!hd.dimension) return c.bad_field(field, value, "expected an integer");
  } else if (field == "sizes") {
    for (std::string_view w : words(value)) {
      const std::optional<long long> n = parse_number<long long>(w);
      if (!n || *n < 1 || *n > std::numeric_limits<int>::max()) return c.bad_field(field, value, "expected positive integers");
      hd.sizes.push_back(*n);
    }
  } else if (field == "endian") {
    const std::string e = lower(value);
    if (e != "little" && e != "big") return c.bad_field(field, value, "expected little or big");
    hd.big_endian = e == "big";
  } else if (field == "space directions") {
    hd.directions = vector_list(value);
    if (!hd.directions) return c.bad_field(field, value, "expected vectors like (0.47,0,0)");
  } else if (field == "spacings") {
    std::vector<double> v;
    for (std::string_view w : words(value)) {
      const std::optional<double> x = parse_number<double>(w);
      if (!x) return c.bad_field(field, value, "expected numbers");
      v.push_back(*x);
    }
    hd.spacings = std::move(v);
  } else if (field == "space units" || field == "units") {
    std::optional<std::vector<std::string>> u = quoted_list(value);
    if (!u) return c.bad_field(field, value, "expected quoted strings like \"um\"");
    hd.units = std::move(*u);
  } else if (field == "line skip" || field == "lineskip") {
    const std::optional<long long> n = parse_number<long long>(value);
    if (!n || *n < 0) return c.bad_field(field, value, "expected a non-negative integer");
    hd.line_skip = *n;
  } else if (field == "byte skip" || field == "byteskip") {
    const std::optional<long long> n = parse_number<long long>(value);
    if (!n || *n < -1) return c.bad_field(field, value, "expected a non-negative integer or -1");
    hd.byte_skip = *n;
  } else if (field == "data file" || field == "datafile") {
    const std::vector<std::string_view> w = words(value);
    if (w.size() != 1 || value.find('%') != std::string_view::npos || lower(value) == "list")
      return c.bad_field(field, value, "expected one data file (lists and patterns of files are not read)");
    const fs::path data(std::string{w[0]});
    hd.data_file = data.is_absolute() ? data : header_path.parent_path() / data;
  } else if (field == "space dimension") {
    const std::optional<long long> n = parse_number<long long>(value);
    if (!n || *n != 3) return c.bad_field(field, value, "expected 3");
  }
  // Everything else (space, space origin, kinds, content, ...) does not
  // change how the voxels are laid out or how far apart they are.
  return Status::ok();
}

// Reads the header from the start of `fd`, up to its first empty line (or
// the end of a detached header).
Status parse_header(int fd, std::uint64_t file_size, const fs::path& path, Header& hd, const Complaint& c) {
  std::string text(static_cast<std::size_t>(std::min<std::uint64_t>(file_size, kMaxHeaderBytes)), '\0');
  const ssize_t n = ::pread(fd, text.data(), text.size(), 0);
  if (n < 0) return errno_status("read", path, errno);
  text.resize(static_cast<std::size_t>(n));
  const std::string_view bytes = text;
  // Exactly NRRD0001 to NRRD0005: the versions the format defines.
  if (bytes.size() < 8 || bytes.substr(0, 7) != "NRRD000" || bytes[7] < '1' || bytes[7] > '5')
    return c.corrupt("not a NRRD file (it does not start with the magic NRRD0001 to NRRD0005)");
  std::size_t pos = bytes.find('\n');
  if (pos == std::string_view::npos) return c.corrupt("header ends after the magic line");
  ++pos;
  bool ended = false;
  while (pos < bytes.size()) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) {
      if (bytes.size() == kMaxHeaderBytes) return c.corrupt("header longer than 1 MiB (or no empty line before the data)");
      eol = bytes.size();
    }
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) {
      ended = true;
      break;
    }
    if (line.front() == '#') {  // a comment; `# key: value` is kept (write_nrrd's provenance)
      const std::string_view body = line.substr(1);
      const std::size_t colon = body.find(": ");
      if (colon != std::string_view::npos)
        hd.comments.emplace_back(std::string(trim(body.substr(0, colon))), std::string(trim(body.substr(colon + 2))));
      continue;
    }
    if (line.find(":=") != std::string_view::npos) continue;  // key/value pairs
    const std::size_t colon = line.find(": ");
    if (colon == std::string_view::npos)
      return c.corrupt("header line '" + std::string(line) + "' is neither a field ('name: value') nor a comment");
    WOOD3D_RETURN_IF_ERROR(parse_field(hd, lower(trim(line.substr(0, colon))), trim(line.substr(colon + 2)), path, c));
  }
  // A detached header may end at the end of its file.
  if (!ended && !hd.data_file) return c.corrupt("header never ends: no empty line before the data (truncated file?)");
  hd.data_offset = hd.data_file ? 0 : pos;
  return Status::ok();
}

Status check_header(const Header& hd, const Complaint& c) {
  if (hd.type.empty()) return c.corrupt("field 'type' is missing");
  if (!hd.dimension) return c.corrupt("field 'dimension' is missing");
  if (*hd.dimension != 3) return c.bad_field("dimension", std::to_string(*hd.dimension), "only 3 is supported");
  if (hd.sizes.empty()) return c.corrupt("field 'sizes' is missing");
  if (hd.sizes.size() != 3) return c.corrupt("field 'sizes': expected 3 sizes for dimension 3, got " + std::to_string(hd.sizes.size()));
  if (hd.encoding_name.empty()) return c.corrupt("field 'encoding' is missing");
  if (hd.byte_skip == -1 && hd.encoding != Encoding::kRaw)
    return c.bad_field("byte skip", "-1", "-1 (data at the end) is only for raw data, not " + hd.encoding_name);
  return Status::ok();
}

// Spacing in µm, from the axis vectors (their lengths: Slicer writes rotated
// ones) or the old spacings, scaled by the units.
Result<std::array<double, 3>> spacing_of(const Header& hd, const Complaint& c) {
  std::array<double, 3> spacing{};
  if (hd.directions) {
    if (hd.directions->size() != 3)
      return c.corrupt("field 'space directions': expected 3 vectors, got " + std::to_string(hd.directions->size()));
    for (std::size_t a = 0; a < 3; ++a) {
      const std::vector<double>& v = (*hd.directions)[a];
      if (v.size() != 3) return c.corrupt("field 'space directions': axis " + std::to_string(a) + " is not a 3-vector");
      spacing[a] = std::hypot(v[0], v[1], v[2]);
    }
  } else if (hd.spacings) {
    if (hd.spacings->size() != 3) return c.corrupt("field 'spacings': expected 3 numbers, got " + std::to_string(hd.spacings->size()));
    for (std::size_t a = 0; a < 3; ++a) spacing[a] = (*hd.spacings)[a];
  } else {
    return c.corrupt("no voxel spacing: neither 'space directions' nor 'spacings' is given");
  }
  for (std::size_t a = 0; a < 3; ++a)
    if (!std::isfinite(spacing[a]) || spacing[a] <= 0)
      return c.corrupt(std::string(hd.directions ? "field 'space directions'" : "field 'spacings'") + ": axis " +
                       std::to_string(a) + " has no positive finite spacing");
  if (!hd.units.empty() && hd.units.size() != 3)
    return c.corrupt("field 'space units': expected 3 units, got " + std::to_string(hd.units.size()));
  for (std::size_t a = 0; a < hd.units.size(); ++a) {
    const std::optional<double> f = micrometres_per(hd.units[a]);
    if (!f) return c.bad_field("space units", hd.units[a], "expected a length unit (um, nm, mm, cm, m)");
    spacing[a] *= *f;
  }
  return spacing;
}

// The bytes of the data file from an offset, buffered.
class FileBytes {
 public:
  FileBytes(int fd, std::uint64_t offset) : fd_(fd), offset_(offset) {}
  // Up to n bytes; 0 at the end of the file.
  Result<std::size_t> read(std::uint8_t* out, std::size_t n, const fs::path& path) {
    ssize_t got;
    do {
      got = ::pread(fd_, out, n, static_cast<off_t>(offset_));
    } while (got < 0 && errno == EINTR);
    if (got < 0) return errno_status("read", path, errno);
    offset_ += static_cast<std::uint64_t>(got);
    return static_cast<std::size_t>(got);
  }
  std::uint64_t offset() const { return offset_; }
  void seek(std::uint64_t offset) { offset_ = offset; }

 private:
  int fd_;
  std::uint64_t offset_;
};

// The decoded data as a sequence of bytes: raw, gzip (zlib, gzip or zlib
// header detected) or bzip2, each fed from the file in 64 KiB pieces.
class Decoder {
 public:
  Decoder(FileBytes& file, Encoding encoding, const fs::path& path) : file_(file), encoding_(encoding), path_(path) {
    if (encoding_ == Encoding::kGzip) ok_ = inflateInit2(&zs_, 15 + 32) == Z_OK;
    if (encoding_ == Encoding::kBzip2) ok_ = BZ2_bzDecompressInit(&bz_, 0, 0) == BZ_OK;
  }
  ~Decoder() {
    if (encoding_ == Encoding::kGzip && ok_) inflateEnd(&zs_);
    if (encoding_ == Encoding::kBzip2 && ok_) BZ2_bzDecompressEnd(&bz_);
  }
  Decoder(const Decoder&) = delete;
  Decoder& operator=(const Decoder&) = delete;

  // Fills `out` whole; kCorrupt when the data ends first.
  Status read_exactly(std::uint8_t* out, std::size_t n) {
    std::size_t done = 0;
    while (done < n) {
      Result<std::size_t> got = read_some(out + done, n - done);
      if (!got.is_ok()) return got.status();
      if (*got == 0) return Status(ErrorCode::kCorrupt, path_.string() + ": data is truncated");
      done += *got;
    }
    return Status::ok();
  }
  // True when nothing (decoded) follows.
  Result<bool> at_end() {
    std::uint8_t byte;
    Result<std::size_t> got = read_some(&byte, 1);
    if (!got.is_ok()) return got.status();
    return *got == 0;
  }

 private:
  Result<std::size_t> read_some(std::uint8_t* out, std::size_t n);

  FileBytes& file_;
  Encoding encoding_;
  const fs::path& path_;
  bool ok_ = true, ended_ = false;
  z_stream zs_{};
  bz_stream bz_{};
  std::array<std::uint8_t, 65536> in_{};
};

Result<std::size_t> Decoder::read_some(std::uint8_t* out, std::size_t n) {
  if (!ok_) return internal_error(path_.string() + ": cannot start the " + std::string(encoding_ == Encoding::kGzip ? "gzip" : "bzip2") + " decoder");
  if (encoding_ == Encoding::kRaw) return file_.read(out, n, path_);
  const std::string what = encoding_ == Encoding::kGzip ? "gzip" : "bzip2";
  const unsigned chunk = static_cast<unsigned>(std::min<std::size_t>(n, 1u << 30));
  while (!ended_) {
    const bool need_input = encoding_ == Encoding::kGzip ? zs_.avail_in == 0 : bz_.avail_in == 0;
    std::size_t fed = 0;
    if (need_input) {
      Result<std::size_t> got = file_.read(in_.data(), in_.size(), path_);
      if (!got.is_ok()) return got.status();
      fed = *got;
      if (fed == 0) return Status(ErrorCode::kCorrupt, path_.string() + ": the " + what + " data is truncated");
    }
    std::size_t produced = 0;
    if (encoding_ == Encoding::kGzip) {
      if (need_input) zs_.next_in = in_.data(), zs_.avail_in = static_cast<uInt>(fed);
      zs_.next_out = out;
      zs_.avail_out = chunk;
      const int r = inflate(&zs_, Z_NO_FLUSH);
      if (r != Z_OK && r != Z_STREAM_END && r != Z_BUF_ERROR)
        return Status(ErrorCode::kCorrupt, path_.string() + ": the gzip data is damaged (zlib error " + std::to_string(r) + ")");
      ended_ = r == Z_STREAM_END;
      produced = chunk - zs_.avail_out;
    } else {
      if (need_input) bz_.next_in = reinterpret_cast<char*>(in_.data()), bz_.avail_in = static_cast<unsigned>(fed);
      bz_.next_out = reinterpret_cast<char*>(out);
      bz_.avail_out = chunk;
      const int r = BZ2_bzDecompress(&bz_);
      if (r != BZ_OK && r != BZ_STREAM_END)
        return Status(ErrorCode::kCorrupt, path_.string() + ": the bzip2 data is damaged (bzip2 error " + std::to_string(r) + ")");
      ended_ = r == BZ_STREAM_END;
      produced = chunk - bz_.avail_out;
    }
    if (produced > 0) return produced;
  }
  return std::size_t{0};
}

// Skips `lines` lines of the (undecoded) data file, as `line skip` asks.
Status skip_lines(FileBytes& file, long long lines, const fs::path& path, const Complaint& c) {
  std::array<std::uint8_t, 65536> buf{};
  while (lines > 0) {
    const std::uint64_t at = file.offset();
    Result<std::size_t> got = file.read(buf.data(), buf.size(), path);
    if (!got.is_ok()) return got.status();
    if (*got == 0) return c.corrupt("field 'line skip': the file has fewer lines than it skips");
    for (std::size_t i = 0; i < *got; ++i)
      if (buf[i] == '\n' && --lines == 0) {
        file.seek(at + i + 1);
        break;
      }
  }
  return Status::ok();
}

// The value of voxel i of a slice of stored bytes, by type and endianness.
long long voxel_value(const Header& hd, const std::uint8_t* p) {
  if (hd.voxel_bytes == 1) return hd.is_signed ? static_cast<long long>(static_cast<std::int8_t>(p[0])) : p[0];
  const std::uint16_t u = hd.big_endian ? static_cast<std::uint16_t>(p[0] << 8 | p[1]) : static_cast<std::uint16_t>(p[1] << 8 | p[0]);
  return hd.is_signed ? static_cast<long long>(static_cast<std::int16_t>(u)) : u;
}

// Every stored value (int16 and uint16 together span -32768..65535), shifted
// by kValueShift, indexes the tables below.
constexpr long long kValueShift = 32768;
constexpr std::size_t kValueRange = 98304;

// The slices, decoded one at a time into 0/1 labels appended to `volume`;
// `seen` marks the values that occur.
Status decode_slices(Decoder& decoder, const Header& hd, const std::vector<long long>& wall, Volume& volume,
                     std::vector<bool>& seen) {
  const auto w = static_cast<std::size_t>(hd.sizes[0]), h = static_cast<std::size_t>(hd.sizes[1]);
  const auto bytes = static_cast<std::size_t>(hd.voxel_bytes);
  std::vector<std::uint8_t> is_wall(kValueRange, 0);
  for (std::size_t k = 0; k < is_wall.size(); ++k) {
    const long long v = static_cast<long long>(k) - kValueShift;
    is_wall[k] = wall.empty() ? v != 0 : std::find(wall.begin(), wall.end(), v) != wall.end();
  }
  std::vector<std::uint8_t> stored(w * h * bytes);
  cv::Mat labels(static_cast<int>(h), static_cast<int>(w), CV_8UC1);
  for (long long z = 0; z < hd.sizes[2]; ++z) {
    WOOD3D_RETURN_IF_ERROR(decoder.read_exactly(stored.data(), stored.size()));
    std::uint8_t* out = labels.ptr<std::uint8_t>(0);
    for (std::size_t i = 0; i < w * h; ++i) {
      const auto k = static_cast<std::size_t>(voxel_value(hd, stored.data() + i * bytes) + kValueShift);
      seen[k] = true;
      out[i] = is_wall[k];
    }
    WOOD3D_RETURN_IF_ERROR(volume.append(labels));
  }
  return Status::ok();
}

}  // namespace

const std::string* NrrdHeader::comment(const std::string& key) const {
  for (const auto& [k, v] : provenance.fields)
    if (k == key) return &v;
  return nullptr;
}

Result<NrrdHeader> read_nrrd_header(const std::filesystem::path& path) {
  const Complaint c{path.string()};
  Result<OpenedFile> header_file = open_regular_file(path);
  if (!header_file.is_ok()) return header_file.status();
  Header hd;
  WOOD3D_RETURN_IF_ERROR(parse_header(header_file->fd.get(), header_file->size, path, hd, c));
  WOOD3D_RETURN_IF_ERROR(check_header(hd, c));
  Result<std::array<double, 3>> spacing = spacing_of(hd, c);
  if (!spacing.is_ok()) return spacing.status();
  NrrdHeader out;
  out.spacing = Spacing{(*spacing)[0], (*spacing)[1], (*spacing)[2]};
  out.width = hd.sizes[0], out.height = hd.sizes[1], out.depth = hd.sizes[2];
  out.provenance.fields = std::move(hd.comments);
  return out;
}

Result<Spacing> read_nrrd_spacing(const std::filesystem::path& path) {
  Result<NrrdHeader> h = read_nrrd_header(path);
  if (!h.is_ok()) return h.status();
  return h->spacing;
}

Result<Volume> read_nrrd(const std::filesystem::path& path, const NrrdReadOptions& options, NrrdInfo* info) {
  const Complaint c{path.string()};
  Result<OpenedFile> header_file = open_regular_file(path);
  if (!header_file.is_ok()) return header_file.status();
  Header hd;
  WOOD3D_RETURN_IF_ERROR(parse_header(header_file->fd.get(), header_file->size, path, hd, c));
  WOOD3D_RETURN_IF_ERROR(check_header(hd, c));
  Result<std::array<double, 3>> spacing = spacing_of(hd, c);
  if (!spacing.is_ok()) return spacing.status();

  const auto w = static_cast<std::uint64_t>(hd.sizes[0]), h = static_cast<std::uint64_t>(hd.sizes[1]),
             d = static_cast<std::uint64_t>(hd.sizes[2]);
  // The volume holds a byte per voxel: checked against the limit before
  // anything is allocated (each size is below 2^31, so w * h cannot
  // overflow, and the limit is capped so that the stored bytes cannot).
  const std::uint64_t slice_voxels = w * h;
  const std::uint64_t limit = std::min<std::uint64_t>(options.max_bytes, 1ull << 50);
  if (d > limit / slice_voxels)
    return Status(ErrorCode::kUnavailable, c.name + ": sizes " + std::to_string(w) + " " + std::to_string(h) + " " +
                                               std::to_string(d) + " need " + gib(static_cast<double>(slice_voxels) * static_cast<double>(d)) +
                                               " in memory, more than the limit of " + gib(static_cast<double>(limit)) +
                                               " (--max-memory)");
  const std::uint64_t need = slice_voxels * d * static_cast<std::uint64_t>(hd.voxel_bytes);

  Result<OpenedFile> data_file = hd.data_file ? open_regular_file(*hd.data_file) : std::move(header_file);
  if (!data_file.is_ok()) return data_file.status().with_context(c.name + ": field 'data file'");
  const fs::path data_path = hd.data_file ? *hd.data_file : path;
  FileBytes file(data_file->fd.get(), hd.data_offset);
  WOOD3D_RETURN_IF_ERROR(skip_lines(file, hd.line_skip, data_path, c));
  if (hd.encoding == Encoding::kRaw) {
    const std::uint64_t start = hd.byte_skip == -1 ? (data_file->size >= need ? data_file->size - need : 0)
                                                   : file.offset() + static_cast<std::uint64_t>(hd.byte_skip);
    const std::uint64_t have = data_file->size > start ? data_file->size - start : 0;
    if (have != need)
      return c.corrupt(std::string(have < need ? "data is truncated: " : "") + std::to_string(have) + " bytes of data, but sizes " +
                       std::to_string(w) + " " + std::to_string(h) + " " + std::to_string(d) + " of " + hd.type + " need " +
                       std::to_string(need) + (have > need ? " (wrong sizes or trailing data)" : ""));
    file.seek(start);
  }
  Decoder decoder(file, hd.encoding, data_path);
  if (hd.encoding != Encoding::kRaw)
    for (long long skipped = 0; skipped < hd.byte_skip; ++skipped) {
      std::uint8_t byte;
      WOOD3D_RETURN_IF_ERROR(decoder.read_exactly(&byte, 1).with_context("field 'byte skip'"));
    }

  Volume volume(static_cast<int>(w), static_cast<int>(h), Spacing{(*spacing)[0], (*spacing)[1], (*spacing)[2]});
  std::vector<bool> seen(kValueRange, false);
  WOOD3D_RETURN_IF_ERROR(decode_slices(decoder, hd, options.wall_values, volume, seen));
  if (hd.encoding != Encoding::kRaw) {
    Result<bool> end = decoder.at_end();
    if (!end.is_ok()) return end.status();
    if (!*end) return c.corrupt("the " + hd.encoding_name + " data holds more than sizes " + std::to_string(w) + " " +
                                std::to_string(h) + " " + std::to_string(d) + " need (wrong sizes?)");
  }
  if (info != nullptr) {
    *info = NrrdInfo{hd.type, hd.encoding_name, hd.data_file.has_value(), {}, 0};
    for (std::size_t k = 0; k < seen.size(); ++k)
      if (seen[k]) {
        ++info->distinct_values;
        if (info->values.size() < 16) info->values.push_back(static_cast<long long>(k) - kValueShift);
      }
  }
  return volume;
}

}  // namespace wood3d::pipeline
