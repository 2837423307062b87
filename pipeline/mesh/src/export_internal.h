// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What the four mesh writers share: a text buffer that formats numbers with
// std::to_chars (no iostreams, no allocation per number), a file that is
// written under a temporary name beside its final one and renamed only when
// complete, and the per-format entry points export.cpp dispatches to.

#include <charconv>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "wood3d/base/status.h"
#include "wood3d/mesh/export.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh::detail {

// Appends text and numbers to one growing string. The capacity is reserved
// up front, so appending a number is a bounds check and a to_chars.
class TextBuffer {
 public:
  explicit TextBuffer(std::size_t reserve = 1 << 16) { text_.reserve(reserve); }

  void put(std::string_view s) { text_.append(s); }
  void put(char c) { text_.push_back(c); }
  void put_int(std::int64_t v) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    text_.append(tmp, r.ptr);
  }
  // Shortest text that reads back as the same double (round trip exact).
  void put_double(double v) {
    char tmp[32];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    text_.append(tmp, r.ptr);
  }
  // Right-aligned in a field of `width` characters (Fortran iW).
  void put_int_width(std::int64_t v, int width) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, v);
    const auto n = static_cast<int>(r.ptr - tmp);
    if (n < width) text_.append(static_cast<std::size_t>(width - n), ' ');
    text_.append(tmp, r.ptr);
  }
  // Fortran 1P E21.13E3 as ANSYS writes it: " 1.2345678901234E+003".
  void put_e21_13e3(double v);

  std::size_t size() const { return text_.size(); }
  const std::string& str() const { return text_; }
  std::string& str() { return text_; }
  void clear() { text_.clear(); }

 private:
  std::string text_;
};

// A file that appears under its final name only at commit(): bytes go to
// ".NAME.tmp-PID-N" in the same directory, commit() fsyncs, renames and
// fsyncs the directory. Destroying an uncommitted file removes the
// temporary, so an abandoned or failed write leaves nothing behind.
class StagedFile {
 public:
  static Result<StagedFile> create(const std::filesystem::path& path);
  StagedFile(StagedFile&& other) noexcept;
  StagedFile& operator=(StagedFile&&) = delete;
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;
  ~StagedFile();

  Status write(std::string_view bytes);
  Status commit();
  const std::filesystem::path& path() const { return path_; }

 private:
  StagedFile(std::filesystem::path path, std::filesystem::path temp, int fd)
      : path_(std::move(path)), temp_(std::move(temp)), fd_(fd) {}
  void abandon();

  std::filesystem::path path_;
  std::filesystem::path temp_;
  int fd_ = -1;
  bool committed_ = false;
};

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
