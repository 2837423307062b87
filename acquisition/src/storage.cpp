// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/acquisition/storage.h"

#include "wood3d/base/file_util.h"

namespace wood3d::acquisition {

Status DiskStorage::write_atomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  return write_file_atomically(path, bytes);
}

Status DiskStorage::append_line(const std::filesystem::path& path, const std::string& line) {
  return append_line_durably(path, line);
}

Result<std::uint64_t> DiskStorage::free_bytes(const std::filesystem::path& path) { return wood3d::free_bytes(path); }

Status FaultyStorage::injected(const std::filesystem::path& path) {
  if (full_) return Status(ErrorCode::kNoSpace, "write " + path.string() + ": No space left on device (injected)");
  if (failing_.load() > 0 && passing_.fetch_sub(1) > 0) return Status::ok();
  int n = failing_.load();
  while (n > 0 && !failing_.compare_exchange_weak(n, n - 1)) {
  }
  if (n > 0) return Status(ErrorCode::kIo, "write " + path.string() + ": Input/output error (injected)");
  return Status::ok();
}

Status FaultyStorage::write_atomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
  WOOD3D_RETURN_IF_ERROR(injected(path));
  return inner_.write_atomically(path, bytes);
}

Status FaultyStorage::append_line(const std::filesystem::path& path, const std::string& line) {
  WOOD3D_RETURN_IF_ERROR(injected(path));
  return inner_.append_line(path, line);
}

Result<std::uint64_t> FaultyStorage::free_bytes(const std::filesystem::path& path) {
  if (full_) return std::uint64_t{0};
  return inner_.free_bytes(path);
}

}  // namespace wood3d::acquisition
