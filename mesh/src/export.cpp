// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/export.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "export_internal.h"
#include "wood3d/base/file_util.h"

namespace wood3d::mesh {
namespace fs = std::filesystem;

Result<Format> parse_format(std::string_view name) {
  if (name == "inp") return Format::kInp;
  if (name == "cdb") return Format::kCdb;
  if (name == "msh") return Format::kMsh;
  if (name == "vtu") return Format::kVtu;
  return invalid_argument("unknown mesh format '" + std::string(name) + "' (inp, cdb, msh or vtu)");
}

const char* format_name(Format f) {
  switch (f) {
    case Format::kInp: return "inp";
    case Format::kCdb: return "cdb";
    case Format::kMsh: return "msh";
    case Format::kVtu: return "vtu";
  }
  return "?";
}

Status write_mesh(const Mesh& mesh, Format format, const fs::path& path, const ExportOptions& options) {
  if (Status s = detail::validate_mesh(mesh, options); !s) return s.with_context(path.string());
  switch (format) {
    case Format::kInp: return detail::write_inp(mesh, path, options);
    case Format::kCdb: return detail::write_cdb(mesh, path, options);
    case Format::kMsh: return detail::write_msh(mesh, path, options);
    case Format::kVtu: return detail::write_vtu(mesh, path, options);
  }
  return internal_error("unknown mesh format");
}

Result<std::unique_ptr<MeshSink>> open_inp_stream(const fs::path& path, const Provenance& provenance,
                                                  const ExportOptions& options) {
  return detail::open_inp_writer(path, provenance, options, Orientation{});
}

std::filesystem::path inp_stream_side_file(const std::filesystem::path& path) { return path.string() + ".elements"; }

namespace detail {

void TextBuffer::put_e21_13e3(double v) {
  // printf gives "1.2345678901234E+03"; Fortran's E..E3 wants three exponent
  // digits, right-aligned in 21 columns.
  char tmp[40];
  const int n = std::snprintf(tmp, sizeof tmp, "%.13E", v == 0.0 ? 0.0 : v);  // no "-0"
  std::string_view s(tmp, static_cast<std::size_t>(n > 0 ? n : 0));
  const auto e = s.find('E');
  char out[40];
  std::size_t len = 0;
  for (std::size_t i = 0; i < e; ++i) out[len++] = s[i];
  out[len++] = 'E';
  out[len++] = s[e + 1];  // sign
  std::string_view digits = s.substr(e + 2);
  for (std::size_t i = digits.size(); i < 3; ++i) out[len++] = '0';
  for (char c : digits) out[len++] = c;
  if (len < 21) put_spaces(21 - len);
  put(std::string_view(out, len));
}

void TextBuffer::grow(std::size_t n) {
  const std::size_t capacity = std::max(capacity_ * 2, size_ + n);
  auto data = std::make_unique<char[]>(capacity);
  std::memcpy(data.get(), data_.get(), size_);
  data_ = std::move(data);
  capacity_ = capacity;
}

void TextBuffer::format_coord(double v) {
  constexpr double kScale = 1e9;
  const double scaled = v * kScale;
  if (!(std::fabs(scaled) < 9e18)) {  // huge or not finite: the general form
    put_double(v);
    return;
  }
  // Round half away from zero (what llround does, without the libm call).
  auto units = static_cast<std::int64_t>(scaled < 0 ? scaled - 0.5 : scaled + 0.5);
  if (units == 0) {
    put('0');
    return;
  }
  char* out = room(24);
  if (units < 0) {
    *out++ = '-';
    units = -units;
  }
  out = std::to_chars(out, out + 20, units / 1'000'000'000).ptr;
  std::int64_t frac = units % 1'000'000'000;
  if (frac != 0) {
    // Drop the trailing zeros first, then write what is left with its
    // leading zeros: 0.0500 -> frac 50000000 -> "05".
    std::size_t width = 9;
    while (frac % 10 == 0) {
      frac /= 10;
      --width;
    }
    *out++ = '.';
    char digits[10];
    const auto n = static_cast<std::size_t>(std::to_chars(digits, digits + 10, frac).ptr - digits);
    std::memset(out, '0', width - n);
    std::memcpy(out + (width - n), digits, n);
    out += width;
  }
  end_at(out);
}

std::string one_line(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return out;
}

Status validate_mesh(const Mesh& mesh, const ExportOptions& options) {
  const auto n = static_cast<std::size_t>(nodes_per_element(mesh.type));
  if (n == 0) return invalid_argument("unknown element type");
  if (mesh.connectivity.size() != mesh.element_count() * n) {
    return invalid_argument("connectivity holds " + std::to_string(mesh.connectivity.size()) + " ids for " +
                            std::to_string(mesh.element_count()) + " " + element_type_name(mesh.type) +
                            " elements");
  }
  const auto node_count = static_cast<NodeId>(mesh.nodes.size());
  for (std::size_t i = 0; i < mesh.connectivity.size(); ++i) {
    const NodeId id = mesh.connectivity[i];
    if (id < 1 || id > node_count) {
      return invalid_argument("element " + std::to_string(i / n + 1) + " names node " + std::to_string(id) +
                              " of " + std::to_string(node_count));
    }
  }
  for (const NodeTie& tie : mesh.ties) {
    if (tie.dependent < 1 || tie.dependent > node_count) {
      return invalid_argument("a tie names dependent node " + std::to_string(tie.dependent));
    }
    for (const auto& [id, w] : tie.independents) {
      if (id < 1 || id > node_count || !std::isfinite(w)) {
        return invalid_argument("the tie of node " + std::to_string(tie.dependent) + " names node " +
                                std::to_string(id));
      }
    }
  }
  for (const PointField& f : options.point_fields) {
    if (f.values.size() != mesh.nodes.size()) {
      return invalid_argument("point field '" + f.name + "' has " + std::to_string(f.values.size()) +
                              " values for " + std::to_string(mesh.nodes.size()) + " nodes");
    }
    if (f.name.empty()) return invalid_argument("a point field has no name");
  }
  return Status::ok();
}

}  // namespace detail
}  // namespace wood3d::mesh
