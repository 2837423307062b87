// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The foot pedal, the microtome's step input and its step-complete output on
// a real GPIO chip, through libgpiod 1.6 (the v1 C API).
//
// GpiodEdgeInput requests a line for events on both edges, with the bias
// the wiring needs (a pedal switching to ground wants a pull-up). It reports
// physical edges and levels with the kernel's CLOCK_MONOTONIC timestamps,
// the clock hal::SteadyClock reads: debouncing and active-low are
// acquisition::PressDetector's job, as on the simulated pedal. libgpiod v1
// itself has no debounce.
//
// GpiodOutputLine requests a line as an output, released (inactive) at
// start; `active_low` makes "asserted" drive the line low.
//
// Every libgpiod handle has one owner: the chip is shared by the lines
// opened on it (shared_ptr), each line request is released by its owner.
//
// Thread-safety: one thread per line.
#include <memory>
#include <string>

#include "wood3d/base/status.h"
#include "wood3d/hal/clock.h"
#include "wood3d/hal/edge_input.h"
#include "wood3d/hal/output_line.h"

struct gpiod_chip;
struct gpiod_line;

namespace wood3d::hal::gpiod {

enum class Bias { kAsIs, kDisabled, kPullUp, kPullDown };
Result<Bias> parse_bias(const std::string& name);  // "as-is", "disabled", "pull-up", "pull-down"

// An open chip; `name` as gpiod_chip_open_lookup takes it: "gpiochip0",
// "/dev/gpiochip0", a label or a number.
class Chip {
 public:
  static Result<std::shared_ptr<Chip>> open(const std::string& name);
  ~Chip();
  Chip(const Chip&) = delete;
  Chip& operator=(const Chip&) = delete;
  gpiod_chip* get() const { return chip_; }
  const std::string& name() const { return name_; }
  int lines() const;

 private:
  Chip(gpiod_chip* chip, std::string name) : chip_(chip), name_(std::move(name)) {}
  gpiod_chip* chip_;
  std::string name_;
};

class GpiodEdgeInput final : public EdgeInput {
 public:
  static Result<std::unique_ptr<GpiodEdgeInput>> open(std::shared_ptr<Chip> chip, int offset, Bias bias,
                                                      const std::string& consumer);
  ~GpiodEdgeInput() override;
  Result<EdgeEvent> wait_edge(Nanos timeout) override;
  Result<bool> read_level() override;
  std::string name() const override;

 private:
  GpiodEdgeInput(std::shared_ptr<Chip> chip, gpiod_line* line, int offset)
      : chip_(std::move(chip)), line_(line), offset_(offset) {}
  std::shared_ptr<Chip> chip_;
  gpiod_line* line_;  // requested; released by the destructor
  int offset_;
};

class GpiodOutputLine final : public OutputLine {
 public:
  static Result<std::unique_ptr<GpiodOutputLine>> open(std::shared_ptr<Chip> chip, int offset, bool active_low,
                                                       const std::string& consumer, Clock& clock);
  ~GpiodOutputLine() override;
  std::string name() const override;

 protected:
  Status do_set_level(bool asserted) override;

 private:
  GpiodOutputLine(std::shared_ptr<Chip> chip, gpiod_line* line, int offset, Clock& clock)
      : OutputLine(clock), chip_(std::move(chip)), line_(line), offset_(offset) {}
  std::shared_ptr<Chip> chip_;
  gpiod_line* line_;
  int offset_;
};

}  // namespace wood3d::hal::gpiod
