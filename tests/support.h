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
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "ffit/distance/engine.h"
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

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

// The square patch of side L about a pose's center, along its axis.
inline Patch square_patch(const Pose& pose, double L) {
  Patch p;
  p.center = pose.center;
  p.reference = pose.axis();
  p.length_x = p.length_y = L;
  return p;
}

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

/// A regular n x n grid mesh of the square [-L/2, L/2]^2 in the plane z = height.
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

// `t.point(sample, J)` against central differences of `t.point(sample)` in each parameter, over
// every `stride`-th sample of the parts: the worst difference relative to the column's size (at
// least 1) and where it is, and the largest gap between the two overloads' points.
struct PointJacobianCheck {
  double worst = 0;
  std::string where;
  double value_gap = 0;
  bool columns_ok = true; // every J had one column per parameter
};
inline PointJacobianCheck check_point_jacobian(const FeatureTemplate& t, const std::vector<const PartLayout*>& parts,
                                               std::size_t stride = 1) {
  PointJacobianCheck c;
  const Eigen::VectorXd q0 = t.parameters();
  const std::unique_ptr<FeatureTemplate> copy = t.clone();
  for (const PartLayout* part : parts)
    for (std::size_t i = 0; i < part->samples.size(); i += stride) {
      const Sample& s = part->samples[i];
      Eigen::Matrix3Xd J;
      const Vec3 p = t.point(s, J);
      c.value_gap = std::max(c.value_gap, (p - t.point(s)).norm());
      if (J.cols() != q0.size()) {
        c.columns_ok = false;
        continue;
      }
      for (Eigen::Index k = 0; k < q0.size(); ++k) {
        const double h = 1e-6 * std::max(1.0, std::abs(q0[k]));
        Eigen::VectorXd qp = q0, qm = q0;
        qp[k] += h, qm[k] -= h;
        copy->set_parameters(qp);
        const Vec3 fp = copy->point(s);
        copy->set_parameters(qm);
        const Vec3 fm = copy->point(s);
        const double e = ((fp - fm) / (2 * h) - J.col(k)).norm() / std::max(1.0, J.col(k).norm());
        if (e > c.worst)
          c.worst = e, c.where = t.parameter_names()[static_cast<std::size_t>(k)] + " at piece " +
                                 std::to_string(s.piece) + " (" + std::to_string(s.s) + ", " + std::to_string(s.t) +
                                 ", " + std::to_string(s.w) + ")";
      }
    }
  return c;
}

inline std::string data_file(const std::string& relative) { return std::string(FFIT_DATA_DIR) + "/" + relative; }

} // namespace ffit::test
