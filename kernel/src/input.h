// The kernel's private reading machinery, shared by the readers of each format (read_*.cpp):
// an input opened once and read forward once (a regular file, or a stream: a FIFO, a device),
// numbers parsed whole with what is wrong with them, and the sniffing of a file's real format.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ffit/kernel/io.h"
#include "ffit/kernel/types.h"

namespace ffit::detail {

/// An input opened once and read forward once. A regular file has a known size; anything else
/// (a named pipe, a character device) is a stream, read as its bytes come, at most `byte_limit`
/// of them. Reads poll the stop flag and give way to a signal (EINTR) when a stop was asked.
class Input {
 public:
  /// Opens `path` (which `check_input_file` found there). \throw InvalidInput naming it when it
  /// cannot be opened or read.
  Input(const std::string& path, const ReadOptions& options);
  ~Input();
  Input(const Input&) = delete;
  Input& operator=(const Input&) = delete;

  const std::string& path() const { return path_; }
  /// A regular file (its size known before reading), not a stream.
  bool regular() const { return regular_; }
  /// The file's size; for a stream, the bytes read so far (all of them after `read_all`).
  std::uintmax_t size() const { return regular_ ? size_ : consumed_ + (buffer_.size() - at_); }
  /// Whether the input holds no byte at all.
  bool empty();

  /// Up to `n` of the next bytes, not consumed (valid until the next call).
  std::string_view peek(std::size_t n);
  /// The next `n` bytes (fewer at the end), consumed (valid until the next call).
  std::string_view take(std::size_t n);
  /// The next line without its '\n' (and a '\r' before it); false at the end. Valid until the
  /// next call. \throw InvalidInput for a line longer than `max_line`.
  bool line(std::string_view& out);
  /// The number of the line `line` returned last (1-based).
  std::size_t line_number() const { return line_number_; }
  /// Skips a UTF-8 byte-order mark at the very start (text formats).
  void skip_bom();
  /// Reads a stream to its end (a regular file's size is known without it).
  void read_all();
  /// Bytes consumed so far.
  std::uintmax_t offset() const { return consumed_; }
  /// Whether every byte was consumed.
  bool at_end();

  /// The format the file's first bytes show ("ply", "off", "stl" or ""), judged at opening.
  const std::string& sniffed() const { return sniffed_; }
  /// \throw InvalidInput when the content is another format ffit reads than `ending` says.
  void check_not_other_format(const std::string& ending) const;

  static constexpr std::size_t max_line = std::size_t{1} << 20;

 private:
  bool fill(std::size_t n); // at least n unread bytes buffered; false if the input ends first

  std::string path_;
  int fd_ = -1;
  bool regular_ = false;
  std::uintmax_t size_ = 0;
  std::uintmax_t byte_limit_ = 0;
  std::string limit_name_; // what messages call the limit
  std::string buffer_;
  std::size_t at_ = 0;          // the first unread byte of buffer_
  std::uintmax_t consumed_ = 0; // bytes consumed since the start
  bool ended_ = false;          // the input gave its last byte
  std::size_t line_number_ = 0;
  std::string sniffed_;
  std::string ending_; // the reader's format, for the message when the content is another's
};

/// \throw InvalidInput naming `path` when it is missing, a folder, a socket, or not readable.
void check_input_file(const std::string& path);

/// What is wrong with a number, if anything.
enum class NumberStatus { ok, not_a_number, non_finite, too_large, too_small };

/// Parses `word` whole as a decimal number (a leading '+' allowed): `ok`, or `non_finite` for
/// NaN and Inf (with the value), `too_large` / `too_small` for what a double cannot hold.
NumberStatus parse_number(std::string_view word, double& value);

/// "line 12 has a number too large for a double ('1e400')" and so on: the problem of a word that
/// did not parse, for a message after `where`.
std::string number_problem(NumberStatus status, std::string_view word);

/// Splits `line` into words at spaces, tabs and carriage returns.
void split_words(std::string_view line, std::vector<std::string_view>& words);

/// `text` made printable and short for a message (control and non-ASCII bytes as '?').
std::string shown(std::string_view text, std::size_t most = 40);

/// The ending whose reader reads `path`: its file ending, `.pwn` (CGAL's points with normals,
/// x y z nx ny nz a line) read as `.xyz`.
std::string reader_ending(const std::string& path);

/// "1 face", "2 faces", "1 vertex", "3 vertices".
std::string count_text(std::uintmax_t n, const std::string& what);

/// Refuses `points` beyond `options.max_points`; `what` says how the count is known.
void check_point_limit(const std::string& path, std::uintmax_t points, const ReadOptions& options,
                       const std::string& what);
/// A mesh has about twice as many faces as vertices: four times the point limit is refused.
void check_face_limit(const std::string& path, std::uintmax_t faces, const ReadOptions& options,
                      const std::string& what = "declares");

[[noreturn]] void throw_not_triangle(const std::string& path, std::size_t face, std::uintmax_t corners);
/// A face's vertex index as a Face holds it. \throw InvalidInput unless a whole number below 2^32 - 1.
std::uint32_t face_index(const std::string& path, std::size_t face, double index);

// The readers of each format (read_xyz.cpp, read_ply.cpp, read_off.cpp, read_obj.cpp, read_stl.cpp).
Geometry read_xyz(Input& in, const ReadOptions& options);
Geometry read_ply(Input& in, const ReadOptions& options);
Geometry read_off(Input& in, const ReadOptions& options);
Geometry read_obj(Input& in, const ReadOptions& options);
Geometry read_stl(Input& in, const ReadOptions& options);

} // namespace ffit::detail
