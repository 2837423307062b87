// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The console's ROI meshes (POST /v1/sessions/<id>/mesh): a box of the
// volume so far, meshed as `wood3d mesh` would (wood3d/mesh/mesh_job.h), on
// a thread of its own at a lower priority, one job at a time, never on the
// acquisition thread. The request is checked against the session's masks
// first (pipeline/masks/NNNN.png: the registered slices of the volume, as
// the pipeline worker writes them), so that bad input gets an error in words
// and nothing is written. A job writes under the session's folder,
//   pipeline/meshes/NNN/volume.nrrd          the box's label volume
//   pipeline/meshes/NNN/mesh.{msh,vtu,inp,cdb} one file per export format,
//                                             each with its .report.json
//                                             (and .quality.json/.png when
//                                             the mesh was whole in memory)
// which the existing /v1/sessions/<id>/files/ route serves. A section cut
// but not imaged repeats the slice before it, as in the session's volume.
//
// Thread-safety: start() and status() from any thread (one mutex); the
// destructor waits for a running job.
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "wood3d/pipeline/volume.h"

namespace wood3d::daemon {

struct MeshServiceReply {
  int status = 500;
  nlohmann::ordered_json body;
};

class MeshService {
 public:
  // `data_dir` holds sessions/; `spacing`: the masks' voxel, in µm.
  MeshService(std::filesystem::path data_dir, pipeline::Spacing spacing);
  ~MeshService();
  MeshService(const MeshService&) = delete;
  MeshService& operator=(const MeshService&) = delete;

  // The body {"roi": [x, y, w, h], "sections": [first, last], "type":
  // "hex"|"tet"|"octree", "bin": N} (sections optional: all; type hex and
  // bin 4 by default). 202 with the job; 400/404 in words, nothing written;
  // 409 while another job runs.
  MeshServiceReply start(const std::string& session, const std::string& body);
  // The last job of `session`: {"state": "none"|"running"|"done"|"failed", ...}.
  MeshServiceReply status(const std::string& session) const;

 private:
  void run(nlohmann::ordered_json job);

  std::filesystem::path data_dir_;
  pipeline::Spacing spacing_;
  mutable std::mutex mutex_;
  bool running_ = false;                                       // guarded by mutex_
  nlohmann::ordered_json last_ = nlohmann::ordered_json::object();  // guarded by mutex_: the last job
  std::thread thread_;                                         // guarded by mutex_
};

}  // namespace wood3d::daemon
