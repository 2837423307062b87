// SPDX-License-Identifier: AGPL-3.0-or-later
// The gpio-sim side of the daemon's end-to-end run in the QEMU guest
// (tests/vm/daemon_guest.sh): plays bouncy pedal presses on an input line's
// pull file, and watches the microtome's output line.
//
//   gpio_sim_tool press PULL_FILE COUNT INTERVAL_MS HOLD_MS BOUNCES BOUNCE_WINDOW_MS
//   gpio_sim_tool watch VALUE_FILE MAX_SECONDS
//
// `watch` records pulses until SIGTERM (or MAX_SECONDS) and prints their
// widths as a JSON list of milliseconds.
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "../conformance/gpio_sim.h"

namespace {

using wood3d::Status;
using namespace wood3d::conformance;

int fail(const Status& s) {
  std::fprintf(stderr, "gpio_sim_tool: %s\n", s.to_string().c_str());
  return 1;
}

int to_int(const char* text, const char* what) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < 0 || v > 1000000) {
    std::fprintf(stderr, "gpio_sim_tool: %s '%s': expected a non-negative integer\n", what, text);
    std::exit(2);
  }
  return static_cast<int>(v);
}

int press(char** argv) {
  wood3d::Result<SysfsFile> pull = SysfsFile::open(argv[0], true);
  if (!pull.is_ok()) return fail(pull.status());
  PressScript s;
  s.presses = to_int(argv[1], "COUNT");
  s.first = std::chrono::milliseconds(50);
  s.interval = std::chrono::milliseconds(to_int(argv[2], "INTERVAL_MS"));
  s.hold = std::chrono::milliseconds(to_int(argv[3], "HOLD_MS"));
  s.bounces = to_int(argv[4], "BOUNCES");
  s.bounce_window = std::chrono::milliseconds(to_int(argv[5], "BOUNCE_WINDOW_MS"));
  PressPlayer player(std::move(*pull), s);
  const Status status = player.wait();
  return status.is_ok() ? 0 : fail(status);
}

int watch(char** argv) {
  wood3d::Result<SysfsFile> value = SysfsFile::open(argv[0], false);
  if (!value.is_ok()) return fail(value.status());
  const int max_seconds = to_int(argv[1], "MAX_SECONDS");
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // before the watcher thread starts: it inherits the mask
  PulseWatcher watcher(std::move(*value));
  timespec limit{max_seconds, 0};
  sigtimedwait(&set, nullptr, &limit);
  const Status s = watcher.status();
  if (!s.is_ok()) return fail(s);
  std::string json = "[";
  for (const wood3d::hal::Nanos w : watcher.pulses()) {
    if (json.size() > 1) json += ", ";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", static_cast<double>(w.count()) / 1e6);
    json += buf;
  }
  std::printf("%s]\n", json.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd == "press" && argc == 8) return press(argv + 2);
  if (cmd == "watch" && argc == 4) return watch(argv + 2);
  std::fprintf(stderr,
               "usage: gpio_sim_tool press PULL_FILE COUNT INTERVAL_MS HOLD_MS BOUNCES BOUNCE_WINDOW_MS\n"
               "       gpio_sim_tool watch VALUE_FILE MAX_SECONDS\n");
  return 2;
}
