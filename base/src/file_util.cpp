// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace wood3d {
namespace fs = std::filesystem;

Status errno_status(const std::string& what, const fs::path& path, int err) {
  const std::string message = path.string() + ": " + what + ": " + std::strerror(err);
  if (err == ENOSPC || err == EDQUOT) return {ErrorCode::kNoSpace, message};
  if (err == ENOENT) return {ErrorCode::kNotFound, message};
  return {ErrorCode::kIo, message};
}

namespace {

// Owns a file descriptor; closes it exactly once.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { reset(); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  // Close now and report the error close() gives (NFS reports late write errors there).
  int close_now() {
    const int r = fd_ >= 0 ? ::close(fd_) : 0;
    fd_ = -1;
    return r;
  }

 private:
  void reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int fd_;
};

std::string temp_name_for(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  return "." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
         std::to_string(counter.fetch_add(1));
}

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

Status write_parts_atomically(const fs::path& path, std::span<const std::span<const std::uint8_t>> parts) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::path temp = dir / temp_name_for(path);
  Fd fd(::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644));
  if (!fd.valid()) return errno_status("create", temp, errno);
  auto fail = [&](const char* what, int err) {
    fd.close_now();
    ::unlink(temp.c_str());
    return errno_status(what, path, err);
  };
  for (std::span<const std::uint8_t> bytes : parts) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        return fail("write", errno);
      }
      done += static_cast<std::size_t>(n);
    }
  }
  if (::fsync(fd.get()) != 0) return fail("fsync", errno);
  if (fd.close_now() != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    return errno_status("close", path, err);
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    return errno_status("rename", path, err);
  }
  return fsync_directory(dir);
}

Status write_file_atomically(const fs::path& path, std::span<const std::uint8_t> bytes) {
  return write_parts_atomically(path, std::span<const std::span<const std::uint8_t>>(&bytes, 1));
}

Status write_file_atomically(const fs::path& path, const std::string& text) {
  return write_file_atomically(
      path, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

Result<std::string> read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return errno_status("open", path, errno == 0 ? ENOENT : errno);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return io_error(path.string() + ": read failed");
  return ss.str();
}

}  // namespace wood3d
