#include "brute_force.h"

#include <algorithm>

#include "../distance/src/triangle.h"

namespace ffit::bench {

double ScalarBrute::squared_distance(const Vec3& p) const {
  double best = 1e300;
  for (std::size_t i = 0; i + 2 < c_.size(); i += 3)
    best = std::min(best, (detail::closest_on_triangle(p, c_[i], c_[i + 1], c_[i + 2]) - p).squaredNorm());
  return best;
}

namespace {
enum Row { ax, ay, az, ux, uy, uz, vx, vy, vz, wx, wy, wz, nx, ny, nz, iu, iv, iw, g00, g01, g11, rows };
double clamp01(double x) { return x < 0 ? 0 : (x > 1 ? 1 : x); }
double sq(double x, double y, double z) { return x * x + y * y + z * z; }
} // namespace

VectorBrute::VectorBrute(const std::vector<Vec3>& corners) : n_(corners.size() / 3), rows_(rows * n_), d2_(n_) {
  for (std::size_t i = 0; i < n_; ++i) {
    const Vec3 a = corners[3 * i], u = corners[3 * i + 1] - a, v = corners[3 * i + 2] - a,
               w = corners[3 * i + 2] - corners[3 * i + 1];
    const Vec3 n = u.cross(v).normalized();
    const double uu = u.dot(u), uv = u.dot(v), vv = v.dot(v), det = uu * vv - uv * uv;
    const double row[rows] = {a.x(), a.y(),  a.z(),  u.x(),        u.y(),    u.z(),     v.x(),
                              v.y(), v.z(),  w.x(),  w.y(),        w.z(),    n.x(),     n.y(),
                              n.z(), 1 / uu, 1 / vv, 1 / w.dot(w), vv / det, -uv / det, uu / det};
    for (int r = 0; r < rows; ++r) rows_[r * n_ + i] = row[r];
  }
}

double VectorBrute::squared_distance(const Vec3& p) const {
  const double px = p.x(), py = p.y(), pz = p.z();
  const std::size_t m = n_;
  double* out = d2_.data();
  const double* A = rows_.data();
#pragma GCC ivdep // out does not alias A
  for (std::size_t i = 0; i < m; ++i) {
    const double qx = px - A[ax * m + i], qy = py - A[ay * m + i], qz = pz - A[az * m + i];
    const double Ux = A[ux * m + i], Uy = A[uy * m + i], Uz = A[uz * m + i];
    const double Vx = A[vx * m + i], Vy = A[vy * m + i], Vz = A[vz * m + i];
    const double Wx = A[wx * m + i], Wy = A[wy * m + i], Wz = A[wz * m + i];
    const double du = qx * Ux + qy * Uy + qz * Uz, dv = qx * Vx + qy * Vy + qz * Vz;
    const double s = A[g00 * m + i] * du + A[g01 * m + i] * dv,
                 t = A[g01 * m + i] * du + A[g11 * m + i] * dv; // barycentric
    const double h = qx * A[nx * m + i] + qy * A[ny * m + i] + qz * A[nz * m + i];
    const double tu = clamp01(du * A[iu * m + i]), tv = clamp01(dv * A[iv * m + i]);
    const double rx = qx - Ux, ry = qy - Uy, rz = qz - Uz; // p - b
    const double tw = clamp01((rx * Wx + ry * Wy + rz * Wz) * A[iw * m + i]);
    const double eu = sq(qx - tu * Ux, qy - tu * Uy, qz - tu * Uz), ev = sq(qx - tv * Vx, qy - tv * Vy, qz - tv * Vz);
    const double ew = sq(rx - tw * Wx, ry - tw * Wy, rz - tw * Wz);
    const double e1 = eu < ev ? eu : ev, edge = e1 < ew ? e1 : ew;
    const double r1 = s < t ? s : t, r = r1 < 1 - s - t ? r1 : 1 - s - t; // >= 0 inside the triangle
    out[i] = r >= 0 ? h * h : edge;
  }
  double best = 1e300;
  for (std::size_t i = 0; i < m; ++i) best = out[i] < best ? out[i] : best;
  return best;
}

} // namespace ffit::bench
