// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_pedal.h"

#include <algorithm>
#include <chrono>

#include "wood3d/sim/random.h"

namespace wood3d::sim {

namespace {

// Purposes for stream_seed: jitter and bounce draw from separate streams, so
// changing the bounce settings does not move the presses.
constexpr std::uint64_t kJitterStream = 0x7065'6461'6c4a'0001ull;
constexpr std::uint64_t kBounceStream = 0x7065'6461'6c42'0002ull;

std::string ms(hal::Nanos t) {
  return std::to_string(std::chrono::duration<double, std::milli>(t).count()) + " ms";
}

// Uniform integer on [0, span] from the generator (spans beyond int range).
std::int64_t uniform_ns(Rng& rng, std::int64_t span) {
  if (span <= 0) return 0;
  return static_cast<std::int64_t>(rng.next() % (static_cast<std::uint64_t>(span) + 1));
}

std::vector<PedalPress> presses_of(const PedalScript& s) {
  if (!s.presses.empty()) return s.presses;
  std::vector<PedalPress> out;
  Rng rng(stream_seed(s.seed, kJitterStream));
  const std::int64_t jitter = s.interval_jitter.count();
  for (int i = 0; i < s.count; ++i) {
    const std::int64_t offset = jitter > 0 ? uniform_ns(rng, 2 * jitter) - jitter : 0;
    out.push_back({s.first_press + i * s.interval + hal::Nanos(offset), s.hold});
  }
  return out;
}

// Even bounce counts only: the contact must come to rest at the new level.
int even_at_least(int n) { return n % 2 == 0 ? n : n + 1; }
int even_at_most(int n) { return n % 2 == 0 ? n : n - 1; }

Status check_presses(const std::vector<PedalPress>& presses, hal::Nanos window) {
  for (std::size_t i = 0; i < presses.size(); ++i) {
    const PedalPress& p = presses[i];
    const std::string which = "pedal press " + std::to_string(i);
    if (p.start < hal::Nanos::zero()) return invalid_argument(which + " starts before the origin: " + ms(p.start));
    if (p.hold <= window)
      return invalid_argument(which + " held " + ms(p.hold) + ": must be longer than the bounce window " + ms(window));
    if (i + 1 < presses.size() && presses[i + 1].start <= p.start + p.hold + window)
      return invalid_argument(which + " overlaps the next one (release bounce ends at " +
                              ms(p.start + p.hold + window) + ", next press at " + ms(presses[i + 1].start) + ")");
  }
  return Status::ok();
}

}  // namespace

PedalScript PedalScript::regular(int count, hal::Nanos interval, std::uint64_t seed) {
  PedalScript s;
  s.count = count;
  s.interval = interval;
  s.seed = seed;
  return s;
}

Status validate(const PedalScript& s) {
  if (s.presses.empty()) {
    if (s.count < 0) return invalid_argument("pedal script count = " + std::to_string(s.count) + ": must be >= 0");
    if (s.count > 1 && s.interval <= hal::Nanos::zero()) return invalid_argument("pedal script interval must be positive");
    if (s.interval_jitter < hal::Nanos::zero()) return invalid_argument("pedal script interval_jitter must be >= 0");
  }
  if (s.bounce_window < hal::Nanos::zero()) return invalid_argument("pedal script bounce_window must be >= 0");
  if (s.bounce_min < 0 || s.bounce_max < s.bounce_min)
    return invalid_argument("pedal script bounce " + std::to_string(s.bounce_min) + ".." +
                            std::to_string(s.bounce_max) + ": need 0 <= min <= max");
  if (even_at_least(s.bounce_min) > even_at_most(s.bounce_max))
    return invalid_argument("pedal script bounce " + std::to_string(s.bounce_min) + ".." +
                            std::to_string(s.bounce_max) + ": contains no even count");
  // Bounce toggles sit at distinct nanoseconds of the window.
  if (s.bounce_max > 0 && s.bounce_window.count() < s.bounce_max)
    return invalid_argument("pedal script bounce window " + ms(s.bounce_window) + " too short for " +
                            std::to_string(s.bounce_max) + " toggles");
  return check_presses(presses_of(s), s.bounce_window);
}

SimPedal::SimPedal(const PedalScript& script, hal::Clock& clock)
    : clock_(clock), status_(validate(script)), active_low_(script.active_low), origin_(clock.now()) {
  if (!status_.is_ok()) return;
  presses_ = presses_of(script);

  Rng rng(stream_seed(script.seed, kBounceStream));
  const int lo = even_at_least(script.bounce_min);
  const int hi = even_at_most(script.bounce_max);
  const std::int64_t window = script.bounce_window.count();
  bool level = active_low_;  // idle
  auto transition = [&](hal::Nanos at) {
    level = !level;
    edges_.push_back({level ? hal::Edge::kRising : hal::Edge::kFalling, origin_ + at});
    const int toggles = lo + 2 * rng.uniform_int(0, (hi - lo) / 2);
    std::vector<std::int64_t> offsets;
    while (static_cast<int>(offsets.size()) < toggles) {
      const std::int64_t o = 1 + uniform_ns(rng, window - 1);
      if (std::find(offsets.begin(), offsets.end(), o) == offsets.end()) offsets.push_back(o);
    }
    std::sort(offsets.begin(), offsets.end());
    bool bounce = level;
    for (const std::int64_t o : offsets) {
      bounce = !bounce;
      edges_.push_back({bounce ? hal::Edge::kRising : hal::Edge::kFalling, origin_ + at + hal::Nanos(o)});
    }
  };
  for (const PedalPress& p : presses_) {
    transition(p.start);
    transition(p.start + p.hold);
  }
}

Result<hal::EdgeEvent> SimPedal::wait_edge(hal::Nanos timeout) {
  if (!status_.is_ok()) return status_;
  if (timeout < hal::Nanos::zero()) return invalid_argument("sim:pedal: negative wait_edge timeout");
  const hal::Nanos deadline = clock_.now() + timeout;
  if (next_ < edges_.size() && edges_[next_].timestamp <= deadline) {
    clock_.sleep_until(edges_[next_].timestamp);
    return edges_[next_++];
  }
  clock_.sleep_until(deadline);
  return timeout_error("sim:pedal: no edge within " + ms(timeout));
}

Result<bool> SimPedal::read_level() {
  if (!status_.is_ok()) return status_;
  const hal::Nanos now = clock_.now();
  const auto after = std::upper_bound(edges_.begin(), edges_.end(), now,
                                      [](hal::Nanos t, const hal::EdgeEvent& e) { return t < e.timestamp; });
  if (after == edges_.begin()) return active_low_;  // idle before the first edge
  return std::prev(after)->edge == hal::Edge::kRising;
}

Status SimPedal::add_press(hal::Nanos at, hal::Nanos hold) {
  if (!status_.is_ok()) return status_;
  if (hold <= hal::Nanos::zero()) return invalid_argument("sim:pedal: a press must be held a positive time");
  if (!edges_.empty() && at <= edges_.back().timestamp)
    return failed_precondition("sim:pedal: a press is under way or scripted later; try again after it");
  // Pressed is low when the idle level is high, and the other way round.
  edges_.push_back({active_low_ ? hal::Edge::kFalling : hal::Edge::kRising, at});
  edges_.push_back({active_low_ ? hal::Edge::kRising : hal::Edge::kFalling, at + hold});
  presses_.push_back({at - origin_, hold});
  return Status::ok();
}

std::vector<hal::Nanos> SimPedal::press_times() const {
  std::vector<hal::Nanos> out;
  for (const PedalPress& p : presses_) out.push_back(origin_ + p.start);
  return out;
}

std::vector<hal::Nanos> SimPedal::release_times() const {
  std::vector<hal::Nanos> out;
  for (const PedalPress& p : presses_) out.push_back(origin_ + p.start + p.hold);
  return out;
}

}  // namespace wood3d::sim
