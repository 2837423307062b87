// SPDX-License-Identifier: AGPL-3.0-or-later
#include "control_server.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <fstream>

#include <httplib.h>

#include "wood3d/base/file_util.h"
#include "wood3d/base/log.h"

namespace wood3d::daemon {

namespace fs = std::filesystem;
using ordered_json = nlohmann::ordered_json;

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
  // Mode 0600 from the start; written whole and renamed (base's one durable
  // write): a crash never leaves an empty or partial token file.
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(path, token + "\n", 0600).with_context("token file"));
  return token;
}

struct ControlServer::Impl {
  std::unique_ptr<httplib::Server> server;  // an httplib::SSLServer with TLS
  PreviewHub* hub = nullptr;  // the state's: closed at stop() so that viewers end
};

namespace {

// The request as ControlApi takes it, and its reply back into httplib's:
// a file is streamed in 64 KiB pieces, never held whole in memory.
ApiRequest to_api(const httplib::Request& req) {
  ApiRequest r{req.method, req.path, {}, req.body};
  for (const auto& [key, value] : req.headers) r.headers.emplace_back(key, value);
  return r;
}

// The viewfinder: one part per new frame; with no frame for a second a
// keep-alive part (empty text/plain), so that a client that went away is
// found by the failed write within seconds and its worker freed.
void stream_preview(PreviewHub& hub, std::shared_ptr<void> viewer, httplib::Response& res) {
  auto seq = std::make_shared<std::uint64_t>(hub.frames());
  res.status = 200;
  res.set_header("Cache-Control", "no-store");
  res.set_chunked_content_provider(
      "multipart/x-mixed-replace; boundary=wood3dframe",
      [&hub, viewer, seq](std::size_t, httplib::DataSink& sink) {
        const std::optional<PreviewHub::Jpeg> jpeg = hub.wait_newer(*seq, std::chrono::milliseconds(1000));
        if (hub.closed()) return false;
        if (!jpeg) {
          static constexpr std::string_view kAlive = "--wood3dframe\r\nContent-Type: text/plain\r\nContent-Length: 0\r\n\r\n\r\n";
          return sink.write(kAlive.data(), kAlive.size());
        }
        *seq = jpeg->seq;
        const std::string head = "--wood3dframe\r\nContent-Type: image/jpeg\r\nContent-Length: " +
                                 std::to_string(jpeg->bytes->size()) + "\r\nX-Frame: " + std::to_string(jpeg->seq) +
                                 "\r\nX-Frame-Time: " + std::to_string(jpeg->captured_unix_ms) + "\r\n\r\n";
        return sink.write(head.data(), head.size()) && sink.write(jpeg->bytes->data(), jpeg->bytes->size()) &&
               sink.write("\r\n", 2);
      });
}

void to_httplib(ApiReply reply, httplib::Response& res, PreviewHub& hub) {
  if (reply.viewer) return stream_preview(hub, std::move(reply.viewer), res);
  res.status = reply.status;
  if (!reply.file) return res.set_content(reply.body, reply.content_type.c_str());
  std::shared_ptr<UniqueFd> fd = std::move(reply.file);
  const std::uint64_t size = reply.file_size;
  res.set_content_provider(
      static_cast<std::size_t>(size), reply.content_type.c_str(),
      [fd, size](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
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

std::string control_url(const std::string& host, int port, bool tls) {
  const bool v6 = host.find(':') != std::string::npos;
  return (tls ? "https://" : "http://") + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

ControlServer::ControlServer(ControlState& state, fs::path data_dir, std::string token, fs::path console_root,
                             const TlsFiles& tls)
    : impl_(std::make_unique<Impl>()),
      api_(std::make_unique<ControlApi>(state, std::move(data_dir), std::move(token), std::move(console_root))),
      tls_(!tls.empty()) {
  if (tls_) impl_->server = std::make_unique<httplib::SSLServer>(tls.certificate.c_str(), tls.key.c_str());
  else impl_->server = std::make_unique<httplib::Server>();
  httplib::Server& s = *impl_->server;
  impl_->hub = &state.preview();
  set_limits(s);
  // Every method and path (newlines too, hence not ".*") goes to
  // ControlApi, which checks the token first and answers unknown ones.
  const char* any = R"([\s\S]*)";
  const auto forward = [api = api_.get(), hub = &state.preview()](const httplib::Request& req, httplib::Response& res) {
    to_httplib(api->handle(to_api(req)), res, *hub);
  };
  s.Get(any, forward);
  s.Post(any, forward);
  s.Put(any, forward);
  s.Patch(any, forward);
  s.Delete(any, forward);
  s.Options(any, forward);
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
    res.status = 500;
    res.set_content(error_reply(500, what).body, "application/json");
  });
}

ControlServer::~ControlServer() { stop(); }

Status ControlServer::start(const std::string& host, int port) {
  httplib::Server& s = *impl_->server;
  if (!is_loopback(host) && !tls_)
    return failed_precondition("control API: refused to listen on " + host +
                               " (beyond loopback) over plain HTTP: the bearer token would cross the network in clear");
  if (!s.is_valid()) return failed_precondition("control API: OpenSSL refused the TLS certificate or key");
  if (port == 0) {
    port_ = s.bind_to_any_port(host.c_str());
    if (port_ < 0) return Status(ErrorCode::kUnavailable, "control API: cannot bind " + host);
  } else {
    if (!s.bind_to_port(host.c_str(), port))
      return Status(ErrorCode::kUnavailable, "control API: cannot bind " + host + ":" + std::to_string(port) + " (in use?)");
    port_ = port;
  }
  thread_ = std::thread([this] { impl_->server->listen_after_bind(); });
  return Status::ok();
}

void ControlServer::stop() {
  if (impl_ && impl_->hub != nullptr) impl_->hub->close();
  if (impl_) impl_->server->stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace wood3d::daemon
