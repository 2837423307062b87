// SPDX-License-Identifier: AGPL-3.0-or-later
// A session's manifest.jsonl on arbitrary bytes: summarize() and resume()
// (which verifies, repairs and accounts every cut) return a Status or a
// store, never crash. Each input gets a fresh session directory.
#include "fuzz_input.h"
#include "wood3d/acquisition/session_store.h"
#include "wood3d/acquisition/storage.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  const fs::path session = wood3d::fuzz::scratch_dir() / "sessions" / "s";
  std::error_code ec;
  fs::remove_all(session, ec);
  fs::create_directories(session / "sections", ec);
  {
    std::ofstream out(session / "manifest.jsonl", std::ios::binary);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  (void)wood3d::acquisition::SessionStore::summarize(session);
  wood3d::acquisition::DiskStorage disk;
  (void)wood3d::acquisition::SessionStore::resume(disk, session);
  return 0;
}
