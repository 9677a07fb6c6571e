/// \file
/// The small exception hierarchy of ffit. Bad input throws; an expected outcome of an algorithm
/// (no convergence, nothing to track) is a status value in its result, never an exception.
#pragma once

#include <stdexcept>
#include <string>

namespace ffit {

/// Base of every exception ffit throws on purpose.
class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// The input cannot be used: unreadable or malformed file, no points, non-finite coordinates,
/// a region of interest with too few points. The message is one line, `FILE: problem`.
class InvalidInput : public Error {
public:
  InvalidInput(const std::string& file, const std::string& problem)
      : Error(file.empty() ? problem : file + ": " + problem), file_(file), problem_(problem) {}
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }

private:
  std::string file_;
  std::string problem_;
};

/// Bad usage: an unknown flag value, contradictory options, a malformed `--roi`.
class InvalidArgument : public Error {
public:
  using Error::Error;
};

/// Writing an output file failed.
class IOError : public Error {
public:
  using Error::Error;
};

} // namespace ffit
