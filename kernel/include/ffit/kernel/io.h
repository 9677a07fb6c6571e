/// \file
/// Reading scans and writing results. Readers pick the format by the file ending
/// (`.xyz .ply .off .obj .stl`, case-insensitive); they are ffit's own (one file a format in
/// kernel/src/, each reading its input once, forward, by lines for the text formats), not CGAL's.
/// Writers write `.ply` (with per-vertex scalar properties), `.off` and `.xyz`. Every write goes to a temporary file in
/// the target's folder that is renamed over the target only when complete, so a failed run never leaves a truncated
/// file.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "ffit/kernel/control.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"

namespace ffit {

/// The largest input read by default: 20 million points (a region set-up takes ~225 bytes a
/// point, benchmarks/REPORT.md, so about 4.5 GB at the limit).
constexpr std::size_t default_max_points = 20'000'000;

/// The largest `ReadOptions::max_points` (face indices are 32-bit, the PLY writer's signed).
constexpr std::size_t max_points_limit = 2'000'000'000;

/// Limits of `read_geometry`.
struct ReadOptions {
  /// Inputs with more points (for a file with a header, as its header declares) are refused
  /// before they are read; meshes with more than four times as many faces too. At most
  /// `max_points_limit`.
  std::size_t max_points = default_max_points;
  /// What messages call the limit (the tool's "--max-points").
  std::string limit_name = "ReadOptions::max_points";
  /// The read's callback and thread limit (control.h): it is asked as the reading goes (with
  /// progress 0 until the file is read, then 1), and its false stops the read (`Interrupted`).
  CallControl control;
};

/// Reads a point set or a triangle mesh. The file is opened once and read forward once, so a
/// named pipe or a device reads as a stream (at most 256 bytes a point of the limit).
///
/// `.xyz`: `x y z`, `x y z nx ny nz` or `x y z r g b` per line (numbers apart by spaces, tabs,
/// commas or semicolons; normals where a value is negative, nine rows in ten are of length 1, or
/// the values are whole numbers and half their rows or more of length 1 (`0 0 1`, `0 1 0`);
/// colours, whole numbers 0-255 or fractions 0-1, read past, and columns that are neither
/// refused); blank lines and lines
/// starting with `#` are skipped, and a first line of one whole number is the point count the file
/// must hold; `.pwn` (CGAL's points with normals) is read as `.xyz`. `.ply` (ASCII, one element a
/// line, or binary; faces optional, normals `nx ny nz` read when present), `.off`, `.obj` (a file without faces is a
/// point set), `.stl` (binary or ASCII; corners at one position are one vertex). A UTF-8 byte-order mark is skipped. A
/// file with faces gives a mesh, whose `normals` are the faces' vertex normals (a point set keeps the file's normals).
///
/// \throw InvalidInput, with the message `PATH: problem`, when the file is missing, is a folder
///   or a socket, has an unknown ending, is empty, holds no points, has a malformed line or
///   header (with its line), a number a double cannot hold, a non-finite coordinate, a
///   placeholder coordinate (the largest float or double), a non-finite normal, a face index out
///   of range, a face that is not a triangle, or faces in a form it does not read (a PLY's
///   triangle strips, a single index for a face's list); when it holds less or more than its header declares
///   (truncated, or data after the last element), or more points than `options.max_points`; and, when its ending's
///   reader fails, names the format the content has if it is another one ffit reads.
Geometry read_geometry(const std::string& path, const ReadOptions& options = {});

/// Per-vertex scalar properties to write with a PLY file (name -> one value per point).
using ScalarProperties = std::map<std::string, std::vector<double>>;
/// Per-vertex integer properties to write with a PLY file (name -> one value per point), as `int`.
using IntegerProperties = std::map<std::string, std::vector<int>>;

/// Where an output goes, resolved before any work by `resolve_output`.
struct OutputTarget {
  /// What kind of thing the output is.
  enum class Kind {
    file,   ///< a regular file (new, or replaced through a temporary file renamed over it)
    stream, ///< a descriptor of this process: "-" (standard output), /dev/stdout, /dev/fd/N
    device, ///< a character device or a named pipe, written in place
    linked  ///< a regular file with other names (hard links), rewritten in place so that every
            ///< name sees the new content (not atomically: a failure while writing it leaves it cut)
  };
  Kind kind = Kind::file; ///< what it is
  std::string given;      ///< the name as given
  std::string path;       ///< the file or device written (a symbolic link's target), "stdout" for "-"
  int fd = -1;            ///< a stream's descriptor
  std::string identity;   ///< the same for two names of one target (and for an input, file_identity)
  bool shareable = false; ///< a character device: two outputs may both go there (/dev/null)
};

/// Where `path` would be written, checked before any work: "-" is standard output; a descriptor
/// of this process (/dev/stdout, /dev/fd/N) is written to; a symbolic link is followed to its
/// target (which may be new); a character device or named pipe is written in place, and so is a
/// file with other hard links; anything else must be a regular file or a new name in a folder
/// that exists and takes new files.
/// \throw InvalidArgument, `LABEL 'PATH': problem`, for a missing folder, a folder, a socket, a
///   block device, a closed descriptor, a folder that is not writable or on a kernel file system
///   (/proc, /sys), a name longer than its file system takes, a loop of links.
OutputTarget resolve_output(const std::string& path, const std::string& label = "output");

/// The identity of an existing file (its device and inode) to compare with an output's; "" when
/// it does not exist.
std::string file_identity(const std::string& path);

/// Whether `path` is a named pipe or a character device: a stream, which can be read only once.
bool is_stream(const std::string& path);

/// Output files that appear together or not at all. A regular file is written to a temporary
/// file beside its target (`NAME.tmp-PID-K`) that `commit()` renames over it; a stream or device
/// output is held in memory and written at `commit()`, before any rename, so that a failure
/// there (a full device, a closed pipe) leaves every target as it was. Until then no target is
/// touched, and the temporary files of a batch that is not committed (an error, a stop) are
/// removed when it is destroyed.
class OutputFiles {
 public:
  OutputFiles();
  ~OutputFiles();
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;

  /// A stream to the output `path` ("-": standard output). \throw IOError when it cannot be made.
  std::ostream& add(const std::string& path);

  /// Writes the streams and devices, then renames every file over its target.
  /// \throw Interrupted (stop.h), leaving every target as it was, when a stop was requested;
  ///   IOError, with the system's reason, when an output could not be written.
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Adds `geometry` to a batch of outputs, written in `geometry_format(path)`.
void write_geometry(OutputFiles& outputs, const std::string& path, const Geometry& geometry,
                    const ScalarProperties& properties = {});

/// The same in binary PLY with `integers` as `int` vertex properties after the `double` ones.
/// \throw InvalidArgument when `path` is not written as PLY (`geometry_format`).
void write_geometry(OutputFiles& outputs, const std::string& path, const Geometry& geometry,
                    const ScalarProperties& properties, const IntegerProperties& integers);

/// Adds `text` to a batch of outputs.
void write_text_file(OutputFiles& outputs, const std::string& path, const std::string& text);

/// Writes `geometry` (points, normals if present, faces if any) to `path` as binary little-endian
/// PLY, with every entry of `properties` as a `double` vertex property of that name.
/// \pre each property has one value per point. \throw IOError when the file cannot be written.
void write_ply(const std::string& path, const Geometry& geometry, const ScalarProperties& properties = {});

/// Writes `geometry` as ASCII OFF (17 significant digits). \throw IOError.
void write_off(const std::string& path, const Geometry& geometry);

/// Writes the points (and normals, if present) as ASCII XYZ, one point a line, 17 significant
/// digits. Faces and properties are not written. \throw IOError.
void write_xyz(const std::string& path, const Geometry& geometry);

/// The format `write_geometry` writes `path` in: its ending (`ply`, `off` or `xyz`), or binary
/// `ply` for a device, a named pipe or a descriptor without one (`/dev/null`, `-`, `/dev/stdout`).
/// \throw InvalidArgument for any other ending.
std::string geometry_format(const std::string& path);

/// Checks that `write_geometry` can write `path` (`geometry_format`), before any work is done.
/// \throw InvalidArgument for an ending other than `.ply`, `.off` or `.xyz` on a file.
void check_geometry_ending(const std::string& path);

/// Checks a scan held in memory as `read_geometry` checks what it reads, with the same messages:
/// at least one point, every coordinate finite and none a placeholder for a missing value
/// (FLT_MAX, DBL_MAX), every face's vertices among the points, and none or one finite normal a
/// point. `prepare_region` calls it. \throw InvalidInput naming `source` and the first problem.
void check_geometry(const Geometry& geometry, const std::string& source);

/// Writes in `geometry_format(path)`. \throw InvalidArgument for an ending it does not write.
void write_geometry(const std::string& path, const Geometry& geometry, const ScalarProperties& properties = {});

/// Writes `text` to `path` through a temporary file and a rename. \throw IOError.
void write_text_file(const std::string& path, const std::string& text);

/// The lower-case file ending without the dot ("" when there is none).
std::string file_ending(const std::string& path);

} // namespace ffit
