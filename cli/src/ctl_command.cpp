// SPDX-License-Identifier: AGPL-3.0-or-later
// cpp-httplib is compiled here and in control_server.cpp only.
#include "wood3d/cli/ctl_command.h"

#include <cstdio>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "wood3d/base/file_util.h"

namespace wood3d::cli {

Status run_ctl(const CtlOptions& o) {
  std::string url = o.url;
  std::filesystem::path token_file = o.token_file;
  if (!o.data_dir.empty()) {
    Result<std::string> text = read_file(o.data_dir / "control.json");
    if (!text.is_ok()) return not_found(o.data_dir.string() + "/control.json: no daemon has run with this data directory (" +
                                        text.status().message() + ")");
    const nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("url") || !j["url"].is_string() || !j.contains("token_file") ||
        !j["token_file"].is_string())
      return Status(ErrorCode::kCorrupt, o.data_dir.string() + "/control.json: not the daemon's control file");
    if (url.empty()) url = j["url"].get<std::string>();
    if (token_file.empty()) token_file = j["token_file"].get<std::string>();
  }
  if (url.empty() || token_file.empty()) return invalid_argument("give --data-dir, or --url and --token-file");
  Result<std::string> token = read_file(token_file);
  if (!token.is_ok()) return token.status().with_context("token file");
  std::string t = *token;
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();

  httplib::Client client(url);
  client.set_connection_timeout(3);
  client.set_read_timeout(10);
  const httplib::Headers headers = {{"Authorization", "Bearer " + t}};
  if (o.command != "status" && o.command != "sessions" && o.command != "start" && o.command != "stop" &&
      o.command != "finish")
    return invalid_argument("ctl command '" + o.command + "': expected status, start, stop, finish or sessions");
  nlohmann::json body = nlohmann::json::object();
  if (!o.species.empty()) body["species"] = o.species;
  if (!o.specimen.empty()) body["specimen"] = o.specimen;
  if (!o.notes.empty()) body["notes"] = o.notes;
  httplib::Result res = o.command == "status"     ? client.Get("/v1/status", headers)
                        : o.command == "sessions" ? client.Get("/v1/sessions", headers)
                        : o.command == "start"    ? client.Post("/v1/sessions", headers, body.dump(), "application/json")
                                                  : client.Post("/v1/session/" + o.command, headers, "", "application/json");
  if (!res) return Status(ErrorCode::kUnavailable, url + ": " + httplib::to_string(res.error()) + " (is wood3dd running?)");
  if (res->status >= 400) {
    const nlohmann::json j = nlohmann::json::parse(res->body, nullptr, false);
    const std::string msg =
        (!j.is_discarded() && j.is_object() && j.contains("error") && j["error"].is_string()) ? j["error"].get<std::string>()
                                                                                              : res->body;
    const ErrorCode code = res->status == 400   ? ErrorCode::kInvalidArgument
                           : res->status == 404 ? ErrorCode::kNotFound
                           : res->status == 401 || res->status == 409 ? ErrorCode::kFailedPrecondition
                                                                      : ErrorCode::kUnavailable;
    return Status(code, "wood3dd answered " + std::to_string(res->status) + ": " + msg);
  }
  std::fputs(res->body.c_str(), stdout);
  return Status::ok();
}

}  // namespace wood3d::cli
