// SPDX-License-Identifier: AGPL-3.0-or-later
#include "pipeline_worker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <new>

#include <opencv2/imgproc.hpp>

#include "wood3d/anatomy/coverage.h"
#include "wood3d/anatomy/section_measures.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/log.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/report/json_forms.h"
#include "wood3d/report/previews.h"

namespace wood3d::daemon {

namespace fs = std::filesystem;

PipelineWorker::PipelineWorker(pipeline::PipelineConfig config, fs::path out_dir, LiveMeshConfig mesh)
    : pipeline_(config), out_dir_(std::move(out_dir)) {
  if (mesh.enabled) mesh_.emplace(mesh, out_dir_ / "mesh.inp");
  thread_ = std::thread([this] { loop(); });
}

PipelineWorker::PipelineWorker(fs::path out_dir, Step step)
    : pipeline_(pipeline::PipelineConfig{}), step_(std::move(step)), out_dir_(std::move(out_dir)) {
  thread_ = std::thread([this] { loop(); });
}

PipelineWorker::~PipelineWorker() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PipelineWorker::push(const acquisition::StoredSection& section) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back(section);
    status_.backlog = queue_.size();
  }
  wake_.notify_one();
}

std::size_t PipelineWorker::backlog() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

nlohmann::ordered_json PipelineWorker::feedback() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return feedback_;
}

namespace {

// The section at 320 px wide (area-averaged), for the console's gallery.
Status write_thumbnail(const fs::path& path, const ImageU8& rgb) {
  const cv::Mat full = pipeline::as_mat(rgb);
  const int width = std::min(320, full.cols);
  const int height = std::max(1, full.rows * width / std::max(1, full.cols));
  ImageU8 thumb;
  thumb.reset(width, height, rgb.channels, 0);
  cv::Mat out = pipeline::as_mat(thumb);
  cv::resize(full, out, out.size(), 0, 0, cv::INTER_AREA);
  return pipeline::write_png(path, thumb);
}

nlohmann::ordered_json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); }

}  // namespace

nlohmann::ordered_json section_anatomy(const cv::Mat& mask, const cv::Mat& coverage, double pixel_um) {
  if (mask.empty() || pixel_um <= 0 || cv::countNonZero(mask) == 0) return nullptr;
  const auto t0 = std::chrono::steady_clock::now();
  anatomy::MeasureOptions o;
  o.pixel_um = pixel_um;
  // Every 8th pixel of every 8th row: ~9 000 wall pixels a section for the
  // distribution, whose mean is within 0.11 % of the full map's and its
  // quantiles within a 1/16 px level on the simulator's sections
  // (docs/anatomy.md); the whole measure within 10 ms (bench_anatomy).
  o.thickness_stride = 8;
  const bool whole = coverage.empty() || cv::countNonZero(coverage) == static_cast<int>(coverage.total());
  Result<anatomy::SectionMeasures> m = anatomy::measure_section(mask, whole ? cv::Mat() : coverage, o);
  if (!m.is_ok()) return nullptr;
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return {{"porosity", m->porosity},
          {"lumens_complete", m->lumens_complete},
          {"lumens_cut", m->lumens_cut},
          {"cell_density_per_mm2", m->cell_density_per_mm2},
          {"lumen_area_mean_um2", finite_or_null(m->lumen_area_um2.mean)},
          {"lumen_area_median_um2", finite_or_null(m->lumen_area_um2.median)},
          {"drad_um", finite_or_null(m->drad_um)},
          {"dtan_um", finite_or_null(m->dtan_um)},
          {"dwt_rad_um", finite_or_null(m->dwt_rad_um)},
          {"dwt_tan_um", finite_or_null(m->dwt_tan_um)},
          {"local_thickness_mean_um", finite_or_null(m->local_thickness_um.mean)},
          {"local_thickness_median_um", finite_or_null(m->local_thickness_um.median)},
          {"local_thickness_p10_um", finite_or_null(m->local_thickness_um.p10)},
          {"local_thickness_p90_um", finite_or_null(m->local_thickness_um.p90)},
          {"latewood_fraction", finite_or_null(m->latewood_fraction)},
          {"vessels", m->vessels},
          {"vessel_density_per_mm2", m->vessel_density_per_mm2},
          {"box_dimension_2d", finite_or_null(m->box_dimension)},
          {"radial_axis", anatomy::radial_axis_name(m->radial_axis)},
          {"ms", ms}};
}

namespace {

nlohmann::ordered_json feedback_of(const report::SectionRecord& rec, const std::string& stem) {
  nlohmann::ordered_json anomalies = nlohmann::ordered_json::array();
  for (const pipeline::Anomaly& a : rec.anomalies)
    anomalies.push_back({{"kind", pipeline::anomaly_name(a.kind)}, {"serious", a.serious}, {"area_px", a.area_px},
                         {"box", {a.box.x, a.box.y, a.box.width, a.box.height}}});
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  return {{"index", rec.index},
          {"verdict", pipeline::verdict_name(rec.verdict)},
          {"note", rec.note},
          {"confidence", rec.confidence},
          {"porosity", rec.porosity},
          {"threshold", rec.threshold},
          {"saturated_share", rec.saturated_share},
          {"lumens", rec.lumens},
          {"anomalies", anomalies},
          {"image", "sections/" + stem + ".png"},
          {"sidecar", "sections/" + stem + ".json"},
          {"mask", "pipeline/masks/" + stem + ".png"},
          {"coverage", "pipeline/coverage/" + stem + ".png"},
          {"thumbnail", "pipeline/thumbs/" + stem + ".png"},
          // The affine part of its registration (section pixels -> reference
          // pixels), for the console's before/after overlay with the previous one.
          {"to_reference", report::affine_json(rec.to_reference)},
          {"processed_unix_ms", std::chrono::duration_cast<std::chrono::milliseconds>(now).count()}};
}

}  // namespace

PipelineStatus PipelineWorker::status() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void PipelineWorker::loop() {
  while (true) {
    acquisition::StoredSection next;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return closing_ || !queue_.empty(); });
      if (queue_.empty()) {  // closing, and everything processed
        exited_ = true;
        wake_.notify_all();
        return;
      }
      next = queue_.front();
      queue_.pop_front();
      if (!status_.error.empty()) {  // stopped at the first error: drain, and say so
        status_.backlog = queue_.size();
        continue;
      }
    }
    const Status st = process_guarded(next);
    const std::lock_guard<std::mutex> lock(mutex_);
    status_.backlog = queue_.size();
    if (!st.is_ok() && status_.error.empty()) {
      status_.error = st.message();
      log_error("pipeline", st.message());
    }
  }
}

// Nothing thrown on this thread may end the daemon: an exception is the
// section's error, like any other.
Status PipelineWorker::process_guarded(const acquisition::StoredSection& section) {
  const std::string where = "section " + acquisition::SessionStore::section_stem(section.index) + ": ";
  try {
    return step_ ? step_(section) : process(section);
  } catch (const std::bad_alloc&) {
    return Status(ErrorCode::kUnavailable, where + "out of memory in the pipeline");
  } catch (const std::exception& e) {
    return internal_error(where + "the pipeline failed: " + e.what());
  } catch (...) {
    return internal_error(where + "the pipeline failed (unknown exception)");
  }
}

Status PipelineWorker::process(const acquisition::StoredSection& section) {
  Result<ImageU8> rgb = pipeline::read_image(section.png, 3);
  if (!rgb.is_ok()) return rgb.status();
  // Cuts that were never imaged come before this section: one repeated
  // slice each, once there is a slice to repeat.
  for (int gap = std::max(next_index_, 0); gap < section.index; ++gap) {
    gaps_.push_back(gap);
    if (next_index_ < 0) continue;  // before the first image: the volume starts there
    WOOD3D_RETURN_IF_ERROR(pipeline_.append_gap().with_context("section " + std::to_string(gap) + " (cut, not imaged)"));
    if (mesh_) {
      const pipeline::Spacing spacing = pipeline_.volume()->spacing();
      WOOD3D_RETURN_IF_ERROR(mesh_->push(last_mask_, spacing).with_context("live mesh"));
    }
  }
  next_index_ = section.index + 1;
  Result<pipeline::SectionResult> r = pipeline_.push(pipeline::as_mat(*rgb), section.png.filename().string());
  if (!r.is_ok()) return r.status();
  last_mask_ = r->mask;
  const std::string stem = acquisition::SessionStore::section_stem(section.index);
  std::error_code ec;
  for (const char* sub : {"coverage", "masks"}) {
    fs::create_directories(out_dir_ / sub, ec);
    if (ec) return io_error("create " + (out_dir_ / sub).string() + ": " + ec.message());
  }
  // The coverage first: a mask on disk always has its coverage beside it (a
  // crash between the two leaves a coverage alone, written again with its
  // mask when the resumed session re-feeds the section).
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(out_dir_ / "coverage" / (stem + ".png"), report::image_from_mat(r->coverage),
                                             PngCompression::kRuns));
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(out_dir_ / "masks" / (stem + ".png"), report::image_from_mat(r->mask)));
  if (mesh_) {
    const pipeline::Volume* v = pipeline_.volume();
    const pipeline::Spacing spacing = v != nullptr ? v->spacing() : pipeline::Spacing{};
    WOOD3D_RETURN_IF_ERROR(mesh_->push(r->mask, spacing).with_context("live mesh"));
  }

  report::SectionRecord rec = report::section_record(*r, section.index, "sections/" + section.png.filename().string());
  if (!r->field.empty()) {
    fs::create_directories(out_dir_ / "fields", ec);
    if (ec) return io_error("create " + (out_dir_ / "fields").string() + ": " + ec.message());
    rec.field_file = "fields/" + stem + ".nrrd";
    WOOD3D_RETURN_IF_ERROR(pipeline::write_field((out_dir_ / rec.field_file).string(), r->field));
  }
  fs::create_directories(out_dir_ / "thumbs", ec);
  if (ec) return io_error("create " + (out_dir_ / "thumbs").string() + ": " + ec.message());
  WOOD3D_RETURN_IF_ERROR(write_thumbnail(out_dir_ / "thumbs" / (stem + ".png"), *rgb));
  records_.push_back(rec);
  nlohmann::ordered_json fb = feedback_of(rec, stem);
  const pipeline::Volume* volume = pipeline_.volume();
  fb["anatomy"] = section_anatomy(r->mask, r->coverage, volume != nullptr ? volume->spacing().x_um : 0);

  const std::lock_guard<std::mutex> lock(mutex_);
  status_.anatomy = fb["anatomy"];
  feedback_.push_back(std::move(fb));
  ++status_.processed;
  status_.last_verdict = stem + " " + pipeline::verdict_name(r->verdict) + (r->note.empty() ? "" : ": " + r->note);
  return Status::ok();
}

Status PipelineWorker::finish(const std::string& session_id, const std::function<void()>& heartbeat) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    closing_ = true;
    wake_.notify_all();
    // A long queue (a resumed session re-fed whole) drains with the
    // watchdog fed.
    while (thread_.joinable() && !exited_) {
      if (wake_.wait_for(lock, std::chrono::seconds(1), [&] { return exited_; })) break;
      if (heartbeat) {
        lock.unlock();
        heartbeat();
        lock.lock();
      }
    }
  }
  if (thread_.joinable()) thread_.join();
  const PipelineStatus st = status();
  if (!st.error.empty()) return Status(ErrorCode::kInternal, "pipeline stopped: " + st.error);
  std::error_code ec;
  fs::create_directories(out_dir_, ec);
  if (ec) return io_error("create " + out_dir_.string() + ": " + ec.message());
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(out_dir_ / "transforms.json", report::transforms_json(records_).dump(2) + "\n"));
  if (const pipeline::Volume* v = pipeline_.volume(); v != nullptr) {
    pipeline::NrrdProvenance p;
    p.fields = {{"software", "wood3dd"}, {"session", session_id}, {"sections", std::to_string(records_.size())}};
    if (!gaps_.empty()) {
      std::string list;
      for (int g : gaps_) list += (list.empty() ? "" : " ") + acquisition::SessionStore::section_stem(g);
      p.fields.emplace_back("cut_not_imaged", list + " (each repeats the slice before it; none before the first image)");
    }
    WOOD3D_RETURN_IF_ERROR(pipeline::write_nrrd(out_dir_ / "volume.nrrd", *v, p));
  }
  if (mesh_ && mesh_->sections() > 0) {
    auto r = mesh_->finish();
    if (!r.is_ok()) return r.status().with_context("live mesh");
    log_info("pipeline", "mesh.inp: " + std::to_string(r->counts.wall_elements) + " hexahedra, " +
                             std::to_string(r->counts.nodes) + " nodes, " + std::to_string(r->components_after) +
                             " components, from " + std::to_string(mesh_->sections()) + " sections");
  }
  return Status::ok();
}

}  // namespace wood3d::daemon
