// PLY, ASCII or binary of either byte order: x, y, z (and nx, ny, nz) of the vertices, of any
// numeric type, and the faces' vertex_indices (or vertex_index) lists; other elements and
// properties are read past. Our own reader (CGAL 5.5's dereferences a failed cast when a
// coordinate has an integer type, and reads past a property declared before any element: both
// found by fuzzing). The header is checked against the file's size before the data is read; an
// ASCII file is read one element a line, each line holding exactly what the header declares.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"
#include "input.h"

namespace ffit::detail {
namespace {

// The numeric types of PLY, known by code once the header is read (a name compared a value
// would cost more than reading it).
enum class PlyType { none, i8, u8, i16, u16, i32, u32, f32, f64 };

PlyType ply_type(const std::string& type) {
  if (type == "char" || type == "int8") return PlyType::i8;
  if (type == "uchar" || type == "uint8") return PlyType::u8;
  if (type == "short" || type == "int16") return PlyType::i16;
  if (type == "ushort" || type == "uint16") return PlyType::u16;
  if (type == "int" || type == "int32") return PlyType::i32;
  if (type == "uint" || type == "uint32") return PlyType::u32;
  if (type == "float" || type == "float32") return PlyType::f32;
  if (type == "double" || type == "float64") return PlyType::f64;
  return PlyType::none;
}

struct PlyProperty {
  std::string name;
  std::string type;       // of the value, or of a list's items
  std::string count_type; // a list's count; empty for a single value
  PlyType code = PlyType::none, count_code = PlyType::none;
};

struct PlyElement {
  std::string name;
  std::uintmax_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  bool binary = false;
  bool big_endian = false;
  std::uintmax_t vertices = 0;
  std::uintmax_t faces = 0;
  std::uintmax_t header_bytes = 0;
  std::uintmax_t min_data_bytes = 0;
  std::vector<PlyElement> elements;
};

std::size_t ply_type_size(PlyType t) {
  switch (t) {
    case PlyType::i8:
    case PlyType::u8:
      return 1;
    case PlyType::i16:
    case PlyType::u16:
      return 2;
    case PlyType::i32:
    case PlyType::u32:
    case PlyType::f32:
      return 4;
    case PlyType::f64:
      return 8;
    case PlyType::none:
      break;
  }
  return 0;
}
std::size_t ply_type_size(const std::string& type) { return ply_type_size(ply_type(type)); }

bool ply_integer_type(PlyType t) { return t != PlyType::f32 && t != PlyType::f64; }

// Whether a value read as text fits an integer type: whole, and within its range.
bool fits_integer_type(PlyType t, double v) {
  const bool is_signed = t == PlyType::i8 || t == PlyType::i16 || t == PlyType::i32;
  const double top =
      std::ldexp(1.0, static_cast<int>(8 * ply_type_size(t)) - (is_signed ? 1 : 0)); // 2^bits or 2^(bits-1)
  return v == std::floor(v) && v <= top - 1 && v >= (is_signed ? -top : 0.0);
}

PlyHeader read_header(Input& in) {
  const std::string& path = in.path();
  in.skip_bom();
  std::string_view line;
  if (!in.line(line) || line.substr(0, 3) != "ply" || line.find_first_not_of(" \t", 3) != std::string_view::npos) {
    in.check_not_other_format("ply");
    throw InvalidInput(path, "is not a PLY file (no 'ply' magic line)");
  }
  const auto bad = [&](const std::string& what) { throw InvalidInput(path, "PLY header: " + what); };
  PlyHeader header;
  bool has_format = false;
  std::vector<std::string_view> words;
  while (in.line(line)) {
    split_words(line, words);
    const std::string keyword = words.empty() ? std::string() : std::string(words[0]);
    const auto word = [&](std::size_t i) { return i < words.size() ? std::string(words[i]) : std::string(); };
    if (keyword == "end_header") {
      if (!has_format) bad("no format line");
      // each element takes at least its fixed-size properties (binary) or a character and a
      // separator per property (ASCII; the last value may end the file without one)
      for (const PlyElement& e : header.elements) {
        if (e.count > 0 && e.properties.empty()) bad("element '" + shown(e.name) + "' has no properties");
        // faces are read from element 'face' as lists of vertex indices: faces in another form
        // are refused, never read past as a point set
        if (e.count == 0) continue;
        const PlyProperty* indices = nullptr;
        for (const PlyProperty& p : e.properties)
          if (p.name == "vertex_indices" || p.name == "vertex_index") indices = &p;
        if (e.name == "face" && !indices)
          bad("element 'face' has no list of vertex indices ('property list uchar int vertex_indices'): its faces "
              "cannot be read");
        if (indices && indices->count_type.empty())
          bad("'" + shown(indices->name) + "' of element '" + shown(e.name) + "' is a single " + shown(indices->type) +
              ", not a list (expected 'property list uchar int " + shown(indices->name) + "')");
        if (indices && e.name != "face")
          bad("element '" + shown(e.name) + "' holds vertex indices (" +
              (e.name == "tristrips" ? "triangle strips" : "faces under another name") +
              "); ffit reads faces from element 'face' only (convert the strips to triangles)");
        std::uintmax_t bytes = 0;
        for (const PlyProperty& p : e.properties)
          bytes += header.binary ? ply_type_size(p.count_type.empty() ? p.type : p.count_type) : 2;
        // saturating at 2^62, far beyond any file: no sum of elements can wrap around
        constexpr std::uintmax_t most = std::uintmax_t{1} << 62;
        if (bytes > 0 && e.count > (most - header.min_data_bytes) / bytes)
          header.min_data_bytes = most;
        else
          header.min_data_bytes += e.count * bytes;
      }
      if (!header.binary && header.min_data_bytes > 0) --header.min_data_bytes;
      header.header_bytes = in.offset();
      return header;
    }
    if (keyword == "format") {
      const std::string format = word(1);
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        bad("unknown format '" + shown(format) + "'");
      if (has_format) bad("two format lines");
      header.binary = format != "ascii";
      header.big_endian = format == "binary_big_endian";
      has_format = true;
    } else if (keyword == "element") {
      PlyElement e;
      e.name = word(1);
      const std::string number = word(2);
      const bool digits =
          !number.empty() && number.size() <= 18 && number.find_first_not_of("0123456789") == std::string::npos;
      if (!digits) bad("element '" + shown(e.name) + "' has no count");
      e.count = std::stoull(number);
      for (const PlyElement& other : header.elements)
        if (other.name == e.name) bad("element '" + shown(e.name) + "' is declared twice");
      if (e.name == "vertex") header.vertices = e.count;
      if (e.name == "face") header.faces = e.count;
      header.elements.push_back(e);
    } else if (keyword == "property") {
      if (header.elements.empty()) bad("a property comes before any element");
      PlyProperty p;
      p.type = word(1);
      std::size_t name_at = 2;
      if (p.type == "list") {
        p.count_type = word(2);
        p.type = word(3);
        name_at = 4;
        if (ply_type_size(p.count_type) == 0 || ply_type_size(p.type) == 0) bad("a list property has an unknown type");
        if (!ply_integer_type(ply_type(p.count_type))) bad("a list's count has a floating-point type");
      } else if (ply_type_size(p.type) == 0) {
        bad("property '" + shown(word(2)) + "' has an unknown type '" + shown(p.type) + "'");
      }
      p.name = word(name_at);
      if (p.name.empty()) bad("a property has no name");
      p.code = ply_type(p.type);
      p.count_code = p.count_type.empty() ? PlyType::none : ply_type(p.count_type);
      header.elements.back().properties.push_back(p);
    } else if (keyword != "comment" && keyword != "obj_info" && !keyword.empty()) {
      bad("unknown keyword '" + shown(keyword) + "'");
    }
  }
  throw InvalidInput(path, "PLY header has no end_header line");
}

// Checks what a PLY header declares against the point limit and, for a file, its size.
void check_sizes(const Input& in, const PlyHeader& h, const ReadOptions& options) {
  const std::string& path = in.path();
  check_point_limit(path, h.vertices, options, "declares " + count_text(h.vertices, "vertex"));
  check_face_limit(path, h.faces, options);
  if (!in.regular() || !h.binary) return; // a stream's end tells, and an ASCII file's lines
  const std::uintmax_t size = in.size();
  const std::uintmax_t data = size - std::min(size, h.header_bytes);
  if (data < h.min_data_bytes)
    throw InvalidInput(path, "is truncated: its header declares " + count_text(h.vertices, "vertex") + " and " +
                                 count_text(h.faces, "face") + ", at least " + std::to_string(h.min_data_bytes) +
                                 " bytes of data, but " + std::to_string(data) + " follow the header");
}

// One binary value of a PLY type, in the file's byte order.
double binary_value(const char* at, PlyType type, bool swap) {
  unsigned char bytes[8];
  const std::size_t size = ply_type_size(type);
  std::memcpy(bytes, at, size);
  if (swap) std::reverse(bytes, bytes + size);
  const auto as = [&](auto v) {
    std::memcpy(&v, bytes, sizeof v);
    return static_cast<double>(v);
  };
  switch (type) {
    case PlyType::i8:
      return as(std::int8_t{});
    case PlyType::u8:
      return as(std::uint8_t{});
    case PlyType::i16:
      return as(std::int16_t{});
    case PlyType::u16:
      return as(std::uint16_t{});
    case PlyType::i32:
      return as(std::int32_t{});
    case PlyType::u32:
      return as(std::uint32_t{});
    case PlyType::f32:
      return as(float{});
    case PlyType::f64:
    case PlyType::none:
      break;
  }
  return as(double{});
}

} // namespace

Geometry read_ply(Input& in, const ReadOptions& options) {
  const std::string& path = in.path();
  const PlyHeader header = read_header(in);
  check_sizes(in, header, options);
  Geometry g;
  std::vector<Vector> normals;
  const bool swap = header.big_endian != (__BYTE_ORDER__ == __ORDER_BIG_ENDIAN__);
  std::vector<std::string_view> words;
  std::string_view line;
  for (const PlyElement& e : header.elements) {
    const auto find = [&](const char* name) {
      for (std::size_t k = 0; k < e.properties.size(); ++k)
        if (e.properties[k].name == name && e.properties[k].count_type.empty()) return static_cast<int>(k);
      return -1;
    };
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    const int x = find("x"), y = find("y"), z = find("z"), nx = find("nx"), ny = find("ny"), nz = find("nz");
    if (is_vertex && (x < 0 || y < 0 || z < 0)) throw InvalidInput(path, "PLY vertices have no x, y and z");
    const bool with_normals = is_vertex && nx >= 0 && ny >= 0 && nz >= 0;
    // (no more than the file can hold: an ASCII header's counts are checked by its lines)
    const std::size_t room = static_cast<std::size_t>(
        std::min<std::uintmax_t>(e.count, in.regular() ? in.size() / 2 + 1 : std::uintmax_t{1} << 20));
    if (is_vertex) g.points.reserve(room), normals.reserve(with_normals ? room : 0);
    if (is_face) g.faces.reserve(static_cast<std::size_t>(std::min<std::uintmax_t>(e.count, std::uintmax_t{1} << 24)));
    std::size_t declared_values = 0; // an ASCII line's values when the element has no list
    bool has_list = false;
    for (const PlyProperty& p : e.properties) has_list = has_list || !p.count_type.empty(), ++declared_values;
    std::vector<double> v(e.properties.size());
    const std::string element = shown(e.name);
    for (std::uintmax_t i = 0; i < e.count; ++i) {
      if ((i & 0xffff) == 0) throw_if_stop_requested();
      // (names made only for a message: a string an element would cost more than its parse)
      const auto what = [&] { return element + " " + std::to_string(i); };
      Face f{};
      bool face_read = false;
      if (!header.binary) {
        // one element a line
        do {
          if (!in.line(line))
            throw InvalidInput(path, "is truncated: it ends at " + what() + " of its " + count_text(e.count, element));
          split_words(line, words);
        } while (words.empty());
        const auto where = [&] { return "line " + std::to_string(in.line_number()) + " (" + what() + ")"; };
        std::size_t at = 0;
        const auto value = [&](PlyType type, double& out) {
          if (at == words.size()) {
            if (!has_list)
              throw InvalidInput(path, where() + " holds " + std::to_string(words.size()) +
                                           (words.size() == 1 ? " value" : " values") + "; the header declares " +
                                           std::to_string(declared_values) + " for a " + element);
            throw InvalidInput(path, where() + " ends before the values its header declares");
          }
          const std::string_view word = words[at++];
          const NumberStatus status = parse_number(word, out);
          if (status == NumberStatus::ok || status == NumberStatus::non_finite) {
            if (ply_integer_type(type) && !fits_integer_type(type, out))
              throw InvalidInput(path, where() + " holds '" + shown(word) + "' for a property of an integer type");
            return;
          }
          throw InvalidInput(path, where() + " " + number_problem(status, word));
        };
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
          const PlyProperty& p = e.properties[k];
          if (p.count_type.empty()) {
            value(p.code, v[k]);
            continue;
          }
          double count = 0;
          value(p.count_code, count);
          if (!(count >= 0)) throw InvalidInput(path, where() + " has a list of " + shown(words[at - 1]) + " items");
          const bool indices = is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
          // (a count that the line does not hold first: a vertex line read as a face, when the
          // header's vertex count is too small, is named as such rather than as a polygon)
          if (count > static_cast<double>(words.size() - at))
            throw InvalidInput(path, where() + " has a list of " + std::to_string(static_cast<std::uintmax_t>(count)) +
                                         " items but " + std::to_string(words.size() - at) + " values follow");
          if (indices && count != 3)
            throw_not_triangle(path, static_cast<std::size_t>(i), static_cast<std::uintmax_t>(count));
          for (std::size_t j = 0; j < static_cast<std::size_t>(count); ++j) {
            double item = 0;
            value(p.code, item);
            if (indices) f[j] = face_index(path, static_cast<std::size_t>(i), item);
          }
          face_read = face_read || indices;
        }
        if (at != words.size())
          throw InvalidInput(path, where() + " holds " + std::to_string(words.size()) + " values, more than the " +
                                       (has_list ? std::to_string(at) : std::to_string(declared_values)) +
                                       " its header declares for a " + element);
      } else {
        const auto value = [&](PlyType type) {
          const std::size_t size = ply_type_size(type);
          const std::string_view bytes = in.take(size);
          if (bytes.size() < size)
            throw InvalidInput(path, "is truncated: it ends in " + what() + " of its " + count_text(e.count, element));
          return binary_value(bytes.data(), type, swap);
        };
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
          const PlyProperty& p = e.properties[k];
          if (p.count_type.empty()) {
            v[k] = value(p.code);
            continue;
          }
          const double count = value(p.count_code);
          if (!(count >= 0))
            throw InvalidInput(path,
                               what() + " has a list of " + std::to_string(static_cast<long long>(count)) + " items");
          const bool indices = is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
          if (indices && count != 3)
            throw_not_triangle(path, static_cast<std::size_t>(i), static_cast<std::uintmax_t>(count));
          const std::uintmax_t item_size = ply_type_size(p.code);
          if (in.regular() && count * static_cast<double>(item_size) >
                                  static_cast<double>(in.size() - std::min(in.size(), in.offset())))
            throw InvalidInput(path, what() + " has a list of " + std::to_string(static_cast<std::uintmax_t>(count)) +
                                         " items, more than the file holds");
          for (std::size_t j = 0; j < static_cast<std::size_t>(count); ++j) {
            const double item = value(p.code);
            if (indices) f[j] = face_index(path, static_cast<std::size_t>(i), item);
          }
          face_read = face_read || indices;
        }
      }
      if (is_vertex) {
        g.points.emplace_back(v[static_cast<std::size_t>(x)], v[static_cast<std::size_t>(y)],
                              v[static_cast<std::size_t>(z)]);
        if (with_normals) {
          const Vec3 n(v[static_cast<std::size_t>(nx)], v[static_cast<std::size_t>(ny)],
                       v[static_cast<std::size_t>(nz)]);
          if (!n.allFinite()) throw InvalidInput(path, what() + " has a non-finite normal (NaN or Inf)");
          // (in units of its largest component: a normal of 1e200 does not overflow to zero)
          const double m = n.cwiseAbs().maxCoeff();
          normals.push_back(m > 0 ? to_vector((n / m).normalized()) : CGAL::NULL_VECTOR);
        }
      }
      if (face_read) g.faces.push_back(f);
    }
  }
  // nothing may follow the last element but white space (a header's counts too small)
  if (!header.binary) {
    while (in.line(line)) {
      split_words(line, words);
      if (!words.empty())
        throw InvalidInput(path,
                           "line " + std::to_string(in.line_number()) +
                               " holds data after the last element its header declares (are its counts too small?)");
    }
  } else {
    if (!in.regular()) in.read_all(); // a file's size says what is left without reading it
    const std::uintmax_t left = in.size() - std::min(in.size(), in.offset());
    const std::string_view rest = in.take(static_cast<std::size_t>(std::min<std::uintmax_t>(left, 64)));
    const bool blank = left <= 64 && rest.find_first_not_of(std::string_view(" \t\r\n\0", 5)) == std::string_view::npos;
    if (left > 0 && !blank)
      throw InvalidInput(path, "holds " + std::to_string(left) +
                                   " bytes after the data its header declares (are its counts too small?)");
  }
  if (g.faces.empty() && normals.size() == g.points.size()) g.normals = std::move(normals);
  return g;
}

} // namespace ffit::detail
