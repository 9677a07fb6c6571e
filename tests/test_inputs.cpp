// The library side of each class the adversarial probe found: text read by lines and
// checked against what it declares, inputs read once (pipes), outputs onto special files,
// numbers at the edges of double, far glitches, featureless regions.
#include <catch2/catch.hpp>

#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ffit/distance/distance.h"
#include "ffit/extend/report.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/bump.h"
#include "support.h"

using namespace ffit;
using ffit::test::write_file;

namespace {

template <class F>
std::string input_error(F f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

template <class F>
std::string argument_error(F f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

// `problem` in the message of reading `path`, and the message one line naming the file.
void check_refused(const std::string& path, const std::string& problem) {
  const std::string message = input_error([&] { read_geometry(path); });
  INFO(message);
  CHECK(message.rfind(path + ": ", 0) == 0);
  CHECK(message.find(problem) != std::string::npos);
  CHECK(message.find('\n') == std::string::npos);
}

// A noisy square plate of side 16 in the plane z = 0, `n` points, seeded.
Geometry plate(std::size_t n, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-8, 8);
  std::normal_distribution<double> z(0, noise);
  Geometry g;
  for (std::size_t i = 0; i < n; ++i) g.points.emplace_back(u(rng), u(rng), z(rng));
  return g;
}

// A bump of height 1.5 and radius 3 in the middle of a 16 x 16 plate, noise 0.01.
Geometry bump_scan(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-8, 8);
  std::normal_distribution<double> z(0, 0.01);
  Geometry g;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng), r2 = (x * x + y * y) / 9;
    g.points.emplace_back(x, y, (r2 < 1 ? 1.5 * std::pow(1 - r2, 3) : 0.0) + z(rng));
  }
  return g;
}

} // namespace

TEST_CASE("text formats are read by lines and checked against what they declare", "[io][robustness]") {
  const auto dir = test::temp_dir("lines");
  // decimal commas, as European locales export, are named, not read as more columns
  check_refused(write_file(dir / "comma.xyz", "-4,88 -4,87 0,003\n1,5 2,5 0,1\n"),
                "line 1 writes a number with a decimal comma ('-4,88')");
  check_refused(write_file(dir / "semicolon.xyz", "-4,88;-4,87;0,003\n"), "decimal comma");
  // CSV with commas or semicolons between numbers is read
  CHECK(read_geometry(write_file(dir / "csv.xyz", "1.5,2.5,3.5\n1, 2, 3\n4;5;6\n")).points.size() == 3);
  check_refused(write_file(dir / "trailing.xyz", "1,2,3,\n"), "line 1 is malformed");
  check_refused(write_file(dir / "four.xyz", "0 0 0 1\n"), "line 1 is malformed: it holds 4 numbers");
  // a count line must hold
  CHECK(read_geometry(write_file(dir / "count.xyz", "3\n0 0 0\n1 0 0\n0 1 0\n")).points.size() == 3);
  check_refused(write_file(dir / "lying.xyz", "4\n0 0 0\n1 0 0\n0 1 0\n"),
                "line 1 declares 4 points, the file holds 3");
  // colours are not normals; normals are
  const Geometry rgb = read_geometry(write_file(dir / "rgb.xyz", "0 0 0 255 128 0\n1 0 0 12 200 3\n0 1 0 0 0 255\n"));
  CHECK(rgb.points.size() == 3);
  CHECK_FALSE(rgb.has_normals());
  const Geometry normals = read_geometry(write_file(dir / "normals.xyz", "0 0 0 0 0 1\n1 0 0 0 0 2\n0 1 0 0 1 0\n"));
  CHECK(normals.has_normals());
  // numbers a double cannot hold are named as such (an underflow is not "non-finite")
  check_refused(write_file(dir / "under.xyz", "1e-400 0 0\n"),
                "line 1 has a number too small for a double to hold ('1e-400'");
  check_refused(write_file(dir / "over.xyz", "0 0 0\n1e400 0 0\n"),
                "line 2 has a number too large for a double ('1e400'");
  CHECK(read_geometry(write_file(dir / "subnormal.xyz", "1e-310 0 0\n")).points[0].x() == 1e-310);
  // a UTF-8 byte-order mark is skipped, in every text format
  CHECK(read_geometry(write_file(dir / "bom.xyz",
                                 "\xEF\xBB\xBF"
                                 "0 0 0\n1 0 0\n"))
            .points.size() == 2);
  CHECK(read_geometry(write_file(dir / "bom.off",
                                 "\xEF\xBB\xBF"
                                 "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"))
            .faces.size() == 1);
  CHECK(read_geometry(write_file(dir / "bom.obj",
                                 "\xEF\xBB\xBF"
                                 "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))
            .faces.size() == 1);

  // ASCII PLY: one element a line, exactly what the header declares
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  check_refused(write_file(dir / "extra.ply", head + "end_header\n0 0 0 0.5\n1 0 0 0.5\n0 1 0 0.5\n"),
                "line 8 (vertex 0) holds 4 values, more than the 3 its header declares for a vertex");
  check_refused(
      write_file(dir / "missing.ply", head + "end_header\n0.000 0.000 0.000\n1.000 0.000\n0.000 1.000 0.000\n"),
      "line 9 (vertex 1) holds 2 values; the header declares 3 for a vertex");
  check_refused(write_file(dir / "more.ply", head + "end_header\n0 0 0\n1 0 0\n0 1 0\n5 5 5\n"),
                "line 11 holds data after the last element its header declares");
  check_refused(
      write_file(
          dir / "list.ply",
          head + "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n"),
      "line 13 (face 0) has a list of 3 items but 2 values follow");
  check_refused(write_file(dir / "short.ply", head + "end_header\n0 0 0\n1 0 0\n"), "is truncated");
  {
    // a header of 10,000 comments is a header
    std::string comments = "ply\nformat ascii 1.0\n";
    for (int i = 0; i < 10000; ++i) comments += "comment line " + std::to_string(i) + "\n";
    CHECK(read_geometry(
              write_file(
                  dir / "comments.ply",
                  comments +
                      "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"))
              .points.size() == 1);
  }
  {
    // binary PLY: bytes after the declared data mean its counts are wrong
    std::string text =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double "
        "z\nend_header\n";
    const double v[6] = {1, 2, 3, 4, 5, 6};
    text.append(reinterpret_cast<const char*>(v), sizeof v);
    check_refused(write_file(dir / "over.ply", text), "holds 24 bytes after the data its header declares");
    CHECK(read_geometry(write_file(dir / "newline.ply", text.substr(0, text.size() - 24) + "\n")).points.size() == 1);
  }
  // OFF: nothing after the faces it declares
  check_refused(write_file(dir / "more.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n"),
                "line 7 holds more than the 3 vertices and 1 face its header declares");
  CHECK(read_geometry(write_file(dir / "colour.off",
                                 "OFF\n3 1 0\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2 0.5 0.5 0.5\n"))
            .faces.size() == 1);

  // OBJ: a file of vertices is a point set; negative references count back; texture refs
  const Geometry cloud =
      read_geometry(write_file(dir / "points.obj", "# points\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\n"));
  CHECK(cloud.points.size() == 4);
  CHECK_FALSE(cloud.is_mesh());
  const Geometry refs = read_geometry(write_file(
      dir / "refs.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf -3/1/1 -2/1/1 -1/1/1\nf 1//1 2//1 3//1\n"));
  REQUIRE(refs.faces.size() == 2);
  CHECK(refs.faces[0] == Face{0, 1, 2});
  check_refused(write_file(dir / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"),
                "line 4: face 0 has a vertex reference '0'");
  check_refused(write_file(dir / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"),
                "face 0 has 4 vertices");
  check_refused(write_file(dir / "junk.obj", "v 0 0 0\nwhat is this\n"), "line 2 is not an OBJ statement ('what')");
  check_refused(write_file(dir / "short.obj", "v 0 0\n"), "line 1: a vertex takes 3 numbers");

  // STL: corners at one position are one vertex; the point limit counts vertices, not corners
  std::string stl = "solid s\n";
  for (int i = 0; i < 8; ++i) // a fan of 8 triangles around the origin: 10 vertices, 24 corners
    stl += "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex " + std::to_string(std::cos(i)) + " " +
           std::to_string(std::sin(i)) + " 0\nvertex " + std::to_string(std::cos(i + 1)) + " " +
           std::to_string(std::sin(i + 1)) + " 0\nendloop\nendfacet\n";
  stl += "endsolid s\n";
  const std::string fan = write_file(dir / "fan.stl", stl);
  ReadOptions ten;
  ten.max_points = 10;
  const Geometry fan_mesh = read_geometry(fan, ten);
  CHECK(fan_mesh.points.size() == 10);
  CHECK(fan_mesh.faces.size() == 8);
  check_refused(write_file(dir / "four.stl",
                           "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex "
                           "0 1 0\nendloop\nendfacet\nendsolid s\n"),
                "facet 0 has 4 vertices");
  {
    std::string binary(80, ' ');
    const std::uint32_t count = 1;
    binary.append(reinterpret_cast<const char*>(&count), 4);
    const float tri[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0};
    binary.append(reinterpret_cast<const char*>(tri), sizeof tri);
    binary.append(2, '\0');
    CHECK(read_geometry(write_file(dir / "one.stl", binary)).faces.size() == 1);
    check_refused(write_file(dir / "padded.stl", binary + std::string(50, '\0')),
                  "holds 50 bytes more than the 1 triangle its header declares");
    // a binary file whose header starts with "solid" is binary by its size
    CHECK(read_geometry(write_file(dir / "solid-header.stl", "solid" + binary.substr(5))).faces.size() == 1);
  }
  // placeholders for missing values are named
  check_refused(write_file(dir / "fltmax.xyz", "0 0 0\n3.40282347e+38 0 0\n"),
                "point 1 has the coordinate 3.40282e+38 (the largest float, FLT_MAX)");
  check_refused(write_file(dir / "dblmax.off", "OFF\n3 0 0\n0 0 0\n1.7976931348623157e308 0 0\n0 1 0\n"),
                "(the largest double, DBL_MAX)");
}

TEST_CASE("an input is opened once and read as a stream: a named pipe loses nothing", "[io][robustness]") {
  const auto dir = test::temp_dir("fifo");
  std::string text;
  for (int i = 0; i < 1600; ++i) text += std::to_string(i % 40) + " " + std::to_string(i / 40) + " 0.5\n";
  const std::string fifo = (dir / "pipe.xyz").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  std::thread writer([&] {
    const int fd = ::open(fifo.c_str(), O_WRONLY);
    // slowly, in pieces: a stream brings its bytes as they come
    for (std::size_t at = 0; at < text.size(); at += 997) {
      const std::size_t n = std::min<std::size_t>(997, text.size() - at);
      CHECK(::write(fd, text.data() + at, n) == static_cast<ssize_t>(n));
    }
    ::close(fd);
  });
  const Geometry g = read_geometry(fifo);
  writer.join();
  CHECK(g.points.size() == 1600);
  CHECK(g.points.back() == Point(39, 39, 0.5));
  // a stream of a binary format (no size to judge it by) too
  const Geometry mesh = test::plane_grid(5, 1.0);
  const std::string ply = (dir / "grid.ply").string(), pipe_ply = (dir / "pipe.ply").string();
  write_geometry(ply, mesh);
  REQUIRE(::mkfifo(pipe_ply.c_str(), 0600) == 0);
  const std::string bytes = test::read_text(ply);
  std::thread ply_writer([&] {
    const int fd = ::open(pipe_ply.c_str(), O_WRONLY);
    CHECK(::write(fd, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size()));
    ::close(fd);
  });
  const Geometry back = read_geometry(pipe_ply);
  ply_writer.join();
  CHECK(back.faces == mesh.faces);
  // and STL, binary and ASCII, whose size is not known: told apart by their first bytes
  std::string binary(80, ' ');
  const std::uint32_t count = 2;
  binary.append(reinterpret_cast<const char*>(&count), 4);
  const float tris[2][12] = {{0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 0}};
  for (const auto& t : tris) binary.append(reinterpret_cast<const char*>(t), sizeof t), binary.append(2, '\0');
  const std::string ascii =
      "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid "
      "s\n";
  for (const std::string* bytes : std::vector<const std::string*>{&binary, &ascii}) {
    const std::string pipe_stl = (dir / (bytes == &binary ? "binary.stl" : "ascii.stl")).string();
    REQUIRE(::mkfifo(pipe_stl.c_str(), 0600) == 0);
    std::thread stl_writer([&] {
      const int fd = ::open(pipe_stl.c_str(), O_WRONLY);
      CHECK(::write(fd, bytes->data(), bytes->size()) == static_cast<ssize_t>(bytes->size()));
      ::close(fd);
    });
    const Geometry stl = read_geometry(pipe_stl);
    stl_writer.join();
    CHECK(stl.faces.size() == (bytes == &binary ? 2u : 1u));
    CHECK(stl.points.size() == (bytes == &binary ? 4u : 3u)); // shared corners merged
  }
}

TEST_CASE("outputs onto devices, pipes and links are written to, never replaced", "[io][outputs][robustness]") {
  const auto dir = test::temp_dir("targets");
  struct stat st {};
  // a character device: written in place (/dev/null stays a device)
  {
    OutputFiles outputs;
    write_text_file(outputs, "/dev/null", "report\n");
    outputs.commit();
  }
  REQUIRE(::stat("/dev/null", &st) == 0);
  CHECK(S_ISCHR(st.st_mode));
  CHECK(resolve_output("/dev/null").kind == OutputTarget::Kind::device);
  // a full device: the write fails with its reason, and no other output of the batch appears
  const std::string other = (dir / "other.txt").string();
  {
    OutputFiles outputs;
    write_text_file(outputs, other, "x");
    write_text_file(outputs, "/dev/full", "report\n");
    try {
      outputs.commit();
      FAIL("writing to /dev/full succeeded");
    } catch (const IOError& e) {
      CHECK(std::string(e.what()) == "/dev/full: writing failed (No space left on device)");
    }
  }
  CHECK_FALSE(std::filesystem::exists(other));
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    CHECK(entry.path().filename().string().find(".tmp-") == std::string::npos);
  // a named pipe: written to its reader
  const std::string fifo = (dir / "out.json").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  std::string received;
  std::thread reader([&] { received = test::read_text(fifo); });
  {
    OutputFiles outputs;
    write_text_file(outputs, fifo, "through the pipe\n");
    outputs.commit();
  }
  reader.join();
  CHECK(received == "through the pipe\n");
  REQUIRE(::lstat(fifo.c_str(), &st) == 0);
  CHECK(S_ISFIFO(st.st_mode));
  // a symbolic link: written through, the link stays; a dangling one creates its target
  const std::string target = write_file(dir / "target.json", "old");
  const std::string link = (dir / "link.json").string();
  std::filesystem::create_symlink("target.json", link);
  write_text_file(link, "new");
  CHECK(test::read_text(target) == "new");
  CHECK(std::filesystem::is_symlink(link));
  const std::string dangling = (dir / "dangling.json").string();
  std::filesystem::create_symlink("made.json", dangling);
  write_text_file(dangling, "made");
  CHECK(test::read_text((dir / "made.json").string()) == "made");
  CHECK(std::filesystem::is_symlink(dangling));
  // two names of one file are one target; a descriptor of this process is a stream
  CHECK(resolve_output(link).identity == resolve_output(target).identity);
  CHECK(resolve_output((dir / "." / "new.json").string()).identity ==
        resolve_output((dir / "new.json").string()).identity);
  CHECK(resolve_output("/dev/stdout").kind == OutputTarget::Kind::stream);
  CHECK(resolve_output("/dev/stdout").fd == 1);
  CHECK(resolve_output("-").identity == resolve_output("/proc/self/fd/1").identity);
  // what cannot be written is refused before any work, with a reason
  CHECK(argument_error([&] {
          resolve_output("/proc/ffit-test.json", "--json");
        }).find("is on /proc, a kernel file system") != std::string::npos);
  CHECK(argument_error([&] {
          resolve_output((dir / "missing" / "x.json").string(), "--json");
        }).find("does not exist") != std::string::npos);
  CHECK(argument_error([&] { resolve_output((dir / std::string(300, 'n')).string(), "--json"); }).find("--json '") ==
        0);
  // a name of 250 bytes is written (its temporary file's name is shortened)
  const std::string long_name = (dir / (std::string(245, 'l') + ".json")).string();
  write_text_file(long_name, "long");
  CHECK(test::read_text(long_name) == "long");
  const std::string loop = (dir / "loop.json").string();
  std::filesystem::create_symlink("loop.json", loop);
  CHECK(argument_error([&] { resolve_output(loop, "--json"); }).find("a loop of symbolic links") != std::string::npos);
  // a file with another hard link is rewritten in place: both names see the new content
  const std::string first = write_file(dir / "first.json", "old");
  const std::string second = (dir / "second.json").string();
  std::filesystem::create_hard_link(first, second);
  CHECK(resolve_output(first).kind == OutputTarget::Kind::linked);
  write_text_file(first, "new content");
  CHECK(test::read_text(second) == "new content");
  // a mesh to a device or a descriptor without an ending goes as binary PLY
  CHECK(geometry_format("/dev/null") == "ply");
  CHECK(geometry_format("-") == "ply");
  CHECK(geometry_format((dir / "x.off").string()) == "off");
  CHECK_THROWS_AS(geometry_format((dir / "x.stl").string()), InvalidArgument);
  // a replaced file keeps its permissions
  const std::string locked = write_file(dir / "mode.txt", "a");
  ::chmod(locked.c_str(), 0640);
  write_text_file(locked, "b");
  REQUIRE(::stat(locked.c_str(), &st) == 0);
  CHECK((st.st_mode & 0777) == 0640);
}

TEST_CASE("the frame is robust to far glitches and overflow-free at any magnitude", "[kernel][robustness]") {
  std::vector<Point> points;
  for (int i = 0; i < 100; ++i) points.emplace_back(i % 10, i / 10, 0);
  points.emplace_back(1e10, 0, 0); // a glitch far off
  const Frame f = robust_frame(points);
  CHECK((f.offset - Vec3(5, 5, 0)).norm() < 1.5);
  CHECK(f.scale > 2);
  CHECK(f.scale < 6);
  CHECK_NOTHROW(check_far_points(points, f, "scan.xyz"));
  points.emplace_back(1e30, 0, 0);
  const std::string message = input_error([&] { check_far_points(points, f, "scan.xyz"); });
  CHECK(message.find("scan.xyz: point 101 (1e+30, 0, 0) lies") == 0);
  CHECK(safe_distance(Vec3(1e300, 0, 0), Vec3(-1e300, 0, 0)) == Approx(2e300));
  CHECK(safe_distance(Vec3(3e-300, 0, 0), Vec3(0, 4e-300, 0)) == Approx(5e-300));
  // a sphere of 1e200 about a point 1e300 away holds none of the points near the origin
  const Roi roi = Roi::parse("sphere:1e300,0,0,1e200");
  CHECK_FALSE(roi.contains(Vec3(0, 0, 0)));
  CHECK(roi.contains(Vec3(1e300, 1e199, 0)));
  CHECK_THROWS_AS(Roi::parse("sphere:0,0,0,5,"), InvalidArgument);
  // vertex normals of a mesh at 1e200 and at 1e-200 are unit, not zero
  for (double s : {1e200, 1e-200}) {
    Geometry g = test::plane_grid(3, 1.0);
    for (Point& p : g.points) p = Point(p.x() * s, p.y() * s, p.z() * s);
    for (const Vector& n : vertex_normals(g.points, g.faces)) CHECK(std::sqrt(n.squared_length()) == Approx(1));
  }
}

TEST_CASE("a glitch far off neither moves nor stretches the fit; a placeholder is named", "[fitting][robustness]") {
  const Geometry clean = bump_scan(3000, 4);
  const FitResult reference = fit_template(prepare_region(clean, "bump.xyz"), TemplateType::bump);
  const auto& p0 = dynamic_cast<const BumpTemplate&>(*reference.fitted).params;
  CHECK(p0.height == Approx(1.5).epsilon(0.02));
  for (double far : {1e4, 1e7, 1e10}) {
    Geometry g = clean;
    g.points.emplace_back(16 * far, 0, 0);
    const Region region = prepare_region(g, "bump.xyz");
    const FitResult r = fit_template(region, TemplateType::bump);
    const auto& p = dynamic_cast<const BumpTemplate&>(*r.fitted).params;
    INFO("a point " << far << " region sizes away");
    CHECK(r.converged);
    CHECK(region.detached == 1);
    CHECK(p.height == Approx(p0.height).epsilon(1e-3));
    CHECK(p.radius_u == Approx(p0.radius_u).epsilon(1e-3));
    CHECK(p.radius_v == Approx(p0.radius_v).epsilon(1e-3));
    CHECK((p.pose.center - p0.pose.center).norm() < 1e-3);
  }
  // the glitch of a scan in UTM coordinates: a 0,0,0 among points near (5e5, 5.4e6, 300)
  Geometry utm = clean;
  for (Point& q : utm.points) q = Point(q.x() + 5e5, q.y() + 5.4e6, q.z() + 300);
  const FitResult shifted = fit_template(prepare_region(utm, "utm.xyz"), TemplateType::bump);
  utm.points.emplace_back(0, 0, 0);
  const FitResult glitched = fit_template(prepare_region(utm, "utm.xyz"), TemplateType::bump);
  const auto& a = dynamic_cast<const BumpTemplate&>(*shifted.fitted).params;
  const auto& b = dynamic_cast<const BumpTemplate&>(*glitched.fitted).params;
  CHECK(b.height == Approx(a.height).epsilon(1e-3));
  CHECK(b.radius_u == Approx(a.radius_u).epsilon(1e-3));
  CHECK((b.pose.center - a.pose.center).norm() < 1e-3);
  // twenty to a thousand copies of the glitch (each other's neighbours, a third of the scan at
  // most): detached from the region, which is fitted as if they were not there
  for (int copies : {20, 300, 1000}) {
    Geometry many = utm;
    for (int k = 1; k < copies; ++k) many.points.emplace_back(0, 0, 0);
    const Region region = prepare_region(many, "utm.xyz");
    CHECK(region.detached == static_cast<std::size_t>(copies));
    const FitResult fitted = fit_template(region, TemplateType::bump);
    const auto& m = dynamic_cast<const BumpTemplate&>(*fitted.fitted).params;
    INFO(copies << " copies");
    CHECK(m.height == Approx(a.height).epsilon(1e-6));
    CHECK(m.radius_u == Approx(a.radius_u).epsilon(1e-6));
  }
  Geometry sentinel = clean;
  sentinel.points.emplace_back(1e30, 0, 0);
  CHECK(input_error([&] { prepare_region(sentinel, "bump.xyz"); }).find("bump.xyz: point 3000 (1e+30, 0, 0) lies") ==
        0);
  // the same scan at 1e200 and at 1e-200: the same fit, scaled (no square overflows)
  for (double s : {1e200, 1e-200}) {
    Geometry g = clean;
    for (Point& q : g.points) q = Point(q.x() * s, q.y() * s, q.z() * s);
    const FitResult r = fit_template(prepare_region(g, "scaled.xyz"), TemplateType::bump);
    const auto& p = dynamic_cast<const BumpTemplate&>(*r.fitted).params;
    CHECK(p.height / s == Approx(p0.height).epsilon(1e-6));
    CHECK(p.radius_u / s == Approx(p0.radius_u).epsilon(1e-6));
  }
}

TEST_CASE("a featureless region is none, and a fit of a type that is not there fails as no feature",
          "[fitting][robustness][suite]") {
  // 72 noisy flat plates (12 seeds, noise 0.0001 to 0.03 of a 16 x 16 plate): one in five used to
  // throw "a mesh distance needs at least one non-degenerate face" from a bump start of NaN width
  int found = 0, regions = 0;
  const auto every = static_cast<unsigned>(test::suite_every());
  for (unsigned seed = 0; seed < 12; seed += every)
    for (double noise : {0.0001, 0.001, 0.003, 0.01, 0.02, 0.03}) {
      const Region region = prepare_region(plate(1600, noise, 100 * seed + static_cast<unsigned>(noise * 1e4)),
                                           "plate.xyz", test::engine());
      RecognizeOptions options;
      options.fit.engine = test::engine();
      const Recognition rec = recognize(region, options);
      INFO("seed " << seed << ", noise " << noise);
      CHECK(to_string(rec.type) == "none");
      for (const FitResult& c : rec.candidates) {
        CHECK(c.fitted->parameters().allFinite());
        CHECK(std::isfinite(c.sigma));
        found += c.found;
        if (!c.found) CHECK_FALSE(c.failure.empty());
      }
      ++regions;
    }
  CHECK(regions == 6 * static_cast<int>((12 + every - 1) / every));
  CHECK(found == 0);
  // a tilted plate far from the origin, and a tiny one
  Geometry tilted = plate(2000, 0.005, 7);
  for (Point& p : tilted.points) p = Point(1e5 + p.x(), p.y() * 0.8 - p.z() * 0.6, 300 + p.y() * 0.6 + p.z() * 0.8);
  CHECK(to_string(recognize(prepare_region(tilted, "tilted.xyz")).type) == "none");
  Geometry tiny = plate(400, 0.01, 3);
  for (Point& p : tiny.points) p = Point(p.x() * 1e-6, p.y() * 1e-6, p.z() * 1e-6);
  CHECK(to_string(recognize(prepare_region(tiny, "tiny.xyz")).type) == "none");
}

TEST_CASE("the Hausdorff distance reports the spacing it achieved", "[distance][robustness]") {
  // a 1000 x 1000 square of two triangles against four points: the farthest point of the square
  // from them is a Voronoi vertex inside it, (605, 500) at 637.18 from three of them, on no grid
  // (the cap of 64 intervals an edge of old sampled this square 22 apart while the report said 1)
  Geometry square;
  square.points = {Point(0, 0, 0), Point(1000, 0, 0), Point(1000, 1000, 0), Point(0, 1000, 0)};
  square.faces = {{0, 1, 2}, {0, 2, 3}};
  const PointSetDistance corners({Point(0, 0, 0), Point(1000, 0, 0), Point(0, 700, 0), Point(1000, 1000, 0)});
  const double truth = std::hypot(395.0, 500.0);
  for (double spacing : {50.0, 5.0, 1.0}) {
    HausdorffSampling sampling;
    const double h = directed_hausdorff(square, corners, spacing, &sampling);
    INFO("spacing " << spacing << ": achieved " << sampling.spacing << ", " << sampling.samples << " samples, h " << h);
    CHECK(sampling.spacing <= spacing);
    CHECK(h <= truth + 1e-9);
    CHECK(h >= truth - sampling.spacing);
  }
  // a budget too small for the spacing asked: the spacing achieved says so, and holds
  HausdorffSampling coarse;
  const double h = directed_hausdorff(square, corners, 1.0, &coarse, 10000);
  CHECK(coarse.samples <= 10000);
  CHECK(coarse.spacing > 1.0);
  CHECK(h >= truth - coarse.spacing);
}

TEST_CASE("a track is the same at any scale of the data", "[extend][robustness]") {
  // the bundled figure-eight tube (radius 1) at 1e-9, 1 and 1e9: before the refits took their
  // center offsets in units of the radius, BFGS's absolute tolerances lost it at both ends
  const Geometry tube = read_geometry(test::data_file("samples/figure-eight-tube.off"));
  std::vector<Track> tracks;
  for (double s : {1e-9, 1.0, 1e9}) {
    std::vector<Point> points;
    for (const Point& p : tube.points) points.emplace_back(p.x() * s, p.y() * s, p.z() * s);
    const PointSetDistance data(points);
    tracks.push_back(track_tube(data, Vec3(17 * s, 0, 0)));
    tracks.back() = transformed(tracks.back(), Mat3::Identity(), Vec3::Zero(), 1 / s);
  }
  for (const Track& t : tracks) {
    CHECK(t.stopped_because == TrackStop::closed_loop);
    REQUIRE(t.steps.size() == tracks[1].steps.size());
    for (std::size_t i = 0; i < t.steps.size(); ++i) {
      CHECK(t.steps[i].value("radius") == Approx(tracks[1].steps[i].value("radius")).epsilon(1e-6));
      CHECK((t.steps[i].center - tracks[1].steps[i].center).norm() < 1e-6);
    }
  }
}

TEST_CASE("outputs are replaced all or none, and one that cannot be replaced is refused before the work",
          "[io][robustness]") {
  const auto dir = test::temp_dir("replace");
  // an immutable or append-only file (where the file system takes the flags): refused at once
  const std::string locked = write_file(dir / "locked.json", "old");
  if (std::system(("chattr +i '" + locked + "' 2>/dev/null").c_str()) == 0) {
    CHECK(argument_error([&] {
            resolve_output(locked, "--json");
          }).find("cannot be replaced (it is immutable or append-only") != std::string::npos);
    CHECK(std::system(("chattr -i '" + locked + "'").c_str()) == 0);
  }
  // two outputs, the second's folder made immutable after they were checked: the first keeps its old contents
  const std::string first = write_file(dir / "first.txt", "old first");
  std::filesystem::create_directories(dir / "sub");
  const std::string second = (dir / "sub" / "second.txt").string();
  OutputFiles outputs;
  write_text_file(outputs, first, "new first");
  write_text_file(outputs, second, "new second");
  // (the rename into it made to fail: by the immutable flag where the file system takes it, else
  // by taking away the write permission, which holds for all but root)
  const std::string sub = (dir / "sub").string();
  const bool flagged = std::system(("chattr +i '" + sub + "' 2>/dev/null").c_str()) == 0;
  if (!flagged) {
    if (::geteuid() == 0) {
      WARN("neither chattr nor permissions stop root here: the all-or-none replacement is not exercised");
      return;
    }
    std::filesystem::permissions(sub,
                                 std::filesystem::perms::owner_write | std::filesystem::perms::group_write |
                                     std::filesystem::perms::others_write,
                                 std::filesystem::perm_options::remove);
  }
  CHECK_THROWS_AS(outputs.commit(), IOError);
  if (flagged)
    CHECK(std::system(("chattr -i '" + sub + "'").c_str()) == 0);
  else
    std::filesystem::permissions(sub, std::filesystem::perms::owner_all, std::filesystem::perm_options::add);
  CHECK(test::read_text(first) == "old first");
  CHECK(!std::filesystem::exists(second));
  std::size_t left = 0; // (no temporary file or second name left behind)
  for (const auto& e : std::filesystem::directory_iterator(dir))
    left += e.path().filename().string().find(".tmp-") != std::string::npos;
  CHECK(left == 0);
}

TEST_CASE("faces and normals a reader does not take are refused, never read past; colours are not normals",
          "[io][robustness]") {
  const auto dir = test::temp_dir("columns");
  // PLY faces in forms ffit does not read, ASCII and binary: a single index, strips, faces under another name
  for (const bool binary : {false, true}) {
    const std::string format = binary ? "binary_little_endian" : "ascii";
    const std::string head =
        "ply\nformat " + format + " 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
    const struct {
      const char* element;
      const char* property;
      const char* problem;
    } forms[] = {{"face", "property int vertex_indices", "is a single int, not a list"},
                 {"tristrips", "property list int int vertex_indices", "holds vertex indices (triangle strips)"},
                 {"polygon", "property list uchar int vertex_index", "holds vertex indices (faces under another name)"},
                 {"face", "property list uchar int corners", "element 'face' has no list of vertex indices"}};
    for (const auto& f : forms) {
      INFO(format << ": " << f.element << " " << f.property);
      check_refused(write_file(dir / (std::string(f.element) + (binary ? "-b" : "-a") + ".ply"),
                               head + "element " + f.element + " 1\n" + f.property + "\nend_header\n"),
                    f.problem);
    }
  }
  // a non-finite normal in a PLY, ASCII and binary, is refused (it was set to zero); a huge one is normalized
  const std::string normals =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
  for (const char* bad : {"nan 0 1", "0 inf 1", "0 0 -inf"})
    check_refused(write_file(dir / "nan.ply", normals + "0 0 0 0 0 1\n1 0 0 " + bad + "\n0 1 0 0 0 1\n"),
                  "vertex 1 has a non-finite normal (NaN or Inf)");
  {
    std::string text =
        "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double "
        "z\n"
        "property double nx\nproperty double ny\nproperty double nz\nend_header\n";
    const double values[] = {0, 0, 0, 0, 0, 1, 1, 0, 0, std::nan(""), 0, 1};
    text.append(reinterpret_cast<const char*>(values), sizeof values);
    check_refused(write_file(dir / "nan-binary.ply", text), "vertex 1 has a non-finite normal");
  }
  const Geometry huge =
      read_geometry(write_file(dir / "huge.ply", normals + "0 0 0 0 0 1e38\n1 0 0 1e38 0 0\n0 1 0 0 1 0\n"));
  REQUIRE(huge.has_normals());
  CHECK(huge.normals[0] == Vector(0, 0, 1));
  CHECK(huge.normals[1] == Vector(1, 0, 0));
  // XYZ's columns 4 to 6: normals, colours (bytes or fractions, read past), or refused
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  const auto rows = [&](const std::function<std::string()>& extra) {
    std::string text;
    for (int i = 0; i < 50; ++i) text += std::to_string(u(rng)) + " " + std::to_string(u(rng)) + " 0 " + extra() + "\n";
    return text;
  };
  const auto fraction = [&] {
    return std::to_string(u(rng)) + " " + std::to_string(u(rng)) + " " + std::to_string(u(rng));
  };
  const auto byte = [&] { return std::to_string(static_cast<int>(255 * u(rng))) + " 7 200"; };
  const auto unit = [&] {
    Vec3 n(u(rng), u(rng), u(rng) + 0.1); // (in the positive octant: no negative value to tell them by)
    n.normalize();
    return std::to_string(n.x()) + " " + std::to_string(n.y()) + " " + std::to_string(n.z());
  };
  const auto signed_normal = [&] { return std::to_string(u(rng) - 0.5) + " " + std::to_string(u(rng) - 0.5) + " 3"; };
  CHECK_FALSE(read_geometry(write_file(dir / "fractions.xyz", rows(fraction))).has_normals());
  CHECK_FALSE(read_geometry(write_file(dir / "bytes.xyz", rows(byte))).has_normals());
  CHECK(read_geometry(write_file(dir / "unit.xyz", rows(unit))).has_normals());
  CHECK(read_geometry(write_file(dir / "signed.xyz", rows(signed_normal))).has_normals());
  check_refused(write_file(dir / "neither.xyz", rows([&] { return std::to_string(1 + 3 * u(rng)) + " 0.5 0.25"; })),
                "its columns 4 to 6 are neither normals");
}

TEST_CASE("a report is bounded in what it may hold, and says it at once", "[io][robustness]") {
  const auto dir = test::temp_dir("bounds");
  std::string steps;
  for (std::size_t i = 0; i < max_report_steps + 1; ++i)
    steps += std::string(i ? "," : "") + "{\"center\":[" + std::to_string(i) +
             ",0,0],\"axis\":[1,0,0],\"radius_u\":1,\"radius_v\":1}";
  const std::string many = "{\"template\":\"tube\",\"steps\":[" + steps + "]}";
  CHECK(input_error([&] {
          parse_report(many, "many.json");
        }).find("holds 200002 steps, more than a track of ffit holds") != std::string::npos);
  // a stop asked is heard while the text is parsed, not only once it is read in
  request_stop();
  CHECK_THROWS_AS(parse_report(many, "many.json"), Interrupted);
  clear_stop_request();
  // a file larger than a report may be is refused from its size, before a byte is read
  const std::string big = (dir / "big.json").string();
  {
    std::ofstream(big, std::ios::binary).close();
    std::filesystem::resize_file(big, std::uintmax_t{300} << 20);
  }
  CHECK(input_error([&] { read_report(big); }).find("holds 300 MB, more than 256 MB") != std::string::npos);
}
