// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A test's own folder under the system's temporary directory:
// wood3d-PREFIX-NAME-PID, so that test binaries, cases and parallel runs
// never share one. Whatever a previous run left there is removed first.

#include <unistd.h>

#include <filesystem>
#include <string>

namespace wood3d::test_support {

// The folder's path, nothing there: for the code under test to create.
inline std::filesystem::path scratch_path(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("wood3d-" + prefix + "-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  return p;
}

// The folder, created empty.
inline std::filesystem::path fresh_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = scratch_path(prefix, name);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace wood3d::test_support
