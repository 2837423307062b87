// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The outside of a gpio-sim chip (the kernel's simulated GPIO chip), as the
// conformance rigs and the guest's daemon test see it: an input line is
// driven by writing "pull-up" / "pull-down" to
//   <chip dir>/sim_gpio<line>/pull
// and an output line's level is read from <chip dir>/sim_gpio<line>/value,
// where <chip dir> is /sys/devices/platform/gpio-sim.<n>/gpiochip<N>.
//
// PressPlayer plays a PressScript on a pull file from its own thread;
// PulseWatcher polls a value file from its own thread and records the
// pulses it saw (gpio-sim offers no notification on value changes, so the
// widths are as good as the polling: 0.5 ms, plus the guest's scheduling).
//
// Every file descriptor has one owner (SysfsFile).
#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "conformance.h"
#include "wood3d/base/status.h"

namespace wood3d::conformance {

// One open sysfs attribute: written or re-read from offset 0.
class SysfsFile {
 public:
  static Result<SysfsFile> open(const std::string& path, bool write);
  SysfsFile(SysfsFile&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) { o.fd_ = -1; }
  SysfsFile& operator=(SysfsFile&&) = delete;
  SysfsFile(const SysfsFile&) = delete;
  ~SysfsFile();
  Status write(const std::string& text);
  Result<std::string> read();
  const std::string& path() const { return path_; }

 private:
  SysfsFile(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_;
  std::string path_;
};

// The chip directory and the gpiochip name libgpiod opens ("gpiochipN"),
// from the directory named by the environment (or kNotFound).
struct GpioSimChip {
  std::string dir;   // /sys/devices/platform/gpio-sim.0/gpiochip1
  std::string name;  // gpiochip1
  std::string line_file(int line, const std::string& attribute) const;
};
Result<GpioSimChip> gpio_sim_chip(const std::string& dir);

// Plays `script` on the pull file of an active-low input (idle pull-up,
// pressed pull-down), starting `script.first` after construction. Each
// transition is followed by `bounces` toggles, each at least
// bounce_window / bounces after the one before.
class PressPlayer {
 public:
  PressPlayer(SysfsFile pull, const PressScript& script);
  ~PressPlayer();  // waits for the script to end
  PressPlayer(const PressPlayer&) = delete;
  PressPlayer& operator=(const PressPlayer&) = delete;
  // Waits for the script to end: the first write error, or ok.
  Status wait();

 private:
  void play();
  SysfsFile pull_;
  PressScript script_;
  std::mutex mutex_;
  Status status_;  // guarded by mutex_
  std::thread thread_;
};

// Records the pulses (high spells) seen on a value file until destroyed.
class PulseWatcher {
 public:
  explicit PulseWatcher(SysfsFile value);
  ~PulseWatcher();
  PulseWatcher(const PulseWatcher&) = delete;
  PulseWatcher& operator=(const PulseWatcher&) = delete;
  std::vector<hal::Nanos> pulses();  // widths of the completed pulses so far
  Status status();                   // the first read error, or ok

 private:
  void watch();
  SysfsFile value_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<hal::Nanos> pulses_;  // guarded by mutex_
  Status status_;                   // guarded by mutex_
  std::thread thread_;
};

}  // namespace wood3d::conformance
