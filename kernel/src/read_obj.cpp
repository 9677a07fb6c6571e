// Wavefront OBJ, line by line: `v x y z [w]` (or `v x y z r g b`, the vertex-colour extension),
// `f` with triangles of `i`, `i/t`, `i/t/n` or `i//n` references (negative ones count back from the
// last vertex), and the other statements of the format read past (normals, texture coordinates,
// groups, materials, lines, free-form curves). A file of vertices without faces is a point set.
// Our own reader, so that every problem is reported with its line.
#include <algorithm>
#include <charconv>

#include "ffit/kernel/error.h"
#include "input.h"

namespace ffit::detail {
namespace {

bool known_statement(std::string_view s) {
  static const char* const known[] = {
      "vt",     "vn",     "vp",     "l",    "p",     "o",        "g",        "s",          "mg",        "usemtl",
      "mtllib", "usemap", "maplib", "lod",  "bevel", "c_interp", "d_interp", "shadow_obj", "trace_obj", "ctech",
      "stech",  "cstype", "deg",    "bmat", "step",  "curv",     "curv2",    "surf",       "parm",      "trim",
      "hole",   "scrv",   "sp",     "end",  "con",   "call",     "csh"};
  return std::any_of(std::begin(known), std::end(known), [&](const char* k) { return s == k; });
}

} // namespace

Geometry read_obj(Input& in, const ReadOptions& options) {
  const std::string& path = in.path();
  in.skip_bom();
  Geometry g;
  std::vector<std::string_view> words;
  std::string_view piece;
  std::string line; // a statement, joined over lines that end in '\'
  std::vector<long long> references;
  std::size_t line_number = 0;
  while (in.line(piece)) {
    line.assign(piece.data(), piece.size());
    line_number = in.line_number();
    while (!line.empty() && line.back() == '\\' && in.line(piece)) {
      line.pop_back();
      line += ' ';
      line.append(piece.data(), piece.size());
    }
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    split_words(line, words);
    if (words.empty()) continue;
    const std::string where = "line " + std::to_string(line_number);
    const std::string_view statement = words[0];
    if (statement == "v") {
      const std::size_t n = words.size() - 1;
      if (n != 3 && n != 4 && n != 6 && n != 7)
        throw InvalidInput(path,
                           where + ": a vertex takes 3 numbers 'v x y z' (or 'v x y z w', 'v x y z r g b'), this one " +
                               std::to_string(n));
      double v[3];
      for (std::size_t k = 1; k < words.size(); ++k) {
        double value = 0;
        const NumberStatus status = parse_number(words[k], value);
        if (status != NumberStatus::ok) throw InvalidInput(path, where + " " + number_problem(status, words[k]));
        if (k <= 3) v[k - 1] = value;
      }
      if (g.points.size() == options.max_points)
        throw InvalidInput(path, "holds more than the limit of " + std::to_string(options.max_points) + " points (" +
                                     options.limit_name + ")");
      g.points.emplace_back(v[0], v[1], v[2]);
    } else if (statement == "f") {
      const std::size_t face = g.faces.size();
      if (words.size() - 1 != 3) throw_not_triangle(path, face, words.size() - 1);
      Face f{};
      for (std::size_t j = 0; j < 3; ++j) {
        const std::string_view ref = words[j + 1].substr(0, words[j + 1].find('/'));
        long long index = 0;
        const auto [end, ec] = std::from_chars(ref.data(), ref.data() + ref.size(), index);
        if (ec != std::errc() || end != ref.data() + ref.size() || index == 0)
          throw InvalidInput(path, where + ": face " + std::to_string(face) + " has a vertex reference '" +
                                       shown(words[j + 1]) +
                                       "' (OBJ counts vertices from 1, or back from the last with -1)");
        // negative references count back from the last vertex read
        const long long resolved = index > 0 ? index - 1 : static_cast<long long>(g.points.size()) + index;
        if (resolved < 0)
          throw InvalidInput(path, where + ": face " + std::to_string(face) + " refers back " + std::to_string(-index) +
                                       " vertices, before the first");
        f[j] = face_index(path, face, static_cast<double>(resolved));
      }
      if (g.faces.size() / 4 >= options.max_points)
        throw InvalidInput(path, "holds more than " + count_text(4 * options.max_points, "face") +
                                     ", four times the limit of " + std::to_string(options.max_points) + " points (" +
                                     options.limit_name + ")");
      g.faces.push_back(f);
    } else if (!known_statement(statement)) {
      if (g.points.empty()) in.check_not_other_format("obj");
      throw InvalidInput(path, where + " is not an OBJ statement ('" + shown(statement) + "')");
    }
  }
  return g;
}

} // namespace ffit::detail
