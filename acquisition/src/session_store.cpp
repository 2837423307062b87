// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/acquisition/session_store.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <map>
#include <set>
#include <system_error>

#include "wood3d/base/file_util.h"
#include "wood3d/base/log.h"

namespace wood3d::acquisition {
namespace fs = std::filesystem;
using ordered_json = nlohmann::ordered_json;

namespace {

constexpr const char* kManifest = "manifest.jsonl";

std::string hex32(std::uint32_t v) {
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

std::uint32_t crc_of(const std::string& s) {
  return crc32_of(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
}

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// A line's checksum covers its JSON without the "crc" member.
std::string seal(ordered_json line) {
  line.erase("crc");
  const std::string body = line.dump(-1, ' ', false, ordered_json::error_handler_t::replace);
  line["crc"] = hex32(crc_of(body));
  return line.dump(-1, ' ', false, ordered_json::error_handler_t::replace);
}

// The line's object when its checksum holds.
std::optional<ordered_json> unseal(const std::string& text) {
  ordered_json j = ordered_json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("crc") || !j["crc"].is_string()) return std::nullopt;
  const std::string crc = j["crc"].get<std::string>();
  j.erase("crc");
  if (hex32(crc_of(j.dump(-1, ' ', false, ordered_json::error_handler_t::replace))) != crc) return std::nullopt;
  return j;
}

Result<std::uint32_t> file_crc(const fs::path& path, std::uint64_t* bytes) {
  Result<std::string> data = read_file(path);
  if (!data.is_ok()) return data.status();
  *bytes = data->size();
  return crc_of(*data);
}

// A manifest's complete lines. A last line without its newline was torn by a
// crash mid-append: `torn`, and `complete_bytes` the text before it.
struct ManifestLines {
  std::vector<std::string> lines;
  std::size_t complete_bytes = 0;
  bool torn = false;
};

ManifestLines split_lines(const std::string& text) {
  ManifestLines out;
  std::size_t& at = out.complete_bytes;
  while (at < text.size()) {
    const std::size_t nl = text.find('\n', at);
    if (nl == std::string::npos) {
      out.torn = true;
      break;
    }
    out.lines.push_back(text.substr(at, nl - at));
    at = nl + 1;
  }
  return out;
}

// The sizes and CRCs of a section's two files when both are complete and
// belong together: the sidecar names its PNG's size and CRC, and a pair
// from two different attempts is not a section.
struct SectionFiles {
  std::uint64_t png_bytes = 0;
  std::uint32_t png_crc = 0, json_crc = 0;
};

std::optional<SectionFiles> paired_files(const fs::path& png, const fs::path& json) {
  SectionFiles f;
  std::uint64_t json_bytes = 0;
  Result<std::uint32_t> pc = file_crc(png, &f.png_bytes);
  Result<std::uint32_t> jc = file_crc(json, &json_bytes);
  if (!pc.is_ok() || !jc.is_ok()) return std::nullopt;
  Result<std::string> side = read_file(json);
  const ordered_json sj = side.is_ok() ? ordered_json::parse(*side, nullptr, false) : ordered_json();
  if (!(sj.is_object() && sj.contains("png") && sj["png"].is_object() && sj["png"].value("crc32", "") == hex32(*pc) &&
        sj["png"].value("bytes", std::uint64_t{0}) == f.png_bytes))
    return std::nullopt;
  f.png_crc = *pc;
  f.json_crc = *jc;
  return f;
}

}  // namespace

std::string SessionStore::section_stem(int index) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04d", index);
  return buf;
}

SessionStore::SessionStore(Storage& storage, fs::path dir) : storage_(storage), dir_(std::move(dir)) {}

Status SessionStore::append(ordered_json line) {
  return storage_.append_line(dir_ / kManifest, seal(std::move(line)));
}

Result<std::unique_ptr<SessionStore>> SessionStore::create(Storage& storage, const fs::path& data_dir,
                                                           const std::string& id, const ordered_json& info) {
  if (id.empty() || id.find('/') != std::string::npos || id.front() == '.')
    return invalid_argument("session id '" + id + "': must be a plain, non-empty name");
  const fs::path dir = data_dir / "sessions" / id;
  std::error_code ec;
  if (fs::exists(dir, ec)) return failed_precondition("session " + dir.string() + " exists already");
  fs::create_directories(dir / "sections", ec);
  if (ec) return io_error("create " + (dir / "sections").string() + ": " + ec.message());
  WOOD3D_RETURN_IF_ERROR(fsync_directory(data_dir));
  WOOD3D_RETURN_IF_ERROR(fsync_directory(data_dir / "sessions"));
  std::unique_ptr<SessionStore> s(new SessionStore(storage, dir));
  s->id_ = id;
  s->info_ = info;
  // The first line whole or not at all: a manifest is never empty.
  const std::string first = seal({{"kind", "session"}, {"id", id}, {"created", utc_now()}, {"info", info}}) + "\n";
  WOOD3D_RETURN_IF_ERROR(storage.write_atomically(
      dir / kManifest, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(first.data()), first.size())));
  return s;
}

Result<SessionSummary> SessionStore::summarize(const fs::path& session_dir) {
  Result<std::string> text = read_file(session_dir / kManifest);
  if (!text.is_ok()) return text.status();
  SessionSummary out;
  for (const std::string& line : split_lines(*text).lines) {  // a torn last line counts for nothing
    const std::optional<ordered_json> j = unseal(line);
    if (!j) continue;
    const std::string kind = j->value("kind", "");
    if (kind == "session") out.valid = true;
    else if (kind == "finished") out.finished = true;
    else if (kind == "section") ++out.sections;
    else if (kind == "missing") ++out.missing, out.sections -= j->value("damaged", false) ? 1 : 0;
  }
  return out;
}

Result<std::optional<fs::path>> SessionStore::find_open(const fs::path& data_dir) {
  std::error_code ec;
  const fs::path root = data_dir / "sessions";
  if (!fs::exists(root, ec)) return std::optional<fs::path>{};
  std::vector<fs::path> open;
  for (const fs::directory_entry& e : fs::directory_iterator(root, ec)) {
    if (!e.is_directory()) continue;
    Result<SessionSummary> s = summarize(e.path());
    // Not a session, or one whose first line never made it to disk: it has
    // no sections either (the first line is written before anything else).
    if (!s.is_ok() || !s->valid) continue;
    if (!s->finished) open.push_back(e.path());
  }
  if (ec) return io_error("list " + root.string() + ": " + ec.message());
  if (open.empty()) return std::optional<fs::path>{};
  std::sort(open.begin(), open.end());  // ids start with the creation time
  return std::optional<fs::path>{open.back()};
}

// What the manifest's lines say of each cut index: its state ("cut",
// "section" or "missing") and, for a section, its line.
struct SessionStore::Replayed {
  std::map<int, std::string> state;
  std::map<int, ordered_json> section_lines;
};

Result<std::unique_ptr<SessionStore>> SessionStore::resume(Storage& storage, const fs::path& session_dir) {
  std::unique_ptr<SessionStore> s(new SessionStore(storage, session_dir));
  const fs::path manifest = session_dir / kManifest;
  Result<std::string> text = read_file(manifest);
  if (!text.is_ok()) return text.status().with_context("resume session");
  const ManifestLines m = split_lines(*text);
  if (m.torn) {
    // Rewrite the manifest without the torn tail, durably.
    s->recovery_.torn_line_dropped = true;
    WOOD3D_RETURN_IF_ERROR(write_file_atomically(manifest, text->substr(0, m.complete_bytes)));
  }
  const Replayed replayed = s->replay(m.lines);
  if (s->id_.empty()) return Status(ErrorCode::kCorrupt, manifest.string() + ": no session line");
  s->remove_temporaries();
  for (const auto& [index, st] : replayed.state) {
    if (st == "section") WOOD3D_RETURN_IF_ERROR(s->verify_section(index, replayed.section_lines.at(index)));
    else if (st == "cut") WOOD3D_RETURN_IF_ERROR(s->settle_cut(index));
  }
  std::sort(s->missing_.begin(), s->missing_.end(), [](const MissingSection& a, const MissingSection& b) { return a.index < b.index; });
  s->next_index_ = replayed.state.empty() ? 0 : replayed.state.rbegin()->first + 1;
  return s;
}

// The session's id, info and finished flag, the missing sections, and each
// index's state; a line whose checksum fails is a problem, not a state.
SessionStore::Replayed SessionStore::replay(const std::vector<std::string>& lines) {
  Replayed out;
  const fs::path manifest = dir_ / kManifest;
  int line_no = 0;
  for (const std::string& line : lines) {
    ++line_no;
    const std::optional<ordered_json> j = unseal(line);
    if (!j) {
      recovery_.problems.push_back(manifest.string() + " line " + std::to_string(line_no) + ": checksum or JSON invalid, ignored");
      continue;
    }
    const std::string kind = j->value("kind", "");
    if (kind == "session") {
      id_ = j->value("id", "");
      if (j->contains("info")) info_ = (*j)["info"];
    } else if (kind == "finished") {
      finished_ = true;
    } else if (kind == "cut" || kind == "section" || kind == "missing") {
      const int index = j->value("index", -1);
      if (index < 0) {
        recovery_.problems.push_back(manifest.string() + " line " + std::to_string(line_no) + ": no index");
        continue;
      }
      // A later kind wins over "cut"; "section" and "missing" are final,
      // but for a section found damaged at a resume, listed missing after it.
      std::string& st = out.state[index];
      if (st.empty() || st == "cut" || (kind == "missing" && j->value("damaged", false))) st = kind;
      if (kind == "section") out.section_lines[index] = *j;
      if (kind == "missing") missing_.push_back({index, j->value("reason", "")});
    }
  }
  return out;
}

// Temporaries of interrupted writes.
void SessionStore::remove_temporaries() {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(sections_dir(), ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 1 && name.front() == '.' && name.find(".tmp-") != std::string::npos) {
      fs::remove(e.path(), ec);
      ++recovery_.temporaries_removed;
    }
  }
}

// A stored section whose files still match its manifest line; one that no
// longer does is not a silent hole: listed missing, its files left for
// inspection.
Status SessionStore::verify_section(int index, const ordered_json& line) {
  const fs::path png = sections_dir() / (section_stem(index) + ".png");
  const fs::path json = sections_dir() / (section_stem(index) + ".json");
  std::uint64_t png_bytes = 0, json_bytes = 0;
  Result<std::uint32_t> pc = file_crc(png, &png_bytes);
  Result<std::uint32_t> jc = file_crc(json, &json_bytes);
  std::string damage;
  if (!pc.is_ok() || hex32(*pc) != line.value("png_crc32", "") || png_bytes != line.value("png_bytes", std::uint64_t{0}))
    damage = png.string() + ": " + (pc.is_ok() ? "checksum does not match the manifest" : pc.status().message());
  else if (!jc.is_ok() || hex32(*jc) != line.value("json_crc32", ""))
    damage = json.string() + ": " + (jc.is_ok() ? "checksum does not match the manifest" : jc.status().message());
  if (!damage.empty()) {
    recovery_.problems.push_back(damage);
    recovery_.damaged.push_back(index);
    const std::string reason = "damaged after it was stored: " + damage;
    WOOD3D_RETURN_IF_ERROR(append({{"kind", "missing"}, {"index", index}, {"reason", reason}, {"damaged", true}}));
    missing_.push_back({index, reason});
    return Status::ok();
  }
  sections_.push_back({index, png, json, png_bytes, *pc});
  ++recovery_.sections;
  return Status::ok();
}

// A cut without its section line: a recovered section when both files are
// complete under their final names (the sidecar is written after the PNG,
// so only the manifest line is missing), else cut but not imaged.
Status SessionStore::settle_cut(int index) {
  const fs::path png = sections_dir() / (section_stem(index) + ".png");
  const fs::path json = sections_dir() / (section_stem(index) + ".json");
  std::error_code ec;
  if (fs::exists(png, ec) && fs::exists(json, ec)) {
    if (const std::optional<SectionFiles> f = paired_files(png, json)) {
      WOOD3D_RETURN_IF_ERROR(append({{"kind", "section"}, {"index", index},
                                     {"png", "sections/" + png.filename().string()}, {"png_bytes", f->png_bytes},
                                     {"png_crc32", hex32(f->png_crc)}, {"json", "sections/" + json.filename().string()},
                                     {"json_crc32", hex32(f->json_crc)}, {"recovered", true}}));
      sections_.push_back({index, png, json, f->png_bytes, f->png_crc});
      recovery_.recovered.push_back(index);
      return Status::ok();
    }
  }
  // A PNG without its sidecar is an interrupted write: not a section.
  fs::remove(png, ec);
  fs::remove(json, ec);
  const std::string reason = "cut, not imaged: the daemon stopped during the cycle";
  WOOD3D_RETURN_IF_ERROR(append({{"kind", "missing"}, {"index", index}, {"reason", reason}}));
  missing_.push_back({index, reason});
  recovery_.cut_not_imaged.push_back(index);
  return Status::ok();
}

Status SessionStore::record_cut(int index) {
  if (finished_) return failed_precondition("session " + id_ + " is finished");
  if (index != next_index_)
    return failed_precondition("section " + std::to_string(index) + " cut out of order (next is " + std::to_string(next_index_) + ")");
  WOOD3D_RETURN_IF_ERROR(append({{"kind", "cut"}, {"index", index}}));
  ++next_index_;
  return Status::ok();
}

Status SessionStore::put_section(int index, const ImageU8& rgb, ordered_json sidecar) {
  const std::string stem = section_stem(index);
  const fs::path png = sections_dir() / (stem + ".png");
  const fs::path json = sections_dir() / (stem + ".json");
  Result<std::vector<std::uint8_t>> bytes = encode_png_fast(rgb, compression_);
  if (!bytes.is_ok()) return bytes.status();
  const std::uint32_t png_crc = crc32_of(bytes->data(), bytes->size());
  sidecar["png"] = {{"file", png.filename().string()}, {"bytes", bytes->size()}, {"crc32", hex32(png_crc)}};
  const std::string side = sidecar.dump(2) + "\n";
  WOOD3D_RETURN_IF_ERROR(storage_.write_atomically(png, *bytes));
  const Status js = storage_.write_atomically(
      json, std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(side.data()), side.size()));
  std::error_code ec;
  if (!js.is_ok()) {
    fs::remove(png, ec);  // a PNG without its sidecar is not a section
    (void)fsync_directory(sections_dir());
    return js;
  }
  const Status ms = append({{"kind", "section"}, {"index", index}, {"png", "sections/" + png.filename().string()},
                            {"png_bytes", bytes->size()}, {"png_crc32", hex32(png_crc)},
                            {"json", "sections/" + json.filename().string()}, {"json_crc32", hex32(crc_of(side))}});
  // On a manifest failure both files stay: they are complete, and a retry
  // rewrites them (or recovery pairs them with the "cut" line).
  if (!ms.is_ok()) return ms;
  sections_.push_back({index, png, json, bytes->size(), png_crc});
  return Status::ok();
}

Status SessionStore::put_missing(int index, const std::string& reason) {
  WOOD3D_RETURN_IF_ERROR(append({{"kind", "missing"}, {"index", index}, {"reason", reason}}));
  missing_.push_back({index, reason});
  return Status::ok();
}

Status SessionStore::finish(const ordered_json& summary) {
  if (finished_) return Status::ok();
  // A cut whose section never arrived (finished while paused on storage) is
  // listed, so that the finished manifest accounts for every cut.
  std::set<int> accounted;
  for (const StoredSection& x : sections_) accounted.insert(x.index);
  for (const MissingSection& m : missing_) accounted.insert(m.index);
  for (int index = 0; index < next_index_; ++index)
    if (accounted.count(index) == 0)
      WOOD3D_RETURN_IF_ERROR(put_missing(index, "cut, not imaged: the session was finished before the section was stored"));
  WOOD3D_RETURN_IF_ERROR(append({{"kind", "finished"}, {"time", utc_now()}, {"summary", summary}}));
  finished_ = true;
  return Status::ok();
}

}  // namespace wood3d::acquisition
