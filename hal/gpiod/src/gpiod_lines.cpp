// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/gpiod/gpiod_lines.h"

#include <gpiod.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace wood3d::hal::gpiod {
namespace {

Status gpio_error(const std::string& what, int err) {
  const ErrorCode code = err == ENOENT || err == ENODEV ? ErrorCode::kNotFound
                         : err == EBUSY                ? ErrorCode::kUnavailable
                                                       : ErrorCode::kDevice;
  return Status(code, what + ": " + std::strerror(err));
}

int bias_flag(Bias b) {
  switch (b) {
    case Bias::kAsIs: return 0;
    case Bias::kDisabled: return GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
    case Bias::kPullUp: return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
    case Bias::kPullDown: return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
  }
  return 0;
}

Result<gpiod_line*> line_of(const Chip& chip, int offset) {
  if (offset < 0 || offset >= chip.lines())
    return invalid_argument(chip.name() + " line " + std::to_string(offset) + ": the chip has lines 0.." +
                            std::to_string(chip.lines() - 1));
  gpiod_line* line = gpiod_chip_get_line(chip.get(), static_cast<unsigned>(offset));
  if (line == nullptr) return gpio_error(chip.name() + " line " + std::to_string(offset), errno);
  return line;
}

}  // namespace

Result<Bias> parse_bias(const std::string& name) {
  if (name == "as-is") return Bias::kAsIs;
  if (name == "disabled") return Bias::kDisabled;
  if (name == "pull-up") return Bias::kPullUp;
  if (name == "pull-down") return Bias::kPullDown;
  return invalid_argument("bias '" + name + "': expected as-is, disabled, pull-up or pull-down");
}

Result<std::shared_ptr<Chip>> Chip::open(const std::string& name) {
  gpiod_chip* chip = gpiod_chip_open_lookup(name.c_str());
  if (chip == nullptr) return gpio_error("GPIO chip '" + name + "'", errno);
  return std::shared_ptr<Chip>(new Chip(chip, name));
}

Chip::~Chip() { gpiod_chip_close(chip_); }

int Chip::lines() const { return static_cast<int>(gpiod_chip_num_lines(chip_)); }

Result<std::unique_ptr<GpiodEdgeInput>> GpiodEdgeInput::open(std::shared_ptr<Chip> chip, int offset, Bias bias,
                                                             const std::string& consumer) {
  Result<gpiod_line*> line = line_of(*chip, offset);
  if (!line.is_ok()) return line.status();
  gpiod_line_request_config config{};
  config.consumer = consumer.c_str();
  config.request_type = GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES;
  config.flags = bias_flag(bias);
  if (gpiod_line_request(*line, &config, 0) != 0)
    return gpio_error(chip->name() + " line " + std::to_string(offset) + ": request for edge events", errno);
  return std::unique_ptr<GpiodEdgeInput>(new GpiodEdgeInput(std::move(chip), *line, offset));
}

GpiodEdgeInput::~GpiodEdgeInput() { gpiod_line_release(line_); }

std::string GpiodEdgeInput::name() const { return "gpiod:" + chip_->name() + ":" + std::to_string(offset_); }

Result<EdgeEvent> GpiodEdgeInput::wait_edge(Nanos timeout) {
  if (timeout < Nanos::zero()) timeout = Nanos::zero();
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000000000);
  ts.tv_nsec = static_cast<long>(timeout.count() % 1000000000);
  const int ready = gpiod_line_event_wait(line_, &ts);
  if (ready < 0) return gpio_error(name() + ": wait for an edge", errno);
  if (ready == 0) return timeout_error(name() + ": no edge within " + std::to_string(timeout.count() / 1000000) + " ms");
  gpiod_line_event event{};
  if (gpiod_line_event_read(line_, &event) != 0) return gpio_error(name() + ": read an edge", errno);
  EdgeEvent e;
  e.edge = event.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? Edge::kRising : Edge::kFalling;
  // The kernel stamps v1 line events with CLOCK_MONOTONIC (Linux >= 5.7),
  // the clock of hal::SteadyClock.
  e.timestamp = Nanos(static_cast<std::int64_t>(event.ts.tv_sec) * 1000000000 + event.ts.tv_nsec);
  return e;
}

Result<bool> GpiodEdgeInput::read_level() {
  const int v = gpiod_line_get_value(line_);
  if (v < 0) return gpio_error(name() + ": read the level", errno);
  return v == 1;
}

Result<std::unique_ptr<GpiodOutputLine>> GpiodOutputLine::open(std::shared_ptr<Chip> chip, int offset, bool active_low,
                                                               const std::string& consumer, Clock& clock) {
  Result<gpiod_line*> line = line_of(*chip, offset);
  if (!line.is_ok()) return line.status();
  gpiod_line_request_config config{};
  config.consumer = consumer.c_str();
  config.request_type = GPIOD_LINE_REQUEST_DIRECTION_OUTPUT;
  config.flags = active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (gpiod_line_request(*line, &config, 0) != 0)  // released (logical 0) from the start
    return gpio_error(chip->name() + " line " + std::to_string(offset) + ": request as an output", errno);
  return std::unique_ptr<GpiodOutputLine>(new GpiodOutputLine(std::move(chip), *line, offset, clock));
}

GpiodOutputLine::~GpiodOutputLine() {
  gpiod_line_set_value(line_, 0);  // never leave the microtome asserted
  gpiod_line_release(line_);
}

std::string GpiodOutputLine::name() const { return "gpiod:" + chip_->name() + ":" + std::to_string(offset_); }

Status GpiodOutputLine::do_set_level(bool asserted) {
  if (gpiod_line_set_value(line_, asserted ? 1 : 0) != 0) return gpio_error(name() + ": set the level", errno);
  return Status::ok();
}

}  // namespace wood3d::hal::gpiod
