// SPDX-License-Identifier: AGPL-3.0-or-later
// toml++ is compiled here only, and its exceptions stop here.
#include "daemon_config.h"

#include <limits>
#include <set>
#include <tuple>
#include <sstream>

#include <toml++/toml.h>

// The console's files as built (CMake sets it to the source tree's console/);
// an installed wood3dd is configured with [console] web_root.
#ifndef WOOD3D_CONSOLE_DIR
#define WOOD3D_CONSOLE_DIR ""
#endif

namespace wood3d::daemon {
namespace {

// The console's files when the config does not name them: the build's
// console/ (CMake's WOOD3D_CONSOLE_DIR) where it exists, else the installed
// copy beside the program (BIN/../share/wood3d/console: a package).
std::filesystem::path default_console_root() {
  std::error_code ec;
  const std::filesystem::path built = WOOD3D_CONSOLE_DIR;
  if (!built.empty() && std::filesystem::is_directory(built, ec)) return built;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return built;
  return exe.parent_path().parent_path() / "share" / "wood3d" / "console";
}

// A number as the user would write it (2, not 2.000000).
std::string shortest(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// Reads one table, remembering which keys were read so that the rest can
// be reported as unknown. Every error names the file, the key and the value
// (`sim.toml: camera.gamma = 'high': expected a number`); the first one stays.

class TableReader {
 public:
  TableReader(const toml::table* table, std::string prefix, std::string file, Status* error)
      : table_(table), prefix_(std::move(prefix)), file_(std::move(file)), error_(error) {}

  bool present() const { return table_ != nullptr; }

  template <typename T>
  void get(const char* key, T* out) {
    seen_.insert(key);
    if (table_ == nullptr || !error_->is_ok()) return;
    const toml::node* node = table_->get(key);
    if (node == nullptr) return;
    if constexpr (std::is_same_v<T, bool>) {
      if (const auto v = node->value_exact<bool>()) *out = *v; else fail(key, *node, "expected true or false");
    } else if constexpr (std::is_integral_v<T>) {
      if (const auto v = node->value_exact<std::int64_t>()) {
        if (*v < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
            (*v > 0 && static_cast<std::uint64_t>(*v) > static_cast<std::uint64_t>(std::numeric_limits<T>::max())))
          fail(key, *node, "out of range");
        else
          *out = static_cast<T>(*v);
      } else {
        fail(key, *node, "expected an integer");
      }
    } else if constexpr (std::is_floating_point_v<T>) {
      if (const auto v = node->value<double>(); v && (node->is_floating_point() || node->is_integer())) *out = *v;
      else fail(key, *node, "expected a number");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (const auto v = node->value_exact<std::string>()) *out = *v; else fail(key, *node, "expected a string");
    } else if constexpr (std::is_same_v<T, std::vector<int>>) {
      const toml::array* a = node->as_array();
      if (a == nullptr) return fail(key, *node, "expected a list of integers");
      out->clear();
      for (const toml::node& e : *a) {
        const auto v = e.value_exact<std::int64_t>();
        if (!v) return fail(key, *node, "expected a list of integers");
        // Section indices: never wrapped into another section's.
        if (*v < 0 || *v > std::numeric_limits<int>::max())
          return fail(key, *node, "expected section indices from 0 to 2147483647");
        out->push_back(static_cast<int>(*v));
      }
    }
  }

  TableReader sub(const char* key) {
    seen_.insert(key);
    const toml::node* node = table_ == nullptr ? nullptr : table_->get(key);
    if (node != nullptr && !node->is_table() && error_->is_ok())
      *error_ = invalid_argument(file_ + ": " + name(key) + ": expected a table");
    return TableReader(node == nullptr ? nullptr : node->as_table(), name(key), file_, error_);
  }

  // A value read by the caller is out of range.
  void bad(const char* key, const std::string& value, const std::string& why) {
    if (error_->is_ok()) *error_ = invalid_argument(file_ + ": " + name(key) + " = " + value + ": " + why);
  }

  // An integer read by the caller must lie in [least, most]; `note` follows
  // the range in the message. True when it does.
  bool between(const char* key, std::int64_t v, std::int64_t least, std::int64_t most, const char* note = "") {
    if (v >= least && v <= most) return true;
    bad(key, std::to_string(v), "must be between " + std::to_string(least) + " and " + std::to_string(most) + note);
    return false;
  }

  // A check of several keys failed; its message starts with the key it names.
  void invalid(const Status& why) {
    if (error_->is_ok() && !why.is_ok()) *error_ = invalid_argument(file_ + ": " + name(why.message()));
  }

  void reject_unknown() {
    if (table_ == nullptr || !error_->is_ok()) return;
    for (auto&& [k, v] : *table_) {
      const std::string key(k.str());
      if (seen_.count(key) == 0) {
        *error_ = invalid_argument(file_ + ": unknown key '" + name(key) + "'" +
                                   (k.source().begin.line > 0 ? " (line " + std::to_string(k.source().begin.line) + ")" : ""));
        return;
      }
    }
  }

 private:
  std::string name(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  void fail(const char* key, const toml::node& node, const char* what) {
    std::ostringstream shown;
    node.visit([&](auto&& n) { shown << n; });
    if (error_->is_ok()) *error_ = invalid_argument(file_ + ": " + name(key) + " = " + shown.str() + ": " + what);
  }

  const toml::table* table_;
  std::string prefix_, file_;
  Status* error_;
  std::set<std::string> seen_;
};

std::chrono::milliseconds msec(std::int64_t v) { return std::chrono::milliseconds(v); }

// Ranges of the integers that size or index something.
constexpr int kMaxGpioLine = 65535;
constexpr int kMaxPresses = 1000000;                      // a block of 15 mm at 15 µm is 1000
constexpr std::int64_t kMaxScriptMs = 365LL * 86400000;  // a year of presses
constexpr std::int64_t kHourMs = 3600000;                // the longest wait or duration
constexpr const char* kAnHour = " (an hour)";

// A string value as the file writes it.
std::string in_quotes(const std::string& v) { return "\"" + v + "\""; }

// [control] tls_certificate and tls_key: both or neither, each taken from
// the config file's folder when relative (the files are read at start).
void read_tls_files(TableReader& control, const std::filesystem::path& config_path, DaemonConfig* c) {
  std::string certificate, key;
  control.get("tls_certificate", &certificate);
  control.get("tls_key", &key);
  if (certificate.empty() != key.empty())
    control.bad(certificate.empty() ? "tls_key" : "tls_certificate", "\"" + (certificate.empty() ? key : certificate) + "\"",
                certificate.empty() ? "needs tls_certificate too" : "needs tls_key too");
  const auto from_config = [&](const std::string& p) {
    const std::filesystem::path f = p;
    return p.empty() || f.is_absolute() ? f : config_path.parent_path() / f;
  };
  c->tls_certificate = from_config(certificate);
  c->tls_key = from_config(key);
}

// The file parsed; a syntax error names the file, line and column.
Result<toml::table> parse_toml(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return not_found("config " + path.string() + ": No such file (or not a regular file)");
  try {
    return toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    std::ostringstream msg;
    msg << path.string() << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << e.description();
    return invalid_argument(msg.str());
  } catch (const std::exception& e) {
    return invalid_argument(path.string() + ": " + e.what());
  }
}

// One function per table, in the file's order. Each reads its keys, checks
// their values and rejects the keys it does not know; the first error is the
// one reported, so the order of reads and checks within a table is kept.

void read_storage(TableReader storage, DaemonConfig& c) {
  std::string data_dir = c.data_dir.string(), png = "fast";
  storage.get("data_dir", &data_dir);
  storage.get("png", &png);
  c.data_dir = data_dir;
  if (png == "fast") c.png = PngCompression::kFast;
  else if (png == "stored") c.png = PngCompression::kStored;
  else storage.bad("png", in_quotes(png), "expected \"fast\" or \"stored\"");
  storage.reject_unknown();
}

void read_camera(TableReader camera, DaemonConfig& c) {
  hal::CameraSettings& s = c.camera;
  camera.get("backend", &c.camera_backend);
  camera.get("device", &c.camera_device);
  camera.get("width", &s.width);
  camera.get("height", &s.height);
  camera.get("exposure_us", &s.exposure_us);
  camera.get("analogue_gain", &s.analogue_gain);
  camera.get("gamma", &s.gamma);
  camera.get("saturation", &s.saturation);
  camera.get("brightness_percent", &s.brightness_percent);
  camera.get("black_level_percent", &s.black_level_percent);
  camera.get("white_level_percent", &s.white_level_percent);
  camera.get("colour_gain_red", &s.colour_gains.red);
  camera.get("colour_gain_blue", &s.colour_gains.blue);
  std::int64_t capture_timeout_ms = 2000;
  camera.get("capture_timeout_ms", &capture_timeout_ms);
  camera.get("capture_attempts", &c.session.cycle.capture_attempts);
  camera.get("verify_attempts", &c.session.verify_attempts);
  c.session.cycle.capture_timeout = msec(capture_timeout_ms);
  if (c.camera_backend != "sim" && c.camera_backend != "v4l2" && c.camera_backend != "libcamera")
    camera.bad("backend", in_quotes(c.camera_backend), "expected \"sim\", \"v4l2\" or \"libcamera\"");
  camera.between("capture_timeout_ms", capture_timeout_ms, 1, kHourMs, kAnHour);
  camera.between("verify_attempts", c.session.verify_attempts, 1, 100);
  camera.between("capture_attempts", c.session.cycle.capture_attempts, 1, 100);
  camera.reject_unknown();
  camera.invalid(hal::validate(s));  // the settings together (hal's ranges)
}

void read_gpio(TableReader gpio, DaemonConfig& c) {
  gpio.get("backend", &c.gpio_backend);
  gpio.get("chip", &c.gpio_chip);
  gpio.get("pedal_line", &c.pedal_line);
  gpio.get("microtome_line", &c.microtome_line);
  gpio.get("step_complete_line", &c.step_complete_line);
  gpio.get("pedal_active_low", &c.pedal.active_low);
  gpio.get("pedal_bias", &c.pedal_bias);
  gpio.get("microtome_active_low", &c.microtome_active_low);
  for (auto [key, v, least] : {std::tuple{"pedal_line", c.pedal_line, 0}, {"microtome_line", c.microtome_line, 0},
                               {"step_complete_line", c.step_complete_line, -1}})
    if (v < least || v > kMaxGpioLine)
      gpio.bad(key, std::to_string(v), "expected a line offset from " + std::to_string(least) + " to " + std::to_string(kMaxGpioLine) +
                                           (least < 0 ? " (-1: none)" : ""));
  if (c.pedal_bias != "as-is" && c.pedal_bias != "disabled" && c.pedal_bias != "pull-up" && c.pedal_bias != "pull-down")
    gpio.bad("pedal_bias", in_quotes(c.pedal_bias), "expected as-is, disabled, pull-up or pull-down");
  std::int64_t confirm = 20, hold_off = 50, max_hold = 5000, pulse = 20, settle = 600;
  gpio.get("debounce_confirm_ms", &confirm);
  gpio.get("debounce_hold_off_ms", &hold_off);
  gpio.get("max_hold_ms", &max_hold);
  gpio.get("step_pulse_ms", &pulse);
  gpio.get("settle_ms", &settle);
  for (auto [key, v] : {std::pair{"debounce_confirm_ms", confirm}, {"debounce_hold_off_ms", hold_off}, {"max_hold_ms", max_hold},
                        {"step_pulse_ms", pulse}, {"settle_ms", settle}})
    gpio.between(key, v, 1, kHourMs, kAnHour);
  if (hold_off <= confirm) gpio.bad("debounce_hold_off_ms", std::to_string(hold_off), "must be longer than debounce_confirm_ms");
  c.pedal.confirm = msec(confirm);
  c.pedal.hold_off = msec(hold_off);
  c.pedal.max_hold = msec(max_hold);
  c.session.cycle.step_pulse = msec(pulse);
  c.session.cycle.settle = msec(settle);
  if (c.gpio_backend != "sim" && c.gpio_backend != "libgpiod")
    gpio.bad("backend", in_quotes(c.gpio_backend), "expected \"sim\" or \"libgpiod\"");
  gpio.reject_unknown();
}

void read_pipeline(TableReader pipeline, DaemonConfig& c) {
  pipeline.get("enabled", &c.pipeline);
  pipeline.get("live_mesh", &c.live_mesh);
  pipeline.get("live_mesh_bin", &c.live_mesh_bin);
  pipeline.get("live_mesh_subdivide", &c.live_mesh_subdivide);
  if (c.live_mesh_bin < 1 || c.live_mesh_bin > 64) pipeline.bad("live_mesh_bin", std::to_string(c.live_mesh_bin), "expected 1 to 64");
  if (c.live_mesh_subdivide < 0 || c.live_mesh_subdivide > 256)
    pipeline.bad("live_mesh_subdivide", std::to_string(c.live_mesh_subdivide), "expected 0 (auto) to 256");
  std::string deformation = pipeline::deformation_name(c.elastic.mode);
  pipeline.get("deformation", &deformation);
  if (Result<pipeline::Deformation> d = pipeline::parse_deformation(deformation); d.is_ok()) c.elastic.mode = *d;
  else pipeline.bad("deformation", in_quotes(deformation), "expected \"none\" or \"elastic\"");
  pipeline.get("grid_spacing_px", &c.elastic.grid_spacing_px);
  pipeline.get("regularisation", &c.elastic.regularisation);
  pipeline.get("window_sections", &c.elastic.window_sections);
  pipeline.get("max_distortion_px", &c.elastic.max_displacement_px);
  if (!(c.elastic.grid_spacing_px >= 8 && c.elastic.grid_spacing_px <= 1024))
    pipeline.bad("grid_spacing_px", shortest(c.elastic.grid_spacing_px), "expected 8 to 1024");
  if (!(c.elastic.regularisation >= 0 && c.elastic.regularisation <= 1e6))
    pipeline.bad("regularisation", shortest(c.elastic.regularisation), "expected 0 to 1e6");
  if (c.elastic.window_sections < 1 || c.elastic.window_sections > 64)
    pipeline.bad("window_sections", std::to_string(c.elastic.window_sections), "expected 1 to 64");
  if (!(c.elastic.max_displacement_px > 0 && c.elastic.max_displacement_px <= 1000))
    pipeline.bad("max_distortion_px", shortest(c.elastic.max_displacement_px), "expected more than 0, up to 1000");
  pipeline.reject_unknown();
}

void read_control(TableReader control, DaemonConfig& c) {
  std::string token_file;
  control.get("enabled", &c.control);
  control.get("listen", &c.listen);
  control.get("port", &c.port);
  control.get("token_file", &token_file);
  c.token_file = token_file;
  if (c.port < 0 || c.port > 65535) control.bad("port", std::to_string(c.port), "must be 0..65535");
  if (c.listen.empty()) control.bad("listen", "\"\"", "must be an address such as 127.0.0.1");
  read_tls_files(control, c.source, &c);
  control.reject_unknown();
}

void read_console(TableReader console, DaemonConfig& c) {
  std::string web_root = default_console_root().string();
  console.get("web_root", &web_root);
  // A relative root is taken from the config file's folder, as the file names it.
  c.console_root = web_root;
  if (!web_root.empty() && c.console_root.is_relative()) c.console_root = c.source.parent_path() / c.console_root;
  console.reject_unknown();
}

// [sim.session]: the simulated pedal's script.
void read_sim_session(TableReader script, SimSessionScript& sc) {
  script.get("open_at_launch", &sc.open_at_launch);
  script.get("id", &sc.id);
  script.get("presses", &sc.presses);
  script.get("interval_ms", &sc.interval_ms);
  script.get("bounce_min", &sc.bounce_min);
  script.get("bounce_max", &sc.bounce_max);
  script.get("bounce_window_ms", &sc.bounce_window_ms);
  script.get("exit_when_done", &sc.exit_when_done);
  script.between("presses", sc.presses, 0, kMaxPresses);
  // The press times are planned up front: the whole script must fit in a year.
  if (script.between("interval_ms", sc.interval_ms, 1, kHourMs, kAnHour) && sc.presses > 0 &&
      static_cast<std::int64_t>(sc.presses) * sc.interval_ms > kMaxScriptMs)
    script.bad("presses", std::to_string(sc.presses),
               "times interval_ms = " + std::to_string(sc.interval_ms) + " is " +
                   std::to_string(static_cast<std::int64_t>(sc.presses) * sc.interval_ms / 86400000) +
                   " days of presses, more than the 365 allowed");
  script.between("bounce_window_ms", sc.bounce_window_ms, 0, 1000);
  if (sc.bounce_max > 100) script.bad("bounce_max", std::to_string(sc.bounce_max), "must be at most 100");
  if (sc.bounce_min < 0 || sc.bounce_max < sc.bounce_min)
    script.bad("bounce_max", std::to_string(sc.bounce_max), "must be at least bounce_min, which must not be negative");
  script.reject_unknown();
}

// [sim.faults]: the sections whose capture or write fails on purpose.
void read_sim_faults(TableReader faults, SimFaults& f) {
  faults.get("camera_timeout_sections", &f.camera_timeout_sections);
  faults.get("frozen_sections", &f.frozen_sections);
  faults.get("dropped_sections", &f.dropped_sections);
  faults.get("storage_error_sections", &f.storage_error_sections);
  faults.reject_unknown();
}

void read_sim(TableReader simt, DaemonConfig& c) {
  std::string species = "spruce", clock = "virtual";
  simt.get("species", &species);
  simt.get("seed", &c.seed);
  simt.get("clock", &clock);
  if (Result<sim::Species> sp = sim::parse_species(species); sp.is_ok()) c.species = *sp;
  else simt.bad("species", in_quotes(species), "expected spruce, walnut or honeycomb");
  if (clock == "virtual" || clock == "real") c.virtual_clock = clock == "virtual";
  else simt.bad("clock", in_quotes(clock), "expected \"virtual\" or \"real\"");
  read_sim_session(simt.sub("session"), c.script);
  read_sim_faults(simt.sub("faults"), c.faults);
  simt.reject_unknown();
}

}  // namespace

Result<DaemonConfig> load_daemon_config(const std::filesystem::path& path) {
  Result<toml::table> root = parse_toml(path);
  if (!root.is_ok()) return root.status();
  DaemonConfig c;
  c.source = path;
  Status error;  // the first error any table reports
  TableReader top(&*root, "", path.filename().string(), &error);
  read_storage(top.sub("storage"), c);
  read_camera(top.sub("camera"), c);
  read_gpio(top.sub("gpio"), c);
  read_pipeline(top.sub("pipeline"), c);
  read_control(top.sub("control"), c);
  read_console(top.sub("console"), c);
  read_sim(top.sub("sim"), c);
  top.reject_unknown();
  if (!error.is_ok()) return error;
  return c;
}

}  // namespace wood3d::daemon
