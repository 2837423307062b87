// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// wood3dd's local control API: HTTP + JSON on 127.0.0.1 by default, every
// request carrying `Authorization: Bearer <token>` (the token file is made
// with mode 0600 at first start). The server thread never touches the
// station: it reads the status the daemon publishes and leaves commands in
// a mailbox the daemon's loop takes between turns.
//
//   GET  /v1/status                      state, session, counts, backlog, free disk
//   GET  /v1/sessions                    every session on disk, open or finished: figures, species, specimen, files
//   POST /v1/sessions   {"species","specimen","notes"}   start one (409 while one is active)
//   POST /v1/session/stop                stop acquiring; the session stays open
//   POST /v1/session/finish              finish it (volume and outputs written)
//   GET  /v1/sessions/<id>/files/<path>  a regular file inside a session (sections/0003.png, pipeline/volume.nrrd, ...),
//                                        streamed; symbolic links, devices, FIFOs and directories are refused (403)
//   GET  /v1/preview/latest.png          the newest mask of the active session
//   GET  /v1/preview/stream.mjpg         the viewfinder (MJPEG; X-Frame, X-Frame-Time per part)
//   GET  /v1/sessions/<id>/sections      the running session's per-section feedback (verdict, confidence, porosity, thumbnail)
//   POST /v1/sim/press                   press the simulated pedal (409 when the pedal is real)
//   POST /v1/sessions/<id>/mesh {"roi","sections","type","bin"}  mesh a box of the masks so far (mesh_service.h;
//                                        409 while a job runs); GET: the last job's state, report and files
//   GET  /, /<file>                      the operator's console (console/, no token: it holds none), docs/console.md
// Beyond loopback only over TLS (tls_identity.h; docs/console.md).
// Errors are 4xx with {"error": "..."}; cpp-httplib's exceptions stop here.
// The requests are answered by ControlApi (control_api.h); this is the HTTP around it.
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "control_api.h"
#include "tls_identity.h"
#include "wood3d/base/status.h"

namespace wood3d::daemon {

// "http://HOST:PORT" ("https://" with TLS), with an IPv6 address in brackets ("http://[::1]:8080").
std::string control_url(const std::string& host, int port, bool tls = false);
// 127.0.0.0/8, ::1 and localhost.
bool is_loopback(const std::string& host);

// The server's limits: silence allowed between reads of a request, the
// largest body accepted (413 beyond), and the worker threads.
inline constexpr int kReadTimeoutSeconds = 2;
inline constexpr std::size_t kMaxBodyBytes = 64 * 1024;
inline constexpr std::size_t kWorkers = 32;

// Reads the token file (refused when group or others may read it), or creates it (mode 0600, 32 random hex digits).
Result<std::string> load_or_create_token(const std::filesystem::path& path);

class ControlServer {
 public:
  // With `tls` (PEM certificate and key, checked by prepare_tls_identity)
  // the page and the API are served over TLS only; without, plain HTTP,
  // which start() refuses beyond loopback: the bearer token would cross
  // the network in clear.
  ControlServer(ControlState& state, std::filesystem::path data_dir, std::string token,
                std::filesystem::path console_root = {}, const TlsFiles& tls = {});
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Binds host:port (port 0: any free one) and serves on its own thread.
  Status start(const std::string& host, int port);
  int port() const { return port_; }
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<ControlApi> api_;  // used by the server thread until stop()
  int port_ = 0;
  bool tls_ = false;
  std::thread thread_;
};

}  // namespace wood3d::daemon
