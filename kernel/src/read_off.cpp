// Geomview's OFF (ASCII), line by line: a header keyword ([ST][C][N]OFF), the counts, one vertex
// a line (x y z, then colours or normals, numbers that are read past), one face a line (k, then
// k indices, then an optional colour), and nothing after the faces the header declares. Our own
// parser: CGAL 5.5's scanner converts a face's vertex count to an unsigned integer unchecked,
// undefined behaviour that fuzzing found on malformed files.
#include <algorithm>
#include <charconv>

#include "ffit/kernel/error.h"
#include "input.h"

namespace ffit::detail {
namespace {

bool whole_number(std::string_view word, long long& value) {
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
  return ec == std::errc() && end == word.data() + word.size();
}

// Checks the counts an OFF header declares against the point limit and a file's size.
void check_counts(const Input& in, std::uintmax_t vertices, std::uintmax_t faces, const ReadOptions& options) {
  const std::string& path = in.path();
  check_point_limit(path, vertices, options, "declares " + count_text(vertices, "vertex"));
  check_face_limit(path, faces, options);
  if (!in.regular()) return;
  // a vertex takes at least "0 0 0\n", a face "3 0 1 2\n"; the last line may lack its newline
  const std::uintmax_t size = in.size();
  if (vertices * 6 + faces * 8 > size + 1)
    throw InvalidInput(path, "is truncated: its header declares " + count_text(vertices, "vertex") + " and " +
                                 count_text(faces, "face") + ", more than its " + std::to_string(size) + " bytes hold");
}

} // namespace

Geometry read_off(Input& in, const ReadOptions& options) {
  const std::string& path = in.path();
  in.skip_bom();
  std::string_view text;
  std::vector<std::string_view> words;
  // the next line with something on it, split into words (comments dropped); false at the end
  const auto next_line = [&]() {
    while (in.line(text)) {
      const std::size_t hash = text.find('#');
      if (hash != std::string_view::npos) text = text.substr(0, hash);
      split_words(text, words);
      if (!words.empty()) return true;
    }
    return false;
  };
  const auto where = [&] { return "line " + std::to_string(in.line_number()); };
  if (!next_line()) throw InvalidInput(path, "holds no points");
  const std::string_view magic = words[0];
  const bool has_magic = magic.size() >= 3 && magic.size() <= 7 && magic.substr(magic.size() - 3) == "OFF" &&
                         magic.substr(0, magic.size() - 3).find_first_not_of("STCN4n") == std::string_view::npos;
  if (!has_magic) {
    in.check_not_other_format("off");
    throw InvalidInput(path, "has no OFF header (its first line should be 'OFF')");
  }
  if (magic.find_first_of("4n") != std::string_view::npos)
    throw InvalidInput(path,
                       "is a " + std::string(magic) + " file (not three-dimensional); ffit reads OFF of points in 3-D");
  std::size_t first_count = 1;
  if (words.size() > 1 && words[1] == "BINARY") throw InvalidInput(path, "is a binary OFF file; ffit reads ASCII OFF");
  if (words.size() == 1) {
    if (!next_line()) throw InvalidInput(path, "holds no points");
    first_count = 0;
  }
  long long counts[3] = {0, 0, 0};
  if (words.size() < first_count + 2 || !whole_number(words[first_count], counts[0]) ||
      !whole_number(words[first_count + 1], counts[1]) || counts[0] < 0 || counts[1] < 0 ||
      words.size() > first_count + 3 ||
      (words.size() == first_count + 3 && !whole_number(words[first_count + 2], counts[2])))
    throw InvalidInput(path, where() + " should give the counts of vertices and faces (and edges)");
  const auto vertices = static_cast<std::size_t>(counts[0]), faces = static_cast<std::size_t>(counts[1]);
  check_counts(in, vertices, faces, options); // before anything is allocated for them
  Geometry g;
  g.points.reserve(std::min<std::size_t>(vertices, std::size_t{1} << 20));
  double extra = 0;
  for (std::size_t i = 0; i < vertices; ++i) {
    if (!next_line())
      throw InvalidInput(
          path, "is truncated: it ends after " + std::to_string(i) + " of its " + count_text(vertices, "vertex"));
    double v[3];
    if (words.size() > 12) // x y z, a normal, a colour of 4, texture coordinates
      throw InvalidInput(
          path, where() + " holds " + std::to_string(words.size()) + " numbers, more than vertex " + std::to_string(i) +
                    " takes (x y z and at most a normal, a colour and texture coordinates: one vertex a line)");
    for (std::size_t k = 0; k < words.size(); ++k) {
      double& out = k < 3 ? v[k] : extra;
      const NumberStatus status = parse_number(words[k], out);
      if (status == NumberStatus::ok || (status == NumberStatus::non_finite && k < 3)) continue;
      if (status == NumberStatus::not_a_number)
        throw InvalidInput(path, where() + " should hold vertex " + std::to_string(i) + " as 'x y z'" +
                                     (k >= 3 ? " (and numbers after it: '" + shown(words[k]) + "' is not one)" : ""));
      throw InvalidInput(path, where() + " (vertex " + std::to_string(i) + ") " + number_problem(status, words[k]));
    }
    if (words.size() < 3)
      throw InvalidInput(path, where() + " should hold vertex " + std::to_string(i) + " as 'x y z'");
    g.points.emplace_back(v[0], v[1], v[2]);
  }
  g.faces.reserve(std::min<std::size_t>(faces, std::size_t{1} << 20));
  std::size_t last_words = 0; // of the last face line: a line of many faces reads as one with a colour
  for (std::size_t i = 0; i < faces; ++i) {
    if (!next_line())
      throw InvalidInput(path, "is truncated: it ends after " + std::to_string(i) + " of its " +
                                   count_text(faces, "face") +
                                   (last_words > 4 ? " (the last face's line held " + std::to_string(last_words) +
                                                         " numbers, its colour among them: one face a line?)"
                                                   : std::string()));
    last_words = words.size();
    long long k = 0;
    if (!whole_number(words[0], k) || k < 0 || static_cast<std::size_t>(k) >= words.size())
      throw InvalidInput(path, where() + " should hold face " + std::to_string(i) + " as 'k i1 ... ik'");
    if (k != 3) throw_not_triangle(path, i, static_cast<std::uintmax_t>(k));
    Face f{};
    for (std::size_t j = 0; j < 3; ++j) {
      long long index = 0;
      if (!whole_number(words[j + 1], index))
        throw InvalidInput(
            path, where() + ": face " + std::to_string(i) + " has a vertex index that is not a whole number >= 0");
      f[j] = face_index(path, i, static_cast<double>(index));
    }
    if (words.size() > 8)
      throw InvalidInput(path, where() + " holds " + std::to_string(words.size()) + " numbers, more than face " +
                                   std::to_string(i) +
                                   " takes ('3 i1 i2 i3' and a colour of at most 4: one face a line)");
    for (std::size_t j = 4; j < words.size(); ++j) // a colour: numbers only
      if (parse_number(words[j], extra) != NumberStatus::ok)
        throw InvalidInput(path, where() + " should hold face " + std::to_string(i) +
                                     " as '3 i1 i2 i3' and a colour, not '" + shown(words[j]) + "'");
    g.faces.push_back(f);
  }
  if (next_line())
    throw InvalidInput(path, where() + " holds more than the " + count_text(vertices, "vertex") + " and " +
                                 count_text(faces, "face") + " its header declares");
  return g;
}

} // namespace ffit::detail
