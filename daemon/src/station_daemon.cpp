// SPDX-License-Identifier: AGPL-3.0-or-later
#include "station_daemon.h"

#include <cstdio>
#include <ctime>
#include <memory>
#include <set>
#include <thread>

#include <unistd.h>

#include "control_server.h"
#include "daemon_config.h"
#include "pipeline_worker.h"
#include "preview_grabber.h"
#include "station_builder.h"
#include "systemd_notify.h"
#include "wood3d/acquisition/session.h"
#include "wood3d/acquisition/session_store.h"
#include "wood3d/acquisition/storage.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/interrupt_guard.h"
#include "wood3d/base/log.h"
#include "wood3d/hal/clock.h"
#include "wood3d/sim/faults.h"
#include "wood3d/sim/sim_station.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::daemon {
namespace {

namespace fs = std::filesystem;
using ordered_json = nlohmann::ordered_json;
using acquisition::Storage;

std::string utc_session_id() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

// Arms the simulated faults the config asks for when their section comes up.
class FaultPlan {
 public:
  FaultPlan(const SimFaults& f, sim::FaultyCamera* camera, acquisition::FaultyStorage& storage, int attempts)
      : faults_(f), camera_(camera), storage_(storage), attempts_(attempts) {}
  void before_turn(int next_index) {
    if (!armed_.insert(next_index).second) return;
    auto has = [&](const std::vector<int>& v) { return std::find(v.begin(), v.end(), next_index) != v.end(); };
    if (camera_ != nullptr) {
      if (has(faults_.camera_timeout_sections)) camera_->timeout_next(attempts_);
      if (has(faults_.frozen_sections)) camera_->freeze_next(1);
      if (has(faults_.dropped_sections)) camera_->drop_next(1);
    }
    if (has(faults_.storage_error_sections)) storage_.fail_writes(3, 1);  // after the cut line: the PNG, three times
  }

 private:
  const SimFaults& faults_;
  sim::FaultyCamera* camera_;  // null: the camera is not simulated
  acquisition::FaultyStorage& storage_;
  int attempts_;
  std::set<int> armed_;
};

void print_recovery(const acquisition::RecoveryReport& r, const fs::path& dir) {
  std::printf("wood3dd: resumed %s: %d sections verified", dir.c_str(), r.sections);
  if (!r.recovered.empty()) std::printf(", %zu recovered from files", r.recovered.size());
  if (!r.cut_not_imaged.empty()) std::printf(", %zu cut but not imaged (now recorded missing)", r.cut_not_imaged.size());
  if (!r.damaged.empty()) std::printf(", %zu damaged (now recorded missing)", r.damaged.size());
  if (r.temporaries_removed > 0) std::printf(", %d unfinished writes removed", r.temporaries_removed);
  if (r.torn_line_dropped) std::printf(", a torn manifest line dropped");
  std::printf("\n");
  for (const std::string& p : r.problems) std::printf("wood3dd: damaged or unreadable: %s\n", p.c_str());
  std::fflush(stdout);
}

// The console's address. The link with the token in its fragment (which no
// browser sends to a server) is printed only to a terminal: under systemd
// stdout is the journal, and the token stays out of logs there
// (`wood3d ctl console-url` prints the link on demand).
void print_console_link(const DaemonConfig& config, const std::string& url, const std::string& token,
                        const std::string& fingerprint) {
  std::error_code ec;
  if (config.console_root.empty() || !fs::is_regular_file(config.console_root / "index.html", ec)) {
    if (!config.console_root.empty())
      log_warning("wood3dd", "[console] web_root = " + config.console_root.string() + ": no index.html there; no console is served");
    return;
  }
  if (::isatty(STDOUT_FILENO) != 0) std::printf("wood3dd: console on %s/#token=%s\n", url.c_str(), token.c_str());
  else std::printf("wood3dd: console on %s/ (the link with the token: wood3d ctl console-url)\n", url.c_str());
  if (!fingerprint.empty()) std::printf("wood3dd: TLS certificate SHA-256 fingerprint %s\n", fingerprint.c_str());
  std::fflush(stdout);
}

}  // namespace

namespace {

// How one session's run ended.
enum class SessionEnd { kScriptDone, kStopped, kFinishRequested, kSignal };

ordered_json status_json(const acquisition::SessionStatus& st, const PipelineWorker* worker, const fs::path& data_dir,
                         Storage& storage) {
  ordered_json j;
  j["state"] = acquisition::session_state_name(st.state);
  j["session"] = st.session_id;
  j["sections"] = st.sections;
  j["missing"] = st.missing;
  j["ignored_presses"] = st.ignored_presses;
  j["camera_restarts"] = st.camera_restarts;
  j["paused_reason"] = st.paused_reason;
  j["last_error"] = st.last_error;
  j["last_verdicts"] = st.last_verdicts;
  j["last_cycle_ms"] = st.last_cycle_ms;
  j["last_persist_ms"] = st.last_persist_ms;
  if (worker != nullptr) {
    const PipelineStatus p = worker->status();
    j["backlog"] = p.backlog;
    j["pipeline"] = {{"processed", p.processed}, {"last_verdict", p.last_verdict}, {"error", p.error}, {"anatomy", p.anatomy}};
  } else {
    j["backlog"] = 0;
  }
  const Result<std::uint64_t> free = storage.free_bytes(data_dir);
  j["free_disk_bytes"] = free.is_ok() ? ordered_json(*free) : ordered_json(nullptr);
  return j;
}

// The console's gallery: what the pipeline made of each stored section,
// and the cuts that were never imaged, in index order.
ordered_json sections_json(const PipelineWorker* worker, const acquisition::SessionStore& store) {
  ordered_json out = worker != nullptr ? worker->feedback() : ordered_json::array();
  for (const acquisition::MissingSection& m : store.missing())
    out.push_back({{"index", m.index}, {"verdict", "cut_not_imaged"}, {"note", m.reason}});
  std::stable_sort(out.begin(), out.end(), [](const ordered_json& a, const ordered_json& b) {
    return a["index"].get<int>() < b["index"].get<int>();
  });
  return out;
}

// The console's "press the pedal" on the simulated station: each press
// asked for becomes a clean press a few milliseconds from now.
void inject_presses(ControlState& control, Station& station) {
  const int presses = control.take_presses();
  for (int i = 0; i < presses && station.sim != nullptr; ++i) {
    const Status st = station.sim->pedal().add_press(station.clock->now() + std::chrono::milliseconds(5 + 400 * i),
                                                     std::chrono::milliseconds(150));
    if (!st.is_ok()) log_warning("wood3dd", "console press ignored: " + st.message());
  }
}

// Finishes the session (its outputs written, the pipeline's status given):
// every cut is listed in the manifest's finished line. Storage still failing
// leaves it open instead.
Result<SessionEnd> finish_session(const DaemonConfig& config, acquisition::SessionStore& store,
                                  const acquisition::SessionStatus& st, const Status& pipeline_status, bool pipeline,
                                  int microtome_steps, SessionEnd end) {
  if (!pipeline_status.is_ok())
    std::printf("wood3dd: the pipeline failed (%s); the stored sections are complete and can be processed with "
                "`wood3d process`\n", pipeline_status.message().c_str());
  // finish() lists a cut whose section never arrived (finished while paused)
  // as missing: counted here already, so that the finished line adds up.
  const std::size_t sections = store.sections().size();
  const std::size_t missing = static_cast<std::size_t>(store.next_index()) - sections;
  const Status finished = store.finish({{"sections", sections}, {"missing", missing},
                                        {"ignored_presses", st.ignored_presses}, {"camera_restarts", st.camera_restarts}});
  if (finished.code() == ErrorCode::kNoSpace || finished.code() == ErrorCode::kIo) {
    // Storage still failing: the session cannot be closed, so it stays open.
    std::printf("wood3dd: session %s cannot be finished (%s); it stays open and can be finished later\n", store.dir().c_str(),
                finished.message().c_str());
    std::fflush(stdout);
    return SessionEnd::kStopped;
  }
  WOOD3D_RETURN_IF_ERROR(finished);
  std::printf("wood3dd: session %s finished: %zu sections stored, %zu missing, %d presses ignored, %d microtome steps this run\n",
              store.dir().c_str(), store.sections().size(), store.missing().size(), st.ignored_presses,
              microtome_steps);
  for (const acquisition::MissingSection& m : store.missing())
    std::printf("wood3dd:   section %04d missing: %s\n", m.index, m.reason.c_str());
  if (pipeline)
    std::printf("wood3dd: pipeline outputs in %s (masks/, coverage/, fields/, transforms.json, volume.nrrd%s)\n", (store.dir() / "pipeline").c_str(),
                config.live_mesh ? ", mesh.inp" : "");
  std::fflush(stdout);
  return end;
}

// The species a resumed session was started with (its info), else the config's.
sim::Species session_species(const DaemonConfig& config, const acquisition::SessionStore& store) {
  if (const ordered_json info = store.info(); info.contains("species") && info["species"].is_string())
    if (Result<sim::Species> sp = sim::parse_species(info["species"].get<std::string>()); sp.is_ok()) return *sp;
  return config.species;
}

// The pipeline thread for the session when the config enables it, fed again
// with what the session has stored so far.
std::unique_ptr<PipelineWorker> start_pipeline(const DaemonConfig& config, const acquisition::SessionStore& store) {
  if (!config.pipeline) return nullptr;
  pipeline::PipelineConfig pc;
  pc.keep_registered_rgb = false;
  pc.keep_lumen_labels = false;  // the worker writes masks; lumens are reported by their contours
  // A camera on the bench may see every section at the same place; the
  // station knows a cut that did not happen from the microtome instead.
  pc.unmoved_px = 0;
  pc.elastic = config.elastic;
  auto worker = std::make_unique<PipelineWorker>(
      pc, store.dir() / "pipeline", LiveMeshConfig{config.live_mesh, config.live_mesh_bin, config.live_mesh_subdivide});
  for (const acquisition::StoredSection& s : store.sections()) worker->push(s);  // re-feed what is stored
  return worker;
}

// The console reads the pipeline worker's feedback as it grows (the loop
// publishes only after each turn); cleared before the worker goes.
class LiveFeedback {
 public:
  LiveFeedback(ControlState* control, PipelineWorker* worker) : control_(worker != nullptr ? control : nullptr) {
    if (control_ != nullptr) control_->set_live_feedback([worker] { return worker->feedback(); });
  }
  ~LiveFeedback() {
    if (control_ != nullptr) control_->set_live_feedback({});
  }
  LiveFeedback(const LiveFeedback&) = delete;
  LiveFeedback& operator=(const LiveFeedback&) = delete;

 private:
  ControlState* control_;
};

// One session's run on a station whose camera is started: the session and
// its pipeline thread, the turns, and what the daemon does between them
// (commands, the console's presses and previews, status for the console and
// systemd, scripted faults).
class SessionRun {
 public:
  // `camera`: the station's camera, started, as the session and the
  // preview share it.
  SessionRun(const DaemonConfig& config, acquisition::SessionStore& store, acquisition::FaultyStorage& storage,
             ControlState* control, const InterruptGuard& signals, std::unique_ptr<Station> station,
             std::unique_ptr<SharedCamera> camera)
      : config_(config), store_(store), storage_(storage), control_(control), signals_(signals), station_(std::move(station)),
        camera_(std::move(camera)), pedal_(*station_->pedal, *station_->clock, config.pedal),
        worker_(start_pipeline(config, store)), live_(control, worker_.get()),
        session_(pedal_, *station_->microtome, *camera_, *station_->clock, station_->step_complete, store, worker_.get(),
                 config.session),
        faults_(config.faults, station_->faulty.get(), storage, config.session.cycle.capture_attempts),
        preview_(start_preview()) {
    session_.set_heartbeat([this] { while_paused(); });
    // The console sees the cycle as it runs (and polls faster meanwhile),
    // not only at the end of the turn that ran it.
    if (control_ != nullptr)
      session_.set_on_state([this](const acquisition::SessionStatus& st) {
        control_->patch_status({{"state", acquisition::session_state_name(st.state)}, {"sections", st.sections},
                                {"missing", st.missing}, {"last_verdicts", st.last_verdicts}});
      });
    notify_systemd("READY=1\nSTATUS=armed: session " + store.id());
    // The console's pedal button exists where the pedal is the simulated one.
    if (control_ != nullptr) control_->set_sim_pedal(station_->sim != nullptr && station_->pedal == &station_->sim->pedal());
    // Only a scripted (simulated) pedal has an end.
    if (station_->scripted) {
      const std::vector<hal::Nanos> presses = station_->sim->pedal().press_times();
      script_end_ = (presses.empty() ? station_->clock->now() : presses.back()) + std::chrono::seconds(3);
    }
  }

  // Turns until the script is done or a signal or command ends the session;
  // the error of a turn that failed.
  Result<SessionEnd> turns() {
    while (true) {
      if (const std::optional<SessionEnd> end = requested_end()) return *end;
      before_turn();
      if (const Status turn = session_.run_turn(); !turn.is_ok()) {
        if (stopped_while_paused_) return *stopped_while_paused_;  // the paused section is accounted at the next start
        return turn;
      }
      after_turn();
      if (station_->clock->now() >= script_end_) {
        if (config_.script.exit_when_done) return SessionEnd::kScriptDone;
        // Virtual time with nothing left to play: do not spin.
        if (config_.virtual_clock) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    }
  }

  // After the turns: the pipeline catches up, then the session is finished,
  // or left open for the next start when it was stopped.
  Result<SessionEnd> wind_down(const Result<SessionEnd>& end) {
    if (preview_) preview_->stop();  // no more preview while the session winds down
    const acquisition::SessionStatus st = session_.status();
    if (control_ != nullptr) control_->set_sim_pedal(false);
    Status pipeline_status;
    if (worker_)
      pipeline_status = worker_->finish(store_.id(), [&] {
        notify_systemd("WATCHDOG=1\nSTATUS=stopping: the pipeline catches up (" + std::to_string(worker_->backlog()) + " queued)");
      });
    if (!end.is_ok()) {
      log_error("wood3dd", "session " + store_.id() + " stopped: " + end.status().message());
      return end.status();
    }
    if (*end == SessionEnd::kSignal || *end == SessionEnd::kStopped) {
      std::printf("wood3dd: %s; session %s stays open (%d sections, %d missing) and resumes at the next start\n",
                  *end == SessionEnd::kSignal ? "stopped by signal" : "stopped on request", store_.dir().c_str(), st.sections,
                  st.missing);
      std::fflush(stdout);
      return *end;
    }
    return finish_session(config_, store_, st, pipeline_status, worker_ != nullptr, station_->microtome_steps(), *end);
  }

 private:
  // A signal, or a stop or finish from the control API (a start is answered
  // already: the session runs).
  std::optional<SessionEnd> requested_end() {
    if (signals_.interrupted()) return SessionEnd::kSignal;
    if (control_ == nullptr) return std::nullopt;
    const std::optional<PendingCommand> c = control_->take();
    if (c && c->command == Command::kStop) return SessionEnd::kStopped;
    if (c && c->command == Command::kFinish) return SessionEnd::kFinishRequested;
    return std::nullopt;
  }

  // The console's viewfinder, when there is a console: on its own thread
  // on a real clock, so that the acquisition thread never waits for a
  // preview exposure; on a virtual clock, which only one thread may move,
  // between turns on this one (after_turn). A simulated camera with
  // scripted faults is asked directly, so that a preview never takes a
  // fault meant for a section (the same camera: under the same mutex).
  std::unique_ptr<PreviewGrabber> start_preview() {
    if (control_ == nullptr) return nullptr;
    hal::Camera& camera = station_->faulty ? static_cast<hal::Camera&>(station_->sim->camera()) : *station_->camera;
    PreviewGrabber::Hooks hooks{[this] { return session_.state() == acquisition::SessionState::kArmed; },
                                [this](std::uint64_t sequence) { session_.frame_taken_between_turns(sequence); }};
    auto grabber = std::make_unique<PreviewGrabber>(camera, camera_->mutex(), control_->preview(), std::move(hooks),
                                                    config_.session.cycle.capture_timeout);
    if (!config_.virtual_clock) grabber->start();
    return grabber;
  }

  void before_turn() {
    if (control_ != nullptr) inject_presses(*control_, *station_);
    faults_.before_turn(store_.next_index());
  }

  // The status to systemd and the console, the gallery when the pipeline
  // has done more, and a preview frame for the console's viewers.
  void after_turn() {
    const acquisition::SessionStatus st = session_.status();
    notify_systemd("WATCHDOG=1");
    if (control_ != nullptr) {
      control_->publish(status_json(st, worker_.get(), config_.data_dir, storage_), true);
      const std::size_t done = (worker_ ? static_cast<std::size_t>(worker_->status().processed) : 0) + store_.missing().size();
      if (done != published_feedback_) {
        published_feedback_ = done;
        control_->publish_sections(store_.id(), sections_json(worker_.get(), store_));
      }
      if (config_.virtual_clock) preview_->grab_if_due();
    }
    if (st.sections + st.missing != last_reported_) {
      last_reported_ = st.sections + st.missing;
      notify_systemd("STATUS=" + std::string(acquisition::session_state_name(st.state)) + ": " +
                     std::to_string(st.sections) + " sections, " + std::to_string(st.missing) + " missing");
    }
  }

  // While paused on storage: keep systemd's watchdog fed, show the pause,
  // and let SIGTERM or an API stop end the wait.
  void while_paused() {
    notify_systemd("WATCHDOG=1\nSTATUS=paused: " + session_.status().paused_reason);
    if (control_ != nullptr) {
      control_->publish(status_json(session_.status(), worker_.get(), config_.data_dir, storage_), true);
      if (std::optional<PendingCommand> c = control_->take(); c && c->command != Command::kStart) {
        stopped_while_paused_ = c->command == Command::kFinish ? SessionEnd::kFinishRequested : SessionEnd::kStopped;
        session_.request_stop();
      }
    }
    if (signals_.interrupted()) {
      stopped_while_paused_ = SessionEnd::kSignal;
      session_.request_stop();
    }
  }

  const DaemonConfig& config_;
  acquisition::SessionStore& store_;
  acquisition::FaultyStorage& storage_;
  ControlState* control_;  // null: no control API
  const InterruptGuard& signals_;
  std::unique_ptr<Station> station_;
  std::unique_ptr<SharedCamera> camera_;  // around station_->camera: goes first
  acquisition::PressDetector pedal_;
  std::unique_ptr<PipelineWorker> worker_;  // null: no pipeline
  LiveFeedback live_;                        // after worker_: goes first
  acquisition::Session session_;
  FaultPlan faults_;
  std::unique_ptr<PreviewGrabber> preview_;  // null: no console; stopped before the session and camera go
  std::optional<SessionEnd> stopped_while_paused_;
  std::size_t published_feedback_ = static_cast<std::size_t>(-1);
  hal::Nanos script_end_ = hal::Nanos::max();
  int last_reported_ = -1;
};

// Runs the station on one session until the script is done, a command or a
// signal stops it, or an error ends it. `finish_now`: a finish that arrived
// after the session had stopped; the session is resumed only to be finished.
Result<SessionEnd> run_session(const DaemonConfig& config, acquisition::SessionStore& store, acquisition::FaultyStorage& storage,
                               ControlState* control, bool finish_now, const InterruptGuard& signals) {
  Result<std::unique_ptr<Station>> built = build_station(config, store.next_index(), session_species(config, store));
  if (!built.is_ok()) return built.status();
  hal::Camera& camera = *(*built)->camera;
  WOOD3D_RETURN_IF_ERROR(camera.configure(config.camera).with_context("camera"));
  WOOD3D_RETURN_IF_ERROR(camera.start().with_context("camera"));
  auto shared = std::make_unique<SharedCamera>(camera);
  WOOD3D_RETURN_IF_ERROR(shared->configure(config.camera));
  WOOD3D_RETURN_IF_ERROR(shared->start());
  SessionRun run(config, store, storage, control, signals, std::move(*built), std::move(shared));
  return run.wind_down(finish_now ? Result<SessionEnd>(SessionEnd::kFinishRequested) : run.turns());
}

// TLS for the control server: always beyond loopback, on loopback when the
// config names a certificate. Without a named one, the self-made pair
// (made at first start): its fingerprint is what a browser shows to compare.
Result<std::optional<TlsIdentity>> control_tls(const DaemonConfig& config) {
  if (is_loopback(config.listen) && config.tls_certificate.empty()) return std::optional<TlsIdentity>();
  Result<TlsIdentity> id = prepare_tls_identity({config.tls_certificate, config.tls_key}, config.data_dir, config.listen);
  if (!id.is_ok()) return id.status();
  if (id->made) log_info("wood3dd", "made a self-signed TLS certificate: " + id->files.certificate.string());
  return std::optional<TlsIdentity>(*id);
}

// The control server (TLS beyond loopback), its address, token file and
// certificate in DATA_DIR/control.json, and the console's link printed.
// The control API when enabled (null otherwise), listening (TLS beyond
// loopback); its address, token file and certificate go to
// DATA_DIR/control.json, and the console's link is printed.
Result<std::unique_ptr<ControlServer>> start_control(const DaemonConfig& config, ControlState& control) {
  if (!config.control) return std::unique_ptr<ControlServer>{};
  const fs::path token_file = config.token_file.empty() ? config.data_dir / "token" : config.token_file;
  Result<std::string> token = load_or_create_token(token_file);
  if (!token.is_ok()) return token.status();
  Result<std::optional<TlsIdentity>> tls = control_tls(config);
  if (!tls.is_ok()) return tls.status();
  auto server = std::make_unique<ControlServer>(control, config.data_dir, *token, config.console_root,
                                                *tls ? (*tls)->files : TlsFiles{});
  WOOD3D_RETURN_IF_ERROR(server->start(config.listen, config.port));
  const std::string url = control_url(config.listen, server->port(), tls->has_value());
  ordered_json where{{"url", url}, {"token_file", fs::absolute(token_file).string()}, {"pid", ::getpid()}};
  if (*tls) {
    where["tls_certificate"] = fs::absolute((*tls)->files.certificate).string();
    where["tls_fingerprint"] = (*tls)->fingerprint;
  }
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(config.data_dir / "control.json", where.dump(2) + "\n"));
  std::printf("wood3dd: control API on %s (token in %s)\n", url.c_str(), token_file.c_str());
  print_console_link(config, url, *token, *tls ? (*tls)->fingerprint : std::string());
  return server;
}

// The command that starts a session, if one came. A stop that arrives once
// the session has ended is done already; a finish is carried out on the
// open session (it was answered 202).
std::optional<PendingCommand> take_start(ControlState& control) {
  std::optional<PendingCommand> start = control.take();
  if (start && start->command == Command::kStop) start.reset();
  return start;
}

// Idle: the state for the console once per idle spell (find_open reads
// every manifest), and systemd's watchdog on every call.
void publish_idle(const DaemonConfig& config, ControlState& control, bool& published) {
  if (!published) {
    ordered_json idle = {{"state", "idle"}, {"session", nullptr}};
    if (Result<std::optional<fs::path>> o = acquisition::SessionStore::find_open(config.data_dir); o.is_ok() && o->has_value())
      idle["open_session"] = (*o)->filename().string();
    control.publish(idle, false);
    published = true;
    // Ready too when idle (a Type=notify service waits for it): the
    // packaged default opens no session at launch.
    notify_systemd("READY=1");
  }
  notify_systemd("WATCHDOG=1\nSTATUS=idle: no session");
}

using StoreResult = Result<std::unique_ptr<acquisition::SessionStore>>;

// The open session, checked and repaired, with what its recovery did.
StoreResult resume_session(Storage& storage, const fs::path& dir) {
  StoreResult r = acquisition::SessionStore::resume(storage, dir);
  if (r.is_ok()) print_recovery((*r)->recovery(), (*r)->dir());
  return r;
}

// A new session, named by the config's script or the UTC time, its info the
// station's and what the start command adds.
StoreResult create_session(const DaemonConfig& config, Storage& storage, const std::optional<PendingCommand>& start) {
  std::error_code ec;
  std::string id = (!start && !config.script.id.empty()) ? config.script.id : utc_session_id();
  // Two sessions started within a second: the second gets a suffix.
  for (int n = 2; start && fs::exists(config.data_dir / "sessions" / id, ec); ++n) id = utc_session_id() + "-" + std::to_string(n);
  ordered_json info = {{"species", sim::species_name(config.species)}, {"seed", config.seed},
                       {"camera", config.camera_backend}, {"gpio", config.gpio_backend},
                       {"config", config.source.string()}};
  if (start)
    for (auto it = start->info.begin(); it != start->info.end(); ++it) info[it.key()] = it.value();
  StoreResult r = acquisition::SessionStore::create(storage, config.data_dir, id, info);
  if (!r.is_ok()) return r;
  std::printf("wood3dd: new session %s\n", (*r)->dir().c_str());
  std::fflush(stdout);
  return r;
}

// The session a start command (or, at launch, the config) asks for: the
// open one resumed, else a new one; null when there is none to run.
StoreResult session_to_run(const DaemonConfig& config, Storage& storage, const std::optional<PendingCommand>& start) {
  Result<std::optional<fs::path>> open = acquisition::SessionStore::find_open(config.data_dir);
  if (!open.is_ok()) return open.status();
  if (open->has_value()) return resume_session(storage, **open);
  if (start && start->command == Command::kFinish) {
    log_info("wood3dd", "a finish arrived after the session had ended: nothing is open to finish");
    return std::unique_ptr<acquisition::SessionStore>{};
  }
  if (start || config.script.open_at_launch) return create_session(config, storage, start);
  return std::unique_ptr<acquisition::SessionStore>{};  // wait for a start command
}

}  // namespace

Status run_daemon(const DaemonOptions& options) {
  Result<DaemonConfig> loaded = load_daemon_config(options.config);
  if (!loaded.is_ok()) return loaded.status();
  DaemonConfig config = std::move(*loaded);
  if (options.data_dir) config.data_dir = *options.data_dir;
  std::error_code ec;
  fs::create_directories(config.data_dir, ec);
  if (ec) return io_error("create data directory " + config.data_dir.string() + ": " + ec.message());

  // The station's devices must open before any session is touched: a
  // wrong chip or camera leaves nothing behind.
  {
    Result<std::unique_ptr<Station>> probe = build_station(config, 0, config.species);
    if (!probe.is_ok()) return probe.status();
  }

  acquisition::DiskStorage disk;
  acquisition::FaultyStorage storage(disk);
  const InterruptGuard signals;  // SIGTERM and SIGINT, for as long as the daemon runs
  ControlState control;
  control.set_simulated_camera(config.camera_backend == "sim");
  Result<std::unique_ptr<ControlServer>> server = start_control(config, control);
  if (!server.is_ok()) return server.status();

  bool auto_open = true;  // at start: resume the open session, or open one if the config says so
  bool idle_published = false;
  while (!signals.interrupted()) {
    std::optional<PendingCommand> start;
    if (!auto_open) {
      start = take_start(control);
      if (!start) {
        publish_idle(config, control, idle_published);
        if (!config.control) break;  // nobody can start one
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
    }
    auto_open = false;
    StoreResult store = session_to_run(config, storage, start);
    if (!store.is_ok()) return store.status();
    idle_published = false;
    if (*store == nullptr) continue;
    (*store)->set_compression(config.png);
    const bool finish_now = start && start->command == Command::kFinish;
    Result<SessionEnd> end = run_session(config, **store, storage, config.control ? &control : nullptr, finish_now, signals);
    if (!end.is_ok()) return end.status();
    if (*end == SessionEnd::kScriptDone && config.script.exit_when_done) break;
    if (*end == SessionEnd::kSignal) break;
  }
  notify_systemd("STOPPING=1");
  if (*server) (*server)->stop();
  return Status::ok();
}

}  // namespace wood3d::daemon
