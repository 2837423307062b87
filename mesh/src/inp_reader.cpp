// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/inp_reader.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <unordered_map>

#include "wood3d/base/file_util.h"

namespace wood3d::mesh {

namespace {

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// The value of `key=` in a keyword line ("*ELEMENT, TYPE=C3D8, ELSET=WALL").
std::string parameter(const std::string& keyword_line, const std::string& key) {
  const std::string u = upper(keyword_line);
  std::size_t at = 0;
  while ((at = u.find(key + "=", at)) != std::string::npos) {
    if (at > 0 && (std::isalnum(static_cast<unsigned char>(u[at - 1])) != 0)) { at += key.size(); continue; }
    const auto start = at + key.size() + 1;
    const auto end = u.find(',', start);
    return trim(keyword_line.substr(start, end == std::string::npos ? std::string::npos : end - start));
  }
  return {};
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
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

}  // namespace

Result<InpContents> read_inp(const std::filesystem::path& path) {
  // A device or FIFO (/dev/zero) is refused before a line of it is read.
  if (Result<OpenedFile> f = open_regular_file(path); !f.is_ok()) return f.status();
  std::ifstream in(path);
  if (!in) return not_found(path.string() + ": cannot open the mesh");
  InpContents c;
  std::unordered_map<std::int64_t, NodeId> dense;
  std::unordered_map<std::int64_t, std::size_t> element_index;  // file id -> position
  enum class Block { kNone, kNode, kElement, kEquation, kLumenSet } block = Block::kNone;
  bool generate = false;
  std::vector<std::int64_t> lumen_ids;  // from *ELSET, ELSET=LUMEN (applied at the end)
  std::vector<IdRange> lumen_ranges;    // from *ELSET, ELSET=LUMEN, GENERATE
  int per_element = 0;
  bool have_type = false;
  Material material = Material::kWall;
  std::vector<std::int64_t> pending;  // one element's fields across continuation lines
  int equation_terms = -1;            // -1: expecting the term count
  std::string line;
  std::size_t line_no = 0;
  auto error = [&](const std::string& what) { return Status(ErrorCode::kCorrupt, path.string() + ":" + std::to_string(line_no) + ": " + what); };
  while (std::getline(in, line)) {
    ++line_no;
    line = trim(line);
    if (line.empty() || line.rfind("**", 0) == 0) continue;
    if (line[0] == '*') {
      const std::string u = upper(line);
      block = Block::kNone;
      if (u.rfind("*NODE", 0) == 0 && u.rfind("*NODE PRINT", 0) != 0 && u.rfind("*NODE FILE", 0) != 0) {
        block = Block::kNode;
      } else if (u.rfind("*ELEMENT", 0) == 0) {
        const std::string type = upper(parameter(line, "TYPE"));
        ElementType t;
        if (type == "C3D8" || type == "C3D8I" || type == "C3D8R") t = ElementType::kHex8;
        else if (type == "C3D4") t = ElementType::kTet4;
        else if (type == "C3D10") t = ElementType::kTet10;
        else return error("element type '" + type + "' is not one wood3d reads (C3D8, C3D8I, C3D4, C3D10)");
        if (have_type && t != c.mesh.type) return error("a mesh with two element types");
        c.mesh.type = t;
        have_type = true;
        per_element = nodes_per_element(t);
        const std::string set = upper(parameter(line, "ELSET"));
        material = set == "LUMEN" ? Material::kLumen : Material::kWall;
        if (!set.empty() && std::find(c.element_sets.begin(), c.element_sets.end(), set) == c.element_sets.end()) c.element_sets.push_back(set);
        pending.clear();
        block = Block::kElement;
      } else if (u.rfind("*ELSET", 0) == 0) {
        const std::string set = upper(parameter(line, "ELSET"));
        if (!set.empty() && std::find(c.element_sets.begin(), c.element_sets.end(), set) == c.element_sets.end()) c.element_sets.push_back(set);
        if (set == "LUMEN") {
          block = Block::kLumenSet;
          generate = u.find("GENERATE") != std::string::npos;
        }
      } else if (u.rfind("*EQUATION", 0) == 0) {
        block = Block::kEquation;
        equation_terms = -1;
      }
      continue;
    }
    const auto f = fields(line);
    if (block == Block::kNode) {
      std::int64_t id = 0;
      Point3 p{0, 0, 0};
      if (f.size() < 2 || !parse_number(f[0], id)) return error("a node line needs an id and coordinates");
      for (std::size_t k = 0; k < 3 && k + 1 < f.size(); ++k) {
        if (!parse_number(f[k + 1], p[k])) return error("node " + f[0] + ": coordinate '" + f[k + 1] + "' is not a number");
      }
      if (!dense.emplace(id, static_cast<NodeId>(c.mesh.nodes.size() + 1)).second) return error("node " + f[0] + " defined twice");
      c.mesh.nodes.push_back(p);
      c.file_node_ids.push_back(id);
    } else if (block == Block::kElement) {
      for (const auto& s : f) {
        std::int64_t v = 0;
        if (!parse_number(s, v)) return error("element field '" + s + "' is not an integer");
        pending.push_back(v);
      }
      if (pending.size() > static_cast<std::size_t>(per_element + 1)) return error("element " + std::to_string(pending[0]) + " has too many nodes");
      if (pending.size() == static_cast<std::size_t>(per_element + 1)) {
        for (std::size_t k = 1; k < pending.size(); ++k) {
          const auto it = dense.find(pending[k]);
          if (it == dense.end()) return error("element " + std::to_string(pending[0]) + " names undefined node " + std::to_string(pending[k]));
          c.mesh.connectivity.push_back(it->second);
        }
        element_index[pending[0]] = c.mesh.materials.size();
        c.mesh.materials.push_back(material);
        pending.clear();
      }
    } else if (block == Block::kLumenSet) {
      std::vector<std::int64_t> v;
      for (const auto& x : f) {
        std::int64_t n = 0;
        if (!parse_number(x, n)) return error("*ELSET LUMEN: '" + x + "' is not an element id");
        v.push_back(n);
      }
      if (generate) {
        if (const std::string e = parse_generate(v, lumen_ranges); !e.empty()) return error(e);
      } else {
        lumen_ids.insert(lumen_ids.end(), v.begin(), v.end());
      }
    } else if (block == Block::kEquation) {
      if (equation_terms < 0) {
        if (f.size() != 1 || !parse_number(f[0], equation_terms)) return error("*EQUATION: expected the number of terms");
        if (equation_terms < 1 || equation_terms > kMaxEquationTerms)
          return error("*EQUATION: " + f[0] + " terms, expected 1 to " + std::to_string(kMaxEquationTerms));
        continue;
      }
      // Terms come three fields each (node, dof, coefficient), on this line
      // and continuation lines; the first is the dependent.
      InpEquation eq;
      std::vector<std::string> terms = f;
      while (terms.size() < 3 * static_cast<std::size_t>(equation_terms) && std::getline(in, line)) {
        ++line_no;
        const auto more = fields(trim(line));
        terms.insert(terms.end(), more.begin(), more.end());
      }
      if (terms.size() != 3 * static_cast<std::size_t>(equation_terms)) {
        return error("*EQUATION: expected " + std::to_string(equation_terms) + " terms of node, dof, coefficient");
      }
      for (std::size_t t = 0; t < terms.size(); t += 3) {
        std::int64_t node = 0, dof = 0;
        double coefficient = 0;
        if (!parse_number(terms[t], node) || !parse_number(terms[t + 1], dof) || !parse_number(terms[t + 2], coefficient)) {
          return error("*EQUATION: unreadable term '" + terms[t] + ", " + terms[t + 1] + ", " + terms[t + 2] + "'");
        }
        const auto it = dense.find(node);
        if (it == dense.end()) return error("*EQUATION names undefined node " + terms[t]);
        eq.terms.push_back({it->second, static_cast<int>(dof), coefficient});
      }
      if (eq.terms.front().coefficient == 0.0) return error("*EQUATION: the dependent's coefficient is zero");
      c.dependent_nodes.push_back(eq.terms.front().node);
      c.equations.push_back(std::move(eq));
      equation_terms = -1;
    }
  }
  if (!pending.empty()) return error("the last element is incomplete");
  for (const IdRange& r : lumen_ranges) {
    // Every id must name an element, so a range longer than the mesh cannot.
    if (r.count() > c.mesh.element_count())
      return Status(ErrorCode::kCorrupt, path.string() + ": *ELSET LUMEN, GENERATE " + std::to_string(r.first) + ", " +
                                             std::to_string(r.last) + " names " + std::to_string(r.count()) +
                                             " elements, the mesh has " + std::to_string(c.mesh.element_count()));
    for (std::uint64_t k = 0; k < r.count(); ++k) lumen_ids.push_back(r.first + static_cast<std::int64_t>(k) * r.step);
  }
  for (std::int64_t id : lumen_ids) {
    const auto it = element_index.find(id);
    if (it == element_index.end()) return Status(ErrorCode::kCorrupt, path.string() + ": *ELSET LUMEN names undefined element " + std::to_string(id));
    c.mesh.materials[it->second] = Material::kLumen;
  }
  if (c.mesh.element_count() == 0) return Status(ErrorCode::kCorrupt, path.string() + ": no elements");
  std::sort(c.dependent_nodes.begin(), c.dependent_nodes.end());
  c.dependent_nodes.erase(std::unique(c.dependent_nodes.begin(), c.dependent_nodes.end()), c.dependent_nodes.end());
  return c;
}

}  // namespace wood3d::mesh
