// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/inp_reader.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <unordered_map>

#include "wood3d/base/file_util.h"
#include "wood3d/base/text.h"

namespace wood3d::mesh {

namespace {

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return s;
}

std::string trimmed(std::string_view s) { return std::string(trim(s)); }

// The value of `key=` in a keyword line ("*ELEMENT, TYPE=C3D8, ELSET=WALL").
std::string parameter(const std::string& keyword_line, const std::string& key) {
  const std::string u = upper(keyword_line);
  std::size_t at = 0;
  while ((at = u.find(key + "=", at)) != std::string::npos) {
    if (at > 0 && (std::isalnum(static_cast<unsigned char>(u[at - 1])) != 0)) { at += key.size(); continue; }
    const auto start = at + key.size() + 1;
    const auto end = u.find(',', start);
    return trimmed(std::string_view(keyword_line).substr(start, end == std::string::npos ? std::string::npos : end - start));
  }
  return {};
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  for (std::string_view field : split(line, ',')) out.emplace_back(field);
  if (!out.empty() && out.back().empty()) out.pop_back();  // a trailing comma continues a data line
  return out;
}

template <typename T>
bool parse_number(const std::string& s, T& out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// A *ELSET, GENERATE line: first, last[, step] element ids, kept as a range
// (expanding "1, 1000000000" would allocate before anything is checked).
struct IdRange {
  std::int64_t first = 0, last = 0, step = 1;
  std::uint64_t count() const { return static_cast<std::uint64_t>(last - first) / static_cast<std::uint64_t>(step) + 1; }
};

std::string parse_generate(const std::vector<std::int64_t>& v, std::vector<IdRange>& ranges) {
  if (v.size() < 2 || v.size() > 3) return "*ELSET, GENERATE needs first, last[, step]";
  const IdRange r{v[0], v[1], v.size() > 2 ? v[2] : 1};
  if (r.step <= 0) return "*ELSET, GENERATE: step must be positive";
  if (r.first < 1 || r.last < r.first) return "*ELSET, GENERATE: expected 1 <= first <= last";
  ranges.push_back(r);
  return {};
}

// Octree ties have at most 5 terms; anything near this is not a wood3d deck.
constexpr int kMaxEquationTerms = 1000;

// The reader's state through the file: which block the data lines belong
// to, and what is kept for the end (the LUMEN set is applied once every
// element is known). One method per kind of line.
class InpParser {
 public:
  InpParser(const std::filesystem::path& path, std::ifstream& in) : path_(path), in_(in) {}

  Status run() {
    while (std::getline(in_, line_)) {
      ++line_no_;
      line_ = trimmed(line_);
      if (line_.empty() || line_.rfind("**", 0) == 0) continue;
      if (line_[0] == '*') {
        WOOD3D_RETURN_IF_ERROR(keyword(line_));
        continue;
      }
      const auto f = fields(line_);
      if (block_ == Block::kNode) WOOD3D_RETURN_IF_ERROR(node_line(f));
      else if (block_ == Block::kElement) WOOD3D_RETURN_IF_ERROR(element_line(f));
      else if (block_ == Block::kLumenSet) WOOD3D_RETURN_IF_ERROR(lumen_line(f));
      else if (block_ == Block::kEquation) WOOD3D_RETURN_IF_ERROR(equation_line(f));
    }
    return finish();
  }
  InpContents& contents() { return c_; }

 private:
  enum class Block { kNone, kNode, kElement, kEquation, kLumenSet };

  Status error(const std::string& what) const {
    return Status(ErrorCode::kCorrupt, path_.string() + ":" + std::to_string(line_no_) + ": " + what);
  }
  void add_set(const std::string& set) {
    if (!set.empty() && std::find(c_.element_sets.begin(), c_.element_sets.end(), set) == c_.element_sets.end())
      c_.element_sets.push_back(set);
  }

  Status keyword(const std::string& line) {
    const std::string u = upper(line);
    block_ = Block::kNone;
    if (u.rfind("*NODE", 0) == 0 && u.rfind("*NODE PRINT", 0) != 0 && u.rfind("*NODE FILE", 0) != 0) {
      block_ = Block::kNode;
    } else if (u.rfind("*ELEMENT", 0) == 0) {
      const std::string type = upper(parameter(line, "TYPE"));
      ElementType t;
      if (type == "C3D8" || type == "C3D8I" || type == "C3D8R") t = ElementType::kHex8;
      else if (type == "C3D4") t = ElementType::kTet4;
      else if (type == "C3D10") t = ElementType::kTet10;
      else return error("element type '" + type + "' is not one wood3d reads (C3D8, C3D8I, C3D4, C3D10)");
      if (have_type_ && t != c_.mesh.type) return error("a mesh with two element types");
      c_.mesh.type = t;
      have_type_ = true;
      per_element_ = nodes_per_element(t);
      const std::string set = upper(parameter(line, "ELSET"));
      material_ = set == "LUMEN" ? Material::kLumen : Material::kWall;
      add_set(set);
      pending_.clear();
      block_ = Block::kElement;
    } else if (u.rfind("*ELSET", 0) == 0) {
      const std::string set = upper(parameter(line, "ELSET"));
      add_set(set);
      if (set == "LUMEN") {
        block_ = Block::kLumenSet;
        generate_ = u.find("GENERATE") != std::string::npos;
      }
    } else if (u.rfind("*EQUATION", 0) == 0) {
      block_ = Block::kEquation;
      equation_terms_ = -1;
    }
    return Status::ok();
  }

  Status node_line(const std::vector<std::string>& f) {
    std::int64_t id = 0;
    Point3 p{0, 0, 0};
    if (f.size() < 2 || !parse_number(f[0], id)) return error("a node line needs an id and coordinates");
    for (std::size_t k = 0; k < 3 && k + 1 < f.size(); ++k) {
      if (!parse_number(f[k + 1], p[k])) return error("node " + f[0] + ": coordinate '" + f[k + 1] + "' is not a number");
    }
    if (!dense_.emplace(id, static_cast<NodeId>(c_.mesh.nodes.size() + 1)).second) return error("node " + f[0] + " defined twice");
    c_.mesh.nodes.push_back(p);
    c_.file_node_ids.push_back(id);
    return Status::ok();
  }

  // An element's fields may run over continuation lines.
  Status element_line(const std::vector<std::string>& f) {
    for (const auto& s : f) {
      std::int64_t v = 0;
      if (!parse_number(s, v)) return error("element field '" + s + "' is not an integer");
      pending_.push_back(v);
    }
    if (pending_.size() > static_cast<std::size_t>(per_element_ + 1)) return error("element " + std::to_string(pending_[0]) + " has too many nodes");
    if (pending_.size() == static_cast<std::size_t>(per_element_ + 1)) {
      for (std::size_t k = 1; k < pending_.size(); ++k) {
        const auto it = dense_.find(pending_[k]);
        if (it == dense_.end()) return error("element " + std::to_string(pending_[0]) + " names undefined node " + std::to_string(pending_[k]));
        c_.mesh.connectivity.push_back(it->second);
      }
      element_index_[pending_[0]] = c_.mesh.materials.size();
      c_.mesh.materials.push_back(material_);
      pending_.clear();
    }
    return Status::ok();
  }

  Status lumen_line(const std::vector<std::string>& f) {
    std::vector<std::int64_t> v;
    for (const auto& x : f) {
      std::int64_t n = 0;
      if (!parse_number(x, n)) return error("*ELSET LUMEN: '" + x + "' is not an element id");
      v.push_back(n);
    }
    if (generate_) {
      if (const std::string e = parse_generate(v, lumen_ranges_); !e.empty()) return error(e);
    } else {
      lumen_ids_.insert(lumen_ids_.end(), v.begin(), v.end());
    }
    return Status::ok();
  }

  Status equation_line(const std::vector<std::string>& f) {
    if (equation_terms_ < 0) {
      if (f.size() != 1 || !parse_number(f[0], equation_terms_)) return error("*EQUATION: expected the number of terms");
      if (equation_terms_ < 1 || equation_terms_ > kMaxEquationTerms)
        return error("*EQUATION: " + f[0] + " terms, expected 1 to " + std::to_string(kMaxEquationTerms));
      return Status::ok();
    }
    // Terms come three fields each (node, dof, coefficient), on this line
    // and continuation lines; the first is the dependent.
    InpEquation eq;
    std::vector<std::string> terms = f;
    while (terms.size() < 3 * static_cast<std::size_t>(equation_terms_) && std::getline(in_, line_)) {
      ++line_no_;
      const auto more = fields(trimmed(line_));
      terms.insert(terms.end(), more.begin(), more.end());
    }
    if (terms.size() != 3 * static_cast<std::size_t>(equation_terms_)) {
      return error("*EQUATION: expected " + std::to_string(equation_terms_) + " terms of node, dof, coefficient");
    }
    for (std::size_t t = 0; t < terms.size(); t += 3) {
      std::int64_t node = 0, dof = 0;
      double coefficient = 0;
      if (!parse_number(terms[t], node) || !parse_number(terms[t + 1], dof) || !parse_number(terms[t + 2], coefficient)) {
        return error("*EQUATION: unreadable term '" + terms[t] + ", " + terms[t + 1] + ", " + terms[t + 2] + "'");
      }
      const auto it = dense_.find(node);
      if (it == dense_.end()) return error("*EQUATION names undefined node " + terms[t]);
      eq.terms.push_back({it->second, static_cast<int>(dof), coefficient});
    }
    if (eq.terms.front().coefficient == 0.0) return error("*EQUATION: the dependent's coefficient is zero");
    c_.dependent_nodes.push_back(eq.terms.front().node);
    c_.equations.push_back(std::move(eq));
    equation_terms_ = -1;
    return Status::ok();
  }

  // The LUMEN set applied; the tied nodes sorted.
  Status finish() {
    if (!pending_.empty()) return error("the last element is incomplete");
    const std::string path = path_.string();
    for (const IdRange& r : lumen_ranges_) {
      // Every id must name an element, so a range longer than the mesh cannot.
      if (r.count() > c_.mesh.element_count())
        return Status(ErrorCode::kCorrupt, path + ": *ELSET LUMEN, GENERATE " + std::to_string(r.first) + ", " +
                                               std::to_string(r.last) + " names " + std::to_string(r.count()) +
                                               " elements, the mesh has " + std::to_string(c_.mesh.element_count()));
      for (std::uint64_t k = 0; k < r.count(); ++k) lumen_ids_.push_back(r.first + static_cast<std::int64_t>(k) * r.step);
    }
    for (std::int64_t id : lumen_ids_) {
      const auto it = element_index_.find(id);
      if (it == element_index_.end()) return Status(ErrorCode::kCorrupt, path + ": *ELSET LUMEN names undefined element " + std::to_string(id));
      c_.mesh.materials[it->second] = Material::kLumen;
    }
    if (c_.mesh.element_count() == 0) return Status(ErrorCode::kCorrupt, path + ": no elements");
    std::sort(c_.dependent_nodes.begin(), c_.dependent_nodes.end());
    c_.dependent_nodes.erase(std::unique(c_.dependent_nodes.begin(), c_.dependent_nodes.end()), c_.dependent_nodes.end());
    return Status::ok();
  }

  const std::filesystem::path& path_;
  std::ifstream& in_;
  InpContents c_;
  std::unordered_map<std::int64_t, NodeId> dense_;
  std::unordered_map<std::int64_t, std::size_t> element_index_;  // file id -> position
  Block block_ = Block::kNone;
  bool generate_ = false;
  std::vector<std::int64_t> lumen_ids_;  // from *ELSET, ELSET=LUMEN (applied at the end)
  std::vector<IdRange> lumen_ranges_;    // from *ELSET, ELSET=LUMEN, GENERATE
  int per_element_ = 0;
  bool have_type_ = false;
  Material material_ = Material::kWall;
  std::vector<std::int64_t> pending_;  // one element's fields across continuation lines
  int equation_terms_ = -1;            // -1: expecting the term count
  std::string line_;
  std::size_t line_no_ = 0;
};

}  // namespace

Result<InpContents> read_inp(const std::filesystem::path& path) {
  // A device or FIFO (/dev/zero) is refused before a line of it is read.
  if (Result<OpenedFile> f = open_regular_file(path); !f.is_ok()) return f.status();
  std::ifstream in(path);
  if (!in) return not_found(path.string() + ": cannot open the mesh");
  InpParser parser(path, in);
  WOOD3D_RETURN_IF_ERROR(parser.run());
  return std::move(parser.contents());
}

}  // namespace wood3d::mesh
