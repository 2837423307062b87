// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "wood3d/base/unique_fd.h"

namespace wood3d {
namespace fs = std::filesystem;

Status errno_status(const std::string& what, const fs::path& path, int err) {
  const std::string message = path.string() + ": " + what + ": " + std::strerror(err);
  if (err == ENOSPC || err == EDQUOT) return {ErrorCode::kNoSpace, message};
  if (err == ENOENT) return {ErrorCode::kNotFound, message};
  return {ErrorCode::kIo, message};
}

namespace {

using Fd = UniqueFd;

std::string temp_name_for(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  return staged_prefix(path) + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
}

fs::path dir_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

}  // namespace

Status fsync_directory(const fs::path& dir) {
  Fd fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (!fd.valid()) return errno_status("open directory", dir, errno);
  if (::fsync(fd.get()) != 0) return errno_status("fsync directory", dir, errno);
  return Status::ok();
}

Status append_line_durably(const fs::path& path, const std::string& line) {
  const bool existed = ::access(path.c_str(), F_OK) == 0;
  Fd fd(::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644));
  if (!fd.valid()) return errno_status("open for append", path, errno);
  struct stat before {};
  if (::fstat(fd.get(), &before) != 0) return errno_status("stat", path, errno);
  const std::string bytes = line + "\n";
  const ssize_t n = ::write(fd.get(), bytes.data(), bytes.size());
  if (n != static_cast<ssize_t>(bytes.size())) {
    const int err = n < 0 ? errno : ENOSPC;  // a short append means the disk filled up
    if (::ftruncate(fd.get(), before.st_size) != 0) {
      // Nothing more to do: the reader drops a torn last line.
    }
    return errno_status("append to", path, err);
  }
  if (::fsync(fd.get()) != 0) {
    // The line may or may not be durable: take it back, so that the caller's
    // "failed" is true on disk too.
    const int err = errno;
    if (::ftruncate(fd.get(), before.st_size) == 0) (void)::fsync(fd.get());
    return errno_status("fsync", path, err);
  }
  if (!existed) return fsync_directory(path.has_parent_path() ? path.parent_path() : fs::path("."));
  return Status::ok();
}

Result<std::uint64_t> free_bytes(const fs::path& path) {
  struct statvfs v {};
  if (::statvfs(path.c_str(), &v) != 0) return errno_status("statvfs", path, errno);
  return static_cast<std::uint64_t>(v.f_bavail) * static_cast<std::uint64_t>(v.f_frsize);
}

std::string staged_prefix(const fs::path& path) { return "." + path.filename().string() + ".tmp-"; }

Result<StagedFile> StagedFile::create(const fs::path& path, unsigned mode) {
  if (path.filename().empty()) return invalid_argument(path.string() + ": not a file name");
  fs::path temp = dir_of(path) / temp_name_for(path);
  Fd fd(::open(temp.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, static_cast<mode_t>(mode)));
  if (!fd.valid()) return errno_status("create", path, errno);
  return StagedFile(path, std::move(temp), std::move(fd));
}

StagedFile::StagedFile(StagedFile&& other) noexcept
    : path_(std::move(other.path_)), temp_(std::move(other.temp_)), fd_(std::move(other.fd_)),
      committed_(other.committed_), written_(other.written_), writeback_(other.writeback_) {
  other.committed_ = true;  // nothing left for the moved-from object to remove
}

StagedFile::~StagedFile() {
  if (!committed_) abandon();
}

void StagedFile::abandon() {
  fd_.close_now();
  if (!temp_.empty()) ::unlink(temp_.c_str());
  committed_ = true;
}

Status StagedFile::write(std::string_view bytes) {
  if (!fd_.valid()) return failed_precondition(path_.string() + ": write after the file was closed");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_.get(), bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      abandon();
      return errno_status("write", path_, err);
    }
    done += static_cast<std::size_t>(n);
  }
  written_ += bytes.size();
  // Start the writeback of what is written so far, without waiting for it:
  // the disk works while the next block is formatted, and commit()'s fsync
  // has little left to do. Only a hint; its failure changes nothing.
  constexpr std::uint64_t kWritebackStep = std::uint64_t{8} << 20;
  if (written_ - writeback_ >= kWritebackStep) {
    (void)::sync_file_range(fd_.get(), static_cast<off_t>(writeback_), static_cast<off_t>(written_ - writeback_),
                            SYNC_FILE_RANGE_WRITE);
    writeback_ = written_;
  }
  return Status::ok();
}

Status StagedFile::copy_into(StagedFile& target) {
  if (!fd_.valid()) return failed_precondition(path_.string() + ": copy after the file was closed");
  std::vector<char> piece(std::size_t{4} << 20);
  for (std::uint64_t at = 0; at < written_;) {
    const ssize_t n = ::pread(fd_.get(), piece.data(), std::min<std::uint64_t>(piece.size(), written_ - at),
                              static_cast<off_t>(at));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return errno_status("read back", path_, n < 0 ? errno : EIO);
    WOOD3D_RETURN_IF_ERROR(target.write(std::string_view(piece.data(), static_cast<std::size_t>(n))));
    at += static_cast<std::uint64_t>(n);
  }
  return Status::ok();
}

Status StagedFile::commit() {
  if (!fd_.valid()) return failed_precondition(path_.string() + ": commit after the file was closed");
  if (::fsync(fd_.get()) != 0) {
    const int err = errno;
    abandon();
    return errno_status("fsync", path_, err);
  }
  if (fd_.close_now() != 0) {
    const int err = errno;
    abandon();
    return errno_status("close", path_, err);
  }
  if (::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    abandon();
    return errno_status("rename", path_, err);
  }
  committed_ = true;
  return fsync_directory(dir_of(path_));
}

namespace {

Status write_parts_with_mode(const fs::path& path, std::span<const std::span<const std::uint8_t>> parts, unsigned mode) {
  Result<StagedFile> file = StagedFile::create(path, mode);
  if (!file.is_ok()) return file.status();
  for (std::span<const std::uint8_t> bytes : parts)
    WOOD3D_RETURN_IF_ERROR(file->write(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size())));
  return file->commit();
}

}  // namespace

Status write_parts_atomically(const fs::path& path, std::span<const std::span<const std::uint8_t>> parts) {
  return write_parts_with_mode(path, parts, 0644);
}

Status write_file_atomically(const fs::path& path, std::span<const std::uint8_t> bytes) {
  return write_parts_atomically(path, std::span<const std::span<const std::uint8_t>>(&bytes, 1));
}

Status write_file_atomically(const fs::path& path, const std::string& text, unsigned mode) {
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
  return write_parts_with_mode(path, std::span<const std::span<const std::uint8_t>>(&bytes, 1), mode);
}

namespace {

const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

std::string mode_octal(mode_t mode) {
  char text[16];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(mode & 07777));
  return text;
}

// The fd is opened non-blocking (a FIFO must not stall the caller); reads of
// a regular file ignore O_NONBLOCK, so it stays as it is.
Result<OpenedFile> checked_open(int dirfd, const fs::path& name, const fs::path& shown) {
  struct stat st {};
  if (::fstatat(dirfd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) return errno_status("stat", shown, errno);
  if (!S_ISREG(st.st_mode))
    return invalid_argument(shown.string() + ": " + file_kind(st.st_mode) + " (mode " + mode_octal(st.st_mode) +
                            "), expected a regular file");
  Fd fd(::openat(dirfd, name.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY | O_CLOEXEC));
  if (!fd.valid()) return errno_status("open", shown, errno);
  // Checked again on the open file: it may have been replaced in between.
  if (::fstat(fd.get(), &st) != 0) return errno_status("stat", shown, errno);
  if (!S_ISREG(st.st_mode)) return invalid_argument(shown.string() + ": " + file_kind(st.st_mode) + ", expected a regular file");
  return OpenedFile{std::move(fd), static_cast<std::uint64_t>(st.st_size)};
}

}  // namespace

Result<OpenedFile> open_regular_file(const fs::path& path) { return checked_open(AT_FDCWD, path, path); }

Result<OpenedFile> open_regular_beneath(const fs::path& root, const fs::path& rel) {
  if (rel.empty() || rel.is_absolute()) return invalid_argument(rel.string() + ": expected a relative path");
  std::vector<fs::path> parts;
  for (const fs::path& part : rel) {
    if (part.empty() || part == ".." || part == ".") return invalid_argument(rel.string() + ": expected a plain relative path");
    parts.push_back(part);
  }
  Fd dir(::open(root.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (!dir.valid()) return errno_status("open directory", root, errno);
  fs::path shown = root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    shown /= parts[i];
    Fd next(::openat(dir.get(), parts[i].c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC));
    if (!next.valid()) {
      const int err = errno;
      if (err == ENOTDIR || err == ELOOP) return invalid_argument(shown.string() + ": not a directory (or a symbolic link)");
      return errno_status("open directory", shown, err);
    }
    dir = std::move(next);
  }
  return checked_open(dir.get(), parts.back(), shown / parts.back());
}

Result<std::string> read_file(const fs::path& path, std::uint64_t max_bytes) {
  Result<OpenedFile> file = open_regular_file(path);
  if (!file.is_ok()) return file.status();
  if (file->size > max_bytes)
    return invalid_argument(path.string() + ": " + std::to_string(file->size) + " bytes, more than the " +
                            std::to_string(max_bytes) + " allowed");
  std::string data;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(file->fd.get(), buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno_status("read", path, errno);
    if (n == 0) break;
    if (data.size() + static_cast<std::size_t>(n) > max_bytes)
      return invalid_argument(path.string() + ": grew beyond the " + std::to_string(max_bytes) + " bytes allowed");
    data.append(buffer, static_cast<std::size_t>(n));
  }
  return data;
}

}  // namespace wood3d
