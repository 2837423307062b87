// SPDX-License-Identifier: AGPL-3.0-or-later
// The daemon's own costs per cycle (issue: overhead <= 20 ms median, a
// 1280x1024 section persisted durably in <= 50 ms median):
//   BM_PersistSection/fast|stored  SessionStore::put_section on the real disk:
//                                  PNG encode, write, fsync, rename, directory
//                                  fsync (twice: PNG and sidecar), manifest line
//   BM_CycleOverhead/null|disk     Session::run_turn in virtual time with a
//                                  camera that hands over a prepared frame at
//                                  once, with storage that discards or the
//                                  real disk. Its time is the whole cycle;
//                                  the counter overhead_ms_median is that
//                                  minus persisting: press detection,
//                                  recording the cut, the step pulse,
//                                  verification (CRC of the frame), the
//                                  sidecar, handing over to the pipeline
// Exposure, step and settle times are virtual here and cost nothing.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <vector>
#include <unistd.h>

#include "wood3d/acquisition/session.h"
#include "wood3d/acquisition/session_store.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/sim_station.h"
#include "wood3d/sim/specimen.h"
#include "wood3d/sim/virtual_clock.h"

using namespace wood3d;
namespace fs = std::filesystem;

namespace {

ImageU8 section_image() {
  const auto specimen = sim::make_specimen(sim::Species::kSpruce, 1);
  sim::SectionPlanner planner(1, sim::Disturbances{}, 1280, 1024);
  sim::RenderedSection out;
  sim::SectionRenderer(*specimen).render(planner.at(0), hal::CameraSettings{}, {}, &out);
  return out.rgb;
}

fs::path scratch(const char* name) {
  const fs::path p = fs::temp_directory_path() / ("wood3d-bench-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void BM_PersistSection(benchmark::State& state) {
  const ImageU8 img = section_image();
  const fs::path dir = scratch("persist");
  acquisition::DiskStorage disk;
  Result<std::unique_ptr<acquisition::SessionStore>> created = acquisition::SessionStore::create(disk, dir, "bench", {});
  std::unique_ptr<acquisition::SessionStore> store = std::move(*created);
  store->set_compression(state.range(0) == 0 ? PngCompression::kFast : PngCompression::kStored);
  for (auto _ : state) {
    state.PauseTiming();
    const int index = store->next_index();
    (void)store->record_cut(index);
    state.ResumeTiming();
    const Status st = store->put_section(index, img, {{"index", index}});
    if (!st.is_ok()) state.SkipWithError(st.message().c_str());
  }
  state.SetLabel(state.range(0) == 0 ? "fast (Sub + Huffman)" : "stored");
  fs::remove_all(dir);
}
BENCHMARK(BM_PersistSection)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// Hands over the same frame every time, one byte changed so that it is not
// taken for a frozen frame, with the settings as applied.
class ReplayCamera final : public hal::Camera {
 public:
  explicit ReplayCamera(ImageU8 image) : image_(std::move(image)) {}
  std::string name() const override { return "replay"; }

 protected:
  Status do_configure(const hal::CameraSettings&) override { return Status::ok(); }
  Status do_start() override { return Status::ok(); }
  void do_stop() override {}
  Result<hal::Frame> do_capture(hal::Nanos) override {
    hal::Frame f;
    f.rgb = image_;
    f.rgb.pixels[0] = static_cast<std::uint8_t>(sequence_);
    f.metadata.sequence = sequence_++;
    f.metadata.applied = requested_settings();
    return f;
  }

 private:
  ImageU8 image_;
  std::uint64_t sequence_ = 0;
};

class NullStorage final : public acquisition::Storage {
 public:
  Status write_atomically(const fs::path&, std::span<const std::uint8_t>) override { return Status::ok(); }
  Status append_line(const fs::path&, const std::string&) override { return Status::ok(); }
  Result<std::uint64_t> free_bytes(const fs::path&) override { return std::uint64_t{1} << 40; }
};

void BM_CycleOverhead(benchmark::State& state) {
  const bool disk = state.range(0) == 1;
  sim::VirtualClock clock;
  sim::SimStationConfig sc;
  sc.pedal = sim::PedalScript::regular(100000, std::chrono::seconds(2), 1);
  sim::SimStation station(sc, clock);
  ReplayCamera camera(section_image());
  (void)camera.configure(hal::CameraSettings{});
  (void)camera.start();
  acquisition::PressDetector pedal(station.pedal(), clock);
  const fs::path dir = scratch("cycle");
  acquisition::DiskStorage real;
  NullStorage null;
  acquisition::Storage& storage = disk ? static_cast<acquisition::Storage&>(real) : null;
  // Created on the real disk (its directories and first line); from here on
  // it writes through `storage`.
  { Result<std::unique_ptr<acquisition::SessionStore>> created = acquisition::SessionStore::create(real, dir, "bench", {}); }
  Result<std::unique_ptr<acquisition::SessionStore>> reopened = acquisition::SessionStore::resume(storage, dir / "sessions" / "bench");
  std::unique_ptr<acquisition::SessionStore> resumed = std::move(*reopened);
  acquisition::Session session(pedal, station.microtome(), camera, clock, &station.step_sensor(), *resumed, nullptr);
  std::vector<double> overhead;
  for (auto _ : state) {
    const int before = session.status().sections;
    while (session.status().sections == before) {
      const Status st = session.run_turn();
      if (!st.is_ok()) {
        state.SkipWithError(st.message().c_str());
        break;
      }
    }
    const acquisition::SessionStatus st = session.status();
    overhead.push_back(st.last_cycle_ms - st.last_persist_ms);
  }
  std::sort(overhead.begin(), overhead.end());
  if (!overhead.empty()) state.counters["overhead_ms_median"] = overhead[overhead.size() / 2];
  state.SetLabel(disk ? "whole cycle, real disk" : "whole cycle, storage discarded (PNG still encoded)");
  fs::remove_all(dir);
}
BENCHMARK(BM_CycleOverhead)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
