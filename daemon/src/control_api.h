// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The control API's requests without HTTP: ControlApi::handle takes a
// method, a decoded path, the headers and the body and gives the reply
// (status, JSON, or a file opened for streaming). ControlServer
// (control_server.h) is cpp-httplib around it; fuzz/fuzz_control.cpp calls
// it directly. The endpoints are listed in control_server.h.
//
// Thread-safety: ControlState is shared by the server's workers and the
// daemon's loop (its mutex guards every member); ControlApi is immutable
// after construction and may be called from any number of threads.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "wood3d/base/file_util.h"
#include "wood3d/base/status.h"

namespace wood3d::daemon {

enum class Command { kStart, kStop, kFinish };

struct PendingCommand {
  Command command = Command::kStop;
  nlohmann::ordered_json info;  // for kStart
};

class ControlState {
 public:
  void publish(nlohmann::ordered_json status, bool session_active);
  nlohmann::ordered_json status() const;
  bool session_active() const;
  // kFailedPrecondition when the command makes no sense now or one is pending.
  Status post(PendingCommand c);
  std::optional<PendingCommand> take();

 private:
  mutable std::mutex mutex_;
  nlohmann::ordered_json status_ = nlohmann::ordered_json::object();  // guarded by mutex_
  bool active_ = false;                                                // guarded by mutex_
  std::optional<PendingCommand> pending_;                              // guarded by mutex_
};

struct ApiRequest {
  std::string method;  // "GET", "POST", ...
  std::string path;    // already percent-decoded, without the query
  std::vector<std::pair<std::string, std::string>> headers;  // names compared without case
  std::string body;
};

struct ApiReply {
  int status = 500;
  std::string content_type = "application/json";
  std::string body;                 // when `file` is empty
  std::shared_ptr<UniqueFd> file;   // a regular file to stream, `file_size` bytes
  std::uint64_t file_size = 0;
};

class ControlApi {
 public:
  // `state` is borrowed and must outlive this object.
  ControlApi(ControlState& state, std::filesystem::path data_dir, std::string token);
  ApiReply handle(const ApiRequest& req) const;

 private:
  ApiReply route(const ApiRequest& req) const;
  ApiReply start_session(const std::string& body) const;
  ApiReply session_file(const std::string& rest) const;
  ApiReply latest_preview() const;

  ControlState& state_;
  std::filesystem::path data_dir_;
  std::string bearer_;  // "Bearer <token>"
};

// {"error": message} with the status `code`.
ApiReply error_reply(int code, const std::string& message);
// The first value of header `name` (any case), empty when absent.
std::string header_value(const ApiRequest& req, const std::string& name);

}  // namespace wood3d::daemon
