// SPDX-License-Identifier: AGPL-3.0-or-later
// The control API's request handling (ControlApi::handle: the token, the
// routes, the start body, the session file paths) without sockets; the HTTP
// parsing before it is cpp-httplib's. An input is up to 8 requests
// separated by NUL bytes, after a first byte of flags (bit 0: a session is
// active; bit 1: one is open, stopped; bit 2: the loop takes each command
// between requests). Each request is "METHOD\nPATH\nName: value\n...\n\nBODY",
// the path already percent-decoded. What must hold, or the harness aborts:
// a wrong token gets 401 and nothing else; the status is one the API
// documents; every JSON reply parses and a 4xx carries "error"; a file
// served is a regular file whose real path lies under sessions/; a command
// is accepted exactly when the state allows it.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "control_api.h"
#include "fuzz_input.h"

namespace {

namespace fs = std::filesystem;
using wood3d::daemon::ApiReply;
using wood3d::daemon::ApiRequest;

constexpr const char* kToken = "0123456789abcdef0123456789abcdef";

void require(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz_control: %s\n", what);
  std::abort();
}

// data/sessions/S1 with a section, a manifest, a mask, and the hostile
// entries of issue 16: links to /etc/passwd and /dev/zero, a FIFO, a
// directory, a session id linked to /; a secret beside sessions/.
fs::path make_data_dir() {
  const fs::path data = wood3d::fuzz::scratch_dir() / "data";
  const fs::path s1 = data / "sessions" / "S1";
  fs::create_directories(s1 / "sections");
  fs::create_directories(s1 / "pipeline" / "masks");
  const auto write = [](const fs::path& p, const std::string& text) {
    std::FILE* f = std::fopen(p.c_str(), "wb");
    require(f != nullptr, "cannot create the scratch data directory");
    std::fputs(text.c_str(), f);
    std::fclose(f);
  };
  write(data / "token", std::string(kToken) + "\n");
  write(s1 / "sections" / "0001.png", "\x89PNG not really");
  write(s1 / "manifest.jsonl", "{\"kind\":\"session\"}\n");
  write(s1 / "pipeline" / "masks" / "0001.png", "mask");
  std::error_code ec;
  fs::create_symlink("/etc/passwd", s1 / "passwd", ec);
  fs::create_symlink("/dev/zero", s1 / "zero", ec);
  fs::create_symlink("../../token", s1 / "token", ec);
  fs::create_symlink("/", data / "sessions" / "root", ec);
  ::mkfifo((s1 / "fifo").c_str(), 0600);
  return data;
}

ApiRequest parse_request(std::string_view text) {
  ApiRequest r;
  const auto line = [&text]() {
    const std::size_t nl = text.find('\n');
    std::string l(text.substr(0, nl));
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    return l;
  };
  r.method = line();
  r.path = line();
  for (std::string h = line(); !h.empty(); h = line()) {
    const std::size_t colon = h.find(':');
    std::string value = colon == std::string::npos ? "" : h.substr(colon + 1);
    if (!value.empty() && value[0] == ' ') value.erase(0, 1);
    r.headers.emplace_back(h.substr(0, colon), value);
  }
  r.body = std::string(text);
  return r;
}

void check_file(const ApiReply& reply, const fs::path& sessions_real) {
  require(reply.status == 200, "a file with a status other than 200");
  struct stat st {};
  require(::fstat(reply.file->get(), &st) == 0 && S_ISREG(st.st_mode), "a file served that is not regular");
  require(static_cast<std::uint64_t>(st.st_size) == reply.file_size, "a file's size differs from its length");
  char target[4096];
  const std::string link = "/proc/self/fd/" + std::to_string(reply.file->get());
  const ssize_t n = ::readlink(link.c_str(), target, sizeof target - 1);
  require(n > 0, "readlink of a served fd");
  const std::string real(target, static_cast<std::size_t>(n));
  require(real.rfind(sessions_real.string() + "/", 0) == 0, "a file served from outside sessions/");
}

void check_reply(const ApiRequest& req, const ApiReply& reply, const fs::path& sessions_real) {
  static const std::set<int> documented = {200, 202, 400, 401, 403, 404, 405, 409};
  require(documented.count(reply.status) == 1, "an undocumented status");
  const bool authorised = wood3d::daemon::header_value(req, "Authorization") == std::string("Bearer ") + kToken;
  require(authorised == (reply.status != 401), "the token's verdict is wrong");
  if (reply.file) return check_file(reply, sessions_real);
  const nlohmann::json body = nlohmann::json::parse(reply.body, nullptr, false);
  require(!body.is_discarded() && body.is_object(), "a reply that is not a JSON object");
  if (reply.status >= 400) require(body.contains("error") && body["error"].is_string(), "an error without \"error\"");
  if (reply.status == 202) require(req.method == "POST", "a command accepted from a method other than POST");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const fs::path data_dir = make_data_dir();
  static const fs::path sessions_real = fs::canonical(data_dir / "sessions");
  if (size == 0) return 0;
  const unsigned flags = data[0];
  wood3d::daemon::ControlState state;
  nlohmann::ordered_json status = {{"state", "idle"}};
  if (flags & 1) status["session"] = "S1";
  if (flags & 2) status["open_session"] = "S1";
  state.publish(status, (flags & 1) != 0);
  const wood3d::daemon::ControlApi api(state, data_dir, kToken);
  std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  bool pending = false;
  for (int i = 0; i < 8 && !rest.empty(); ++i) {
    const std::size_t nul = rest.find('\0');
    const ApiRequest req = parse_request(rest.substr(0, nul));
    rest = nul == std::string_view::npos ? std::string_view() : rest.substr(nul + 1);
    const bool active = state.session_active();
    const ApiReply reply = api.handle(req);
    check_reply(req, reply, sessions_real);
    const bool command = req.method == "POST" && (req.path == "/v1/session/stop" || req.path == "/v1/session/finish");
    if (command && reply.status != 401)
      require((reply.status == 202) == (active && !pending), "stop or finish accepted when it should not be, or refused");
    if (reply.status == 202 && req.path == "/v1/sessions") require(!active && !pending, "a start accepted while a session is active");
    pending = pending || reply.status == 202;
    if (flags & 4) {
      (void)state.take();
      pending = false;
    }
  }
  return 0;
}
