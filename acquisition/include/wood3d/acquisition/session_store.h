// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A session on disk, built so that a section, once reported stored, is never
// lost, and a crash at any instant leaves a state the next start can account
// for completely.
//
//   DIR/sessions/<id>/manifest.jsonl   one JSON object per line, each with
//                                      its own CRC-32 ("crc"):
//     {"kind":"session", "id", "created", "info"}      first line
//     {"kind":"cut", "index"}           written *before* the microtome is
//                                       stepped: if the daemon dies during the
//                                       cycle, the section is known to be cut
//     {"kind":"section", "index", "png", "png_bytes", "png_crc32", "json",
//      "json_crc32"}                    after both files are durable
//     {"kind":"missing", "index", "reason"}   cut, but not imaged
//     {"kind":"finished", "summary"}
//   DIR/sessions/<id>/sections/NNNN.png, NNNN.json
//
// Files are written to a temporary name, fsynced, renamed, directory
// fsynced (Storage); the manifest line comes last. resume() checks every
// line against the files (sizes and CRCs), drops a torn last line, removes
// temporaries, turns a dangling "cut" into either a recovered section (both
// files complete) or a "missing" line, and continues the numbering.
//
// Thread-safety: one thread at a time (the acquisition thread).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "wood3d/base/png.h"
#include "wood3d/acquisition/storage.h"
#include "wood3d/base/image.h"
#include "wood3d/base/status.h"

namespace wood3d::acquisition {

struct StoredSection {
  int index = 0;
  std::filesystem::path png, json;  // absolute
  std::uint64_t png_bytes = 0;
  std::uint32_t png_crc = 0;
};

struct MissingSection {
  int index = 0;
  std::string reason;
};

// What resume() found and did; empty when the session was consistent.
struct RecoveryReport {
  int sections = 0;                  // stored sections verified
  std::vector<int> recovered;        // complete on disk, manifest line added
  std::vector<int> cut_not_imaged;   // dangling cuts, now "missing" lines
  std::vector<int> damaged;          // stored sections whose files no longer match, now "missing" lines
  std::vector<std::string> problems; // anything else, in words (file, what)
  int temporaries_removed = 0;
  bool torn_line_dropped = false;
  bool clean() const { return recovered.empty() && cut_not_imaged.empty() && problems.empty() && !torn_line_dropped; }
};

// What a session directory's manifest says, read without repairing anything.
struct SessionSummary {
  bool valid = false;  // has its session line
  bool finished = false;
  int sections = 0, missing = 0;
};

class SessionStore {
 public:
  static Result<SessionSummary> summarize(const std::filesystem::path& session_dir);
  // A new session directory DIR/sessions/<id>; kFailedPrecondition if it exists.
  static Result<std::unique_ptr<SessionStore>> create(Storage& storage, const std::filesystem::path& data_dir,
                                                      const std::string& id, const nlohmann::ordered_json& info);
  // An existing session, checked and repaired as described above.
  static Result<std::unique_ptr<SessionStore>> resume(Storage& storage, const std::filesystem::path& session_dir);
  // The newest session in DIR/sessions without a "finished" line, if any.
  static Result<std::optional<std::filesystem::path>> find_open(const std::filesystem::path& data_dir);

  Status record_cut(int index);
  // PNG + sidecar + manifest line. On failure nothing of the section is
  // left under a final name (the sidecar of a failed attempt is removed
  // together with its PNG) and the call can be repeated.
  Status put_section(int index, const ImageU8& rgb, nlohmann::ordered_json sidecar);
  Status put_missing(int index, const std::string& reason);
  Status finish(const nlohmann::ordered_json& summary);

  const std::string& id() const { return id_; }
  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path sections_dir() const { return dir_ / "sections"; }
  int next_index() const { return next_index_; }
  bool finished() const { return finished_; }
  const std::vector<StoredSection>& sections() const { return sections_; }
  const std::vector<MissingSection>& missing() const { return missing_; }
  const RecoveryReport& recovery() const { return recovery_; }
  nlohmann::ordered_json info() const { return info_; }

  void set_compression(PngCompression c) { compression_ = c; }
  Storage& storage() { return storage_; }

  static std::string section_stem(int index);  // "0007"

 private:
  SessionStore(Storage& storage, std::filesystem::path dir);
  Status append(nlohmann::ordered_json line);
  // resume()'s steps.
  struct Replayed;
  Replayed replay(const std::vector<std::string>& lines);
  void remove_temporaries();
  Status verify_section(int index, const nlohmann::ordered_json& line);
  Status settle_cut(int index);

  Storage& storage_;
  std::filesystem::path dir_;
  std::string id_;
  nlohmann::ordered_json info_;
  int next_index_ = 0;
  bool finished_ = false;
  PngCompression compression_ = PngCompression::kFast;
  std::vector<StoredSection> sections_;
  std::vector<MissingSection> missing_;
  RecoveryReport recovery_;
};

}  // namespace wood3d::acquisition
