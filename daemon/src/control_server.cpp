// SPDX-License-Identifier: AGPL-3.0-or-later
#include "control_server.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <string_view>

#include <httplib.h>

#include "wood3d/acquisition/session_store.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/log.h"

namespace wood3d::daemon {

namespace fs = std::filesystem;
using ordered_json = nlohmann::ordered_json;

void ControlState::publish(ordered_json status, bool session_active) {
  const std::lock_guard<std::mutex> lock(mutex_);
  status_ = std::move(status);
  active_ = session_active;
}

ordered_json ControlState::status() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

bool ControlState::session_active() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return active_;
}

Status ControlState::post(PendingCommand c) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (pending_) return failed_precondition("another command is being carried out; try again");
  if (c.command == Command::kStart && active_) return failed_precondition("a session is active: stop or finish it first");
  if (c.command != Command::kStart && !active_) return failed_precondition("no session is active");
  pending_ = std::move(c);
  return Status::ok();
}

std::optional<PendingCommand> ControlState::take() {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::optional<PendingCommand> c = std::move(pending_);
  pending_.reset();
  // A start taken is a session becoming active: from now on stop and finish
  // make sense and a second start does not.
  if (c && c->command == Command::kStart) active_ = true;
  return c;
}

Result<std::string> load_or_create_token(const fs::path& path) {
  std::error_code ec;
  if (fs::exists(path, ec)) {
    // A token others can read is no secret: refused, not used quietly.
    const fs::perms p = fs::status(path, ec).permissions();
    if (!ec && (p & (fs::perms::group_all | fs::perms::others_all)) != fs::perms::none) {
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(p) & 0777u);
      return failed_precondition("token file " + path.string() + ": mode " + mode +
                                 " lets group or others read it; expected 0600 (chmod 600 " + path.string() + ")");
    }
    Result<std::string> text = read_file(path, 4096);
    if (!text.is_ok()) return text.status();
    std::string t = *text;
    while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
    if (t.size() < 16) return invalid_argument("token file " + path.string() + ": shorter than 16 characters");
    return t;
  }
  unsigned char raw[16];
  std::ifstream urandom("/dev/urandom", std::ios::binary);
  if (!urandom.read(reinterpret_cast<char*>(raw), sizeof raw)) return io_error("read /dev/urandom for a token");
  std::string token;
  static const char* hex = "0123456789abcdef";
  for (unsigned char b : raw) {
    token += hex[b >> 4];
    token += hex[b & 15];
  }
  // Written whole under a temporary name (mode 0600 from the start), then
  // renamed: a crash never leaves an empty or partial token file.
  const std::filesystem::path temp = path.string() + ".tmp";
  ::unlink(temp.c_str());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return errno_status("create token file", temp, errno);
  const std::string line = token + "\n";
  const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(temp.c_str(), path.c_str()) != 0) {
    ::unlink(temp.c_str());
    return io_error("write token file " + path.string());
  }
  WOOD3D_RETURN_IF_ERROR(fsync_directory(path.has_parent_path() ? path.parent_path() : std::filesystem::path(".")));
  return token;
}

struct ControlServer::Impl {
  httplib::Server server;
};

namespace {

// Replies never throw: text from a request (a path, a field name) may not be
// valid UTF-8, and nlohmann's dump() would throw on it.
void reply(httplib::Response& res, int code, const ordered_json& body) {
  res.status = code;
  res.set_content(body.dump(2, ' ', false, ordered_json::error_handler_t::replace) + "\n", "application/json");
}

void error(httplib::Response& res, int code, const std::string& message) { reply(res, code, {{"error", message}}); }

ordered_json list_sessions(const fs::path& data_dir) {
  ordered_json list = ordered_json::array();
  std::error_code ec;
  std::vector<fs::path> dirs;
  for (const fs::directory_entry& e : fs::directory_iterator(data_dir / "sessions", ec))
    if (e.is_directory()) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& d : dirs) {
    const Result<acquisition::SessionSummary> s = acquisition::SessionStore::summarize(d);
    if (!s.is_ok() || !s->valid) continue;
    list.push_back({{"id", d.filename().string()}, {"finished", s->finished}, {"sections", s->sections}, {"missing", s->missing}});
  }
  return list;
}

// A relative path inside `root` without "..": the only files the API serves.
std::optional<fs::path> inside(const fs::path& root, const std::string& rel) {
  const fs::path p(rel);
  if (p.is_absolute() || rel.empty()) return std::nullopt;
  for (const fs::path& part : p)
    if (part == ".." || part == ".") return std::nullopt;
  return root / p;
}

// Equal or not in a time that depends only on the secret's length, so that
// timing replies tells nothing about how much of a guess was right.
bool same_secret(std::string_view given, std::string_view secret) {
  unsigned char diff = given.size() == secret.size() ? 0 : 1;
  for (std::size_t i = 0; i < secret.size(); ++i)
    diff |= static_cast<unsigned char>((i < given.size() ? given[i] : 0) ^ secret[i]);
  return diff == 0;
}

// Streams the regular file `rel` inside `root` (see open_regular_beneath: no
// symlink leaves it, devices, FIFOs and directories are refused) in pieces,
// never holding it whole in memory.
void send_file(httplib::Response& res, const fs::path& root, const fs::path& rel) {
  Result<OpenedFile> file = open_regular_beneath(root, rel);
  if (!file.is_ok()) {
    if (file.status().code() == ErrorCode::kNotFound) return error(res, 404, rel.string() + ": not found");
    return error(res, 403, rel.string() + ": not served (only regular files inside the session are)");
  }
  const std::string ext = rel.extension().string();
  const char* type = ext == ".png" ? "image/png" : ext == ".json" || ext == ".jsonl" ? "application/json" : "application/octet-stream";
  auto fd = std::make_shared<UniqueFd>(std::move(file->fd));
  const std::uint64_t size = file->size;
  res.status = 200;
  res.set_content_provider(
      static_cast<std::size_t>(size), type, [fd, size](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        char buffer[65536];
        const std::size_t want = std::min({length, sizeof buffer, static_cast<std::size_t>(size - offset)});
        ssize_t n;
        do {
          n = ::pread(fd->get(), buffer, want, static_cast<off_t>(offset));
        } while (n < 0 && errno == EINTR);
        // Shrunk or unreadable since it was opened: the length promised
        // cannot be kept, so the connection is closed rather than padded.
        if (n <= 0) return false;
        return sink.write(buffer, static_cast<std::size_t>(n));
      });
}

// A client that stays silent for 2 s between reads is dropped, bodies (only
// small JSON is ever posted) are capped, and the pool is larger than any
// plausible number of honest clients, so slow or large requests cannot
// leave none to answer GET /v1/status.
void set_limits(httplib::Server& s) {
  s.set_read_timeout(kReadTimeoutSeconds, 0);
  s.set_write_timeout(10, 0);
  s.set_keep_alive_timeout(kReadTimeoutSeconds);
  s.set_payload_max_length(kMaxBodyBytes);
  s.new_task_queue = [] { return new httplib::ThreadPool(kWorkers); };
}

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string control_url(const std::string& host, int port) {
  const bool v6 = host.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

ControlServer::ControlServer(ControlState& state, fs::path data_dir, std::string token) : impl_(std::make_unique<Impl>()) {
  httplib::Server& s = impl_->server;
  set_limits(s);
  const std::string bearer = "Bearer " + token;
  s.set_pre_routing_handler([bearer](const httplib::Request& req, httplib::Response& res) {
    if (!same_secret(req.get_header_value("Authorization"), bearer)) {
      error(res, 401, "missing or wrong bearer token (see the daemon's token file)");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  s.Get("/v1/status", [&state](const httplib::Request&, httplib::Response& res) { reply(res, 200, state.status()); });
  s.Get("/v1/sessions", [data_dir](const httplib::Request&, httplib::Response& res) {
    reply(res, 200, {{"sessions", list_sessions(data_dir)}});
  });
  s.Post("/v1/sessions", [&state](const httplib::Request& req, httplib::Response& res) {
    ordered_json body = req.body.empty() ? ordered_json::object() : ordered_json::parse(req.body, nullptr, false);
    if (body.is_discarded() || !body.is_object()) return error(res, 400, "body: expected a JSON object");
    for (auto it = body.begin(); it != body.end(); ++it) {
      if (it.key() != "species" && it.key() != "specimen" && it.key() != "notes")
        return error(res, 400, "body: unknown field '" + it.key() + "' (expected species, specimen, notes)");
      if (!it.value().is_string()) return error(res, 400, "body: " + it.key() + " must be a string");
    }
    if (body.contains("species")) {
      const std::string sp = body["species"].get<std::string>();
      if (sp != "spruce" && sp != "walnut" && sp != "honeycomb")
        return error(res, 400, "body: species '" + sp + "': expected spruce, walnut or honeycomb");
    }
    const ordered_json now = state.status();
    if (now.contains("open_session") && now["open_session"].is_string() && !body.empty())
      return error(res, 409, "session " + now["open_session"].get<std::string>() +
                                 " is open (stopped): POST /v1/sessions with an empty body resumes it; finish it before "
                                 "starting another with new details");
    const Status st = state.post({Command::kStart, body});
    if (!st.is_ok()) return error(res, 409, st.message());
    reply(res, 202, {{"accepted", "start"}});
  });
  for (const auto& [route, command] : {std::pair{"/v1/session/stop", Command::kStop}, {"/v1/session/finish", Command::kFinish}}) {
    const Command c = command;
    const std::string name = route;
    s.Post(route, [&state, c, name](const httplib::Request&, httplib::Response& res) {
      const Status st = state.post({c, {}});
      if (!st.is_ok()) return error(res, 409, st.message());
      reply(res, 202, {{"accepted", name.substr(name.rfind('/') + 1)}});
    });
  }
  s.Get(R"(/v1/sessions/([^/]+)/files/(.+))", [data_dir](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const std::optional<fs::path> session = inside(data_dir / "sessions", id);
    if (!session) return error(res, 400, "session id '" + id + "': not a plain name");
    const std::string rel = req.matches[2];
    if (!inside(*session, rel)) return error(res, 400, "path '" + rel + "': must be relative, without '..'");
    // The session is opened under sessions/ like any other part: a session
    // id that is a symbolic link is refused as well.
    send_file(res, data_dir / "sessions", fs::path(id) / rel);
  });
  s.Get("/v1/preview/latest.png", [&state, data_dir](const httplib::Request&, httplib::Response& res) {
    const ordered_json st = state.status();
    if (!st.contains("session") || !st["session"].is_string()) return error(res, 404, "no session is active");
    const fs::path masks = data_dir / "sessions" / st["session"].get<std::string>() / "pipeline" / "masks";
    std::error_code ec;
    fs::path newest;
    for (const fs::directory_entry& e : fs::directory_iterator(masks, ec))
      if (e.path().extension() == ".png" && e.path().filename().string()[0] != '.' && e.path() > newest) newest = e.path();
    if (newest.empty()) return error(res, 404, "no section processed yet");
    send_file(res, masks, newest.filename());
  });
  // cpp-httplib calls this outside its exception guard: nothing in it may
  // throw, and nothing from the request is echoed.
  s.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    const char* what = res.status == 404   ? "no such endpoint (see GET /v1/status)"
                       : res.status == 400 ? "malformed request"
                       : res.status == 405 ? "method not allowed here"
                       : res.status == 416 ? "range not satisfiable"
                       : res.status == 413 ? "request body too large"
                       : res.status == 414 ? "request URI too long"
                                           : "request refused";
    try {
      res.set_content(std::string("{\"error\": \"") + what + "\"}\n", "application/json");
    } catch (...) {
    }
  });
  s.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "internal error";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    error(res, 500, what);
  });
}

ControlServer::~ControlServer() { stop(); }

Status ControlServer::start(const std::string& host, int port) {
  httplib::Server& s = impl_->server;
  if (!is_loopback(host))
    log_warning("control", "the control API listens on " + host +
                           ", beyond loopback: anyone who can reach this address and read the token can drive the station, "
                           "and the traffic is not encrypted");
  if (port == 0) {
    port_ = s.bind_to_any_port(host.c_str());
    if (port_ < 0) return Status(ErrorCode::kUnavailable, "control API: cannot bind " + host);
  } else {
    if (!s.bind_to_port(host.c_str(), port))
      return Status(ErrorCode::kUnavailable, "control API: cannot bind " + host + ":" + std::to_string(port) + " (in use?)");
    port_ = port;
  }
  thread_ = std::thread([this] { impl_->server.listen_after_bind(); });
  return Status::ok();
}

void ControlServer::stop() {
  if (impl_) impl_->server.stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace wood3d::daemon
