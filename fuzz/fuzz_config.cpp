// SPDX-License-Identifier: AGPL-3.0-or-later
// The daemon's TOML config loader on arbitrary text: every error a Status.
#include "daemon_config.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = wood3d::fuzz::write_input("c.toml", data, size);
  (void)wood3d::daemon::load_daemon_config(p);
  return 0;
}
