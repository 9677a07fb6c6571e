// Writers: binary PLY with double (and integer) vertex properties, ASCII OFF and XYZ (17 significant digits),
// each into a batch of outputs (OutputFiles) or on its own.
#include "ffit/kernel/io.h"

#include <ostream>
#include <string>
#include <type_traits>

#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"

namespace ffit {
namespace {

template <class T>
void put(std::ostream& out, T value) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(&value), sizeof value);
}

void write_ply(std::ostream& out, const Geometry& g, const ScalarProperties& properties,
               const IntegerProperties& integers = {}) {
  for (const auto& [name, values] : properties)
    if (values.size() != g.points.size())
      throw InvalidArgument("property '" + name + "' has " + std::to_string(values.size()) + " values for " +
                            std::to_string(g.points.size()) + " points");
  for (const auto& [name, values] : integers)
    if (values.size() != g.points.size())
      throw InvalidArgument("property '" + name + "' has " + std::to_string(values.size()) + " values for " +
                            std::to_string(g.points.size()) + " points");
  out << "ply\nformat binary_little_endian 1.0\ncomment written by ffit\n";
  out << "element vertex " << g.points.size() << "\n";
  out << "property double x\nproperty double y\nproperty double z\n";
  if (g.has_normals()) out << "property double nx\nproperty double ny\nproperty double nz\n";
  for (const auto& entry : properties) out << "property double " << entry.first << "\n";
  for (const auto& entry : integers) out << "property int " << entry.first << "\n";
  out << "element face " << g.faces.size() << "\nproperty list uchar int vertex_indices\n";
  out << "end_header\n";
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    if ((i & 0xffff) == 0) throw_if_stop_requested();
    put(out, g.points[i].x()), put(out, g.points[i].y()), put(out, g.points[i].z());
    if (g.has_normals()) put(out, g.normals[i].x()), put(out, g.normals[i].y()), put(out, g.normals[i].z());
    for (const auto& entry : properties) put(out, entry.second[i]);
    for (const auto& entry : integers) put(out, static_cast<std::int32_t>(entry.second[i]));
  }
  for (const Face& f : g.faces) {
    put(out, static_cast<unsigned char>(3));
    for (std::uint32_t v : f) put(out, static_cast<std::int32_t>(v));
  }
}

void write_off(std::ostream& out, const Geometry& g) {
  out.precision(17);
  out << "OFF\n" << g.points.size() << ' ' << g.faces.size() << " 0\n";
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    if ((i & 0xffff) == 0) throw_if_stop_requested();
    out << g.points[i].x() << ' ' << g.points[i].y() << ' ' << g.points[i].z() << '\n';
  }
  for (std::size_t i = 0; i < g.faces.size(); ++i) {
    if ((i & 0xffff) == 0) throw_if_stop_requested();
    out << "3 " << g.faces[i][0] << ' ' << g.faces[i][1] << ' ' << g.faces[i][2] << '\n';
  }
}

void write_xyz(std::ostream& out, const Geometry& g) {
  out.precision(17);
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    if ((i & 0xffff) == 0) throw_if_stop_requested();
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

std::string geometry_format(const std::string& path) {
  const std::string ending = file_ending(path);
  if (ending == "ply" || ending == "off" || ending == "xyz") return ending;
  // a device, a pipe or a descriptor (standard output) without an ending gets binary PLY
  if (ending.empty() || path == "-") {
    bool special = path == "-";
    try {
      special = special || resolve_output(path).kind != OutputTarget::Kind::file;
    } catch (const InvalidArgument&) {
    }
    if (special) return "ply";
  }
  throw InvalidArgument(path + ": unknown output ending '" + ending + "' (expected .ply, .off or .xyz)");
}

void check_geometry_ending(const std::string& path) { geometry_format(path); }

void write_geometry(OutputFiles& outputs, const std::string& path, const Geometry& g,
                    const ScalarProperties& properties) {
  const std::string format = geometry_format(path);
  std::ostream& out = outputs.add(path);
  if (format == "ply") return write_ply(out, g, properties);
  if (format == "off") return write_off(out, g);
  write_xyz(out, g);
}

void write_geometry(OutputFiles& outputs, const std::string& path, const Geometry& g,
                    const ScalarProperties& properties, const IntegerProperties& integers) {
  if (geometry_format(path) != "ply")
    throw InvalidArgument(path + ": integer properties are written to PLY alone (expected the ending .ply)");
  write_ply(outputs.add(path), g, properties, integers);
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
