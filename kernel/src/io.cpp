// Readers (our own for XYZ, PLY and OFF, so that a malformed line is reported with its number and
// malformed files cannot reach the undefined behaviour fuzzing found in CGAL 5.5's PLY and OFF
// readers; CGAL's IO for OBJ and STL) and writers (binary PLY with double vertex properties, ASCII
// OFF, XYZ), all through temporary files committed together (OutputFiles).
#include "ffit/kernel/io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <limits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <sstream>
#include <string_view>
#include <system_error>
#include <unistd.h>

#include <CGAL/IO/polygon_soup_io.h>

#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"

namespace ffit {
namespace {

namespace fs = std::filesystem;

// CGAL's readers report problems on std::cerr (and progress on std::cout). While one runs, both
// are captured so that the user sees one line from us (quoting CGAL's first error) and nothing else.
class CerrCapture {
public:
  CerrCapture() : old_(std::cerr.rdbuf(buffer_.rdbuf())), old_out_(std::cout.rdbuf(discard_.rdbuf())) {}
  ~CerrCapture() {
    std::cerr.rdbuf(old_);
    std::cout.rdbuf(old_out_);
  }
  CerrCapture(const CerrCapture&) = delete;
  CerrCapture& operator=(const CerrCapture&) = delete;
  std::string first_line() const {
    std::string text = buffer_.str();
    text.erase(0, text.find_first_not_of(" \t\r\n"));
    const std::size_t end = text.find_first_of("\r\n");
    if (end != std::string::npos) text.resize(end);
    // CGAL quotes the offending line, which may be binary garbage: keep the message printable and short
    for (char& c : text)
      if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
    if (text.size() > 100) text = text.substr(0, 97) + "...";
    return text;
  }

private:
  std::ostringstream buffer_;
  std::ostringstream discard_;
  std::streambuf* old_;
  std::streambuf* old_out_;
};

void check_readable_file(const std::string& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw InvalidInput(path, "no such file");
  if (fs::is_directory(status)) throw InvalidInput(path, "is a directory, not a file");
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw InvalidInput(path, "cannot be opened for reading");
}

void check_not_empty(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (probe.peek() == std::ifstream::traits_type::eof()) throw InvalidInput(path, "file is empty");
}

std::string upper(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return text;
}

std::uintmax_t size_of(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  return ec ? 0 : size;
}

// The first `n` bytes of a file.
std::string head_of(const std::string& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes(n, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(n));
  bytes.resize(static_cast<std::size_t>(in.gcount()));
  return bytes;
}

// What a file that one reader refused holds, judged by its first bytes ("" when nothing known).
std::string sniff_format(const std::string& path) {
  const std::string head = head_of(path, 512);
  const std::uintmax_t size = size_of(path);
  if (head.rfind("ply", 0) == 0 && head.size() > 3 && (head[3] == '\n' || head[3] == '\r')) return "ply";
  const std::size_t first = head.find_first_not_of(" \t\r\n");
  if (first != std::string::npos) {
    const std::string word = head.substr(first, head.find_first_of(" \t\r\n", first) - first);
    if (word.size() >= 3 && word.size() <= 6 && word.compare(word.size() - 3, 3, "OFF") == 0) return "off";
    if (word == "solid" && head.find("facet") != std::string::npos) return "stl";
  }
  if (size >= 84 && head.size() >= 84) {
    std::uint32_t triangles = 0;
    std::memcpy(&triangles, head.data() + 80, 4);
    if (84 + 50ull * triangles == size) return "stl";
  }
  return {};
}

// "a PLY file", "an OFF file", ...
std::string holds_text(const std::string& format) {
  return std::string(format == "ply" ? "a " : "an ") + upper(format) + " file";
}

// Refuses a file whose content is another format than its ending says, when it is.
void check_not_other_format(const std::string& path, const std::string& ending) {
  const std::string holds = sniff_format(path);
  if (!holds.empty() && holds != ending)
    throw InvalidInput(path, "holds " + holds_text(holds) + ", not " + upper(ending) + " (its ending says ." + ending +
                                 "; rename it to ." + holds + ")");
}

bool parse_double(const char*& cursor, const char* end, double& value) {
  while (cursor < end && (*cursor == ' ' || *cursor == '\t' || *cursor == ',')) ++cursor;
  if (cursor == end) return false;
  // std::from_chars does not take a leading '+'.
  const char* start = (*cursor == '+') ? cursor + 1 : cursor;
  const auto [next, ec] = std::from_chars(start, end, value);
  if (ec == std::errc::result_out_of_range) {
    value = std::numeric_limits<double>::infinity();
  } else if (ec != std::errc()) {
    return false;
  }
  cursor = next;
  return true;
}

Geometry read_xyz(const std::string& path, const ReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  Geometry g;
  std::string line;
  std::size_t line_number = 0;
  int columns = 0; // 3 or 6, fixed by the first data line
  while (std::getline(in, line)) {
    ++line_number;
    if ((line_number & 0xffff) == 0) throw_if_stop_requested();
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    double v[7];
    int count = 0;
    const char* cursor = line.data() + first;
    const char* end = line.data() + line.size();
    while (count < 7 && parse_double(cursor, end, v[count])) ++count;
    while (cursor < end && (*cursor == ' ' || *cursor == '\t')) ++cursor;
    const std::string where = "line " + std::to_string(line_number);
    if (cursor != end || (count != 3 && count != 6)) {
      // A lone integer on the first line is the optional point count of some XYZ writers.
      if (g.points.empty() && count == 1 && cursor == end) continue;
      if (g.points.empty()) check_not_other_format(path, "xyz");
      throw InvalidInput(path, where + " is malformed (expected 'x y z' or 'x y z nx ny nz')");
    }
    if (columns == 0) columns = count;
    if (count != columns)
      throw InvalidInput(path, where + " has " + std::to_string(count) + " numbers, earlier lines " +
                                   std::to_string(columns));
    for (int k = 0; k < count; ++k)
      if (!std::isfinite(v[k])) throw InvalidInput(path, where + " has a non-finite number (NaN or Inf)");
    if (g.points.size() == options.max_points)
      throw InvalidInput(path, "holds more than the limit of " + std::to_string(options.max_points) + " points (--max-points)");
    g.points.emplace_back(v[0], v[1], v[2]);
    if (count == 6) {
      Vec3 n(v[3], v[4], v[5]);
      const double len = n.norm();
      g.normals.push_back(len > 0 ? to_vector(n / len) : CGAL::NULL_VECTOR);
    }
  }
  return g;
}

// "1 face", "2 faces", "1 vertex", "3 vertices"
std::string count_text(std::uintmax_t n, const std::string& what) {
  if (n == 1) return "1 " + what;
  return std::to_string(n) + " " + (what == "vertex" ? std::string("vertices") : what + "s");
}

// A mesh has about twice as many faces as vertices: four times the point limit is refused.
void check_face_limit(const std::string& path, std::uintmax_t faces, const ReadOptions& options) {
  if (faces / 4 > options.max_points)
    throw InvalidInput(path, "declares " + count_text(faces, "face") + ", more than four times the limit of " +
                                 std::to_string(options.max_points) + " points (--max-points)");
}

// `what` says how the count is known: "declares 5 vertices", "holds 7 points", ...
void check_point_limit(const std::string& path, std::uintmax_t points, const ReadOptions& options, const std::string& what) {
  if (points > options.max_points)
    throw InvalidInput(path, what + ", more than the limit of " +
                                 std::to_string(options.max_points) + " points (--max-points)");
}

[[noreturn]] void throw_not_triangle(const std::string& path, std::size_t face, double corners) {
  throw InvalidInput(path, "face " + std::to_string(face) + " has " + std::to_string(static_cast<long long>(corners)) +
                               " vertices; ffit reads triangle meshes only");
}

// A face's vertex index as a Face holds it (below 2^32, beyond any input the point limit lets in).
std::uint32_t face_index(const std::string& path, std::size_t face, double index) {
  if (!(index >= 0) || index != std::floor(index))
    throw InvalidInput(path, "face " + std::to_string(face) + " has a vertex index that is not a whole number >= 0");
  if (index > static_cast<double>(std::numeric_limits<std::uint32_t>::max() - 1))
    throw InvalidInput(path, "face " + std::to_string(face) + " refers to vertex " + std::to_string(static_cast<long long>(std::min(index, 9e18))) +
                                 ", beyond the " + std::to_string(max_points_limit) + " points ffit reads at most");
  return static_cast<std::uint32_t>(index);
}

// What a PLY header declares: the format, the elements with their properties, and the least
// number of bytes their data takes.
struct PlyProperty {
  std::string name;
  std::string type;       // of the value, or of a list's items
  std::string count_type; // a list's count; empty for a single value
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

std::uintmax_t ply_type_size(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" || type == "float32") return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

PlyHeader read_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  PlyHeader header;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) {
    check_not_other_format(path, "ply");
    throw InvalidInput(path, "is not a PLY file (no 'ply' magic line)");
  }
  const auto bad = [&](const std::string& what) { throw InvalidInput(path, "PLY header: " + what); };
  const auto shown = [](std::string text) {
    text = text.substr(0, 40);
    for (char& c : text)
      if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
    return text;
  };
  bool has_format = false;
  for (int guard = 0; guard < 10000 && std::getline(in, line); ++guard) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "end_header") {
      if (!has_format) bad("no format line");
      // each element takes at least its fixed-size properties (binary) or a character and a
      // separator per property (ASCII; the last value may end the file without one)
      for (const PlyElement& e : header.elements) {
        if (e.count > 0 && e.properties.empty()) bad("element '" + shown(e.name) + "' has no properties");
        std::uintmax_t bytes = 0;
        for (const PlyProperty& p : e.properties) bytes += header.binary ? ply_type_size(p.count_type.empty() ? p.type : p.count_type) : 2;
        // saturating at 2^62, far beyond any file: no sum of elements can wrap around
        constexpr std::uintmax_t most = std::uintmax_t{1} << 62;
        if (bytes > 0 && e.count > (most - header.min_data_bytes) / bytes)
          header.min_data_bytes = most;
        else
          header.min_data_bytes += e.count * bytes;
      }
      if (!header.binary && header.min_data_bytes > 0) --header.min_data_bytes;
      header.header_bytes = static_cast<std::uintmax_t>(in.tellg());
      return header;
    }
    if (keyword == "format") {
      std::string format;
      words >> format;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        bad("unknown format '" + shown(format) + "'");
      header.binary = format != "ascii";
      header.big_endian = format == "binary_big_endian";
      has_format = true;
    } else if (keyword == "element") {
      PlyElement e;
      std::string number;
      words >> e.name >> number;
      const bool digits = !number.empty() && number.size() <= 18 && number.find_first_not_of("0123456789") == std::string::npos;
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
      words >> p.type;
      if (p.type == "list") {
        words >> p.count_type >> p.type;
        if (ply_type_size(p.count_type) == 0 || ply_type_size(p.type) == 0) bad("a list property has an unknown type");
        if (p.count_type == "float" || p.count_type == "float32" || p.count_type == "double" || p.count_type == "float64")
          bad("a list's count has a floating-point type");
      } else if (ply_type_size(p.type) == 0) {
        words >> p.name;
        bad("property '" + shown(p.name) + "' has an unknown type '" + shown(p.type) + "'");
      }
      words >> p.name;
      if (p.name.empty()) bad("a property has no name");
      header.elements.back().properties.push_back(p);
    } else if (keyword != "comment" && keyword != "obj_info" && !keyword.empty()) {
      bad("unknown keyword '" + shown(keyword) + "'");
    }
  }
  throw InvalidInput(path, "PLY header has no end_header line");
}

// The data of a PLY file after its header, value by value: ASCII words, or binary values of the
// header's types in its byte order.
class PlyValues {
public:
  PlyValues(std::string data, bool binary, bool big_endian) : data_(std::move(data)), binary_(binary), big_endian_(big_endian) {}
  // false at the end of the data or at a word that is not a number
  bool next(const std::string& type, double& value) {
    if (!binary_) {
      while (at_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[at_]))) ++at_;
      if (at_ == data_.size()) return false;
      const char* cursor = data_.data() + at_;
      const char* end = data_.data() + data_.size();
      if (!parse_double(cursor, end, value)) return false;
      at_ = static_cast<std::size_t>(cursor - data_.data());
      return at_ == data_.size() || std::isspace(static_cast<unsigned char>(data_[at_]));
    }
    const std::size_t size = static_cast<std::size_t>(ply_type_size(type));
    if (data_.size() - at_ < size) return false;
    unsigned char bytes[8];
    std::memcpy(bytes, data_.data() + at_, size);
    at_ += size;
    const bool swap = big_endian_ != (__BYTE_ORDER__ == __ORDER_BIG_ENDIAN__);
    if (swap) std::reverse(bytes, bytes + size);
    const auto as = [&](auto v) {
      std::memcpy(&v, bytes, sizeof v);
      return static_cast<double>(v);
    };
    if (type == "char" || type == "int8") value = as(std::int8_t{});
    else if (type == "uchar" || type == "uint8") value = as(std::uint8_t{});
    else if (type == "short" || type == "int16") value = as(std::int16_t{});
    else if (type == "ushort" || type == "uint16") value = as(std::uint16_t{});
    else if (type == "int" || type == "int32") value = as(std::int32_t{});
    else if (type == "uint" || type == "uint32") value = as(std::uint32_t{});
    else if (type == "float" || type == "float32") value = as(float{});
    else value = as(double{});
    return true;
  }
  std::size_t left() const { return data_.size() - at_; }

private:
  std::string data_;
  std::size_t at_ = 0;
  bool binary_, big_endian_;
};

// PLY, ASCII or binary of either byte order: x, y, z (and nx, ny, nz) of the vertices, of any
// numeric type, and the faces' vertex_indices (or vertex_index) lists; other elements and
// properties are read past. Our own reader: CGAL 5.5's dereferences a failed cast when a
// coordinate has an integer type, and reads past a property declared before any element (both
// found by fuzzing).
void read_ply(const std::string& path, const PlyHeader& header, std::vector<Point>& points, std::vector<Vector>& normals,
              std::vector<Face>& faces) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(header.header_bytes));
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  PlyValues values(std::move(data), header.binary, header.big_endian);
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
    if (is_vertex) points.reserve(static_cast<std::size_t>(e.count)), normals.reserve(with_normals ? static_cast<std::size_t>(e.count) : 0);
    std::vector<double> v(e.properties.size());
    for (std::uintmax_t i = 0; i < e.count; ++i) {
      if ((i & 0xffff) == 0) throw_if_stop_requested();
      const std::string where = e.name.substr(0, 40) + " " + std::to_string(i);
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        const auto value = [&](const std::string& type, double& out) {
          if (values.next(type, out)) return;
          if (values.left() == 0) throw InvalidInput(path, "is truncated: it ends in " + where + " of " + std::to_string(e.count));
          throw InvalidInput(path, where + " has a value that is not a number");
        };
        if (p.count_type.empty()) {
          value(p.type, v[k]);
          continue;
        }
        double count = 0;
        value(p.count_type, count);
        if (!(count >= 0) || count != std::floor(count) || count > static_cast<double>(values.left()))
          throw InvalidInput(path, where + " has a list of " + std::to_string(count) + " items, not a count the file can hold");
        const bool indices = is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
        if (indices && count != 3) throw_not_triangle(path, static_cast<std::size_t>(i), count);
        Face f{};
        for (std::size_t j = 0; j < static_cast<std::size_t>(count); ++j) {
          double item = 0;
          value(p.type, item);
          if (indices) f[j] = face_index(path, static_cast<std::size_t>(i), item);
        }
        if (indices) faces.push_back(f);
      }
      if (is_vertex) {
        points.emplace_back(v[static_cast<std::size_t>(x)], v[static_cast<std::size_t>(y)], v[static_cast<std::size_t>(z)]);
        if (with_normals) {
          const Vector n(v[static_cast<std::size_t>(nx)], v[static_cast<std::size_t>(ny)], v[static_cast<std::size_t>(nz)]);
          const double len = std::sqrt(n.squared_length());
          normals.push_back(len > 0 && std::isfinite(len) ? n / len : CGAL::NULL_VECTOR);
        }
      }
    }
  }
}

// Checks what a PLY header declares against the point limit and the file's size.
void check_ply_sizes(const std::string& path, const PlyHeader& h, const ReadOptions& options) {
  check_point_limit(path, h.vertices, options, "declares " + count_text(h.vertices, "vertex"));
  check_face_limit(path, h.faces, options);
  const std::uintmax_t size = size_of(path);
  const std::uintmax_t data = size - std::min(size, h.header_bytes);
  if (data < h.min_data_bytes)
    throw InvalidInput(path, "is truncated: its header declares " + count_text(h.vertices, "vertex") + " and " +
                                 count_text(h.faces, "face") + ", at least " + std::to_string(h.min_data_bytes) +
                                 " bytes of data, but " + std::to_string(data) + " follow the header");
}

// Checks the counts an OFF header declares against the point limit and the file's size.
void check_off_counts(const std::string& path, std::uintmax_t vertices, std::uintmax_t faces, const ReadOptions& options) {
  check_point_limit(path, vertices, options, "declares " + count_text(vertices, "vertex"));
  check_face_limit(path, faces, options);
  // a vertex takes at least "0 0 0\n", a face "3 0 1 2\n"; the last line may lack its newline
  const std::uintmax_t size = size_of(path);
  if (vertices * 6 + faces * 8 > size + 1)
    throw InvalidInput(path, "is truncated: its header declares " + count_text(vertices, "vertex") + " and " +
                                 count_text(faces, "face") + ", more than its " + std::to_string(size) + " bytes hold");
}

// For the files CGAL reads (STL, OBJ): checks what the header declares (or the vertex lines
// count) against the file's size and the point limit, before CGAL allocates for it. Our PLY and
// OFF readers check their own headers (check_ply_sizes, check_off_counts).
void check_declared_sizes(const std::string& path, const std::string& ending, const ReadOptions& options) {
  const std::uintmax_t size = size_of(path);
  if (ending == "stl") {
    check_not_other_format(path, "stl"); // an OFF or PLY named .stl would read as a binary STL's header
    const std::string head = head_of(path, 84);
    const bool ascii = head.rfind("solid", 0) == 0 && head.find('\0') == std::string::npos;
    if (ascii) {
      if (size / 28 > options.max_points) { // a facet's vertex takes at least 28 bytes (86 a facet): count them
        std::ifstream in(path, std::ios::binary);
        std::string word;
        std::uintmax_t vertices = 0;
        while (in >> word) vertices += word == "vertex";
        check_point_limit(path, vertices, options, "holds " + count_text(vertices, "vertex"));
      }
      return;
    }
    if (head.size() < 84)
      throw InvalidInput(path, "is truncated: a binary STL file has an 84-byte header, this one has " + std::to_string(head.size()) + " bytes");
    std::uint32_t triangles = 0;
    std::memcpy(&triangles, head.data() + 80, 4); // little-endian, as the format is
    check_point_limit(path, 3ull * triangles, options, "declares " + count_text(triangles, "triangle"));
    const std::uintmax_t need = 84 + 50ull * triangles;
    if (size < need)
      throw InvalidInput(path, "is truncated: its header declares " + count_text(triangles, "triangle") + " (" +
                                   std::to_string(need) + " bytes), the file has " + std::to_string(size));
  } else if (ending == "obj") {
    if (size / 8 > options.max_points) { // a vertex line takes at least "v 0 0 0\n": count them
      std::ifstream in(path, std::ios::binary);
      std::string line;
      std::uintmax_t vertices = 0;
      while (std::getline(in, line))
        if (line.size() > 1 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) ++vertices;
      check_point_limit(path, vertices, options, "holds " + count_text(vertices, "vertex"));
    }
  }
}

// Geomview's OFF (ASCII), line by line: a header keyword ([ST][C][N]OFF), the counts, one vertex
// a line (x y z, then colours or normals, ignored), one face a line (k, then k indices, then an
// optional colour). Our own parser: CGAL 5.5's scanner converts a face's vertex count to an
// unsigned integer unchecked, undefined behaviour that fuzzing found on malformed files.
void read_off(const std::string& path, const ReadOptions& options, std::vector<Point>& points, std::vector<Face>& triangles) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::size_t line_number = 0;
  std::vector<std::string_view> words;
  // the next line with something on it, split into words (comments dropped); false at the end
  const auto next_line = [&]() {
    while (std::getline(in, line)) {
      ++line_number;
      if ((line_number & 0xffff) == 0) throw_if_stop_requested();
      const std::size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      words.clear();
      std::size_t at = 0;
      while ((at = line.find_first_not_of(" \t\r", at)) != std::string::npos) {
        const std::size_t end = std::min(line.find_first_of(" \t\r", at), line.size());
        words.emplace_back(line.data() + at, end - at);
        at = end;
      }
      if (!words.empty()) return true;
    }
    return false;
  };
  const auto where = [&] { return "line " + std::to_string(line_number); };
  const auto integer = [&](std::string_view word, long long& value) {
    const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    return ec == std::errc() && end == word.data() + word.size();
  };
  if (!next_line()) throw InvalidInput(path, "holds no points");
  const std::string_view magic = words[0];
  const bool has_magic = magic.size() >= 3 && magic.size() <= 7 && magic.substr(magic.size() - 3) == "OFF" &&
                         magic.substr(0, magic.size() - 3).find_first_not_of("STCN4n") == std::string_view::npos;
  if (!has_magic) {
    check_not_other_format(path, "off");
    throw InvalidInput(path, "has no OFF header (its first line should be 'OFF')");
  }
  if (magic.find_first_of("4n") != std::string_view::npos)
    throw InvalidInput(path, "is a " + std::string(magic) + " file (not three-dimensional); ffit reads OFF of points in 3-D");
  std::size_t first_count = 1;
  if (words.size() > 1 && words[1] == "BINARY") throw InvalidInput(path, "is a binary OFF file; ffit reads ASCII OFF");
  if (words.size() == 1) {
    if (!next_line()) throw InvalidInput(path, "holds no points");
    first_count = 0;
  }
  long long counts[2] = {0, 0};
  if (words.size() < first_count + 2 || !integer(words[first_count], counts[0]) || !integer(words[first_count + 1], counts[1]) ||
      counts[0] < 0 || counts[1] < 0)
    throw InvalidInput(path, where() + " should give the counts of vertices and faces");
  const auto vertices = static_cast<std::size_t>(counts[0]), faces = static_cast<std::size_t>(counts[1]);
  check_off_counts(path, vertices, faces, options); // before anything is allocated for them
  points.reserve(std::min<std::size_t>(vertices, 1u << 20));
  for (std::size_t i = 0; i < vertices; ++i) {
    if (!next_line())
      throw InvalidInput(path, "is truncated: it ends after " + std::to_string(i) + " of its " + std::to_string(vertices) + " vertices");
    double v[3];
    for (int k = 0; k < 3; ++k) {
      const char* cursor = k < static_cast<int>(words.size()) ? words[k].data() : nullptr;
      if (!cursor || !parse_double(cursor, words[k].data() + words[k].size(), v[k]) || cursor != words[k].data() + words[k].size())
        throw InvalidInput(path, where() + " should hold vertex " + std::to_string(i) + " as 'x y z'");
    }
    points.emplace_back(v[0], v[1], v[2]);
  }
  triangles.reserve(std::min<std::size_t>(faces, 1u << 20));
  for (std::size_t i = 0; i < faces; ++i) {
    if (!next_line())
      throw InvalidInput(path, "is truncated: it ends after " + std::to_string(i) + " of its " + std::to_string(faces) + " faces");
    long long k = 0;
    if (!integer(words[0], k) || k < 0 || static_cast<std::size_t>(k) >= words.size())
      throw InvalidInput(path, where() + " should hold face " + std::to_string(i) + " as 'k i1 ... ik'");
    if (k != 3) throw_not_triangle(path, i, static_cast<double>(k));
    Face f{};
    for (std::size_t j = 0; j < 3; ++j) {
      long long index = 0;
      if (!integer(words[j + 1], index))
        throw InvalidInput(path, where() + ": face " + std::to_string(i) + " has a vertex index that is not a whole number >= 0");
      f[j] = face_index(path, i, static_cast<double>(index));
    }
    triangles.push_back(f);
  }
}

Geometry read_polygons(const std::string& path, const std::string& ending, const ReadOptions& options) {
  std::vector<Point> points;
  std::vector<Face> faces;
  check_declared_sizes(path, ending, options);
  std::vector<Vector> normals;
  if (ending == "ply") {
    const PlyHeader header = read_ply_header(path);
    check_ply_sizes(path, header, options);
    read_ply(path, header, points, normals, faces);
  } else if (ending == "off") {
    read_off(path, options, points, faces);
  } else {
    std::vector<std::vector<std::size_t>> polygons;
    CerrCapture capture;
    bool ok = false;
    try {
      ok = CGAL::IO::read_polygon_soup(path, points, polygons, CGAL::parameters::verbose(true));
    } catch (const std::exception& e) {
      std::string what = e.what(); // CGAL's assertion messages span lines
      for (char& c : what)
        if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = ' ';
      throw InvalidInput(path, "cannot be parsed as " + ending + ": " + what.substr(0, 160));
    }
    if (!ok) {
      check_not_other_format(path, ending);
      const std::string detail = capture.first_line();
      throw InvalidInput(path, "cannot be parsed as " + ending +
                                   (detail.empty() ? std::string() : " (" + detail + ")"));
    }
    faces.reserve(polygons.size());
    for (std::size_t i = 0; i < polygons.size(); ++i) {
      const auto& poly = polygons[i];
      if (poly.size() != 3) throw_not_triangle(path, i, static_cast<double>(poly.size()));
      faces.push_back({face_index(path, i, static_cast<double>(poly[0])), face_index(path, i, static_cast<double>(poly[1])),
                       face_index(path, i, static_cast<double>(poly[2]))});
    }
  }
  check_point_limit(path, points.size(), options, "holds " + count_text(points.size(), "point"));
  Geometry g;
  g.points = std::move(points);
  g.faces = std::move(faces);
  for (std::size_t i = 0; i < g.faces.size(); ++i)
    for (std::uint32_t v : g.faces[i])
      if (v >= g.points.size())
        throw InvalidInput(path, "face " + std::to_string(i) + " refers to vertex " + std::to_string(v) + " of " +
                                     std::to_string(g.points.size()));
  if (g.faces.empty() && normals.size() == g.points.size()) g.normals = std::move(normals);
  return g;
}

void validate(const std::string& path, Geometry& g) {
  if (g.points.empty()) throw InvalidInput(path, "holds no points");
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    const Point& p = g.points[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw InvalidInput(path, "point " + std::to_string(i) + " has a non-finite coordinate (NaN or Inf)");
  }
  if (g.is_mesh()) {
    // Meshes carry the orientation of their faces; file normals of a mesh are not trusted.
    g.normals = vertex_normals(g.points, g.faces);
  }
}

template <class T>
void put(std::ostream& out, T value) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(&value), sizeof value);
}

} // namespace

std::string file_ending(const std::string& path) {
  const std::string name = fs::path(path).filename().string();
  const std::size_t dot = name.find_last_of('.');
  if (dot == std::string::npos || dot == 0) return {};
  std::string ending = name.substr(dot + 1);
  std::transform(ending.begin(), ending.end(), ending.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ending;
}

Geometry read_geometry(const std::string& path, const ReadOptions& options) {
  check_readable_file(path);
  const std::string ending = file_ending(path);
  if (ending != "xyz" && ending != "ply" && ending != "off" && ending != "obj" && ending != "stl")
    throw InvalidInput(path, "unknown file ending '" + ending + "' (expected .xyz .ply .off .obj .stl)");
  check_not_empty(path);
  Geometry g = ending == "xyz" ? read_xyz(path, options) : read_polygons(path, ending, options);
  validate(path, g);
  return g;
}

struct OutputFiles::Impl {
  struct File {
    std::string path, temp;
    std::ofstream out;
  };
  std::vector<std::unique_ptr<File>> files;
  bool committed = false;
};

OutputFiles::OutputFiles() : impl_(std::make_unique<Impl>()) {}

OutputFiles::~OutputFiles() {
  if (impl_->committed) return;
  for (auto& f : impl_->files) {
    f->out.close();
    std::remove(f->temp.c_str());
  }
}

std::ostream& OutputFiles::add(const std::string& path) {
  auto f = std::make_unique<Impl::File>();
  f->path = path;
  f->temp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(impl_->files.size());
  f->out.open(f->temp, std::ios::binary | std::ios::trunc);
  if (!f->out) throw IOError(path + ": cannot be written (" + std::strerror(errno) + ")");
  impl_->files.push_back(std::move(f));
  return impl_->files.back()->out;
}

void OutputFiles::commit() {
  for (auto& f : impl_->files) {
    f->out.flush();
    const bool good = static_cast<bool>(f->out);
    f->out.close();
    if (!good) throw IOError(f->path + ": writing failed");
  }
  throw_if_stop_requested(); // the last moment to stop: after it, every target is replaced
  impl_->committed = true;
  for (auto& f : impl_->files)
    if (std::rename(f->temp.c_str(), f->path.c_str()) != 0) {
      // the files renamed before this one stay renamed: a rename fails only on a folder that
      // changed under the run (CLI checks the folders before any work)
      const std::string reason = std::strerror(errno);
      for (auto& g : impl_->files) std::remove(g->temp.c_str());
      throw IOError(f->path + ": writing failed (" + reason + ")");
    }
}

namespace {

void write_ply(std::ostream& out, const Geometry& g, const ScalarProperties& properties) {
  for (const auto& [name, values] : properties)
    if (values.size() != g.points.size())
      throw InvalidArgument("property '" + name + "' has " + std::to_string(values.size()) +
                            " values for " + std::to_string(g.points.size()) + " points");
  out << "ply\nformat binary_little_endian 1.0\ncomment written by ffit\n";
  out << "element vertex " << g.points.size() << "\n";
  out << "property double x\nproperty double y\nproperty double z\n";
  if (g.has_normals()) out << "property double nx\nproperty double ny\nproperty double nz\n";
  for (const auto& entry : properties) out << "property double " << entry.first << "\n";
  out << "element face " << g.faces.size() << "\nproperty list uchar int vertex_indices\n";
  out << "end_header\n";
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    put(out, g.points[i].x()), put(out, g.points[i].y()), put(out, g.points[i].z());
    if (g.has_normals()) put(out, g.normals[i].x()), put(out, g.normals[i].y()), put(out, g.normals[i].z());
    for (const auto& entry : properties) put(out, entry.second[i]);
  }
  for (const Face& f : g.faces) {
    put(out, static_cast<unsigned char>(3));
    for (std::uint32_t v : f) put(out, static_cast<std::int32_t>(v));
  }
}

void write_off(std::ostream& out, const Geometry& g) {
  out.precision(17);
  out << "OFF\n" << g.points.size() << ' ' << g.faces.size() << " 0\n";
  for (const Point& p : g.points) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (const Face& f : g.faces) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
}

void write_xyz(std::ostream& out, const Geometry& g) {
  out.precision(17);
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    const Point& p = g.points[i];
    out << p.x() << ' ' << p.y() << ' ' << p.z();
    if (g.has_normals()) out << ' ' << g.normals[i].x() << ' ' << g.normals[i].y() << ' ' << g.normals[i].z();
    out << '\n';
  }
}

} // namespace

void write_ply(const std::string& path, const Geometry& g, const ScalarProperties& properties) {
  OutputFiles outputs;
  write_ply(outputs.add(path), g, properties);
  outputs.commit();
}

void write_off(const std::string& path, const Geometry& g) {
  OutputFiles outputs;
  write_off(outputs.add(path), g);
  outputs.commit();
}

void write_xyz(const std::string& path, const Geometry& g) {
  OutputFiles outputs;
  write_xyz(outputs.add(path), g);
  outputs.commit();
}

void check_geometry_ending(const std::string& path) {
  const std::string ending = file_ending(path);
  if (ending != "ply" && ending != "off" && ending != "xyz")
    throw InvalidArgument(path + ": unknown output ending '" + ending + "' (expected .ply, .off or .xyz)");
}

void write_geometry(OutputFiles& outputs, const std::string& path, const Geometry& g, const ScalarProperties& properties) {
  check_geometry_ending(path);
  const std::string ending = file_ending(path);
  std::ostream& out = outputs.add(path);
  if (ending == "ply") return write_ply(out, g, properties);
  if (ending == "off") return write_off(out, g);
  write_xyz(out, g);
}

void write_geometry(const std::string& path, const Geometry& g, const ScalarProperties& properties) {
  OutputFiles outputs;
  write_geometry(outputs, path, g, properties);
  outputs.commit();
}

void write_text_file(OutputFiles& outputs, const std::string& path, const std::string& text) {
  outputs.add(path) << text;
}

void write_text_file(const std::string& path, const std::string& text) {
  OutputFiles outputs;
  write_text_file(outputs, path, text);
  outputs.commit();
}

} // namespace ffit
