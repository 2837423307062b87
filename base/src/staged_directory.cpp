// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/staged_directory.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>

#include "wood3d/base/file_util.h"

namespace wood3d {
namespace fs = std::filesystem;

Result<StagedDirectory> StagedDirectory::create(const fs::path& final_path, bool replace_existing) {
  if (final_path.empty()) return invalid_argument("output directory: empty path");
  const fs::path clean = final_path.lexically_normal();
  fs::path name = clean.filename();
  if (name.empty()) name = clean.parent_path().filename();  // "out/" -> "out"
  const fs::path parent = clean.has_parent_path() && !clean.parent_path().empty() ? clean.parent_path() : ".";
  const fs::path final_clean = parent / name;
  std::error_code ec;
  if (fs::exists(final_clean, ec)) {
    if (!fs::is_directory(final_clean, ec))
      return invalid_argument(final_clean.string() + ": exists and is not a directory");
    if (!replace_existing)
      return invalid_argument(final_clean.string() + ": already exists (use --force to replace it)");
  }
  if (!fs::is_directory(parent, ec)) return not_found(parent.string() + ": parent directory does not exist");
  const fs::path partial = parent / ("." + name.string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(partial, ec);  // a leftover of an earlier run with the same pid
  if (!fs::create_directory(partial, ec)) return errno_status("create directory", partial, ec.value());
  return StagedDirectory(final_clean, partial, replace_existing);
}

StagedDirectory::StagedDirectory(StagedDirectory&& o) noexcept
    : final_(std::move(o.final_)), partial_(std::move(o.partial_)), replace_(o.replace_), active_(o.active_) {
  o.active_ = false;
}

StagedDirectory::~StagedDirectory() { abandon(); }

void StagedDirectory::abandon() {
  if (!active_) return;
  std::error_code ec;
  fs::remove_all(partial_, ec);
  active_ = false;
}

Status StagedDirectory::commit() {
  if (!active_) return failed_precondition("output directory already committed or abandoned");
  std::error_code ec;
  const fs::path parent = final_.parent_path().empty() ? fs::path(".") : final_.parent_path();
  fs::path old;
  if (fs::exists(final_, ec)) {
    if (!replace_) return invalid_argument(final_.string() + ": appeared while writing; not replaced");
    old = parent / ("." + final_.filename().string() + ".old-" + std::to_string(::getpid()));
    fs::remove_all(old, ec);
    if (::rename(final_.c_str(), old.c_str()) != 0) return errno_status("rename aside", final_, errno);
  }
  if (::rename(partial_.c_str(), final_.c_str()) != 0) {
    const int err = errno;
    if (!old.empty()) (void)::rename(old.c_str(), final_.c_str());  // put the old one back
    return errno_status("rename into place", final_, err);
  }
  active_ = false;
  WOOD3D_RETURN_IF_ERROR(fsync_directory(parent));
  if (!old.empty()) fs::remove_all(old, ec);
  return Status::ok();
}

}  // namespace wood3d
