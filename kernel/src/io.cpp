// Readers (CGAL's IO for PLY/OFF/OBJ/STL; our own line parser for XYZ, so a malformed line is
// reported with its number) and writers (binary PLY with double vertex properties, ASCII OFF).
#include "ffit/kernel/io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <system_error>
#include <unistd.h>

#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/IO/read_ply_points.h>
#include <CGAL/property_map.h>

#include "ffit/kernel/error.h"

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

Geometry read_xyz(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  Geometry g;
  std::string line;
  std::size_t line_number = 0;
  int columns = 0; // 3 or 6, fixed by the first data line
  while (std::getline(in, line)) {
    ++line_number;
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
      throw InvalidInput(path, where + " is malformed (expected 'x y z' or 'x y z nx ny nz')");
    }
    if (columns == 0) columns = count;
    if (count != columns)
      throw InvalidInput(path, where + " has " + std::to_string(count) + " numbers, earlier lines " +
                                   std::to_string(columns));
    for (int k = 0; k < count; ++k)
      if (!std::isfinite(v[k])) throw InvalidInput(path, where + " has a non-finite number (NaN or Inf)");
    g.points.emplace_back(v[0], v[1], v[2]);
    if (count == 6) {
      Vec3 n(v[3], v[4], v[5]);
      const double len = n.norm();
      g.normals.push_back(len > 0 ? to_vector(n / len) : CGAL::NULL_VECTOR);
    }
  }
  return g;
}

// Whether a PLY header declares vertex normals (nx ny nz) and how many faces it declares.
struct PlyHeader {
  bool has_normals = false;
  long faces = 0;
};

PlyHeader read_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  PlyHeader header;
  std::string element;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0)
    throw InvalidInput(path, "is not a PLY file (no 'ply' magic line)");
  for (int guard = 0; guard < 10000 && std::getline(in, line); ++guard) {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "end_header") return header;
    if (keyword == "element") {
      long count = 0;
      words >> element >> count;
      if (element == "face") header.faces = count;
    } else if (keyword == "property" && element == "vertex") {
      std::string type, name;
      words >> type >> name;
      if (name == "nx") header.has_normals = true;
    }
  }
  throw InvalidInput(path, "PLY header has no end_header line");
}

Geometry read_with_cgal(const std::string& path, const std::string& ending) {
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  PlyHeader header;
  if (ending == "ply") header = read_ply_header(path);
  {
    CerrCapture capture;
    bool ok = false;
    try {
      ok = CGAL::IO::read_polygon_soup(path, points, polygons, CGAL::parameters::verbose(true));
    } catch (const std::exception& e) {
      throw InvalidInput(path, std::string("cannot be parsed as ") + ending + ": " + e.what());
    }
    if (!ok) {
      const std::string detail = capture.first_line();
      throw InvalidInput(path, "cannot be parsed as " + ending +
                                   (detail.empty() ? std::string() : " (" + detail + ")"));
    }
  }
  Geometry g;
  g.points = std::move(points);
  g.faces.reserve(polygons.size());
  for (std::size_t i = 0; i < polygons.size(); ++i) {
    const auto& poly = polygons[i];
    if (poly.size() != 3)
      throw InvalidInput(path, "face " + std::to_string(i) + " has " + std::to_string(poly.size()) +
                                   " vertices; ffit reads triangle meshes only");
    Face f{};
    for (int k = 0; k < 3; ++k) {
      if (poly[k] >= g.points.size())
        throw InvalidInput(path, "face " + std::to_string(i) + " refers to vertex " +
                                     std::to_string(poly[k]) + " of " + std::to_string(g.points.size()));
      f[k] = static_cast<std::uint32_t>(poly[k]);
    }
    g.faces.push_back(f);
  }
  if (ending == "ply" && header.has_normals && g.faces.empty()) {
    using PointWithNormal = std::pair<Point, Vector>;
    std::vector<PointWithNormal> pwn;
    CerrCapture capture;
    if (CGAL::IO::read_PLY(path, std::back_inserter(pwn),
                           CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PointWithNormal>())
                               .normal_map(CGAL::Second_of_pair_property_map<PointWithNormal>())) &&
        pwn.size() == g.points.size()) {
      for (const auto& [p, n] : pwn) {
        const double len = std::sqrt(n.squared_length());
        g.normals.push_back(len > 0 && std::isfinite(len) ? n / len : CGAL::NULL_VECTOR);
      }
    }
  }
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

// A temporary file beside `path`, renamed over it on commit() and removed otherwise.
class AtomicFile {
public:
  explicit AtomicFile(std::string path)
      : path_(std::move(path)), temp_(path_ + ".tmp-" + std::to_string(::getpid())) {
    out_.open(temp_, std::ios::binary | std::ios::trunc);
    if (!out_) throw IOError(path_ + ": cannot be written");
  }
  ~AtomicFile() {
    if (!committed_) {
      out_.close();
      std::remove(temp_.c_str());
    }
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  std::ofstream& stream() { return out_; }
  void commit() {
    out_.flush();
    const bool good = static_cast<bool>(out_);
    out_.close();
    if (!good || std::rename(temp_.c_str(), path_.c_str()) != 0) {
      std::remove(temp_.c_str());
      committed_ = true;
      throw IOError(path_ + ": writing failed");
    }
    committed_ = true;
  }

private:
  std::string path_;
  std::string temp_;
  std::ofstream out_;
  bool committed_ = false;
};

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

Geometry read_geometry(const std::string& path) {
  check_readable_file(path);
  const std::string ending = file_ending(path);
  if (ending != "xyz" && ending != "ply" && ending != "off" && ending != "obj" && ending != "stl")
    throw InvalidInput(path, "unknown file ending '" + ending + "' (expected .xyz .ply .off .obj .stl)");
  check_not_empty(path);
  Geometry g = ending == "xyz" ? read_xyz(path) : read_with_cgal(path, ending);
  validate(path, g);
  return g;
}

void write_ply(const std::string& path, const Geometry& g, const ScalarProperties& properties) {
  for (const auto& [name, values] : properties)
    if (values.size() != g.points.size())
      throw InvalidArgument("property '" + name + "' has " + std::to_string(values.size()) +
                            " values for " + std::to_string(g.points.size()) + " points");
  AtomicFile file(path);
  std::ostream& out = file.stream();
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
  file.commit();
}

void write_off(const std::string& path, const Geometry& g) {
  AtomicFile file(path);
  std::ostream& out = file.stream();
  out.precision(17);
  out << "OFF\n" << g.points.size() << ' ' << g.faces.size() << " 0\n";
  for (const Point& p : g.points) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (const Face& f : g.faces) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  file.commit();
}

void write_xyz(const std::string& path, const Geometry& g) {
  AtomicFile file(path);
  std::ostream& out = file.stream();
  out.precision(17);
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    const Point& p = g.points[i];
    out << p.x() << ' ' << p.y() << ' ' << p.z();
    if (g.has_normals()) out << ' ' << g.normals[i].x() << ' ' << g.normals[i].y() << ' ' << g.normals[i].z();
    out << '\n';
  }
  file.commit();
}

void check_geometry_ending(const std::string& path) {
  const std::string ending = file_ending(path);
  if (ending != "ply" && ending != "off" && ending != "xyz")
    throw InvalidArgument(path + ": unknown output ending '" + ending + "' (expected .ply, .off or .xyz)");
}

void write_geometry(const std::string& path, const Geometry& g, const ScalarProperties& properties) {
  const std::string ending = file_ending(path);
  if (ending == "ply") return write_ply(path, g, properties);
  if (ending == "off") return write_off(path, g);
  if (ending == "xyz") return write_xyz(path, g);
  throw InvalidArgument(path + ": unknown output ending '" + ending + "' (expected .ply, .off or .xyz)");
}

void write_text_file(const std::string& path, const std::string& text) {
  AtomicFile file(path);
  file.stream() << text;
  file.commit();
}

} // namespace ffit
