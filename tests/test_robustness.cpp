// The fuzz targets' entry points (tests/fuzz/entries.h) on the inputs fuzzing once found
// (tests/fuzz/regressions/<target>/) and on a few hand-made ones: each must return normally.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "ffit/extend/track.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/stop.h"
#include "fuzz/entries.h"

namespace {

std::vector<std::uint8_t> bytes_of(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void run(const std::string& target, const std::string& text) {
  ffit::fuzz::run(target, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
}

} // namespace

TEST_CASE("the fuzz targets' findings stay fixed", "[robustness][fuzz]") {
  const std::filesystem::path root = std::filesystem::path(FFIT_SOURCE_DIR) / "tests" / "fuzz" / "regressions";
  std::size_t count = 0;
  for (const std::string& target : ffit::fuzz::targets()) {
    if (!std::filesystem::is_directory(root / target)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(root / target)) {
      const std::vector<std::uint8_t> bytes = bytes_of(entry.path());
      INFO(target << ": " << entry.path().filename().string());
      ffit::fuzz::run(target, bytes.data(), bytes.size()); // aborts on a broken invariant
      ++count;
    }
  }
  CHECK(count >= 1);
}

TEST_CASE("the fuzz targets take empty, tiny and hostile inputs", "[robustness][fuzz]") {
  for (const std::string& target : ffit::fuzz::targets()) {
    INFO(target);
    run(target, "");
    run(target, "\n");
    run(target, std::string(1000, '\xff'));
  }
  run("ply", "ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nproperty float x\nend_header\n");
  run("ply",
      "ply\nformat ascii 1.0\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n3 0 1 2\n3 "
      "5 5 5\n");
  run("off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  run("off", "OFF\n3 99999999 0\n0 0 0\n1 0 0\n0 1 0\n");
  run("obj", "v 0 0 0\nv 1 0 0\nf 1 2 9\n");
  run("obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  run("stl", "solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0\n");
  run("xyz", "1e400 0 0\n");
  run("report",
      "{\"template\": \"bump\", \"params\": {\"center\": [0, 0, 0], \"normal\": [0, 0, 1], \"axis\": [0, 0, 1]}}");
  run("report", "{\"template\": \"tube\", \"steps\": [{\"center\": [0, 0, 0], \"axis\": [1, 0, 0], \"radius\": 1}]}");
  run("region", std::string(1, '\x03') + std::string(600, '\0')); // recognize 100 identical points
}

TEST_CASE("a stop requested in the middle of a track ends it with Interrupted", "[robustness][stop]") {
  const ffit::Geometry tube = ffit::read_geometry(std::string(FFIT_DATA_DIR) + "/samples/figure-eight-tube.off");
  const ffit::PointSetDistance data(tube.points);
  ffit::TrackOptions options;
  int steps = 0;
  options.progress = [&](const ffit::TrackStep&, int count) {
    steps = count;
    if (count == 20) ffit::request_stop(); // as the CLI's SIGINT handler does
  };
  CHECK_THROWS_AS(ffit::track_tube(data, ffit::Vec3(17, 0, 0), options), ffit::Interrupted);
  CHECK(steps == 20);
  ffit::clear_stop_request();
  options.progress = nullptr;
  CHECK(ffit::track_tube(data, ffit::Vec3(17, 0, 0), options).steps.size() > 100);
}

TEST_CASE("parallel loops stop between ranges when a stop is requested", "[robustness][stop]") {
  std::vector<int> done(200000, 0);
  const auto body = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) done[i] = 1;
    if (begin == 0) ffit::request_stop(); // after the first range
  };
  for (int threads : {1, 2}) {
    INFO(threads << " threads");
    std::fill(done.begin(), done.end(), 0);
    {
      const ffit::ThreadLimit limit(threads);
      CHECK_THROWS_AS(ffit::parallel_for(done.size(), body), ffit::Interrupted);
    }
    ffit::clear_stop_request();
    CHECK(std::count(done.begin(), done.end(), 1) < static_cast<long>(done.size()));
  }
  std::fill(done.begin(), done.end(), 0);
  ffit::parallel_for(done.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) done[i] = 1;
  });
  CHECK(std::count(done.begin(), done.end(), 1) == static_cast<long>(done.size()));
}
