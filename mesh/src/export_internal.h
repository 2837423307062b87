// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What the four mesh writers share: a text buffer that formats numbers with
// std::to_chars (no iostreams, no allocation per number), a file that is
// written under a temporary name beside its final one and renamed only when
// complete, and the per-format entry points export.cpp dispatches to.

#include <charconv>
#include <cstring>
#include <span>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "wood3d/base/file_util.h"
#include "wood3d/base/status.h"
#include "wood3d/mesh/export.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh::detail {

// Appends text and numbers to one growing buffer. Numbers are formatted
// straight into the buffer by std::to_chars; the only branch per number is
// the capacity check.
class TextBuffer {
 public:
  explicit TextBuffer(std::size_t reserve = 1 << 16)
      : data_(std::make_unique<char[]>(reserve)), capacity_(reserve) {}

  void put(std::string_view s) {
    std::memcpy(room(s.size()), s.data(), s.size());
    size_ += s.size();
  }
  void put(char c) {
    *room(1) = c;
    ++size_;
  }
  void put_int(std::int64_t v) {
    char* p = room(24);
    size_ = static_cast<std::size_t>(std::to_chars(p, p + 24, v).ptr - data_.get());
  }
  // Shortest text that reads back as the same double (round trip exact).
  void put_double(double v) {
    char* p = room(32);
    size_ = static_cast<std::size_t>(std::to_chars(p, p + 32, v).ptr - data_.get());
  }
  // A coordinate in mm, rounded to 9 decimals (1 pm; the pixels are
  // 0.47 um) and without trailing zeros: "0.5", "2.49", "-0.00047". About
  // four times faster than the shortest round-trip form and shorter for
  // grid coordinates such as 0.01 * 249 (which is 2.4899999999999998).
  // Grid meshes repeat a few hundred distinct coordinates millions of
  // times: the text of recent values is kept in a small direct-mapped cache.
  void put_coord(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    CachedCoord& c = coord_cache_[(bits ^ (bits >> 29) ^ (bits >> 41)) & (kCoordCache - 1)];
    if (c.length != 0 && c.bits == bits) {
      std::memcpy(room(sizeof c.text), c.text, sizeof c.text);  // fixed-size copy, then cut
      size_ += c.length;
      return;
    }
    const std::size_t before = size_;
    format_coord(v);
    const std::size_t n = size_ - before;
    if (n <= sizeof c.text) {
      c.bits = bits;
      c.length = static_cast<std::uint8_t>(n);
      std::memcpy(c.text, data_.get() + before, n);
    }
  }
  // The three coordinates of a point (put_coord) or components of a vector
  // (put_double, exact), with `sep` between them.
  void put_coords(const Point3& p, std::string_view sep) {
    put_coord(p[0]);
    put(sep);
    put_coord(p[1]);
    put(sep);
    put_coord(p[2]);
  }
  void put_doubles(const Point3& v, std::string_view sep) {
    put_double(v[0]);
    put(sep);
    put_double(v[1]);
    put(sep);
    put_double(v[2]);
  }
  // Right-aligned in a field of `width` characters (Fortran iW).
  void put_int_width(std::int64_t v, int width) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    const auto n = static_cast<int>(r.ptr - tmp);
    if (n < width) put_spaces(static_cast<std::size_t>(width - n));
    put(std::string_view(tmp, static_cast<std::size_t>(n)));
  }
  void put_spaces(std::size_t n) {
    std::memset(room(n), ' ', n);
    size_ += n;
  }
  // Fortran 1P E21.13E3 as ANSYS writes it: " 1.2345678901234E+003".
  void put_e21_13e3(double v);

  // For the hot loops: room for `n` bytes at the end, written directly, then
  // end_at(one past the last byte written).
  char* room(std::size_t n) {
    if (capacity_ - size_ < n) grow(n);
    return data_.get() + size_;
  }
  void end_at(const char* p) { size_ = static_cast<std::size_t>(p - data_.get()); }

  std::size_t size() const { return size_; }
  std::string_view view() const { return {data_.get(), size_}; }
  std::span<const std::uint8_t> bytes() const { return {reinterpret_cast<const std::uint8_t*>(data_.get()), size_}; }
  void clear() { size_ = 0; }

 private:
  void grow(std::size_t n);

  void format_coord(double v);

  struct CachedCoord {
    std::uint64_t bits = 0;
    std::uint8_t length = 0;  // 0: empty
    char text[23] = {};
  };
  static constexpr std::size_t kCoordCache = 1024;

  std::unique_ptr<char[]> data_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  std::unique_ptr<CachedCoord[]> coord_cache_ = std::make_unique<CachedCoord[]>(kCoordCache);
};

using wood3d::StagedFile;  // base/file_util.h: the one durable file

// One line of provenance text: newlines and carriage returns become spaces
// so that a value can never end a comment early.
std::string one_line(std::string_view s);

// Checks shared by every whole-mesh writer: ids in range, one material per
// element, point fields sized to the nodes.
Status validate_mesh(const Mesh& mesh, const ExportOptions& options);

// The streaming .inp writer behind open_inp_stream, also used for whole
// meshes (which may add an orientation).
Result<std::unique_ptr<MeshSink>> open_inp_writer(const std::filesystem::path& path, const Provenance& provenance,
                                                  const ExportOptions& options, const Orientation& orientation);

Status write_inp(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions& options);
Status write_cdb(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions& options);
Status write_msh(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions& options);
Status write_vtu(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions& options);

}  // namespace wood3d::mesh::detail
