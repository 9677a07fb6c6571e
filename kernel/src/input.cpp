// Reading an input once (Input), the helpers every reader shares, and read_geometry: a file is
// opened once and read forward once, so a named pipe or a device reads as a stream, and each
// format's reader (read_*.cpp, all our own) reads by lines or blocks and checks what it reads
// against what the file declares.
#include "input.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"

namespace ffit {
namespace detail {
namespace {

std::string upper(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return text;
}

// What a file holds, judged by its first bytes ("" when nothing ffit reads). `size` is the
// file's size when known (0 for a stream): a binary STL is known by its size.
std::string sniff_format(std::string_view head, std::uintmax_t size) {
  if (head.substr(0, 3) == "\xEF\xBB\xBF") head.remove_prefix(3);
  if (head.substr(0, 3) == "ply" && head.size() > 3 && (head[3] == '\n' || head[3] == '\r')) return "ply";
  const std::size_t first = head.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos) {
    const std::string_view word = head.substr(first, head.find_first_of(" \t\r\n", first) - first);
    if (word.size() >= 3 && word.size() <= 6 && word.substr(word.size() - 3) == "OFF") return "off";
    if (word == "solid" && head.find("facet") != std::string_view::npos) return "stl";
  }
  if (size >= 84 && head.size() >= 84) {
    std::uint32_t triangles = 0;
    std::memcpy(&triangles, head.data() + 80, 4);
    if (84 + 50ull * triangles == size) return "stl";
  }
  return {};
}

std::string holds_text(const std::string& format) {
  return std::string(format == "ply" ? "a " : "an ") + upper(format) + " file";
}

} // namespace

// Whether `path` exists as something ffit can open for reading; the message says what it is if not.
void check_input_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int e = errno;
    struct stat link {};
    if (e == ENOENT && ::lstat(path.c_str(), &link) == 0 && S_ISLNK(link.st_mode))
      throw InvalidInput(path, "no such file (a symbolic link to a file that does not exist)");
    if (e == ENOENT || e == ENOTDIR) throw InvalidInput(path, "no such file");
    if (e == EACCES) throw InvalidInput(path, "cannot be opened for reading");
    if (e == ELOOP) throw InvalidInput(path, "cannot be opened (a loop of symbolic links)");
    throw InvalidInput(path, std::string("cannot be opened (") + std::strerror(e) + ")");
  }
  if (S_ISDIR(st.st_mode)) throw InvalidInput(path, "is a directory, not a file");
  if (S_ISSOCK(st.st_mode)) throw InvalidInput(path, "is a socket, not a file");
}

Input::Input(const std::string& path, const ReadOptions& options) : path_(path) {
  // (read_geometry has said what a path that is not there or not a file is: check_input_file)
  // a named pipe without a writer blocks here until one comes, or until a stop (the CLI's signal
  // handlers interrupt system calls)
  for (;;) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
    if (fd_ >= 0) break;
    const int e = errno;
    if (e == EINTR) {
      throw_if_stop_requested();
      continue;
    }
    if (e == EACCES || e == EPERM) throw InvalidInput(path, "cannot be opened for reading");
    throw InvalidInput(path, std::string("cannot be opened (") + std::strerror(e) + ")");
  }
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    const int e = errno;
    ::close(fd_);
    throw InvalidInput(path, std::string("cannot be read (") + std::strerror(e) + ")");
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd_);
    throw InvalidInput(path, "is a directory, not a file");
  }
  regular_ = S_ISREG(st.st_mode);
  size_ = regular_ ? static_cast<std::uintmax_t>(st.st_size) : 0;
  // a stream's size is not known: it may bring at most what the point limit could need
  byte_limit_ =
      std::max<std::uintmax_t>(std::uintmax_t{1} << 20, 256 * static_cast<std::uintmax_t>(options.max_points));
  limit_name_ = options.limit_name;
  ending_ = reader_ending(path);
  try {
    sniffed_ = sniff_format(peek(512), size_);
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

Input::~Input() {
  if (fd_ >= 0) ::close(fd_);
}

bool Input::fill(std::size_t n) {
  while (buffer_.size() - at_ < n && !ended_) {
    if (at_ > 0) { // drop what was consumed: the buffer holds only what is still to read
      buffer_.erase(0, at_);
      at_ = 0;
    }
    // what is asked for, and at least 64 KB (a stream) or the rest of the file up to 1 MB (a small
    // file takes no more than itself: fuzzing reads thousands of them a second)
    const std::size_t want = n - buffer_.size();
    std::size_t chunk = std::size_t{64} << 10;
    if (regular_) {
      const std::uintmax_t read = consumed_ + buffer_.size();
      const std::uintmax_t rest = size_ > read ? size_ - read : 0;
      chunk = static_cast<std::size_t>(std::min<std::uintmax_t>(std::uintmax_t{1} << 20, rest + 1));
    }
    chunk = std::max(chunk, std::min(want, std::size_t{64} << 20));
    const std::size_t old = buffer_.size();
    buffer_.resize(old + chunk);
    ssize_t got = 0;
    for (;;) {
      got = ::read(fd_, &buffer_[old], chunk);
      if (got >= 0) break;
      const int e = errno;
      if (e == EINTR) {
        if (stop_requested()) buffer_.resize(old);
        throw_if_stop_requested();
        continue;
      }
      buffer_.resize(old);
      throw InvalidInput(path_, std::string("cannot be read (") + std::strerror(e) + ")");
    }
    buffer_.resize(old + static_cast<std::size_t>(got));
    if (got == 0) ended_ = true;
    throw_if_stop_requested();
    if (!regular_ && consumed_ + buffer_.size() > byte_limit_)
      throw InvalidInput(path_, "is a stream of more than " + std::to_string(byte_limit_) +
                                    " bytes, more than the point limit allows (256 bytes a point; " + limit_name_ +
                                    ")");
  }
  return buffer_.size() - at_ >= n;
}

bool Input::empty() { return !fill(1); }

std::string_view Input::peek(std::size_t n) {
  fill(n);
  return std::string_view(buffer_.data() + at_, std::min(n, buffer_.size() - at_));
}

std::string_view Input::take(std::size_t n) {
  fill(n);
  const std::size_t k = std::min(n, buffer_.size() - at_);
  const std::string_view out(buffer_.data() + at_, k);
  at_ += k;
  consumed_ += k;
  return out;
}

bool Input::line(std::string_view& out) {
  std::size_t scanned = 0;
  for (;;) {
    const char* begin = buffer_.data() + at_;
    const std::size_t available = buffer_.size() - at_;
    const void* newline = scanned < available ? std::memchr(begin + scanned, '\n', available - scanned) : nullptr;
    std::size_t length = 0, used = 0;
    if (newline) {
      length = static_cast<std::size_t>(static_cast<const char*>(newline) - begin);
      used = length + 1;
    } else if (available > max_line) {
      check_not_other_format(ending_);
      throw InvalidInput(path_, "line " + std::to_string(line_number_ + 1) + " is longer than " +
                                    std::to_string(max_line) + " bytes (not a text file of this format)");
    } else if (!ended_) {
      scanned = available;
      fill(available + 1);
      continue;
    } else if (available == 0) {
      return false;
    } else {
      length = used = available; // the last line, without a newline
    }
    if (length > max_line)
      throw InvalidInput(path_, "line " + std::to_string(line_number_ + 1) + " is longer than " +
                                    std::to_string(max_line) + " bytes (not a text file of this format)");
    out = std::string_view(begin, length);
    if (!out.empty() && out.back() == '\r') out.remove_suffix(1);
    if (std::memchr(out.data(), '\r', out.size())) {
      check_not_other_format(ending_);
      throw InvalidInput(path_,
                         "line " + std::to_string(line_number_ + 1) +
                             " holds a carriage return: its lines end in '\\r' alone (as old Mac OS wrote them); "
                             "ffit reads lines that end in '\\n' or '\\r\\n'");
    }
    at_ += used;
    consumed_ += used;
    ++line_number_;
    if ((line_number_ & 0xffff) == 0) throw_if_stop_requested();
    return true;
  }
}

void Input::skip_bom() {
  if (consumed_ == 0 && peek(3) == "\xEF\xBB\xBF") take(3);
}

void Input::read_all() {
  while (!ended_) fill(buffer_.size() - at_ + 1);
}

bool Input::at_end() { return !fill(1); }

void Input::check_not_other_format(const std::string& ending) const {
  if (!sniffed_.empty() && sniffed_ != ending)
    throw InvalidInput(path_, "holds " + holds_text(sniffed_) + ", not " + upper(ending) + " (its ending says ." +
                                  ending + "; rename it to ." + sniffed_ + ")");
}

NumberStatus parse_number(std::string_view word, double& value) {
  if (!word.empty() && word.front() == '+') { // std::from_chars takes no '+'
    word.remove_prefix(1);
    if (!word.empty() && (word.front() == '+' || word.front() == '-')) return NumberStatus::not_a_number;
  }
  if (word.empty()) return NumberStatus::not_a_number;
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (end != word.data() + word.size()) return NumberStatus::not_a_number;
  if (ec == std::errc::result_out_of_range) {
    // from_chars says only "out of range": strtod tells an overflow from an underflow to 0
    const std::string copy(word);
    const double v = std::strtod(copy.c_str(), nullptr);
    value = v;
    return std::isinf(v) ? NumberStatus::too_large : NumberStatus::too_small;
  }
  if (ec != std::errc()) return NumberStatus::not_a_number;
  return std::isfinite(value) ? NumberStatus::ok : NumberStatus::non_finite;
}

std::string number_problem(NumberStatus status, std::string_view word) {
  switch (status) {
    case NumberStatus::ok:
      return "is fine";
    case NumberStatus::not_a_number:
      return "holds '" + shown(word) + "', which is not a number";
    case NumberStatus::non_finite:
      return "has a non-finite number (NaN or Inf)";
    case NumberStatus::too_large:
      return "has a number too large for a double ('" + shown(word) + "', beyond 1.8e308)";
    case NumberStatus::too_small:
      return "has a number too small for a double to hold ('" + shown(word) + "', below 4.9e-324: it would read as 0)";
  }
  return {};
}

void split_words(std::string_view line, std::vector<std::string_view>& words) {
  words.clear();
  const auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; };
  const char* p = line.data();
  const char* const end = p + line.size();
  for (;;) {
    while (p < end && blank(*p)) ++p;
    if (p == end) return;
    const char* word = p;
    while (p < end && !blank(*p)) ++p;
    words.emplace_back(word, static_cast<std::size_t>(p - word));
  }
}

std::string shown(std::string_view text, std::size_t most) {
  std::string out(text.substr(0, most));
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  if (text.size() > most) out += "...";
  return out;
}

std::string count_text(std::uintmax_t n, const std::string& what) {
  if (n == 1) return "1 " + what;
  return std::to_string(n) + " " + (what == "vertex" ? std::string("vertices") : what + "s");
}

void check_point_limit(const std::string& path, std::uintmax_t points, const ReadOptions& options,
                       const std::string& what) {
  if (points > options.max_points)
    throw InvalidInput(path, what + ", more than the limit of " + std::to_string(options.max_points) + " points (" +
                                 options.limit_name + ")");
}

void check_face_limit(const std::string& path, std::uintmax_t faces, const ReadOptions& options,
                      const std::string& what) {
  if (faces / 4 > options.max_points)
    throw InvalidInput(path, what + " " + count_text(faces, "face") + ", more than four times the limit of " +
                                 std::to_string(options.max_points) + " points (" + options.limit_name + ")");
}

void throw_not_triangle(const std::string& path, std::size_t face, std::uintmax_t corners) {
  throw InvalidInput(path, "face " + std::to_string(face) + " has " + std::to_string(corners) +
                               " vertices; ffit reads triangle meshes only");
}

std::uint32_t face_index(const std::string& path, std::size_t face, double index) {
  if (!(index >= 0) || index != std::floor(index))
    throw InvalidInput(path, "face " + std::to_string(face) + " has a vertex index that is not a whole number >= 0");
  if (index > static_cast<double>(std::numeric_limits<std::uint32_t>::max() - 1))
    throw InvalidInput(path, "face " + std::to_string(face) + " refers to vertex " +
                                 std::to_string(static_cast<long long>(std::min(index, 9e18))) + ", beyond the " +
                                 std::to_string(max_points_limit) + " points ffit reads at most");
  return static_cast<std::uint32_t>(index);
}

std::string reader_ending(const std::string& path) {
  const std::string ending = file_ending(path);
  return ending == "pwn" ? "xyz" : ending;
}

} // namespace detail

namespace {

// A coordinate that is the largest float or double is a placeholder some writers put for a
// missing measurement, never a measurement.
const char* sentinel_name(double x) {
  // (as a text file writes it: to 6 to 9 digits)
  const double a = std::abs(x);
  if (std::abs(a / static_cast<double>(FLT_MAX) - 1) < 1e-6) return "the largest float, FLT_MAX";
  if (std::abs(a / DBL_MAX - 1) < 1e-6) return "the largest double, DBL_MAX";
  return nullptr;
}

} // namespace

void check_geometry(const Geometry& g, const std::string& path) {
  if (g.points.empty()) throw InvalidInput(path, "holds no points");
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    const Point& p = g.points[i];
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(p[k]))
        throw InvalidInput(path, "point " + std::to_string(i) + " has a non-finite coordinate (NaN or Inf)");
      if (const char* name = sentinel_name(p[k])) {
        char value[32];
        std::snprintf(value, sizeof value, "%g", p[k]);
        throw InvalidInput(path, "point " + std::to_string(i) + " has the coordinate " + value + " (" + name +
                                     "), a placeholder for a missing value, not a measurement: remove such points");
      }
    }
  }
  for (std::size_t i = 0; i < g.faces.size(); ++i)
    for (std::uint32_t v : g.faces[i])
      if (v >= g.points.size())
        throw InvalidInput(path, "face " + std::to_string(i) + " refers to vertex " + std::to_string(v) + " of " +
                                     std::to_string(g.points.size()));
  if (!g.normals.empty() && g.normals.size() != g.points.size())
    throw InvalidInput(path, std::to_string(g.normals.size()) + " normals for " + std::to_string(g.points.size()) +
                                 " points (none, or one a point)");
  for (std::size_t i = 0; i < g.normals.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(g.normals[i][k]))
        throw InvalidInput(path, "normal " + std::to_string(i) + " has a non-finite coordinate (NaN or Inf)");
}

namespace {

void validate(const std::string& path, Geometry& g) {
  check_geometry(g, path);
  if (g.is_mesh()) g.normals = vertex_normals(g.points, g.faces); // a mesh's orientation is its faces'
}

} // namespace

std::string file_ending(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::size_t dot = name.find_last_of('.');
  if (dot == std::string::npos || dot == 0) return {};
  std::string ending = name.substr(dot + 1);
  std::transform(ending.begin(), ending.end(), ending.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ending;
}

Geometry read_geometry(const std::string& path, const ReadOptions& options) {
  detail::check_input_file(path); // before the ending: a missing file is missing, whatever its name
  const std::string ending = detail::reader_ending(path);
  if (ending != "xyz" && ending != "ply" && ending != "off" && ending != "obj" && ending != "stl")
    throw InvalidInput(path,
                       "unknown file ending '" + detail::shown(ending) + "' (expected .xyz .pwn .ply .off .obj .stl)");
  Geometry g;
  run_controlled(options.control, [&] {
    detail::Input in(path, options);
    if (in.empty()) throw InvalidInput(path, "file is empty");
    g = ending == "xyz"   ? detail::read_xyz(in, options)
        : ending == "ply" ? detail::read_ply(in, options)
        : ending == "off" ? detail::read_off(in, options)
        : ending == "obj" ? detail::read_obj(in, options)
                          : detail::read_stl(in, options);
    validate(path, g);
  });
  return g;
}

} // namespace ffit
