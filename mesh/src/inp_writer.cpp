// SPDX-License-Identifier: AGPL-3.0-or-later
// Abaqus / CalculiX .inp, flat (no parts or assemblies), written as a
// stream with one *NODE block: nodes go to the file as they arrive, elements
// and ties (*EQUATION) to a side file beside it, joined after the nodes at
// the end, followed by the node and element sets as id ranges (*NSET/*ELSET
// with GENERATE, one keyword per run of a material). Memory is two output buffers plus one range per block;
// one *NODE block is what meshio (and so PyVista) can read.

#include <optional>
#include <vector>

#include "export_internal.h"

namespace wood3d::mesh::detail {
namespace {

constexpr std::size_t kFlushAt = std::size_t{4} << 20;  // bytes
constexpr int kTermsPerLine = 4;                        // Abaqus: at most 4 terms per *EQUATION line

const char* inp_type(ElementType t, bool incompatible_modes) {
  switch (t) {
    case ElementType::kHex8: return incompatible_modes ? "C3D8I" : "C3D8";
    case ElementType::kTet4: return "C3D4";
    case ElementType::kTet10: return "C3D10";  // our order is Abaqus's: corners, then edges 12 23 31 14 24 34
  }
  return "?";
}

struct Range {
  Material material;
  std::int64_t first;
  std::int64_t last;
};

class InpStreamWriter final : public MeshSink {
 public:
  InpStreamWriter(StagedFile file, StagedFile side, const ExportOptions& options, const Orientation& orientation)
      : file_(std::move(file)), side_(std::move(side)), incompatible_modes_(options.incompatible_modes),
        orientation_(orientation), buf_(kFlushAt + (std::size_t{1} << 20)), side_buf_(kFlushAt + (std::size_t{1} << 20)) {}

  void write_heading(const Provenance& provenance) {
    buf_.put("*HEADING\nwood3d mesh; units: length mm, stress MPa, force N\n");
    buf_.put("** written by wood3d; flat model (no parts or assemblies)\n");
    buf_.put("** units: coordinates in mm; material data in MPa; forces in N\n");
    for (const auto& [key, value] : provenance.fields) {
      buf_.put("** ");
      buf_.put(one_line(key));
      buf_.put(": ");
      buf_.put(one_line(value));
      buf_.put('\n');
    }
  }

  Status add_nodes(std::span<const Point3> points) override {
    if (Status s = usable(); !s) return s;
    if (points.empty()) return Status::ok();
    if (node_count_ == 0) buf_.put("*NODE\n");
    for (const Point3& p : points) {
      buf_.put_int(++node_count_);
      buf_.put(", ");
      buf_.put_coords(p, ", ");
      buf_.put('\n');
      if (buf_.size() >= kFlushAt) WOOD3D_RETURN_IF_ERROR(flush());
    }
    return Status::ok();
  }

  Status add_elements(ElementType type, Material material, std::span<const NodeId> connectivity) override {
    if (Status s = usable(); !s) return s;
    const auto n = static_cast<std::size_t>(nodes_per_element(type));
    if (n == 0 || connectivity.size() % n != 0) {
      return fail(internal_error("connectivity is not a whole number of " + std::string(element_type_name(type)) +
                                 " elements"));
    }
    if (connectivity.empty()) return Status::ok();
    for (NodeId id : connectivity) {
      if (id < 1 || id > node_count_) {
        return fail(internal_error("an element names node " + std::to_string(id) + " but " +
                                   std::to_string(node_count_) + " nodes have arrived"));
      }
    }
    if (block_ != Block::kElement || type != block_type_) {
      side_buf_.put("*ELEMENT, TYPE=");
      side_buf_.put(inp_type(type, incompatible_modes_));
      side_buf_.put('\n');
      block_ = Block::kElement;
      block_type_ = type;
    }
    const std::int64_t first = element_count_ + 1;
    const NodeId* c = connectivity.data();
    const std::size_t count = connectivity.size() / n;
    const std::size_t line_max = 21 + n * 22;  // an id and n ", id" of at most 20 digits, and the newline
    for (std::size_t e = 0; e < count; ++e, c += n) {
      char* p = side_buf_.room(line_max);
      p = std::to_chars(p, p + 20, ++element_count_).ptr;
      for (std::size_t k = 0; k < n; ++k) {
        *p++ = ',';
        *p++ = ' ';
        p = std::to_chars(p, p + 20, c[k]).ptr;
      }
      *p++ = '\n';
      side_buf_.end_at(p);
      if (side_buf_.size() >= kFlushAt) WOOD3D_RETURN_IF_ERROR(flush_side());
    }
    if (!ranges_.empty() && ranges_.back().material == material && ranges_.back().last + 1 == first) {
      ranges_.back().last = element_count_;
    } else {
      ranges_.push_back({material, first, element_count_});
    }
    return Status::ok();
  }

  Status add_ties(std::span<const NodeTie> ties) override {
    if (Status s = usable(); !s) return s;
    for (const NodeTie& tie : ties) {
      auto known = [&](NodeId id) { return id >= 1 && id <= node_count_; };
      bool ok = known(tie.dependent);
      for (const auto& [id, w] : tie.independents) ok = ok && known(id);
      if (!ok) {
        return fail(internal_error("the tie of node " + std::to_string(tie.dependent) +
                                   " names a node that has not arrived"));
      }
      // One equation per displacement component: u_dep - sum w_i u_i = 0.
      for (int dof = 1; dof <= 3; ++dof) {
        int terms = 1;
        for (const auto& iw : tie.independents) terms += iw.second != 0.0 ? 1 : 0;
        side_buf_.put("*EQUATION\n");
        side_buf_.put_int(terms);
        side_buf_.put('\n');
        side_buf_.put_int(tie.dependent);
        side_buf_.put(", ");
        side_buf_.put_int(dof);
        side_buf_.put(", 1.");
        int on_line = 1;
        for (const auto& [id, w] : tie.independents) {
          if (w == 0.0) continue;
          if (on_line == kTermsPerLine) {
            side_buf_.put('\n');
            on_line = 0;
          } else {
            side_buf_.put(", ");
          }
          side_buf_.put_int(id);
          side_buf_.put(", ");
          side_buf_.put_int(dof);
          side_buf_.put(", ");
          side_buf_.put_double(-w);
          ++on_line;
        }
        side_buf_.put('\n');
      }
      if (side_buf_.size() >= kFlushAt) WOOD3D_RETURN_IF_ERROR(flush_side());
    }
    block_ = Block::kNone;
    return Status::ok();
  }

  Status finish() override {
    if (Status s = usable(); !s) return s;
    finished_ = true;
    // The elements and ties after the one *NODE block.
    WOOD3D_RETURN_IF_ERROR(flush());
    WOOD3D_RETURN_IF_ERROR(flush_side());
    if (Status s = side_->copy_into(file_); !s) return fail(std::move(s));  // file_ removed itself
    side_.reset();
    if (node_count_ > 0) put_generate("*NSET, NSET=NALL, GENERATE\n", 1, node_count_);
    if (element_count_ > 0) put_generate("*ELSET, ELSET=EALL, GENERATE\n", 1, element_count_);
    // One *ELSET per run of a material: Abaqus and CalculiX add a repeated
    // set's members to it, and meshio reads one GENERATE line per keyword.
    for (Material m : {Material::kWall, Material::kLumen}) {
      for (const Range& r : ranges_) {
        if (r.material != m) continue;
        buf_.put("*ELSET, ELSET=");
        buf_.put(material_name(m));
        buf_.put(", GENERATE\n");
        put_range(r.first, r.last);
      }
    }
    if (orientation_.enabled) {
      // Local 1 = R, 2 = T, 3 = L = R x T: a point on the local 1 axis and
      // one in the local 1-2 plane.
      buf_.put("** material orientation for orthotropic wood: 1 = R, 2 = T, 3 = L (along the stack)\n");
      buf_.put("*ORIENTATION, NAME=ORI_WOOD, SYSTEM=RECTANGULAR\n");
      const Point3& r = orientation_.radial;
      const Point3& t = orientation_.tangential;
      for (int i = 0; i < 6; ++i) {
        if (i > 0) buf_.put(", ");
        buf_.put_double(i < 3 ? r[static_cast<std::size_t>(i)] : t[static_cast<std::size_t>(i - 3)]);
      }
      buf_.put('\n');
    }
    WOOD3D_RETURN_IF_ERROR(flush());
    return file_.commit();
  }

 private:
  enum class Block : std::uint8_t { kNone, kElement };

  Status usable() const {
    if (!error_.is_ok()) return error_;
    if (finished_) return failed_precondition(file_.path().string() + ": the mesh stream is finished");
    return Status::ok();
  }
  Status fail(Status s) {
    error_ = s.with_context(file_.path().string());
    side_.reset();  // a failed stream leaves nothing behind
    return error_;
  }
  Status flush() {
    Status s = file_.write(buf_.view());
    buf_.clear();
    if (!s) return fail(std::move(s));  // the temporary is gone already
    return Status::ok();
  }
  Status flush_side() {
    Status s = side_->write(side_buf_.view());
    side_buf_.clear();
    if (!s) return fail(std::move(s));
    return Status::ok();
  }
  void put_range(std::int64_t first, std::int64_t last) {
    buf_.put_int(first);
    buf_.put(", ");
    buf_.put_int(last);
    buf_.put(", 1\n");
  }
  void put_generate(const char* header, std::int64_t first, std::int64_t last) {
    buf_.put(header);
    put_range(first, last);
  }

  StagedFile file_;
  std::optional<StagedFile> side_;  // never committed: removed when reset or destroyed
  bool incompatible_modes_;
  Orientation orientation_;
  TextBuffer buf_;       // nodes, then the sets: to file_
  TextBuffer side_buf_;  // elements and ties: to side_
  std::int64_t node_count_ = 0;
  std::int64_t element_count_ = 0;
  std::vector<Range> ranges_;  // one per run of one material: O(blocks)
  Block block_ = Block::kNone;
  ElementType block_type_ = ElementType::kHex8;
  bool finished_ = false;
  Status error_;
};

}  // namespace

Result<std::unique_ptr<MeshSink>> open_inp_writer(const std::filesystem::path& path, const Provenance& provenance,
                                                  const ExportOptions& options, const Orientation& orientation) {
  Result<StagedFile> file = StagedFile::create(path);
  if (!file) return file.status();
  Result<StagedFile> side = StagedFile::create(inp_stream_side_file(path));
  if (!side) return side.status();
  auto writer = std::make_unique<InpStreamWriter>(std::move(file).value(), std::move(side).value(), options, orientation);
  writer->write_heading(provenance);
  return std::unique_ptr<MeshSink>(std::move(writer));
}

Status write_inp(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions& options) {
  Result<std::unique_ptr<MeshSink>> sink = open_inp_writer(path, mesh.provenance, options, mesh.orientation);
  if (!sink) return sink.status();
  return replay(mesh, **sink);
}

}  // namespace wood3d::mesh::detail
