// The fuzzed entry points (entries.h).
#include "entries.h"

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "../../apps/fit_report.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"

namespace ffit::fuzz {
namespace {

// A broken invariant: report it and abort, which libFuzzer (and ctest) records as a finding.
void check(bool condition, const char* what) {
  if (condition) return;
  std::fprintf(stderr, "ffit fuzz: invariant broken: %s\n", what);
  std::abort();
}

bool finite(const Vec3& v) { return v.allFinite(); }

// The bytes as a file with the given ending, removed when done.
class TempFile {
 public:
  TempFile(const std::uint8_t* data, std::size_t size, const std::string& ending)
      : path_((std::filesystem::temp_directory_path() / ("ffit-fuzz-" + std::to_string(::getpid()) + "." + ending))
                  .string()) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    check(static_cast<bool>(out), "the fuzz input could not be written to a temporary file");
  }
  ~TempFile() { std::remove(path_.c_str()); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void read_file(const std::uint8_t* data, std::size_t size, const std::string& ending) {
  const TempFile file(data, size, ending);
  Geometry g;
  try {
    g = read_geometry(file.path());
  } catch (const InvalidInput& e) {
    check(one_line(e.what()) == e.what(), "an error message spans lines or holds control characters");
    return;
  }
  check(!g.points.empty(), "a successful read holds no points");
  for (const Point& p : g.points)
    check(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()), "a point is not finite");
  check(g.normals.empty() || g.normals.size() == g.points.size(), "normals do not match points");
  for (const Face& f : g.faces)
    for (std::uint32_t v : f) check(v < g.points.size(), "a face refers to a vertex that is not there");
}

void read_report(const std::uint8_t* data, std::size_t size) {
  try {
    const cli::FittedFeature f = cli::parse_fit(std::string(reinterpret_cast<const char*>(data), size), "report.json");
    check(f.is_track ? !f.track.steps.empty() : f.single != nullptr, "a successful read describes no feature");
  } catch (const InvalidInput& e) {
    check(one_line(e.what()) == e.what(), "an error message spans lines or holds control characters");
  } catch (const InvalidArgument& e) {
    check(one_line(e.what()) == e.what(), "an error message spans lines or holds control characters");
  }
}

// Little-endian reads off the front of the bytes; zeros once they run out.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
  double int16(double unit) {
    const auto lo = byte(), hi = byte();
    return unit * static_cast<std::int16_t>(static_cast<std::uint16_t>(lo | (hi << 8)));
  }
  std::size_t left() const { return size_ - std::min(at_, size_); }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

void check_fit(const FitResult& r) {
  check(r.fitted != nullptr && r.start != nullptr, "a fit returned no template");
  check(std::isfinite(r.sigma) && r.sigma >= 0, "a fit's sigma is not a finite non-negative number");
  check(std::isfinite(r.mdhd) && std::isfinite(r.mdhd_reverse), "a fit's distances are not finite");
  check(r.fitted->parameters().allFinite(), "a fitted template's parameters are not finite");
}

// Points decoded from the bytes: a selector byte, ROI numbers, then int16 coordinate triples. The
// selector's bits 0-2 pick the work (0-2 a fit of a bump, ridge or hole, 3 recognition, 4 and 5
// a tube or ridge track, 6 and 7 a fit of a step), bit 3 the forward objective, bits 4-5 the ROI
// (sphere, box, or all), bit 6 a tiny frame (1e-6), bit 7 a far one (1e7 from the origin).
void fit_region(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  const std::uint8_t selector = in.byte();
  const int work = selector & 7;
  const bool forward = selector & 8;
  const int roi_kind = (selector >> 4) & 3; // 1 sphere, 2 box, else all
  const double unit = (selector & 64) ? 1e-6 / 256 : 1.0 / 256;
  const double offset = (selector & 128) ? 1e7 : 0;
  Roi roi;
  if (roi_kind == 1) {
    roi.kind = Roi::Kind::sphere;
    roi.center = Vec3(in.int16(unit * 64), in.int16(unit * 64), in.int16(unit * 64)) + Vec3::Constant(offset);
    roi.radius = std::abs(in.int16(unit * 64)) + unit;
  } else if (roi_kind == 2) {
    roi.kind = Roi::Kind::box;
    const Vec3 a(in.int16(unit * 64), in.int16(unit * 64), in.int16(unit * 64));
    const Vec3 b(in.int16(unit * 64), in.int16(unit * 64), in.int16(unit * 64));
    roi.min = a.cwiseMin(b) + Vec3::Constant(offset);
    roi.max = a.cwiseMax(b) + Vec3::Constant(offset);
  }
  Geometry g;
  while (in.left() >= 6 && g.points.size() < 200) {
    const double x = in.int16(unit), y = in.int16(unit), z = in.int16(unit);
    g.points.emplace_back(x + offset, y + offset, z + offset);
  }
  try {
    const Geometry region_geometry = select_region(g, roi, "fuzz");
    FitOptions options;
    options.direction = forward ? Direction::forward : Direction::reverse;
    // small stages, so that a run takes milliseconds (the code paths are those of the defaults)
    options.fine_density = 8;
    options.sigma_density = 12;
    options.coarse_points = 100;
    options.fine_points = 300;
    options.max_iterations = 25;
    if (work <= 3 || work >= 6) {
      const Region region = prepare_region(region_geometry, "fuzz");
      check(region.points.size() + region.detached + region.thinned == region_geometry.points.size(),
            "the region lost points");
      check(region.source.empty() || region.source.size() == region.points.size(),
            "the region's sources are not one a point");
      check(region.points.size() >= region.detached, "the region left out most of its points as detached");
      check(std::isfinite(region.scale) && region.scale > 0, "the region's scale is not positive");
      if (work != 3) {
        check_fit(fit_template(region, work < 3 ? static_cast<TemplateType>(work) : TemplateType::step, options));
      } else {
        RecognizeOptions recognize_options;
        recognize_options.fit = options;
        const Recognition r = recognize(region, recognize_options);
        bool named = !r.type;
        for (TemplateType t : region_types()) named = named || r.type == t;
        check(named, "recognize named no type");
        for (const FitResult& c : r.candidates) check_fit(c);
      }
    } else {
      const PointSetDistance tree(region_geometry.points);
      TrackOptions track_options;
      track_options.max_steps = 4;
      const Point& middle = region_geometry.points[region_geometry.points.size() / 2];
      const Vec3 start(middle.x(), middle.y(), middle.z());
      const Track t =
          work == 4 ? track_tube(tree, start, track_options, "fuzz") : track_ridge(tree, start, track_options, "fuzz");
      for (const TrackStep& s : t.steps) check(finite(s.center) && finite(s.axis), "a track step is not finite");
      check(t.stopped_because != TrackStop::none, "a track does not say why it stopped");
    }
  } catch (const InvalidInput& e) {
    check(one_line(e.what()) == e.what(), "an error message spans lines or holds control characters");
  }
}

} // namespace

const std::vector<std::string>& targets() {
  static const std::vector<std::string> names = {"xyz", "ply", "off", "obj", "stl", "report", "region"};
  return names;
}

void run(const std::string& name, const std::uint8_t* data, std::size_t size) {
  if (name == "report") return read_report(data, size);
  if (name == "region") return fit_region(data, size);
  read_file(data, size, name);
}

} // namespace ffit::fuzz
