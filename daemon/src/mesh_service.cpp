// SPDX-License-Identifier: AGPL-3.0-or-later
#include "mesh_service.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <new>
#include <optional>

#include "wood3d/base/log.h"
#include "wood3d/mesh/mesh_job.h"
#include "wood3d/pipeline/image_io.h"

namespace wood3d::daemon {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {

// The export formats a job writes, in the order it writes them: the page
// draws the first (Gmsh's ASCII .msh is the simplest to read in a browser).
constexpr const char* kFormats[] = {"msh", "vtu", "inp", "cdb"};
constexpr double kMaxMemoryGib = 1.0;

struct Request {
  pipeline::Roi roi;
  int first = 0, last = 0;  // section indices, inclusive
  std::string type = "hex";
  int bin = 4;
};

MeshServiceReply answer(int code, ordered_json body) { return {code, std::move(body)}; }
MeshServiceReply refuse(int code, const std::string& message) { return {code, {{"error", message}}}; }

// The processed sections' masks: index -> file, from "NNNN.png" names.
std::map<int, fs::path> list_masks(const fs::path& dir) {
  std::map<int, fs::path> out;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() != 8 || name.compare(4, 4, ".png") != 0 || !std::all_of(name.begin(), name.begin() + 4, ::isdigit)) continue;
    out.emplace(std::stoi(name.substr(0, 4)), e.path());
  }
  return out;
}

// A JSON integer in [lo, hi], or an error naming the field.
Result<int> integer_field(const ordered_json& v, const std::string& name, long long lo, long long hi) {
  if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
    return invalid_argument("body: " + name + " " + v.dump(-1, ' ', false, ordered_json::error_handler_t::replace) +
                            ": expected an integer from " + std::to_string(lo) + " to " + std::to_string(hi));
  return static_cast<int>(v.get<long long>());
}

// The checked request; `width` x `height`: the masks' size; `masks` not empty.
Result<Request> parse_request(const std::string& text, int width, int height, const std::map<int, fs::path>& masks) {
  const ordered_json body = text.empty() ? ordered_json::object() : ordered_json::parse(text, nullptr, false);
  if (body.is_discarded() || !body.is_object()) return invalid_argument("body: expected a JSON object");
  for (auto it = body.begin(); it != body.end(); ++it)
    if (it.key() != "roi" && it.key() != "sections" && it.key() != "type" && it.key() != "bin")
      return invalid_argument("body: unknown field '" + it.key() + "' (expected roi, sections, type, bin)");
  Request r;
  r.first = masks.begin()->first;
  r.last = masks.rbegin()->first;
  if (body.contains("type")) {
    if (!body["type"].is_string()) return invalid_argument("body: type must be a string (hex, tet or octree)");
    r.type = body["type"].get<std::string>();
    if (r.type != "hex" && r.type != "tet" && r.type != "octree")
      return invalid_argument("body: type '" + r.type + "': expected hex, tet or octree");
  }
  if (body.contains("bin")) {
    Result<int> bin = integer_field(body["bin"], "bin", 1, 64);
    if (!bin.is_ok()) return bin.status();
    r.bin = *bin;
  }
  if (!body.contains("roi") || !body["roi"].is_array() || body["roi"].size() != 4)
    return invalid_argument("body: roi: expected [x, y, w, h] in mask pixels");
  int v[4];
  for (int i = 0; i < 4; ++i) {
    Result<int> x = integer_field(body["roi"][static_cast<std::size_t>(i)], std::string("roi[") + "xywh"[i] + "]", i < 2 ? 0 : 1, 1 << 20);
    if (!x.is_ok()) return x.status();
    v[i] = *x;
  }
  r.roi = pipeline::Roi{v[0], v[1], v[2], v[3]};
  if (v[0] + v[2] > width || v[1] + v[3] > height)
    return invalid_argument("body: roi " + std::to_string(v[0]) + "," + std::to_string(v[1]) + "," + std::to_string(v[2]) + "," +
                            std::to_string(v[3]) + ": outside the volume (" + std::to_string(width) + " x " + std::to_string(height) +
                            " pixels)");
  if (body.contains("sections")) {
    const ordered_json& s = body["sections"];
    if (!s.is_array() || s.size() != 2) return invalid_argument("body: sections: expected [first, last]");
    Result<int> a = integer_field(s[0], "sections[0]", r.first, r.last);
    Result<int> b = integer_field(s[1], "sections[1]", r.first, r.last);
    if (!a.is_ok()) return a.status().with_context("processed sections");
    if (!b.is_ok()) return b.status().with_context("processed sections");
    if (*b < *a) return invalid_argument("body: sections [" + std::to_string(*a) + ", " + std::to_string(*b) + "]: last before first");
    r.first = masks.lower_bound(*a)->first;  // a cut not imaged repeats the slice before: start at an image
    r.last = *b;
    if (r.last < r.first) return invalid_argument("body: sections: no imaged section in the range");
  }
  return r;
}

// The box's label volume: the masks of sections first..last cropped to the
// ROI, a cut not imaged repeating the slice before it.
Result<pipeline::Volume> box_volume(const std::map<int, fs::path>& masks, const Request& r, pipeline::Spacing spacing) {
  pipeline::Volume v(r.roi.width, r.roi.height, spacing);
  for (int i = r.first; i <= r.last; ++i) {
    const auto m = masks.find(i);
    if (m == masks.end()) {
      WOOD3D_RETURN_IF_ERROR(v.repeat_last());
      continue;
    }
    Result<ImageU8> img = pipeline::read_image(m->second, 1);
    if (!img.is_ok()) return img.status();
    const cv::Mat mat = pipeline::as_mat(*img);
    if (mat.cols < r.roi.x + r.roi.width || mat.rows < r.roi.y + r.roi.height)
      return invalid_argument(m->second.string() + ": " + std::to_string(mat.cols) + " x " + std::to_string(mat.rows) +
                              ", smaller than the ROI");
    WOOD3D_RETURN_IF_ERROR(v.append(mat(cv::Rect(r.roi.x, r.roi.y, r.roi.width, r.roi.height)).clone()));
  }
  return v;
}

ordered_json read_json(const fs::path& path) {
  std::ifstream in(path);
  ordered_json j = ordered_json::parse(in, nullptr, false);
  return j.is_discarded() ? ordered_json() : j;
}

}  // namespace

MeshService::MeshService(fs::path data_dir, pipeline::Spacing spacing) : data_dir_(std::move(data_dir)), spacing_(spacing) {}

MeshService::~MeshService() {
  std::thread t;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    t = std::move(thread_);
  }
  if (t.joinable()) t.join();  // the job ends with the lock taken: joined outside it
}

MeshServiceReply MeshService::start(const std::string& session, const std::string& body) {
  const fs::path dir = data_dir_ / "sessions" / session;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return refuse(404, "session '" + session + "': no such session");
  const std::map<int, fs::path> masks = list_masks(dir / "pipeline" / "masks");
  if (masks.empty()) return refuse(409, "session '" + session + "': no section has been segmented yet: nothing to mesh");
  Result<std::vector<pipeline::ImageSize>> size = pipeline::read_image_sizes(masks.begin()->second);
  if (!size.is_ok()) return refuse(500, size.status().message());
  const Result<Request> r =
      parse_request(body, static_cast<int>(size->front().width), static_cast<int>(size->front().height), masks);
  if (!r.is_ok()) return refuse(400, r.status().message());

  const std::lock_guard<std::mutex> lock(mutex_);
  if (running_)
    return refuse(409, "a mesh is being made (session " + last_.value("session", std::string()) + ", job " +
                           last_.value("job", std::string()) + "): one at a time; wait until GET /v1/sessions/<id>/mesh says done");
  int n = 1;
  char name[16];
  for (;; ++n) {
    std::snprintf(name, sizeof name, "%03d", n);
    if (!fs::exists(dir / "pipeline" / "meshes" / name, ec)) break;
  }
  const std::string folder = std::string("pipeline/meshes/") + name;
  fs::create_directories(dir / folder, ec);
  if (ec) return refuse(500, "create " + (dir / folder).string() + ": " + ec.message());
  ordered_json job = {{"session", session},
                      {"job", name},
                      {"state", "running"},
                      {"folder", folder},
                      {"request",
                       {{"roi", {r->roi.x, r->roi.y, r->roi.width, r->roi.height}},
                        {"sections", {r->first, r->last}},
                        {"type", r->type},
                        {"bin", r->bin}}}};
  last_ = job;
  running_ = true;
  if (thread_.joinable()) thread_.join();  // the last job's thread has finished: running_ was false
  thread_ = std::thread([this, job] { run(job); });
  return answer(202, job);
}

MeshServiceReply MeshService::status(const std::string& session) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (last_.value("session", std::string()) != session) return answer(200, {{"session", session}, {"state", "none"}});
  return answer(200, last_);
}

// One job on its own thread: the box's volume, then a mesh per format.
// Nothing thrown here may end the daemon: an exception is the job's error.
void MeshService::run(ordered_json job) {
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);  // the acquisition and the pipeline come first
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path session_dir = data_dir_ / "sessions" / job["session"].get<std::string>();
  const fs::path out = session_dir / job["folder"].get<std::string>();
  const auto work = [&]() -> Status {
    const ordered_json& q = job["request"];
    Request r;
    r.roi = pipeline::Roi{q["roi"][0], q["roi"][1], q["roi"][2], q["roi"][3]};
    r.first = q["sections"][0];
    r.last = q["sections"][1];
    r.type = q["type"];
    r.bin = q["bin"];
    Result<pipeline::Volume> v = box_volume(list_masks(session_dir / "pipeline" / "masks"), r, spacing_);
    if (!v.is_ok()) return v.status();
    pipeline::NrrdProvenance p;
    p.fields = {{"software", "wood3dd console mesh"},
                {"session", job["session"].get<std::string>()},
                {"roi", q["roi"].dump()},
                {"sections", q["sections"].dump()}};
    WOOD3D_RETURN_IF_ERROR(pipeline::write_nrrd(out / "volume.nrrd", *v, p));
    job["files"] = ordered_json::object();
    for (const char* format : kFormats) {
      mesh::MeshOptions o;
      o.volume = out / "volume.nrrd";
      o.output = out / (std::string("mesh.") + format);
      o.type = r.type;
      o.bin = r.bin;
      o.format = format;
      o.force = true;
      // The acquisition and the pipeline share the machine: a job estimated
      // above this is refused in words (a smaller box or a larger bin).
      o.max_memory_gib = kMaxMemoryGib;
      mesh::MeshSummary s;
      WOOD3D_RETURN_IF_ERROR(mesh::run_mesh(o, &s).with_context(std::string("mesh.") + format));
      const std::string rel = job["folder"].get<std::string>() + "/mesh." + format;
      job["files"][format] = rel;
      if (job.contains("report")) continue;
      job["report"] = read_json(s.report);
      job["report_file"] = rel + ".report.json";
      if (fs::exists(out / (std::string("mesh.") + format + ".quality.png"))) job["quality_png"] = rel + ".quality.png";
    }
    return Status::ok();
  };
  Status st;
  try {
    st = work();
  } catch (const std::bad_alloc&) {
    st = Status(ErrorCode::kUnavailable, "out of memory while meshing: a smaller box or a larger bin");
  } catch (const std::exception& e) {
    st = internal_error(std::string("the mesher failed: ") + e.what());
  }
  job["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  job["state"] = st.is_ok() ? "done" : "failed";
  if (!st.is_ok()) {
    job["error"] = st.message();
    log_warning("mesh", "console mesh " + job["job"].get<std::string>() + ": " + st.message());
  } else {
    log_info("mesh", "console mesh " + job["job"].get<std::string>() + ": " + job["report"].value("elements", ordered_json(0)).dump() +
                         " elements in " + job["seconds"].dump() + " s");
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  last_ = std::move(job);
  running_ = false;
}

}  // namespace wood3d::daemon
