// SPDX-License-Identifier: AGPL-3.0-or-later
#include "gpio_sim.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace wood3d::conformance {
namespace {

Status sys_error(const std::string& what, int err) { return device_error(what + ": " + std::strerror(err)); }

}  // namespace

Result<SysfsFile> SysfsFile::open(const std::string& path, bool write) {
  const int fd = ::open(path.c_str(), (write ? O_WRONLY : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) return sys_error(path, errno);
  return SysfsFile(fd, path);
}

SysfsFile::~SysfsFile() {
  if (fd_ >= 0) ::close(fd_);
}

Status SysfsFile::write(const std::string& text) {
  if (::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size()))
    return sys_error(path_ + ": write '" + text + "'", errno);
  return Status::ok();
}

Result<std::string> SysfsFile::read() {
  char buf[64];
  const ssize_t n = ::pread(fd_, buf, sizeof buf, 0);
  if (n < 0) return sys_error(path_ + ": read", errno);
  return std::string(buf, static_cast<std::size_t>(n));
}

std::string GpioSimChip::line_file(int line, const std::string& attribute) const {
  return dir + "/sim_gpio" + std::to_string(line) + "/" + attribute;
}

Result<GpioSimChip> gpio_sim_chip(const std::string& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir + "/sim_gpio0", ec))
    return not_found(dir + ": not a gpio-sim chip directory (no sim_gpio0/ in it)");
  GpioSimChip c;
  c.dir = dir;
  c.name = std::filesystem::path(dir).filename().string();
  return c;
}

PressPlayer::PressPlayer(SysfsFile pull, const PressScript& script)
    : pull_(std::move(pull)), script_(script), thread_([this] { play(); }) {}

PressPlayer::~PressPlayer() {
  if (thread_.joinable()) thread_.join();
}

Status PressPlayer::wait() {
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  return status_;
}

void PressPlayer::play() {
  hal::SteadyClock clock;
  const hal::Nanos start = clock.now();
  const hal::Nanos gap = script_.bounces > 0 ? script_.bounce_window / script_.bounces : hal::Nanos::zero();
  auto transition = [&](hal::Nanos at, bool pressed) -> Status {
    clock.sleep_until(at);
    bool level_down = pressed;
    if (Status s = pull_.write(level_down ? "pull-down" : "pull-up"); !s) return s;
    for (int b = 0; b < script_.bounces; ++b) {
      // Relative to the write before: a thread that woke late must not
      // catch up by toggling back to back (the edges would merge).
      clock.sleep_for(gap);
      level_down = !level_down;
      if (Status s = pull_.write(level_down ? "pull-down" : "pull-up"); !s) return s;
    }
    return Status::ok();
  };
  for (int k = 0; k < script_.presses; ++k) {
    const hal::Nanos down = start + script_.first + script_.interval * k;
    Status s = transition(down, true);
    if (s) s = transition(down + script_.hold, false);
    if (!s) {
      std::lock_guard lock(mutex_);
      status_ = s;
      return;
    }
  }
}

PulseWatcher::PulseWatcher(SysfsFile value) : value_(std::move(value)), thread_([this] { watch(); }) {}

PulseWatcher::~PulseWatcher() {
  stop_ = true;
  thread_.join();
}

std::vector<hal::Nanos> PulseWatcher::pulses() {
  std::lock_guard lock(mutex_);
  return pulses_;
}

Status PulseWatcher::status() {
  std::lock_guard lock(mutex_);
  return status_;
}

void PulseWatcher::watch() {
  hal::SteadyClock clock;
  bool high = false;
  hal::Nanos rose{0};
  while (!stop_) {
    Result<std::string> v = value_.read();
    if (!v.is_ok()) {
      std::lock_guard lock(mutex_);
      status_ = v.status();
      return;
    }
    const hal::Nanos now = clock.now();
    const bool level = !v->empty() && (*v)[0] == '1';
    if (level && !high) rose = now;
    if (!level && high) {
      std::lock_guard lock(mutex_);
      pulses_.push_back(now - rose);
    }
    high = level;
    clock.sleep_for(std::chrono::microseconds(500));
  }
}

}  // namespace wood3d::conformance
