// Shapes with analytic answers and small file helpers for the tests.
#pragma once

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "ffit/distance/engine.h"
#include "ffit/kernel/types.h"

namespace ffit::test {

/// The distance engine the fitting suites run on: cgal unless `FFIT_TEST_ENGINE` names another
/// (CI runs them on embree too where it is built).
inline Engine engine() {
  const char* text = std::getenv("FFIT_TEST_ENGINE");
  return text ? engine_from_string(text) : Engine::cgal;
}

/// Every how many cases the generated suites run: 1 (all of them) unless `FFIT_SUITE_EVERY` says
/// otherwise (CI's sanitizer build runs every eighth: the whole suite runs in Release).
inline std::size_t suite_every() {
  const char* text = std::getenv("FFIT_SUITE_EVERY");
  const long k = text ? std::strtol(text, nullptr, 10) : 1;
  return k >= 1 ? static_cast<std::size_t>(k) : 1;
}

/// Prints a confusion matrix of recognitions (rows: the truth, columns: what was recognized) under
/// a title, over the region types and none.
inline void print_confusion(const char* title, const std::map<std::string, std::map<std::string, int>>& confusion) {
  const std::vector<std::string> names = {"bump", "ridge", "hole", "step", "none"};
  std::printf("\n%s (rows: truth, columns: recognized):\n%8s", title, "");
  for (const std::string& n : names) std::printf(" %6s", n.c_str());
  std::printf("\n");
  for (const std::string& t : names) {
    std::printf("%8s", t.c_str());
    const auto row = confusion.find(t);
    for (const std::string& n : names) {
      int count = 0;
      if (row != confusion.end() && row->second.count(n)) count = row->second.at(n);
      std::printf(" %6d", count);
    }
    std::printf("\n");
  }
}

/// A regular n x n grid mesh of the square [-L/2, L/2]^2 in the plane z = height.
// A geometry's points as vectors.
inline std::vector<Vec3> eigen_points(const Geometry& g) {
  std::vector<Vec3> v;
  for (const Point& p : g.points) v.push_back(to_eigen(p));
  return v;
}

// The largest distance between the points of two equally long lists, pairwise.
inline double largest_move(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, (a[i] - b[i]).norm());
  return m;
}

inline Geometry plane_grid(int n, double L, double height = 0) {
  Geometry g;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) g.points.emplace_back(-L / 2 + L * i / (n - 1), -L / 2 + L * j / (n - 1), height);
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j) {
      const auto a = static_cast<std::uint32_t>(i * n + j);
      const auto b = a + static_cast<std::uint32_t>(n);
      g.faces.push_back({a, b, b + 1});
      g.faces.push_back({a, b + 1, a + 1});
    }
  return g;
}

/// n points spread evenly over the sphere of radius r (Fibonacci lattice).
inline Geometry sphere_points(std::size_t n, double r, const Vec3& center = Vec3::Zero()) {
  Geometry g;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1 - 2 * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double rho = std::sqrt(1 - z * z), phi = golden * static_cast<double>(i);
    g.points.push_back(to_point(center + r * Vec3(rho * std::cos(phi), rho * std::sin(phi), z)));
  }
  return g;
}

/// A UV sphere mesh of radius r with `rings` latitude rings and `segments` longitudes.
inline Geometry sphere_mesh(int rings, int segments, double r) {
  Geometry g;
  g.points.emplace_back(0, 0, r);
  for (int i = 1; i < rings; ++i) {
    const double theta = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * M_PI * j / segments;
      g.points.emplace_back(r * std::sin(theta) * std::cos(phi), r * std::sin(theta) * std::sin(phi),
                            r * std::cos(theta));
    }
  }
  g.points.emplace_back(0, 0, -r);
  const auto S = static_cast<std::uint32_t>(segments);
  auto ring = [&](int i, int j) {
    return 1 + static_cast<std::uint32_t>(i - 1) * S + static_cast<std::uint32_t>(j % segments);
  };
  const auto south = static_cast<std::uint32_t>(g.points.size() - 1);
  for (int j = 0; j < segments; ++j) {
    g.faces.push_back({0, ring(1, j), ring(1, j + 1)});
    for (int i = 1; i + 1 < rings; ++i) {
      g.faces.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      g.faces.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
    g.faces.push_back({ring(rings - 1, j), south, ring(rings - 1, j + 1)});
  }
  return g;
}

/// A fresh, empty folder for one test's files.
inline std::filesystem::path temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("ffit-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline std::string write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

inline std::string data_file(const std::string& relative) { return std::string(FFIT_DATA_DIR) + "/" + relative; }

} // namespace ffit::test
