// kernel/: poses, readers and writers, the error cases of every reader, region selection,
// surface checks.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>

#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/mesh_check.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/stop.h"
#include "support.h"

using namespace ffit;
using ffit::test::write_file;

namespace {

// The message of the InvalidInput that `f` throws ("" if it throws none).
template <class F>
std::string input_error(F f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

} // namespace

TEST_CASE("rotation vectors and matrices convert both ways", "[kernel][pose]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    Vec3 axis(unit(rng), unit(rng), unit(rng));
    axis.normalize();
    // angles from 0 to just below pi, including the series branch near 0
    const double angle = trial == 0 ? 0.0 : trial == 1 ? 1e-9 : M_PI * (trial % 50) / 50.0 + 1e-3;
    const Vec3 w = angle * axis;
    const Mat3 R = rotation_matrix(w);
    CHECK((R * R.transpose() - Mat3::Identity()).norm() < 1e-12);
    CHECK(R.determinant() == Approx(1).margin(1e-12));
    CHECK((R - Eigen::AngleAxisd(angle, axis).toRotationMatrix()).norm() < 1e-12);
    CHECK((rotation_matrix(rotation_vector(R)) - R).norm() < 1e-9);
  }
}

TEST_CASE("a pose built from center, normal and axis reports them back", "[kernel][pose]") {
  const Vec3 center(1, 2, 3), normal = Vec3(0.2, -0.3, 1).normalized();
  const Pose pose = Pose::from_axes(center, normal, Vec3(1, 1, 0));
  CHECK((pose.normal() - normal).norm() < 1e-12);
  CHECK(std::abs(pose.axis().dot(normal)) < 1e-12);
  CHECK(pose.axis().dot(Vec3(1, 1, 0)) > 0);
  CHECK((pose.v() - normal.cross(pose.axis())).norm() < 1e-12);
  const Vec3 local(0.5, -1, 2);
  CHECK((pose.to_local(pose.to_world(local)) - local).norm() < 1e-12);
  CHECK((pose.to_world(local) - (center + 0.5 * pose.axis() - pose.v() + 2 * pose.normal())).norm() < 1e-12);
  // an axis parallel to the normal still gives a valid frame
  const Pose degenerate = Pose::from_axes(center, normal, normal);
  CHECK(std::abs(degenerate.axis().dot(normal)) < 1e-12);
}

TEST_CASE("PLY, OFF and XYZ writers round-trip points, normals, faces and properties", "[kernel][io]") {
  const auto dir = test::temp_dir("io");
  Geometry g = test::plane_grid(6, 2.0, 0.25);
  g.points[7] = Point(0.1234567890123, -9.87654321e-5, 1e6 + 0.5);
  g.normals = vertex_normals(g.points, g.faces);
  std::vector<double> values(g.points.size());
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = 0.5 * static_cast<double>(i);

  for (const char* name : {"round.ply", "round.off", "round.xyz"}) {
    const std::string path = (dir / name).string();
    write_geometry(path, g, {{"distance", values}});
    const Geometry back = read_geometry(path);
    REQUIRE(back.points.size() == g.points.size());
    if (back.is_mesh()) REQUIRE(back.faces == g.faces);
    for (std::size_t i = 0; i < g.points.size(); ++i) CHECK(back.points[i] == g.points[i]);
    CHECK(back.has_normals());
  }
  // The PLY header names the scalar property for viewers.
  std::ifstream ply(dir / "round.ply", std::ios::binary);
  std::string header((std::istreambuf_iterator<char>(ply)), {});
  CHECK(header.find("property double distance") != std::string::npos);
  // No temporary file is left behind.
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    CHECK(entry.path().string().find(".tmp-") == std::string::npos);

  // A point set (no faces) with normals round-trips through PLY, normals included.
  Geometry cloud;
  cloud.points = {Point(0, 0, 0), Point(1, 0, 0), Point(0, 1, 0)};
  cloud.normals = {Vector(0, 0, 1), Vector(0, 1, 0), Vector(1, 0, 0)};
  const std::string cloud_path = (dir / "cloud.ply").string();
  write_ply(cloud_path, cloud);
  const Geometry cloud_back = read_geometry(cloud_path);
  REQUIRE(!cloud_back.is_mesh());
  REQUIRE(cloud_back.has_normals());
  for (std::size_t i = 0; i < 3; ++i) CHECK(cloud_back.normals[i] == cloud.normals[i]);
}

TEST_CASE("every reader reads a small file of its format", "[kernel][io]") {
  const auto dir = test::temp_dir("formats");
  const std::string xyz = write_file(dir / "a.xyz", "# comment\n0 0 0\n1 0 0  \n\n0 1 0\r\n");
  CHECK(read_geometry(xyz).points.size() == 3);
  const std::string xyzn = write_file(dir / "n.XYZ", "0 0 0 0 0 2\n1 0 0 0 0 1\n");
  const Geometry n = read_geometry(xyzn);
  REQUIRE(n.has_normals());
  CHECK(n.normals[0] == Vector(0, 0, 1)); // normalized
  const std::string obj = write_file(dir / "a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  CHECK(read_geometry(obj).faces.size() == 1);
  const std::string stl = write_file(dir / "a.stl",
                                     "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                     "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  const Geometry s = read_geometry(stl);
  CHECK(s.points.size() == 3);
  CHECK(s.faces.size() == 1);
  const std::string ply = write_file(dir / "a.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                     "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                     "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const Geometry p = read_geometry(ply);
  CHECK(p.faces.size() == 1);
  // mesh normals come from the faces' orientation
  REQUIRE(p.has_normals());
  CHECK(p.normals[0] == Vector(0, 0, 1));
}

TEST_CASE("real scans from ../shared/data are read with their sizes", "[kernel][io][data]") {
  const Geometry knot = read_geometry(test::data_file("cgal/knot.off"));
  CHECK(knot.points.size() == 2080);
  CHECK(knot.faces.size() == 4160);
  const Geometry aorta = read_geometry(test::data_file("vmtk/aorta-surface.stl"));
  CHECK(aorta.faces.size() == 12932);
  CHECK(aorta.points.size() == 6468);
  const Geometry lamp = read_geometry(test::data_file("pcl/lamppost.xyz"));
  CHECK(lamp.points.size() == 1771);
  CHECK(!lamp.is_mesh());
  // A non-orientable soup (Klein bottle) is read as a soup: no halfedge structure is required.
  const Geometry klein = read_geometry(test::data_file("mfem/klein_bottle.off"));
  CHECK(klein.faces.size() == 2304);
}

TEST_CASE("bad input throws InvalidInput naming the file and the problem", "[kernel][io][errors]") {
  const auto dir = test::temp_dir("errors");
  auto check = [](const std::string& path, const std::string& problem) {
    const std::string message = input_error([&] { read_geometry(path); });
    INFO(message);
    CHECK(message.find(path) == 0);
    CHECK(message.find(problem) != std::string::npos);
    CHECK(message.find('\n') == std::string::npos);
  };
  check((dir / "missing.xyz").string(), "no such file");
  check(write_file(dir / "a.txt", "0 0 0\n"), "unknown file ending");
  check(write_file(dir / "noending", "0 0 0\n"), "unknown file ending");
  std::filesystem::create_directory(dir / "really.xyz");
  check((dir / "really.xyz").string(), "is a directory");
  check(write_file(dir / "empty.xyz", ""), "file is empty");
  check(write_file(dir / "empty.off", ""), "file is empty");
  check(write_file(dir / "comments.xyz", "# only a comment\n\n"), "holds no points");
  check(write_file(dir / "nopoints.off", "OFF\n0 0 0\n"), "holds no points");
  check(write_file(dir / "nopoints.ply",
                   "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                   "property float z\nend_header\n"),
        "holds no points");
  check(write_file(dir / "nan.xyz", "0 0 0\n1 nan 0\n"), "line 2 has a non-finite number");
  check(write_file(dir / "inf.xyz", "0 0 0\n1 0 inf\n"), "line 2 has a non-finite number");
  check(write_file(dir / "huge.xyz", "0 0 0\n1 0 1e999\n"), "line 2 has a number too large for a double");
  check(write_file(dir / "malformed.xyz", "0 0 0\n1 0 zero\n"), "line 2 is malformed");
  check(write_file(dir / "four.xyz", "0 0 0\n1 0 0 1\n"), "line 2 is malformed");
  check(write_file(dir / "mixed.xyz", "0 0 0\n1 0 0 0 0 1\n"), "line 2 has 6 numbers");
  check(write_file(dir / "quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"), "face 0 has 4 vertices");
  check(write_file(dir / "garbage.off", "OFF\n3 1 0\n0 0 0\nbanana banana banana\n"),
        "line 4 should hold vertex 1 as 'x y z'");
  check(write_file(dir / "short.off", "OFF\n300 1 0\n0 0 0\n1 0 0\n"),
        "is truncated: its header declares 300 vertices and 1 face");
  check(write_file(dir / "cut.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        "is truncated: it ends after 1 of its 2 faces");
  check(write_file(dir / "negative.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n-10 0 1 2\n"), "line 6 should hold face 0");
  check(write_file(dir / "noheader.off", "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), "has no OFF header");
  {
    // element sizes that sum past 2^64 must not wrap around to a size the file holds
    std::string text =
        "ply\nformat binary_little_endian 1.0\nelement vertex 20000000\nproperty float x\nproperty float y\nproperty "
        "float z\n";
    for (int i = 0; i < 16; ++i) text += "element e" + std::to_string(i) + " 144115188075855871\nproperty double d\n";
    text += "end_header\n";
    check(write_file(dir / "wrap.ply", text), "is truncated: its header declares 20000000 vertices");
  }
  check(write_file(dir / "early.ply", "ply\nformat ascii 1.0\nproperty float x\nelement vertex 1\nend_header\n0\n"),
        "PLY header: a property comes before any element");
  check(write_file(dir / "off-content.ply", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        "holds an OFF file, not PLY");
  check(write_file(dir / "ply-content.off",
                   "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                   "property float z\nend_header\n0 0 0\n"),
        "holds a PLY file, not OFF");
  check(write_file(dir / "off-content.xyz", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        "holds an OFF file, not XYZ");
  check(write_file(dir / "badtype.ply",
                   "ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion x\nend_header\n0\n"),
        "property 'x' has an unknown type 'quaternion'");
  check(write_file(dir / "notply.ply", "hello\n"), "not a PLY file");
  {
    // binary PLY with a NaN coordinate
    std::string text =
        "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
        "property double y\nproperty double z\nend_header\n";
    const double values[6] = {0, 0, 0, 1, std::numeric_limits<double>::quiet_NaN(), 0};
    text.append(reinterpret_cast<const char*>(values), sizeof values);
    check(write_file(dir / "nan.ply", text), "point 1 has a non-finite coordinate");
  }
  {
    // truncated binary PLY: the header promises more vertices than the file holds
    std::string text =
        "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty double x\n"
        "property double y\nproperty double z\nend_header\n";
    const double values[3] = {0, 0, 0};
    text.append(reinterpret_cast<const char*>(values), sizeof values);
    check(write_file(dir / "short.ply", text),
          "is truncated: its header declares 100 vertices and 0 faces, at least 2400 bytes");
  }
  {
    // truncated binary STL: 10 triangles declared, 2 there
    std::string text(80, ' ');
    const std::uint32_t count = 10;
    text.append(reinterpret_cast<const char*>(&count), 4);
    text.append(100, '\0');
    check(write_file(dir / "short.stl", text),
          "is truncated: its header declares 10 triangles (584 bytes), the file has 184");
    check(write_file(dir / "tiny.stl", "abc"), "is truncated: a binary STL file has an 84-byte header");
  }
}

TEST_CASE("inputs above the point limit are refused before they are read", "[kernel][io][errors][limits]") {
  const auto dir = test::temp_dir("limits");
  ReadOptions options;
  options.max_points = 4;
  const auto message = [&](const std::string& path) { return input_error([&] { read_geometry(path, options); }); };
  const std::string five = write_file(dir / "five.xyz", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n");
  CHECK(message(five) == five + ": holds more than the limit of 4 points (ReadOptions::max_points)");
  const std::string ply = write_file(dir / "five.ply",
                                     "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\n"
                                     "property float y\nproperty float z\nend_header\n");
  CHECK(message(ply) == ply + ": declares 5 vertices, more than the limit of 4 points (ReadOptions::max_points)");
  // a header that claims far more than any file holds is refused at once, allocating nothing
  const std::string claim = write_file(dir / "claim.off", "OFF\n4000000000000 1 0\n0 0 0\n");
  CHECK(message(claim).find("declares 4000000000000 vertices, more than the limit") != std::string::npos);
  CHECK(input_error([&] { read_geometry(claim); }).find("more than the limit of 20000000 points") != std::string::npos);
  const std::string short_claim = write_file(dir / "short.off", "OFF\n4000 1 0\n0 0 0\n");
  CHECK(input_error([&] { read_geometry(short_claim); }).find("is truncated") != std::string::npos);
  options.max_points = 5;
  CHECK(read_geometry(five, options).points.size() == 5);
}

TEST_CASE("output files appear together on commit, or not at all", "[kernel][io][outputs]") {
  const auto dir = test::temp_dir("outputs");
  const auto a = (dir / "a.txt").string(), b = (dir / "b.off").string();
  const auto files_in_dir = [&] {
    std::size_t n = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) n += entry.is_regular_file();
    return n;
  };
  {
    OutputFiles outputs;
    write_text_file(outputs, a, "first");
    write_geometry(outputs, b, test::plane_grid(3, 1.0));
    CHECK(!std::filesystem::exists(a));
    CHECK(files_in_dir() == 2); // the temporary files
  }                             // not committed: both removed
  CHECK(files_in_dir() == 0);
  write_file(dir / "a.txt", "kept");
  {
    OutputFiles outputs;
    write_text_file(outputs, a, "second");
    request_stop();
    CHECK_THROWS_AS(outputs.commit(), Interrupted);
    clear_stop_request();
  }
  CHECK(test::read_text(a) == "kept");
  CHECK(files_in_dir() == 1);
  {
    OutputFiles outputs;
    write_text_file(outputs, a, "third");
    write_geometry(outputs, b, test::plane_grid(3, 1.0));
    outputs.commit();
  }
  CHECK(test::read_text(a) == "third");
  CHECK(read_geometry(b).faces.size() == 8);
  CHECK(files_in_dir() == 2);
}

TEST_CASE("a region of interest parses, selects and refuses too few points", "[kernel][roi]") {
  const Roi sphere = Roi::parse("sphere:1,2,3,0.5");
  CHECK(sphere.kind == Roi::Kind::sphere);
  CHECK(sphere.contains(Vec3(1, 2, 3.5)));
  CHECK_FALSE(sphere.contains(Vec3(1, 2, 3.51)));
  const Roi box = Roi::parse("box:-1,-1,-1,1,2,3");
  CHECK(box.contains(Vec3(1, 2, 3)));
  CHECK_FALSE(box.contains(Vec3(1.01, 0, 0)));
  for (const char* bad : {"cube:0,0,0,1", "sphere:1,2,3", "sphere:1,2,3,-1", "sphere:a,b,c,1", "box:0,0,0,1,1",
                          "box:1,0,0,0,1,1", "sphere:0,0,0,nan", "sphere", "sphere:1,2,,3"})
    CHECK_THROWS_AS(Roi::parse(bad), InvalidArgument);

  Geometry grid = test::plane_grid(11, 10.0);
  grid.normals = vertex_normals(grid.points, grid.faces);
  std::vector<std::size_t> indices;
  const Geometry region = select_region(grid, Roi::parse("box:-2.5,-2.5,-1,2.5,2.5,1"), "grid.off", &indices);
  CHECK(region.points.size() == 25); // x, y in {-2, -1, 0, 1, 2}
  CHECK(region.faces.size() == 32);  // 4 x 4 quads
  CHECK(region.has_normals());
  for (std::size_t i = 0; i < indices.size(); ++i) CHECK(region.points[i] == grid.points[indices[i]]);
  const std::string message = input_error([&] { select_region(grid, Roi::parse("sphere:0,0,0,1.5"), "grid.off"); });
  CHECK(message.find("grid.off: the region of interest selects 9 points; at least 10") == 0);
}

TEST_CASE("surface checks find self-intersections and degenerate faces", "[kernel][mesh_check]") {
  Mesh grid = to_mesh(test::plane_grid(5, 1.0));
  const SurfaceCheck clean = check_surface(grid);
  CHECK(clean.ok());
  CHECK(clean.boundary_loops == 1);
  // Two triangles that cross each other.
  Geometry crossing;
  crossing.points = {Point(0, 0, 0),      Point(2, 0, 0),     Point(0, 2, 0),
                     Point(0.5, 0.5, -1), Point(0.5, 0.5, 1), Point(3, 3, 0)};
  crossing.faces = {{0, 1, 2}, {3, 4, 5}};
  const SurfaceCheck crossed = check_surface(to_mesh(crossing));
  CHECK(crossed.self_intersections == 1);
  CHECK_FALSE(crossed.ok());
  // A closed sphere is outward oriented; reversed, it is not.
  Geometry sphere = test::sphere_mesh(12, 24, 1.0);
  const SurfaceCheck closed = check_surface(to_mesh(sphere));
  CHECK(closed.ok());
  CHECK(closed.closed());
  CHECK(closed.outward_oriented);
  for (Face& f : sphere.faces) std::swap(f[1], f[2]);
  CHECK_FALSE(check_surface(to_mesh(sphere)).outward_oriented);
  CHECK_FALSE(clean.outward_oriented); // open
  Geometry flat;
  flat.points = {Point(0, 0, 0), Point(1, 0, 0), Point(2, 0, 0)};
  flat.faces = {{0, 1, 2}};
  CHECK(check_surface(to_mesh(flat)).degenerate_faces == 1);
  // A soup that is not an oriented manifold cannot become a halfedge mesh.
  Geometry fan;
  fan.points = {Point(0, 0, 0), Point(1, 0, 0), Point(0, 1, 0), Point(0, -1, 0), Point(0, 0, 1)};
  fan.faces = {{0, 1, 2}, {0, 1, 3}, {0, 1, 4}}; // one edge shared by three faces
  CHECK_THROWS_AS(to_mesh(fan), InvalidInput);
}

// A mesh's region is its surface, not its vertices. A CAD-like square of two large
// triangles has four vertices; its region inside a sphere is a sample by area, the same on every
// run, inside the sphere, on the plane, with the faces' normal; a dense mesh keeps its vertices.
TEST_CASE("a mesh's region is its surface sampled by area", "[kernel][roi]") {
  Geometry square;
  square.points = {{-5, -5, 1}, {5, -5, 1}, {5, 5, 1}, {-5, 5, 1}};
  square.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  square.faces = {{0, 1, 2}, {0, 2, 3}};
  const Roi roi = Roi::parse("sphere:1,0,1,2");
  CHECK_THROWS_AS(select_region(square, roi, "square.off"), InvalidInput); // no vertex inside
  RegionSampling how;
  const Geometry g = region_of(square, roi, "square.off", 20000, &how);
  CHECK(how.method == "area");
  CHECK(how.faces == 2);
  CHECK(how.area == Approx(100));
  // 20,000 points over 100 square units, a disk of radius 2 of them: about 2,513
  CHECK(std::abs(static_cast<double>(g.points.size()) - 200 * 4 * M_PI) < 4 * std::sqrt(200 * 4 * M_PI));
  REQUIRE(g.has_normals());
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    CHECK(roi.contains(to_eigen(g.points[i])));
    CHECK(g.points[i].z() == Approx(1));
    CHECK(g.normals[i].z() == Approx(1));
  }
  const Geometry again = region_of(square, roi, "square.off");
  REQUIRE(again.points.size() == g.points.size());
  CHECK(again.points.back() == g.points.back());
  // a dense mesh (every vertex a sample already) keeps its vertices
  const Geometry grid = test::plane_grid(200, 10);
  RegionSampling dense;
  const Geometry kept = region_of(grid, Roi::parse("sphere:0,0,0,4"), "grid.off", 2000, &dense);
  CHECK(dense.method == "vertices");
  CHECK(kept.points.size() == dense.vertices);
  // a point set is its points
  Geometry cloud;
  cloud.points = grid.points;
  RegionSampling points;
  CHECK(region_of(cloud, Roi::parse("sphere:0,0,0,4"), "grid.xyz", 20000, &points).points.size() == dense.vertices);
  CHECK(points.method == "points");
}
