// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Where a session's files go, as an interface: the disk in production, and
// a wrapper that makes the disk "full" or failing on command, so that the
// daemon's handling of a full disk is tested through the same code.
//
// Thread-safety: DiskStorage is stateless; FaultyStorage's switches are
// atomic and may be flipped from another thread.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "wood3d/base/status.h"

namespace wood3d::acquisition {

class Storage {
 public:
  virtual ~Storage() = default;
  // Temporary name, fsync, rename, fsync the directory (base/file_util.h).
  virtual Status write_atomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) = 0;
  // One line, one write(2) with O_APPEND, fsynced.
  virtual Status append_line(const std::filesystem::path& path, const std::string& line) = 0;
  virtual Result<std::uint64_t> free_bytes(const std::filesystem::path& path) = 0;
};

class DiskStorage final : public Storage {
 public:
  Status write_atomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) override;
  Status append_line(const std::filesystem::path& path, const std::string& line) override;
  Result<std::uint64_t> free_bytes(const std::filesystem::path& path) override;
};

// Passes through to `inner` unless told otherwise: while full(), every
// write fails with kNoSpace and free_bytes() reports 0; fail_writes(n, after)
// lets `after` writes through, then makes the next n fail with kIo.
class FaultyStorage final : public Storage {
 public:
  explicit FaultyStorage(Storage& inner) : inner_(inner) {}
  void set_full(bool full) { full_ = full; }
  bool full() const { return full_; }
  void fail_writes(int n, int after = 0) {
    passing_ = after;
    failing_ = n;
  }

  Status write_atomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) override;
  Status append_line(const std::filesystem::path& path, const std::string& line) override;
  Result<std::uint64_t> free_bytes(const std::filesystem::path& path) override;

 private:
  Status injected(const std::filesystem::path& path);
  Storage& inner_;
  std::atomic<bool> full_{false};
  std::atomic<int> failing_{0};
  std::atomic<int> passing_{0};
};

}  // namespace wood3d::acquisition
