// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The section pipeline on its own thread, fed from the session's store: the
// acquisition thread push()es a stored section and goes on; the worker reads
// it back from disk (so a backlog costs disk, never memory or sections),
// runs pipeline::SectionPipeline on it and writes, under OUT (the session's
// pipeline/ folder):
//   masks/NNNN.png     as each section is processed, each after its
//   coverage/NNNN.png  (255 where the section's image reaches in the mask)
//   thumbs/NNNN.png    the section at 320 px wide, for the console's gallery
//   transforms.json    and volume.nrrd at finish()
// A section the store recorded as cut but not imaged (its index skipped)
// repeats the slice before it in the volume and the mesh, so that every
// later slice keeps its z; volume.nrrd's header lists these gaps.
//   mesh.inp           the hex mesh grown section by section, when enabled
//                      (live_mesh.h), published at finish()
// On resume the daemon pushes every section already stored first: the
// pipeline is rebuilt from what is on disk.
//
// Thread-safety: push(), backlog(), status() from any thread; finish() once,
// from the owner. Ownership: owns its thread; joins it on destruction.
#include <condition_variable>
#include <deque>
#include <functional>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "live_mesh.h"
#include "wood3d/report/report_json.h"
#include "wood3d/acquisition/session.h"
#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::daemon {

struct PipelineStatus {
  int processed = 0;
  std::size_t backlog = 0;
  std::string last_verdict;  // "0007 ok", "0008 low_confidence: ..."
  std::string error;         // the first error; the worker stops at it
  nlohmann::ordered_json anatomy;  // the last section's section_anatomy(); null before the first
};

// The per-section anatomy measures the daemon adds to each section's record
// (feedback()'s "anatomy") and to the status: anatomy::measure_section on the
// section's mask (255 wall) within its coverage (255 where the section's
// image reaches; empty: all of it), in ROXAS's terms (docs/anatomy.md):
// porosity, lumens, cell density, lumen area, DRAD/DTAN, double walls,
// latewood fraction, vessels, the local wall thickness (from every 8th
// pixel of every 8th row), the 2D box-counting dimension and its time.
// Null when the mask has no wall or cannot be measured.
nlohmann::ordered_json section_anatomy(const cv::Mat& mask, const cv::Mat& coverage, double pixel_um);

class PipelineWorker final : public acquisition::SectionSink {
 public:
  PipelineWorker(pipeline::PipelineConfig config, std::filesystem::path out_dir, LiveMeshConfig mesh = {});
  // What runs for each section in place of the pipeline: the seam through
  // which a test throws what a library might, on the worker's thread.
  using Step = std::function<Status(const acquisition::StoredSection&)>;
  PipelineWorker(std::filesystem::path out_dir, Step step);
  ~PipelineWorker() override;
  PipelineWorker(const PipelineWorker&) = delete;
  PipelineWorker& operator=(const PipelineWorker&) = delete;

  void push(const acquisition::StoredSection& section) override;
  std::size_t backlog() const override;
  PipelineStatus status() const;
  // One object per processed section, in order: index, verdict, note,
  // confidence, porosity, threshold, anomalies, anatomy (section_anatomy())
  // and the files (section, sidecar, mask, thumbnail) relative to the
  // session (the console's gallery and plots; GET /v1/sessions/<id>/sections).
  nlohmann::ordered_json feedback() const;

  // Processes what is queued, stops the thread, writes transforms.json and
  // volume.nrrd. The first error of the run, if any. `heartbeat` is called
  // about once a second while the queue drains (systemd's watchdog).
  Status finish(const std::string& session_id, const std::function<void()>& heartbeat = {});

 private:
  void loop();
  Status process(const acquisition::StoredSection& section);
  Status process_guarded(const acquisition::StoredSection& section);

  pipeline::SectionPipeline pipeline_;
  Step step_;  // empty: process()
  std::filesystem::path out_dir_;
  std::optional<LiveHexMesh> mesh_;  // worker thread only, until joined
  std::vector<report::SectionRecord> records_;  // worker thread only, until joined
  // Sections cut but never imaged: their index, and whether the volume holds
  // a repeated slice for it (not before the first image). Worker thread only.
  std::vector<int> gaps_;
  int next_index_ = -1;  // the index the next section should have; -1 before the first
  cv::Mat last_mask_;    // the last section's mask, repeated in the live mesh for a gap

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<acquisition::StoredSection> queue_;  // guarded by mutex_
  bool closing_ = false;                          // guarded by mutex_
  bool exited_ = false;                           // guarded by mutex_: the thread's loop has returned
  PipelineStatus status_;                         // guarded by mutex_
  nlohmann::ordered_json feedback_ = nlohmann::ordered_json::array();  // guarded by mutex_
  std::thread thread_;
};

}  // namespace wood3d::daemon
