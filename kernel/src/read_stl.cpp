// STL, binary (an 80-byte header, a triangle count, 50 bytes a triangle: the file's size must be
// what the count says) or ASCII (`solid`, facets of three `vertex` lines, `endsolid`, checked
// keyword by keyword). Corners at the same position are merged into one vertex, so that the
// triangles share vertices as a mesh does, and the point limit counts those vertices.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <unordered_map>

#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"
#include "input.h"

namespace ffit::detail {
namespace {

struct CornerKey {
  double x, y, z;
  bool operator==(const CornerKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CornerHash {
  std::size_t operator()(const CornerKey& k) const {
    std::uint64_t h = 1469598103934665603ull;
    for (double v : {k.x, k.y, k.z}) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
      h ^= h >> 29;
    }
    return static_cast<std::size_t>(h);
  }
};

// The triangles read so far, their corners merged by position.
class Corners {
 public:
  Corners(const std::string& path, const ReadOptions& options) : path_(path), options_(options) {}
  std::uint32_t add(double x, double y, double z, std::size_t facet) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      throw InvalidInput(path_, "facet " + std::to_string(facet) + " has a non-finite coordinate (NaN or Inf)");
    const CornerKey key{x + 0.0, y + 0.0, z + 0.0}; // -0 and 0 are one position
    const auto [it, added] = index_.emplace(key, static_cast<std::uint32_t>(g.points.size()));
    if (added) {
      if (g.points.size() == options_.max_points)
        throw InvalidInput(path_, "holds more than the limit of " + std::to_string(options_.max_points) + " points (" +
                                      options_.limit_name + ")");
      g.points.emplace_back(x, y, z);
    }
    return it->second;
  }
  void face(const Face& f) {
    if (g.faces.size() / 4 >= options_.max_points)
      throw InvalidInput(path_, "holds more than " + count_text(4 * options_.max_points, "triangle") +
                                    ", four times the limit of " + std::to_string(options_.max_points) + " points (" +
                                    options_.limit_name + ")");
    g.faces.push_back(f);
  }
  Geometry g;

 private:
  const std::string& path_;
  const ReadOptions& options_;
  std::unordered_map<CornerKey, std::uint32_t, CornerHash> index_;
};

std::string lower(std::string_view w) {
  std::string s(w);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

Geometry read_ascii(Input& in, const ReadOptions& options) {
  const std::string& path = in.path();
  in.skip_bom();
  Corners corners(path, options);
  std::vector<std::string_view> words;
  std::size_t at = 0;
  std::string_view line;
  // the next word, across lines; false at the end
  const auto next = [&](std::string_view& w) {
    while (at == words.size()) {
      if (!in.line(line)) return false;
      split_words(line, words);
      at = 0;
    }
    w = words[at++];
    return true;
  };
  const auto where = [&] { return "line " + std::to_string(in.line_number()); };
  const auto expect = [&](const char* keyword, std::size_t facet) {
    std::string_view w;
    if (!next(w)) throw InvalidInput(path, "is truncated: it ends inside facet " + std::to_string(facet));
    if (lower(w) != keyword)
      throw InvalidInput(path, where() + " should hold '" + keyword + "' in facet " + std::to_string(facet) +
                                   ", not '" + shown(w) + "'");
  };
  const auto number = [&](std::size_t facet, bool finite) {
    std::string_view w;
    if (!next(w)) throw InvalidInput(path, "is truncated: it ends inside facet " + std::to_string(facet));
    double v = 0;
    const NumberStatus status = parse_number(w, v);
    if (status == NumberStatus::ok || (status == NumberStatus::non_finite && !finite)) return v;
    if (status == NumberStatus::non_finite)
      throw InvalidInput(path, "facet " + std::to_string(facet) + " has a non-finite coordinate (NaN or Inf)");
    throw InvalidInput(path, where() + " (facet " + std::to_string(facet) + ") " + number_problem(status, w));
  };
  std::string_view w;
  if (!next(w) || lower(w) != "solid") throw InvalidInput(path, "has no 'solid' line (not an ASCII STL file)");
  at = words.size(); // the solid's name
  std::size_t facet = 0;
  while (next(w)) {
    const std::string keyword = lower(w);
    if (keyword == "endsolid") {
      at = words.size();
      if (!next(w)) break;
      if (lower(w) != "solid") throw InvalidInput(path, where() + " holds '" + shown(w) + "' after 'endsolid'");
      at = words.size();
      continue;
    }
    if (keyword != "facet")
      throw InvalidInput(path, where() + " should hold 'facet' or 'endsolid', not '" + shown(w) + "'");
    expect("normal", facet);
    for (int k = 0; k < 3; ++k) number(facet, false); // the normal: the corners' order is what counts
    expect("outer", facet);
    expect("loop", facet);
    std::vector<std::uint32_t> loop;
    for (;;) {
      if (!next(w)) throw InvalidInput(path, "is truncated: it ends inside facet " + std::to_string(facet));
      const std::string k = lower(w);
      if (k == "endloop") break;
      if (k != "vertex")
        throw InvalidInput(path, where() + " should hold 'vertex' or 'endloop' in facet " + std::to_string(facet) +
                                     ", not '" + shown(w) + "'");
      const double x = number(facet, true), y = number(facet, true), z = number(facet, true);
      loop.push_back(corners.add(x, y, z, facet));
    }
    if (loop.size() != 3)
      throw InvalidInput(path, "facet " + std::to_string(facet) + " has " + std::to_string(loop.size()) +
                                   " vertices; ffit reads triangle meshes only");
    expect("endfacet", facet);
    corners.face({loop[0], loop[1], loop[2]});
    ++facet;
  }
  return std::move(corners.g);
}

} // namespace

Geometry read_stl(Input& in, const ReadOptions& options) {
  const std::string& path = in.path();
  const std::string_view head = in.peek(512);
  std::uint32_t triangles = 0;
  if (head.size() >= 84) std::memcpy(&triangles, head.data() + 80, 4); // little-endian, as the format is
  const std::uintmax_t need = 84 + 50ull * triangles;
  // a file is binary when its size is what its count says (a binary header may begin "solid");
  // a stream, whose size is not known, when its first bytes are not all text
  const bool sized_binary = in.regular() && head.size() >= 84 && need == in.size();
  std::string_view text = head.substr(0, 3) == "\xEF\xBB\xBF" ? head.substr(3) : head;
  text.remove_prefix(std::min(text.size(), text.find_first_not_of(" \t\r\n")));
  const bool ascii = !sized_binary && text.size() >= 5 && lower(text.substr(0, 5)) == "solid" &&
                     head.find('\0') == std::string_view::npos;
  if (ascii) return read_ascii(in, options);
  in.check_not_other_format("stl"); // an OFF or PLY named .stl would read as a binary STL's header
  if (head.size() < 84)
    throw InvalidInput(path, "is truncated: a binary STL file has an 84-byte header, this one has " +
                                 std::to_string(head.size()) + " bytes");
  if (triangles / 4 > options.max_points)
    throw InvalidInput(path, "declares " + count_text(triangles, "triangle") + ", more than four times the limit of " +
                                 std::to_string(options.max_points) + " points (" + options.limit_name + ")");
  if (in.regular() && in.size() < need)
    throw InvalidInput(path, "is truncated: its header declares " + count_text(triangles, "triangle") + " (" +
                                 std::to_string(need) + " bytes), the file has " + std::to_string(in.size()));
  if (in.regular() && in.size() > need)
    throw InvalidInput(path, "holds " + std::to_string(in.size() - need) + " bytes more than the " +
                                 count_text(triangles, "triangle") +
                                 " its header declares (84 + 50 bytes a triangle): its triangle count is wrong");
  Corners corners(path, options);
  corners.g.faces.reserve(std::min<std::uint32_t>(triangles, 1u << 20));
  in.take(84);
  for (std::uint32_t t = 0; t < triangles; ++t) {
    if ((t & 0xffff) == 0) throw_if_stop_requested();
    const std::string_view record = in.take(50);
    if (record.size() < 50)
      throw InvalidInput(path, "is truncated: it ends in triangle " + std::to_string(t) + " of the " +
                                   count_text(triangles, "triangle") + " its header declares");
    Face f{};
    for (int k = 0; k < 3; ++k) {
      float v[3];
      std::memcpy(v, record.data() + 12 + 12 * k, sizeof v);
      f[static_cast<std::size_t>(k)] = corners.add(v[0], v[1], v[2], t);
    }
    corners.face(f);
  }
  if (!in.regular() && !in.at_end())
    throw InvalidInput(path, "holds more bytes than the " + count_text(triangles, "triangle") +
                                 " its header declares (84 + 50 bytes a triangle): its triangle count is wrong");
  return std::move(corners.g);
}

} // namespace ffit::detail
