#include "render/ply_check.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <vector>

namespace cinesched {
namespace {

enum class Number : std::uint8_t { signed_int, unsigned_int, floating };

struct ScalarType {
  int bytes = 0;
  Number number = Number::signed_int;
};

std::optional<ScalarType> scalar_type(std::string_view name) {
  struct Named {
    std::string_view name;
    ScalarType type;
  };
  static constexpr Named kTypes[] = {
      {"char", {1, Number::signed_int}},     {"int8", {1, Number::signed_int}},
      {"uchar", {1, Number::unsigned_int}},  {"uint8", {1, Number::unsigned_int}},
      {"short", {2, Number::signed_int}},    {"int16", {2, Number::signed_int}},
      {"ushort", {2, Number::unsigned_int}}, {"uint16", {2, Number::unsigned_int}},
      {"int", {4, Number::signed_int}},      {"int32", {4, Number::signed_int}},
      {"uint", {4, Number::unsigned_int}},   {"uint32", {4, Number::unsigned_int}},
      {"float", {4, Number::floating}},      {"float32", {4, Number::floating}},
      {"double", {8, Number::floating}},     {"float64", {8, Number::floating}}};
  for (const Named& t : kTypes) {
    if (t.name == name) return t.type;
  }
  return std::nullopt;
}

// What a property's values are checked for.
enum class Role : std::uint8_t { none, coordinate, vertex_index, gathered };

struct Property {
  std::string name;
  ScalarType value;                      // the scalar, or each item of a list
  std::optional<ScalarType> list_count;  // set for a list
  Role role = Role::none;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

struct Header {
  bool ascii = false;
  bool big_endian = false;
  std::vector<Element> elements;
  std::uint64_t vertices = 0;  // of the element "vertex", what face indices may name
  std::size_t body = 0;        // offset of the first byte after the end_header line
  int body_line = 0;           // its line number, from 1
};

[[noreturn]] void fail(const std::string& why) { throw std::runtime_error(why); }

// Where a file that ends early ends: said first, as the likeliest reason
// for what is missing.
[[noreturn]] void truncated_at(std::string_view bytes, const std::string& where) {
  fail("the file is truncated: it ends at byte " + std::to_string(bytes.size()) + ", " + where);
}

// The line just read (`at` past it) is the file's last and has no end: a
// problem in it is that the file was cut there.
bool cut_short(std::string_view bytes, std::size_t at) {
  return at >= bytes.size() && !bytes.empty() && bytes.back() != '\n' && bytes.back() != '\r';
}

// Where ply_vertex_property gathers each vertex's coordinates and its
// wanted property while the body is checked.
struct VertexValues {
  std::string wanted;
  PlyVertexProperty out;
};

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

// The line starting at `at`, split as Assimp 5.2's reader splits them: a
// line ends at the first '\r' or '\n', and one '\n' right after that belongs
// to its end too ("\r\n", but also "\n\n": one blank line vanishes, and so
// does a binary body's first byte if it is 0x0a). `at` moves past the end.
// Checking the lines Assimp reads, not those an editor shows, is what keeps
// the two from disagreeing on where an element or the body starts.
std::string_view next_line(std::string_view bytes, std::size_t& at) {
  const std::size_t end = std::min(bytes.find_first_of("\r\n", at), bytes.size());
  const std::string_view line = bytes.substr(at, end - at);
  at = end;
  if (at < bytes.size()) ++at;
  if (at < bytes.size() && bytes[at] == '\n') ++at;
  return line;
}

std::string element_at(const Element& e, std::uint64_t i) {
  return e.name + " " + std::to_string(i) + " of " + std::to_string(e.count);
}

Header read_header(std::string_view bytes, const std::string& wanted = {}) {
  Header h;
  std::size_t at = 0;
  int line_number = 0;
  bool format_seen = false;
  while (true) {
    if (at >= bytes.size()) {
      if (line_number > 1) truncated_at(bytes, "inside its header (no end_header line)");
      fail("the header has no end_header line");
    }
    const std::string_view line = next_line(bytes, at);
    ++line_number;
    const std::vector<std::string_view> w = words(line);
    auto problem = [&](const std::string& why) {
      if (line_number > 1 && cut_short(bytes, at))
        truncated_at(bytes, "inside header line " + std::to_string(line_number));
      fail("header line " + std::to_string(line_number) + ": " + why);
    };
    if (line_number == 1) {
      if (w.size() != 1 || w[0].size() != 3 || !looks_like_ply(w[0])) problem("not 'ply'");
      continue;
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (w.size() != 3) problem("expected 'format TYPE VERSION'");
      if (w[1] == "ascii") {
        h.ascii = true;
      } else if (w[1] == "binary_little_endian") {
        h.big_endian = false;
      } else if (w[1] == "binary_big_endian") {
        h.big_endian = true;
      } else {
        problem("unknown format '" + std::string(w[1]) + "'");
      }
      format_seen = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) problem("expected 'element NAME COUNT'");
      Element e{std::string(w[1]), 0, {}};
      auto [end, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (ec != std::errc() || end != w[2].data() + w[2].size()) {
        problem("element count '" + std::string(w[2]) + "' is not a non-negative integer");
      }
      h.elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (h.elements.empty()) problem("a property before any element");
      Element& e = h.elements.back();
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        p.list_count = scalar_type(w[2]);
        const auto item = scalar_type(w[3]);
        if (!p.list_count || !item) problem("unknown type in '" + std::string(line) + "'");
        if (p.list_count->number == Number::floating) problem("a list count must be an integer");
        p.value = *item;
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        const auto type = scalar_type(w[1]);
        if (!type) problem("unknown type '" + std::string(w[1]) + "'");
        p.value = *type;
        p.name = std::string(w[2]);
      } else {
        problem("expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
      }
      // What Assimp uses: vertex x/y/z, and the index lists of faces.
      if (e.name == "vertex" && !p.list_count && (p.name == "x" || p.name == "y" || p.name == "z"))
        p.role = Role::coordinate;
      // Read, not skipped, so that ply_vertex_property can gather it.
      if (e.name == "vertex" && !p.list_count && !wanted.empty() && p.name == wanted &&
          p.role == Role::none)
        p.role = Role::gathered;
      if (e.name == "face" && p.list_count &&
          (p.name == "vertex_indices" || p.name == "vertex_index"))
        p.role = Role::vertex_index;
      e.properties.push_back(std::move(p));
    } else {
      problem("unknown keyword '" + std::string(w[0]) + "'");
    }
  }
  if (!format_seen) fail("the header has no format line");
  // What Assimp's loader takes for granted (it aborts on an ai_assert
  // otherwise): one vertex element with x, y and z, one face list per face.
  bool has_vertex = false;
  for (std::size_t k = 0; k < h.elements.size(); ++k) {
    const Element& e = h.elements[k];
    for (std::size_t j = 0; j < k; ++j) {
      if (h.elements[j].name == e.name) fail("the header declares element '" + e.name + "' twice");
    }
    auto has = [&](Role role, const char* name) {
      for (const Property& p : e.properties) {
        if (p.role == role && (name == nullptr || p.name == name)) return true;
      }
      return false;
    };
    if (e.name == "vertex") {
      has_vertex = true;
      h.vertices = e.count;
      for (const char* axis : {"x", "y", "z"}) {
        if (!has(Role::coordinate, axis))
          fail("the vertex element has no property " + std::string(axis));
      }
    }
    if (e.name == "face" && !has(Role::vertex_index, nullptr)) {
      fail("the face element has no vertex_indices list");
    }
    // Assimp 5.2 makes one face of each strip, its last triangle, and drops
    // the others unsaid; a strip of fewer than three indices leaves an empty
    // face that aborts its triangulation (ai_assert), and it takes a strip's
    // indices from its first list whatever the name, unchecked (SIGSEGV).
    if (e.name == "tristrips" && e.count > 0) {
      fail("the header declares " + std::to_string(e.count) +
           " tristrips elements: triangle strips are not read (Assimp 5.2 keeps only the last "
           "triangle of each strip); store the triangles as face elements");
    }
  }
  if (!has_vertex) fail("the header declares no vertex element");
  h.body = at;
  h.body_line = line_number + 1;
  return h;
}

// Checks one value of property `p` of element `e`'s instance `i`.
void check_value(const Header& h, const Element& e, std::uint64_t i, const Property& p,
                 double value, VertexValues* gather = nullptr) {
  if (gather && e.name == "vertex" && !p.list_count) {
    if (p.role == Role::coordinate) gather->out.xyz[3 * i + (p.name[0] - 'x')] = float(value);
    if (p.name == gather->wanted) gather->out.values[i] = float(value);
  }
  if (p.role == Role::coordinate && !std::isfinite(value)) {
    fail(element_at(e, i) + ": coordinate " + p.name + " is not finite");
  }
  if (p.role == Role::vertex_index) {
    if (!(value >= 0 && value < double(h.vertices))) {
      fail(element_at(e, i) + ": vertex index " + std::to_string(std::int64_t(value)) +
           " is outside 0.." + std::to_string(std::int64_t(h.vertices) - 1) + " (" +
           std::to_string(h.vertices) + " vertices declared)");
    }
  }
}

// A face of no vertices makes Assimp's triangulation abort (ai_assert).
void check_list_size(const Element& e, std::uint64_t i, double n) {
  if (n == 0) fail(element_at(e, i) + ": a face of no vertices");
}

class BinaryBody {
 public:
  BinaryBody(std::string_view bytes, std::size_t at, bool big_endian)
      : bytes_(bytes), at_(at), swap_(big_endian != (std::endian::native == std::endian::big)) {}

  std::uint64_t left() const { return bytes_.size() - at_; }
  bool skip(std::uint64_t n) {
    if (n > left()) return false;
    at_ += std::size_t(n);
    return true;
  }
  // Every PLY type fits a double exactly.
  bool read(ScalarType t, double& value) {
    if (std::uint64_t(t.bytes) > left()) return false;
    unsigned char raw[8];
    std::memcpy(raw, bytes_.data() + at_, std::size_t(t.bytes));
    at_ += std::size_t(t.bytes);
    if (swap_) std::reverse(raw, raw + t.bytes);
    auto as = [&]<class T>(T) {
      T v;
      std::memcpy(&v, raw, sizeof v);
      return double(v);
    };
    switch (t.number) {
      case Number::signed_int:
        value = t.bytes == 1   ? as(std::int8_t())
                : t.bytes == 2 ? as(std::int16_t())
                               : as(std::int32_t());
        break;
      case Number::unsigned_int:
        value = t.bytes == 1   ? as(std::uint8_t())
                : t.bytes == 2 ? as(std::uint16_t())
                               : as(std::uint32_t());
        break;
      case Number::floating:
        value = t.bytes == 4 ? as(float()) : as(double());
        break;
    }
    return true;
  }

 private:
  std::string_view bytes_;
  std::size_t at_;
  bool swap_;
};

void check_binary(std::string_view bytes, const Header& h, VertexValues* gather = nullptr) {
  BinaryBody body(bytes, h.body, h.big_endian);
  for (const Element& e : h.elements) {
    std::uint64_t fixed = 0, least = 0;
    bool lists = false, checked = false;
    for (const Property& p : e.properties) {
      least += std::uint64_t(p.list_count ? p.list_count->bytes : p.value.bytes);
      if (!p.list_count) fixed += std::uint64_t(p.value.bytes);
      lists = lists || p.list_count.has_value();
      checked = checked || p.role != Role::none;
    }
    if (least == 0) continue;  // no properties: the element takes no bytes
    // Before walking: a header that claims far more than the file holds is
    // refused at once, not after billions of steps.
    if (e.count > body.left() / least) {
      fail(
          "the file is truncated, or its header claims more than it holds: the header "
          "declares " +
          std::to_string(e.count) + " " + e.name + " elements of at least " +
          std::to_string(least) + " bytes each, but only " + std::to_string(body.left()) +
          " bytes are left for them before its end at byte " + std::to_string(bytes.size()));
    }
    if (!lists && !checked) {
      body.skip(e.count * fixed);
      continue;
    }
    auto truncated = [&](std::uint64_t i) { truncated_at(bytes, "inside " + element_at(e, i)); };
    double value = 0;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (const Property& p : e.properties) {
        if (!p.list_count) {
          if (p.role == Role::none) {
            if (!body.skip(std::uint64_t(p.value.bytes))) truncated(i);
          } else {
            if (!body.read(p.value, value)) truncated(i);
            check_value(h, e, i, p, value, gather);
          }
          continue;
        }
        double n = 0;
        if (!body.read(*p.list_count, n)) truncated(i);
        if (n < 0) fail(element_at(e, i) + ": a list of " + std::to_string(n) + " items");
        if (p.role == Role::none) {
          if (!body.skip(std::uint64_t(n) * std::uint64_t(p.value.bytes))) truncated(i);
          continue;
        }
        check_list_size(e, i, n);
        for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) {
          if (!body.read(p.value, value)) truncated(i);
          check_value(h, e, i, p, value, gather);
        }
      }
    }
  }
}

void check_ascii(std::string_view bytes, const Header& h, VertexValues* gather = nullptr) {
  std::size_t at = h.body;
  int line_number = h.body_line - 1;
  for (const Element& e : h.elements) {
    for (std::uint64_t i = 0; i < e.count; ++i) {
      // One line per element, as Assimp reads them: a blank line it does not
      // fold into the line before is an element of no values.
      if (at >= bytes.size()) {
        fail(
            "the file is truncated, or its header claims more than it holds: the header "
            "declares " +
            std::to_string(e.count) + " " + e.name + " elements but the file ends after " +
            std::to_string(i) + ", at byte " + std::to_string(bytes.size()));
      }
      const std::vector<std::string_view> w = words(next_line(bytes, at));
      ++line_number;
      const std::string where = element_at(e, i) + " (line " + std::to_string(line_number) + ")";
      // A problem on the last line, cut off without its end, is the cut.
      const bool cut = cut_short(bytes, at);
      auto problem = [&](const std::string& why) {
        if (cut) truncated_at(bytes, "inside " + where);
        fail(where + ": " + why);
      };
      std::size_t next = 0;
      auto value = [&](const Property& p) {
        if (next >= w.size()) problem("fewer values than its properties declare");
        const std::string_view token = w[next++];
        double v = 0;
        auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
        if (end != token.data() + token.size() ||
            (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          problem("'" + std::string(token) + "' is not a number");
        }
        if (ec == std::errc::result_out_of_range) v = INFINITY;
        if (p.list_count && p.value.number != Number::floating && v != std::floor(v)) {
          problem("'" + std::string(token) + "' is not an integer");
        }
        return v;
      };
      for (const Property& p : e.properties) {
        if (!p.list_count) {
          check_value(h, e, i, p, value(p), gather);
          continue;
        }
        const double n = value(Property{p.name, *p.list_count, std::nullopt, Role::none});
        if (!(n >= 0 && n == std::floor(n)) || n > double(w.size())) {
          problem("a list of " + std::string(w[next - 1]) + " items");
        }
        if (p.role != Role::none) check_list_size(e, i, n);
        for (std::uint64_t k = 0; k < std::uint64_t(n); ++k)
          check_value(h, e, i, p, value(p), gather);
      }
    }
  }
}

}  // namespace

bool looks_like_ply(std::string_view bytes) {
  // What Assimp's PLY loader goes on with: "ply" in any case, whatever follows.
  auto is = [&](std::size_t i, char c) {
    return std::tolower(static_cast<unsigned char>(bytes[i])) == c;
  };
  return bytes.size() >= 3 && is(0, 'p') && is(1, 'l') && is(2, 'y');
}

std::string_view ply_for_assimp(std::string_view bytes, std::string& storage) {
  std::size_t at = 0;
  bool binary = false;
  for (int line_number = 1; at < bytes.size(); ++line_number) {
    const std::size_t start = at;
    const std::vector<std::string_view> w = words(next_line(bytes, at));
    if (line_number == 1 || w.empty()) continue;
    if (w[0] == "format" && w.size() > 1) binary = w[1].starts_with("binary_");
    if (w[0] != "end_header") continue;
    // The character that ends the end_header line.
    const std::size_t end = bytes.find_first_of("\r\n", start);
    if (!binary || end == std::string_view::npos || bytes[end] != '\n' || end + 1 >= bytes.size() ||
        bytes[end + 1] != '\n') {
      return bytes;
    }
    storage.reserve(bytes.size() + 1);
    storage.assign(bytes.substr(0, end));
    storage += '\r';
    storage.append(bytes.substr(end));
    return storage;
  }
  return bytes;
}

std::string ply_problem(std::string_view bytes) {
  try {
    const Header h = read_header(bytes);
    if (h.ascii) {
      check_ascii(bytes, h);
    } else {
      check_binary(bytes, h);
    }
    // Assimp would say "all meshes are orphaned" of a point cloud.
    bool faces = false;
    for (const Element& e : h.elements) {
      faces = faces || (e.name == "face" && e.count > 0);
    }
    if (!faces) return "the header declares no faces: it holds no triangles";
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return {};
}

PlyVertexProperty ply_vertex_property(std::string_view bytes, const std::string& name) {
  const Header h = read_header(bytes, name);
  std::string names;
  bool found = false;
  for (const Element& e : h.elements) {
    if (e.name != "vertex") continue;
    for (const Property& p : e.properties) {
      if (p.list_count) continue;
      names += (names.empty() ? "" : ", ") + p.name;
      found = found || p.name == name;
    }
  }
  if (!found) {
    fail("its vertices have no property '" + name + "' (they have: " + names + ")");
  }
  VertexValues gather{name, {}};
  gather.out.xyz.assign(3 * h.vertices, 0.0f);
  gather.out.values.assign(h.vertices, 0.0f);
  if (h.ascii) {
    check_ascii(bytes, h, &gather);
  } else {
    check_binary(bytes, h, &gather);
  }
  return std::move(gather.out);
}

}  // namespace cinesched
