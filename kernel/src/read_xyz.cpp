// XYZ: one point a line, `x y z`, `x y z nx ny nz` or `x y z r g b`, the numbers apart by spaces
// or tabs, or by commas or semicolons (CSV); blank lines and lines starting with '#' skipped, and a
// first line holding one whole number taken as the point count, which the file must then hold.
// Read line by line: a line that holds something else is refused with its number, and numbers
// written with decimal commas (as European locales export) are named as such rather than read
// as more columns.
#include <array>
#include <charconv>
#include <cmath>

#include "ffit/kernel/error.h"
#include "input.h"

namespace ffit::detail {
namespace {

// "-4,88": a number with a decimal comma.
bool decimal_comma(std::string_view word) {
  if (!word.empty() && (word.front() == '-' || word.front() == '+')) word.remove_prefix(1);
  const std::size_t comma = word.find(',');
  if (comma == std::string_view::npos || comma == 0 || comma + 1 == word.size()) return false;
  for (std::size_t i = 0; i < word.size(); ++i)
    if (i != comma && !std::isdigit(static_cast<unsigned char>(word[i])) && word[i] != 'e' && word[i] != 'E' &&
        word[i] != '-' && word[i] != '+')
      return false;
  return std::isdigit(static_cast<unsigned char>(word[comma - 1])) &&
         std::isdigit(static_cast<unsigned char>(word[comma + 1]));
}

std::string_view trimmed(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

// The common line, read at the speed of parsing its numbers: up to six finite numbers apart by
// spaces or tabs. False for anything else (a comma, a word, a seventh number, NaN, an
// overflow), which the careful path then reads or names.
bool plain_numbers(std::string_view line, double* v, std::size_t& count) {
  const char* p = line.data();
  const char* const end = p + line.size();
  count = 0;
  for (;;) {
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    if (p == end) return true;
    if (count == 6) return false;
    if (*p == '+') {
      ++p;
      if (p == end || *p == '+' || *p == '-') return false;
    }
    const auto [next, ec] = std::from_chars(p, end, v[count]);
    if (ec != std::errc() || !std::isfinite(v[count]) || (next < end && *next != ' ' && *next != '\t')) return false;
    ++count;
    p = next;
  }
}

} // namespace

Geometry read_xyz(Input& in, const ReadOptions& options) {
  const std::string& path = in.path();
  in.skip_bom();
  Geometry g;
  std::vector<std::array<double, 3>> extra; // columns 4-6
  std::vector<std::string_view> fields, words;
  std::string_view line;
  int columns = 0; // 3 or 6, fixed by the first point's line
  long long declared = -1;
  std::size_t declared_line = 0;
  const std::string expected = "expected 'x y z', 'x y z nx ny nz' or 'x y z r g b'";
  while (in.line(line)) {
    // (the line's name is made only for a message: a string a line would cost more than the parse)
    const auto where = [&] { return "line " + std::to_string(in.line_number()); };
    line = trimmed(line);
    if (line.empty() || line.front() == '#') continue;
    double v[6];
    std::size_t count = 0;
    if (!plain_numbers(line, v, count)) {
      // the fields: apart by semicolons, or by commas, or else by spaces and tabs
      char separator = ' ';
      for (char c : line)
        if (c == ';')
          separator = ';';
        else if (c == ',' && separator == ' ')
          separator = ',';
      if (separator == ' ') {
        split_words(line, fields);
      } else {
        fields.clear();
        std::size_t at = 0;
        for (;;) {
          const std::size_t end = line.find(separator, at);
          fields.push_back(trimmed(line.substr(at, end == std::string_view::npos ? std::string_view::npos : end - at)));
          if (end == std::string_view::npos) break;
          at = end + 1;
        }
        // decimal commas: "-4,88 -4,87 0,003", or "-4,88;-4,87;0,003"
        if (separator == ';') {
          words = fields;
        } else {
          split_words(line, words);
          if (words.size() == 1) words.clear();
        }
        for (std::string_view w : words)
          if (decimal_comma(w))
            throw InvalidInput(
                path,
                where() + " writes a number with a decimal comma ('" + shown(w) +
                    "'); ffit reads numbers with a decimal point (export the scan with '.' as the decimal separator)");
        bool fields_whole = true; // every field one word
        for (std::string_view f : fields) {
          split_words(f, words);
          if (words.size() != 1) fields_whole = false;
        }
        if (!fields_whole) {
          if (g.points.empty() && declared < 0) in.check_not_other_format("xyz");
          throw InvalidInput(path, where() + " is malformed (" + expected + ", apart by spaces, commas or semicolons)");
        }
      }
      count = fields.size();
      for (std::size_t k = 0; k < count && k < 6; ++k) {
        const NumberStatus status = parse_number(fields[k], v[k]);
        if (status == NumberStatus::ok) continue;
        if (status == NumberStatus::not_a_number) {
          if (g.points.empty() && declared < 0) in.check_not_other_format("xyz");
          throw InvalidInput(path,
                             where() + " is malformed (" + expected + "): '" + shown(fields[k]) + "' is not a number");
        }
        throw InvalidInput(path, where() + " " + number_problem(status, fields[k]));
      }
    }
    // a lone whole number on the first line: the point count of some XYZ writers
    if (g.points.empty() && declared < 0 && count == 1 && v[0] >= 0 && v[0] == std::floor(v[0]) && v[0] < 9e18) {
      declared = static_cast<long long>(v[0]);
      declared_line = in.line_number();
      check_point_limit(path, static_cast<std::uintmax_t>(declared), options,
                        where() + " declares " + count_text(static_cast<std::uintmax_t>(declared), "point"));
      continue;
    }
    if (count != 3 && count != 6) {
      if (g.points.empty() && declared < 0) in.check_not_other_format("xyz");
      throw InvalidInput(path, where() + " is malformed: it holds " + std::to_string(count) +
                                   (count == 1 ? " number" : " numbers") + " (" + expected + ")");
    }
    if (columns == 0) columns = static_cast<int>(count);
    if (static_cast<int>(count) != columns)
      throw InvalidInput(
          path, where() + " has " + std::to_string(count) + " numbers, earlier lines " + std::to_string(columns));
    if (g.points.size() == options.max_points)
      throw InvalidInput(path, "holds more than the limit of " + std::to_string(options.max_points) + " points (" +
                                   options.limit_name + ")");
    g.points.emplace_back(v[0], v[1], v[2]);
    if (count == 6) extra.push_back({v[3], v[4], v[5]});
  }
  if (declared >= 0 && static_cast<std::uintmax_t>(declared) != g.points.size())
    throw InvalidInput(path, "line " + std::to_string(declared_line) + " declares " +
                                 count_text(static_cast<std::uintmax_t>(declared), "point") + ", the file holds " +
                                 std::to_string(g.points.size()));
  if (!extra.empty()) {
    // normals (a negative value among them, or nine rows in ten of length 1: normalized here) or
    // colours (whole numbers 0-255, or fractions 0-1: read past); anything else is refused, not
    // taken for normals (colours as fractions once were, and set the scan's orientation)
    bool negative = false, bytes = true, fractions = true;
    std::size_t unit = 0;
    for (const auto& e : extra) {
      for (double x : e) {
        negative = negative || x < 0;
        bytes = bytes && x >= 0 && x <= 255 && x == std::floor(x);
        fractions = fractions && x >= 0 && x <= 1;
      }
      const double m = std::max({std::abs(e[0]), std::abs(e[1]), std::abs(e[2])});
      const double len = m > 0 ? m * Vec3(e[0] / m, e[1] / m, e[2] / m).norm() : 0.0;
      unit += std::abs(len - 1) < 0.01;
    }
    // (whole numbers with half their rows of length 1 or more: normals, as 0 0 1 and 0 1 0 are)
    const bool normals = negative || 10 * unit >= 9 * extra.size() || (bytes && 2 * unit >= extra.size());
    if (!normals && !bytes && !fractions)
      throw InvalidInput(path,
                         "its columns 4 to 6 are neither normals (of length 1, or with negative values) nor colours "
                         "(whole numbers 0 to 255, or fractions 0 to 1)");
    if (normals) {
      g.normals.reserve(extra.size());
      for (const auto& e : extra) {
        // (in units of its largest component: a normal of 1e200 does not overflow to zero)
        const Vec3 n(e[0], e[1], e[2]);
        const double m = n.cwiseAbs().maxCoeff();
        g.normals.push_back(m > 0 ? to_vector((n / m).normalized()) : CGAL::NULL_VECTOR);
      }
    }
  }
  return g;
}

} // namespace ffit::detail
