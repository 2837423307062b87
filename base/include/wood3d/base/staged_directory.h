// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// An output directory that appears complete or not at all. Everything is
// written into a hidden sibling (".NAME.partial-PID"); commit() renames it to
// the final name. If the owner goes away without committing (an error, an
// exception, a signal handled by unwinding) the partial directory is removed,
// so no half-written output ever looks finished.
//
// Ownership: owns the partial directory until commit().

#include <filesystem>

#include "wood3d/base/status.h"

namespace wood3d {

class StagedDirectory {
 public:
  // Fails if `final_path` exists and `replace_existing` is false, or if it
  // exists and is not a directory.
  static Result<StagedDirectory> create(const std::filesystem::path& final_path, bool replace_existing);

  StagedDirectory(StagedDirectory&& other) noexcept;
  StagedDirectory& operator=(StagedDirectory&&) = delete;
  StagedDirectory(const StagedDirectory&) = delete;
  ~StagedDirectory();

  // Where to write now.
  const std::filesystem::path& path() const { return partial_; }
  const std::filesystem::path& final_path() const { return final_; }

  // Atomically publishes the directory (replacing an old one if allowed).
  Status commit();
  // Removes the partial directory now.
  void abandon();

 private:
  StagedDirectory(std::filesystem::path final_path, std::filesystem::path partial, bool replace)
      : final_(std::move(final_path)), partial_(std::move(partial)), replace_(replace) {}
  std::filesystem::path final_;
  std::filesystem::path partial_;
  bool replace_ = false;
  bool active_ = true;
};

}  // namespace wood3d
