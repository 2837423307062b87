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
Result<std::unique_ptr<ControlServer>> start_control_server(const DaemonConfig& config, ControlState& control) {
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

// The console's viewfinder: while someone watches and the session is armed,
// a frame at the session's settings between turns, at most one per
// kPreviewEvery, handed to the hub (which encodes it on its own thread).
// A simulated camera with scripted faults is asked directly, so that a
// preview never takes a fault meant for a section.
constexpr std::chrono::milliseconds kPreviewEvery{200};
constexpr std::chrono::milliseconds kPreviewPressPoll{2};
void grab_preview(ControlState& control, Station& station, acquisition::Session& session,
                  std::chrono::steady_clock::time_point& last) {
  if (!control.preview().wanted() || session.status().state != acquisition::SessionState::kArmed) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last < kPreviewEvery) return;
  last = now;
  hal::Camera& camera = station.faulty ? static_cast<hal::Camera&>(station.sim->camera()) : *station.camera;
  Result<hal::Frame> frame = camera.capture(std::chrono::seconds(2));
  if (!frame.is_ok()) return;  // the next section's capture reports a failing camera
  // Stamped when the camera gave it, on the wall clock a viewer on this
  // machine shares (X-Frame-Time): frame-to-screen latency, not station time.
  const auto given = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch());
  session.frame_taken_between_turns(frame->metadata.sequence);  // one counter, wrapped or not
  control.preview().offer(std::move(frame->rgb), given.count());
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
    std::printf("wood3dd: pipeline outputs in %s (masks/, fields/, transforms.json, volume.nrrd%s)\n", (store.dir() / "pipeline").c_str(),
                config.live_mesh ? ", mesh.inp" : "");
  std::fflush(stdout);
  return end;
}

// Runs the station on one session until the script is done, a command or a
// signal stops it, or an error ends it. `finish_now`: a finish that arrived
// after the session had stopped; the session is resumed only to be finished.
Result<SessionEnd> run_session(const DaemonConfig& config, acquisition::SessionStore& store, acquisition::FaultyStorage& storage,
                               ControlState* control, bool finish_now, const InterruptGuard& signals) {
  sim::Species species = config.species;
  if (const ordered_json info = store.info(); info.contains("species") && info["species"].is_string())
    if (Result<sim::Species> sp = sim::parse_species(info["species"].get<std::string>()); sp.is_ok()) species = *sp;
  Result<std::unique_ptr<Station>> built = build_station(config, store.next_index(), species);
  if (!built.is_ok()) return built.status();
  Station& station = **built;
  hal::Clock* clock = station.clock.get();
  hal::Camera& camera = *station.camera;
  WOOD3D_RETURN_IF_ERROR(camera.configure(config.camera).with_context("camera"));
  WOOD3D_RETURN_IF_ERROR(camera.start().with_context("camera"));
  acquisition::PressDetector pedal(*station.pedal, *clock, config.pedal);

  pipeline::PipelineConfig pc;
  pc.keep_registered_rgb = false;
  pc.keep_lumen_labels = false;  // the worker writes masks; lumens are reported by their contours
  // A camera on the bench may see every section at the same place; the
  // station knows a cut that did not happen from the microtome instead.
  pc.unmoved_px = 0;
  pc.elastic = config.elastic;
  std::unique_ptr<PipelineWorker> worker;
  if (config.pipeline) {
    worker = std::make_unique<PipelineWorker>(
        pc, store.dir() / "pipeline", LiveMeshConfig{config.live_mesh, config.live_mesh_bin, config.live_mesh_subdivide});
    for (const acquisition::StoredSection& s : store.sections()) worker->push(s);  // re-feed what is stored
  }
  // The console reads the worker's feedback as it grows; cleared before the worker goes.
  struct LiveFeedback {
    ControlState* control;
    ~LiveFeedback() { if (control != nullptr) control->set_live_feedback({}); }
  } live{worker && control != nullptr ? control : nullptr};
  if (live.control != nullptr) live.control->set_live_feedback([w = worker.get()] { return w->feedback(); });
  acquisition::Session session(pedal, *station.microtome, camera, *clock, station.step_complete, store, worker.get(),
                               config.session);
  FaultPlan faults(config.faults, station.faulty.get(), storage, config.session.cycle.capture_attempts);
  // While paused on storage: keep systemd's watchdog fed, show the pause,
  // and let SIGTERM or an API stop end the wait.
  std::optional<SessionEnd> stopped_while_paused;
  session.set_heartbeat([&] {
    notify_systemd("WATCHDOG=1\nSTATUS=paused: " + session.status().paused_reason);
    if (control != nullptr) {
      control->publish(status_json(session.status(), worker.get(), config.data_dir, storage), true);
      if (std::optional<PendingCommand> c = control->take(); c && c->command != Command::kStart) {
        stopped_while_paused = c->command == Command::kFinish ? SessionEnd::kFinishRequested : SessionEnd::kStopped;
        session.request_stop();
      }
    }
    if (signals.interrupted()) {
      stopped_while_paused = SessionEnd::kSignal;
      session.request_stop();
    }
  });

  notify_systemd("READY=1\nSTATUS=armed: session " + store.id());
  // The console's pedal button exists where the pedal is the simulated one.
  if (control != nullptr) control->set_sim_pedal(station.sim != nullptr && station.pedal == &station.sim->pedal());
  std::size_t published_feedback = static_cast<std::size_t>(-1);
  std::chrono::steady_clock::time_point last_preview{};
  // Only a scripted (simulated) pedal has an end.
  const std::vector<hal::Nanos> presses = station.scripted ? station.sim->pedal().press_times() : std::vector<hal::Nanos>{};
  const hal::Nanos script_end = station.scripted ? (presses.empty() ? clock->now() : presses.back()) + std::chrono::seconds(3)
                                                 : hal::Nanos::max();
  Status failure;
  SessionEnd end = SessionEnd::kSignal;
  int last_reported = -1;
  while (true) {
    if (finish_now) {
      end = SessionEnd::kFinishRequested;
      break;
    }
    if (signals.interrupted()) {
      end = SessionEnd::kSignal;
      break;
    }
    if (control != nullptr) {
      if (std::optional<PendingCommand> c = control->take()) {
        if (c->command == Command::kStop) {
          end = SessionEnd::kStopped;
          break;
        }
        if (c->command == Command::kFinish) {
          end = SessionEnd::kFinishRequested;
          break;
        }
      }
    }
    if (control != nullptr) {
      inject_presses(*control, station);
      // With viewers of an armed session a turn barely waits (2 ms), so that
      // the frames come as fast as the camera gives them (exposure and
      // readout); a press's time is its edge's either way, and a press is
      // seen by the turn after the preview frame in flight.
      const bool previewing = control->preview().wanted() && session.status().state == acquisition::SessionState::kArmed;
      session.set_press_poll(previewing ? kPreviewPressPoll : config.session.press_poll);
    }
    faults.before_turn(store.next_index());
    const Status turn = session.run_turn();
    if (!turn.is_ok()) {
      if (stopped_while_paused) {
        end = *stopped_while_paused;  // the paused section is accounted at the next start
        break;
      }
      failure = turn;
      break;
    }
    const acquisition::SessionStatus st = session.status();
    notify_systemd("WATCHDOG=1");
    if (control != nullptr) {
      control->publish(status_json(st, worker.get(), config.data_dir, storage), true);
      const std::size_t done = (worker ? static_cast<std::size_t>(worker->status().processed) : 0) + store.missing().size();
      if (done != published_feedback) {
        published_feedback = done;
        control->publish_sections(store.id(), sections_json(worker.get(), store));
      }
      grab_preview(*control, station, session, last_preview);
    }
    if (st.sections + st.missing != last_reported) {
      last_reported = st.sections + st.missing;
      notify_systemd("STATUS=" + std::string(acquisition::session_state_name(st.state)) + ": " +
                     std::to_string(st.sections) + " sections, " + std::to_string(st.missing) + " missing");
    }
    if (clock->now() >= script_end) {
      if (config.script.exit_when_done) {
        end = SessionEnd::kScriptDone;
        break;
      }
      // Virtual time with nothing left to play: do not spin.
      if (config.virtual_clock) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

  const acquisition::SessionStatus st = session.status();
  if (control != nullptr) control->set_sim_pedal(false);
  Status pipeline_status;
  if (worker)
    pipeline_status = worker->finish(store.id(), [&] {
      notify_systemd("WATCHDOG=1\nSTATUS=stopping: the pipeline catches up (" + std::to_string(worker->backlog()) + " queued)");
    });
  if (!failure.is_ok()) {
    log_error("wood3dd", "session " + store.id() + " stopped: " + failure.message());
    return failure;
  }
  if (end == SessionEnd::kSignal || end == SessionEnd::kStopped) {
    std::printf("wood3dd: %s; session %s stays open (%d sections, %d missing) and resumes at the next start\n",
                end == SessionEnd::kSignal ? "stopped by signal" : "stopped on request", store.dir().c_str(), st.sections,
                st.missing);
    std::fflush(stdout);
    return end;
  }
  return finish_session(config, store, st, pipeline_status, worker != nullptr, station.microtome_steps(), end);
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

  // The control API, when enabled; its address and token go to the data directory.
  ControlState control;
  control.set_simulated_camera(config.camera_backend == "sim");
  std::unique_ptr<ControlServer> server;
  if (config.control) {
    Result<std::unique_ptr<ControlServer>> started = start_control_server(config, control);
    if (!started.is_ok()) return started.status();
    server = std::move(*started);
  }

  bool auto_open = true;  // at start: resume the open session, or open one if the config says so
  bool idle_published = false;
  while (!signals.interrupted()) {
    std::unique_ptr<acquisition::SessionStore> store;
    std::optional<PendingCommand> start;
    if (!auto_open) {
      start = control.take();
      // A stop that arrives once the session has ended is done already; a
      // finish is carried out on the open session (it was answered 202).
      if (start && start->command == Command::kStop) start.reset();
      if (!start) {
        if (!idle_published) {  // once per idle spell: find_open reads every manifest
          ordered_json idle = {{"state", "idle"}, {"session", nullptr}};
          if (Result<std::optional<fs::path>> o = acquisition::SessionStore::find_open(config.data_dir); o.is_ok() && o->has_value())
            idle["open_session"] = (*o)->filename().string();
          control.publish(idle, false);
          idle_published = true;
          // Ready too when idle (a Type=notify service waits for it): the
          // packaged default opens no session at launch.
          notify_systemd("READY=1");
        }
        notify_systemd("WATCHDOG=1\nSTATUS=idle: no session");
        if (!config.control) break;  // nobody can start one
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
    }
    Result<std::optional<fs::path>> open = acquisition::SessionStore::find_open(config.data_dir);
    if (!open.is_ok()) return open.status();
    const bool finish_now = start && start->command == Command::kFinish;
    if (finish_now && !open->has_value()) {
      log_info("wood3dd", "a finish arrived after the session had ended: nothing is open to finish");
      idle_published = false;
      continue;
    }
    if (open->has_value()) {
      Result<std::unique_ptr<acquisition::SessionStore>> r = acquisition::SessionStore::resume(storage, **open);
      if (!r.is_ok()) return r.status();
      store = std::move(*r);
      print_recovery(store->recovery(), store->dir());
    } else if (start || config.script.open_at_launch) {
      std::string id = (!start && !config.script.id.empty()) ? config.script.id : utc_session_id();
      // Two sessions started within a second: the second gets a suffix.
      for (int n = 2; start && fs::exists(config.data_dir / "sessions" / id, ec); ++n) id = utc_session_id() + "-" + std::to_string(n);
      ordered_json info = {{"species", sim::species_name(config.species)}, {"seed", config.seed},
                           {"camera", config.camera_backend}, {"gpio", config.gpio_backend},
                           {"config", config.source.string()}};
      if (start)
        for (auto it = start->info.begin(); it != start->info.end(); ++it) info[it.key()] = it.value();
      Result<std::unique_ptr<acquisition::SessionStore>> r = acquisition::SessionStore::create(storage, config.data_dir, id, info);
      if (!r.is_ok()) return r.status();
      store = std::move(*r);
      std::printf("wood3dd: new session %s\n", store->dir().c_str());
      std::fflush(stdout);
    } else {
      auto_open = false;  // wait for a start command
      continue;
    }
    auto_open = false;
    idle_published = false;
    store->set_compression(config.png);
    Result<SessionEnd> end = run_session(config, *store, storage, config.control ? &control : nullptr, finish_now, signals);
    if (!end.is_ok()) return end.status();
    if (*end == SessionEnd::kScriptDone && config.script.exit_when_done) break;
    if (*end == SessionEnd::kSignal) break;
  }
  notify_systemd("STOPPING=1");
  if (server) server->stop();
  return Status::ok();
}

}  // namespace wood3d::daemon
