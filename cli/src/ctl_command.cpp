// SPDX-License-Identifier: AGPL-3.0-or-later
// cpp-httplib is compiled here and in control_server.cpp only.
#include "wood3d/cli/ctl_command.h"

#include <httplib.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "command_line.h"

#include "wood3d/base/file_util.h"

namespace wood3d::cli {

Status run_ctl(const CtlOptions& o) {
  std::string url = o.url;
  std::filesystem::path token_file = o.token_file;
  std::filesystem::path cacert = o.cacert;
  std::string fingerprint;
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
    if (cacert.empty() && j.contains("tls_certificate") && j["tls_certificate"].is_string())
      cacert = j["tls_certificate"].get<std::string>();
    if (j.contains("tls_fingerprint") && j["tls_fingerprint"].is_string()) fingerprint = j["tls_fingerprint"].get<std::string>();
  }
  if (url.empty() || token_file.empty()) return invalid_argument("give --data-dir, or --url and --token-file");
  Result<std::string> token = read_file(token_file);
  if (!token.is_ok()) return token.status().with_context("token file");
  std::string t = *token;
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();

  // The console's link: the token in the fragment, which a browser keeps
  // to itself (the page moves it to the tab's storage and clears it).
  if (o.command == "console-url") {
    std::printf("%s/#token=%s\n", url.c_str(), t.c_str());
    if (!fingerprint.empty()) std::printf("TLS certificate SHA-256 fingerprint %s\n", fingerprint.c_str());
    return Status::ok();
  }
  httplib::Client client(url);
  // An https daemon's certificate is checked (name and signature) against
  // the one it made or was given, not against the system's authorities.
  if (!cacert.empty()) client.set_ca_cert_path(cacert.string());
  client.set_connection_timeout(3);
  client.set_read_timeout(10);
  const httplib::Headers headers = {{"Authorization", "Bearer " + t}};
  if (o.command != "status" && o.command != "sessions" && o.command != "start" && o.command != "stop" &&
      o.command != "finish")
    return invalid_argument("ctl command '" + o.command + "': expected status, start, stop, finish, sessions or console-url");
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


Command add_ctl(CLI::App& app) {
  auto o = std::make_shared<CtlOptions>();
  CLI::App* c = app.add_subcommand("ctl", "Talk to a running wood3dd: status | start | stop | finish | sessions | console-url");
  c->add_option("command", o->command, "status | start | stop | finish | sessions | console-url (the console link with the token)")->required();
  c->add_option("--data-dir", o->data_dir, "the daemon's data directory (finds its URL and token there)");
  c->add_option("--url", o->url, "the daemon's control URL, e.g. http://127.0.0.1:8733");
  c->add_option("--token-file", o->token_file, "the daemon's token file");
  c->add_option("--cacert", o->cacert, "with an https --url: the daemon's TLS certificate (DATA_DIR/tls/certificate.pem)");
  c->add_option("--species", o->species, "start: spruce | walnut | honeycomb (simulated camera), any name with a real one");
  c->add_option("--specimen", o->specimen, "start: the specimen's name or label");
  c->add_option("--notes", o->notes, "start: free text kept with the session");
  return {c, [o] { return run_ctl(*o); }};
}

}  // namespace wood3d::cli
