/// \file
/// Reading scans and writing results. Readers pick the format by the file ending
/// (`.xyz .ply .off .obj .stl`, case-insensitive); writers write `.ply` (with per-vertex scalar
/// properties), `.off` and `.xyz`. Every write goes to a temporary file in the target's folder that is
/// renamed over the target only when complete, so a failed run never leaves a truncated file.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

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
};

/// Reads a point set or a triangle mesh.
///
/// `.xyz`: `x y z` or `x y z nx ny nz` per line; blank lines and lines starting with `#` are
/// skipped. `.ply` (ASCII or binary, faces optional, normals `nx ny nz` read when present),
/// `.off`, `.obj`, `.stl` are read with CGAL's IO. A file with faces gives a mesh, whose
/// `normals` are the faces' vertex normals (or the file's normals for a PLY that has them).
///
/// \throw InvalidInput, with the message `PATH: problem`, when the file is missing, is a
///   folder, has an unknown ending, is empty, holds no points, has a malformed line or header,
///   a non-finite coordinate, a face index out of range, or a face that is not a triangle; when
///   its header declares more data than the file holds (truncated) or more points than
///   `options.max_points`; and, when its ending's reader fails, names the format the content has
///   if it is another one ffit reads.
Geometry read_geometry(const std::string& path, const ReadOptions& options = {});

/// Per-vertex scalar properties to write with a PLY file (name -> one value per point).
using ScalarProperties = std::map<std::string, std::vector<double>>;

/// Output files that appear together or not at all. Each is written to a temporary file beside
/// its target (`TARGET.tmp-PID`); `commit()` renames them all over their targets. Until then no
/// target is touched, and the temporary files of a batch that is not committed (an error, a stop)
/// are removed when it is destroyed.
class OutputFiles {
public:
  OutputFiles();
  ~OutputFiles();
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;

  /// A stream to the temporary file for `path`. 	hrow IOError when it cannot be created.
  std::ostream& add(const std::string& path);

  /// Renames every file over its target. 	hrow Interrupted (stop.h), leaving every target as it
  /// was, when a stop was requested; IOError when a file could not be written.
  void commit();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Adds `geometry` to a batch of outputs, written by the ending of `path` (`write_geometry`).
void write_geometry(OutputFiles& outputs, const std::string& path, const Geometry& geometry,
                    const ScalarProperties& properties = {});

/// Adds `text` to a batch of outputs.
void write_text_file(OutputFiles& outputs, const std::string& path, const std::string& text);

/// Writes `geometry` (points, normals if present, faces if any) to `path` as binary little-endian
/// PLY, with every entry of `properties` as a `double` vertex property of that name.
/// \pre each property has one value per point. \throw IOError when the file cannot be written.
void write_ply(const std::string& path, const Geometry& geometry,
               const ScalarProperties& properties = {});

/// Writes `geometry` as ASCII OFF (17 significant digits). \throw IOError.
void write_off(const std::string& path, const Geometry& geometry);

/// Writes the points (and normals, if present) as ASCII XYZ, one point a line, 17 significant
/// digits. Faces and properties are not written. \throw IOError.
void write_xyz(const std::string& path, const Geometry& geometry);

/// Checks that `write_geometry` can write `path` (its ending), before any work is done.
/// \throw InvalidArgument for an ending other than `.ply`, `.off` or `.xyz`.
void check_geometry_ending(const std::string& path);

/// Writes by the file ending (`.ply`, `.off` or `.xyz`). \throw InvalidArgument for any other ending.
void write_geometry(const std::string& path, const Geometry& geometry,
                    const ScalarProperties& properties = {});

/// Writes `text` to `path` through a temporary file and a rename. \throw IOError.
void write_text_file(const std::string& path, const std::string& text);

/// The lower-case file ending without the dot ("" when there is none).
std::string file_ending(const std::string& path);

} // namespace ffit
