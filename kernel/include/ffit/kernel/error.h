/// \file
/// The small exception hierarchy of ffit. Bad input throws; an expected outcome of an algorithm
/// (no convergence, nothing to track) is a status value in its result, never an exception.
#pragma once

#include <cstdio>
#include <stdexcept>
#include <string>

namespace ffit {

/// `text` with every control character (a newline, an escape sequence quoted from a file) as '?':
/// error messages stay one line.
inline std::string one_line(std::string text) {
  for (char& c : text)
    if (static_cast<unsigned char>(c) < 32 || c == 127) c = '?';
  return text;
}

/// A number as a message shows it: `printf`'s `%g` with `digits` significant digits.
inline std::string message_number(double x, int digits = 6) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*g", digits, x);
  return text;
}

/// Base of every exception ffit throws on purpose. Its message is one line (`one_line`).
class Error : public std::runtime_error {
 public:
  /// An error with this message (made one line).
  explicit Error(const std::string& message) : std::runtime_error(one_line(message)) {}
};

/// The input cannot be used: unreadable or malformed file, no points, non-finite coordinates,
/// a region of interest with too few points. The message is one line, `FILE: problem`.
class InvalidInput : public Error {
 public:
  /// The problem with a file (an empty `file`: the message is the problem alone).
  InvalidInput(const std::string& file, const std::string& problem)
      : Error(file.empty() ? problem : file + ": " + problem), file_(file), problem_(problem) {}
  /// The file named.
  const std::string& file() const { return file_; }
  /// What is wrong with it.
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  std::string problem_;
};

/// Bad usage: an unknown flag value, contradictory options, a malformed `--roi`.
class InvalidArgument : public Error {
 public:
  using Error::Error; ///< an error with a message
};

/// An edit that cannot be made to a fitted feature (`ffit::deform`): a parameter it does not have,
/// a factor that is not positive, a measurement that is no edit's (a hole's chamfer), or a change
/// its surface cannot take (the plate around a hole folding over). The message says why in the
/// edit's own terms (a parameter's name, a factor).
class InvalidEdit : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument; ///< an error with a message
};

/// A number of a result that is not finite: an overflow somewhere (the input's numbers beyond what
/// ffit computes in doubles). A report refuses it rather than write it as JSON's null.
class Overflow : public Error {
 public:
  using Error::Error; ///< an error with a message
};

/// Writing an output file failed.
class IOError : public Error {
 public:
  using Error::Error; ///< an error with a message
};

} // namespace ffit
