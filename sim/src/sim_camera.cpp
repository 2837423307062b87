// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/sim_camera.h"

#include "wood3d/sim/random.h"

namespace wood3d::sim {
namespace {
constexpr std::uint64_t kNoiseStream = 0x4E4F495345;  // "NOISE"
}

SimCamera::SimCamera(const Specimen& specimen, SectionPlanner& planner, const Stage& stage, std::uint64_t seed,
                     SimCameraConfig config)
    : specimen_(specimen), planner_(planner), stage_(stage), seed_(seed), config_(config),
      renderer_(specimen, config.sensor) {}

std::string SimCamera::name() const { return std::string("sim:") + species_name(specimen_.species()); }

Status SimCamera::do_configure(const hal::CameraSettings& settings) {
  if (settings.auto_exposure || settings.auto_white_balance) {
    // A station must hold its settings; the simulator refuses to pretend otherwise.
    return invalid_argument("auto exposure / auto white balance are not supported: the station holds fixed settings");
  }
  settings_ = settings;
  return Status::ok();
}

Status SimCamera::do_start() { return Status::ok(); }
void SimCamera::do_stop() {}

Result<hal::Frame> SimCamera::do_capture(hal::Nanos timeout) {
  hal::Clock& clock = stage_.clock();
  const hal::Nanos exposure = std::chrono::microseconds(settings_.exposure_us);
  const hal::Nanos start = clock.now();
  if (exposure + config_.readout > timeout) {
    clock.sleep_until(start + timeout);
    return timeout_error("no frame within " + std::to_string(timeout.count() / 1000000) + " ms (exposure " +
                         std::to_string(settings_.exposure_us / 1000) + " ms + readout)");
  }
  // The slide under the objective when the exposure starts.
  const int slide = stage_.completed_steps() - 1;
  FrameTruth truth;
  truth.sequence = sequence_++;
  truth.tissue = slide >= 0;
  RenderOptions options;
  options.tissue = truth.tissue;
  options.noise = config_.noise && planner_.disturbances().noise;
  options.noise_seed = stream_seed(seed_, kNoiseStream, truth.sequence);
  if (truth.tissue) truth.conditions = planner_.at(slide);

  RenderedSection rendered;
  renderer_.render(truth.conditions, settings_, options, &rendered);
  clock.sleep_until(start + exposure + config_.readout);

  hal::Frame frame;
  frame.rgb = std::move(rendered.rgb);
  frame.metadata.sequence = truth.sequence;
  frame.metadata.timestamp = start;
  frame.metadata.applied = settings_;
  truth.specimen_to_image = rendered.specimen_to_image;
  truth.labels = std::move(rendered.labels);
  truth.defect_mask = std::move(rendered.defect_mask);
  truth_ = std::move(truth);
  return frame;
}

}  // namespace wood3d::sim
