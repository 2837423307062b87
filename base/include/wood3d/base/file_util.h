// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Durable file writes: nothing half-written is ever visible under a final
// name. errno is translated into a Status here and nowhere else.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

#include "wood3d/base/status.h"
#include "wood3d/base/unique_fd.h"

namespace wood3d {

// Status for a failed system call on `path` (ENOSPC -> kNoSpace, ENOENT ->
// kNotFound, the rest kIo), with the path and strerror in the message.
Status errno_status(const std::string& what, const std::filesystem::path& path, int err);

// A file that appears under its final name only at commit(): bytes go to
// ".NAME.tmp-PID-N" in the same directory (staged_prefix), commit() fsyncs,
// renames and fsyncs the directory. Destroying an uncommitted file removes
// the temporary, so an abandoned or failed write leaves nothing behind. The
// one way wood3d writes a file durably: the functions below use it.
class StagedFile {
 public:
  // `mode`: the file's permissions from its creation on (0600 for a secret:
  // never readable by others, not even while it is written).
  static Result<StagedFile> create(const std::filesystem::path& path, unsigned mode = 0644);
  StagedFile(StagedFile&& other) noexcept;
  StagedFile& operator=(StagedFile&&) = delete;
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;
  ~StagedFile();

  Status write(std::string_view bytes);
  // Appends everything written to this (uncommitted) file to `target`, in
  // pieces: a side file of a stream joined to it at the end.
  Status copy_into(StagedFile& target);
  Status commit();
  const std::filesystem::path& path() const { return path_; }

 private:
  StagedFile(std::filesystem::path path, std::filesystem::path temp, UniqueFd fd)
      : path_(std::move(path)), temp_(std::move(temp)), fd_(std::move(fd)) {}
  void abandon();

  std::filesystem::path path_;
  std::filesystem::path temp_;
  UniqueFd fd_;
  bool committed_ = false;
  std::uint64_t written_ = 0;    // bytes so far
  std::uint64_t writeback_ = 0;  // bytes handed to the kernel's writeback
};

// What every temporary of `path` is called before its PID and number: a
// crashed writer's litter can be recognised (and removed) by it.
std::string staged_prefix(const std::filesystem::path& path);

// Writes `bytes` to `path` by way of a temporary file in the same directory:
// write, fsync, rename, fsync the directory. On any failure the temporary is
// removed and `path` is untouched.
Status write_file_atomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes);
Status write_file_atomically(const std::filesystem::path& path, const std::string& text, unsigned mode = 0644);
// The same for a file made of several pieces (a header and a large body),
// written one after the other without first joining them in memory.
Status write_parts_atomically(const std::filesystem::path& path, std::span<const std::span<const std::uint8_t>> parts);

// Appends one line (a newline is added) to `path` in a single write(2) with
// O_APPEND, then fsyncs it (and the directory when the file was created). A
// crash leaves at worst a torn last line, which a reader can recognise
// (no trailing newline) and drop. kNoSpace when the disk is full; the bytes
// of a short write are then truncated away again.
Status append_line_durably(const std::filesystem::path& path, const std::string& line);

// Free bytes for an unprivileged writer on the file system holding `path`.
Result<std::uint64_t> free_bytes(const std::filesystem::path& path);

// fsync a directory so that renames inside it survive a power cut.
Status fsync_directory(const std::filesystem::path& dir);

// A file opened for reading, and its size when it was opened.
struct OpenedFile {
  UniqueFd fd;
  std::uint64_t size = 0;
};

// Opens `path` for reading when it is a regular file. A directory, FIFO,
// device or socket is refused (kInvalidArgument, naming what it is and its
// mode) without blocking and without reading it.
Result<OpenedFile> open_regular_file(const std::filesystem::path& path);

// The same for `rel` inside the directory `root`, which cannot be left: `rel`
// must be relative and plain (no "..", ".", empty parts), and no component of
// it may be a symbolic link (each is opened with O_NOFOLLOW under the fd of
// the one before). kNotFound when a part is missing, kInvalidArgument when it
// is a link, not a directory where one is needed, or not a regular file.
Result<OpenedFile> open_regular_beneath(const std::filesystem::path& root, const std::filesystem::path& rel);

// The whole of a regular file (see open_regular_file), refused with
// kInvalidArgument before reading when it is larger than `max_bytes`.
Result<std::string> read_file(const std::filesystem::path& path, std::uint64_t max_bytes = UINT64_MAX);

}  // namespace wood3d
