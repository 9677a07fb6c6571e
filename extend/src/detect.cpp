// Every feature of a whole scan (detect.h): candidates where no local base explains the scan
// and where its border encloses a void, each recognized in a region drawn by the rule about it.
#include "ffit/extend/detect.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include <Eigen/Dense>

#include "ffit/distance/distance.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit {
namespace {

// The rule the regions test measured: a sphere of this many footprints about the feature's centre.
constexpr double kRuleFootprints = 2.0;
// A part off its base is seen at a scale when the local bases' radius is this many times its extent
// (the feature then covers at most a ninth of a base's neighbourhood).
constexpr double kScaleOverExtent = 3.0;
// The first region about a part off its base, in its extents.
constexpr double kFirstRegion = 3.0;
// The local bases' smallest radius in the screening sample's spacings, and the ratio between scales.
constexpr double kSmallestScale = 8.0;
constexpr double kScaleRatio = 1.41421356237309515;
// Points a local base is fitted to at most (a sample of its neighbourhood), and at least.
constexpr std::size_t kBasePoints = 400, kBaseMinPoints = 12;
// Points a candidate's part holds at least, off its base and on a border.
constexpr std::size_t kMinPart = 12, kMinBorder = 8;
// The noise level of a local base, at least this share of its radius (a CAD mesh's exact planes).
constexpr double kNoiseFloor = 2e-4;
// The smallest region a candidate is recognized in, in the screening sample's spacings.
constexpr double kLeastRegion = 12;
// Copies of a sliding feature's fit tried at most each way along its axis.
constexpr int kMaxContinued = 200;
// A point is on the scan's border where its neighbours leave a gap wider than this (radians).
constexpr double kBorderGap = 0.7 * M_PI;
// A part already explained, or a feature a duplicate, beyond this share of its points.
constexpr double kExplainedShare = 0.5;

// A robust quadric height field about a centre: z = a x^2 + b x y + c y^2 + d x + e y + f in the
// frame (e1, e2, n) at `center`, x and y in units of the radius.
struct LocalBase {
  Vec3 center = Vec3::Zero(), e1 = Vec3::UnitX(), e2 = Vec3::UnitY(), n = Vec3::UnitZ();
  double radius = 0;
  Eigen::Matrix<double, 6, 1> q = Eigen::Matrix<double, 6, 1>::Zero();
  double noise = 0;
  bool ok = false;

  // The distance of p from the height field along its normal (first order), or a negative number
  // where p lies outside the base's neighbourhood.
  double residual(const Vec3& p) const {
    const Vec3 d = p - center;
    const double x = d.dot(e1) / radius, y = d.dot(e2) / radius;
    if (x * x + y * y > 1) return -1;
    const double z = q[0] * x * x + q[1] * x * y + q[2] * y * y + q[3] * x + q[4] * y + q[5];
    const double gx = (2 * q[0] * x + q[1] * y + q[3]) / radius, gy = (q[1] * x + 2 * q[2] * y + q[4]) / radius;
    return std::abs(d.dot(n) - z) / std::sqrt(1 + gx * gx + gy * gy);
  }
};

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Principal axes of points: the mean, and the eigenvectors by increasing eigenvalue.
struct Principal {
  Vec3 mean = Vec3::Zero();
  Vec3 values = Vec3::Zero();
  Mat3 vectors = Mat3::Identity();
};
Principal principal(const std::vector<Vec3>& pts, const std::vector<std::size_t>& at) {
  Principal out;
  for (std::size_t i : at) out.mean += pts[i];
  out.mean /= static_cast<double>(at.size());
  Mat3 c = Mat3::Zero();
  for (std::size_t i : at) {
    const Vec3 d = pts[i] - out.mean;
    c += d * d.transpose();
  }
  c /= static_cast<double>(at.size());
  const Eigen::SelfAdjointEigenSolver<Mat3> es(c);
  out.values = es.eigenvalues().cwiseMax(0.0);
  out.vectors = es.eigenvectors();
  return out;
}

// A robust plane, then a robust quadric from its weights (a feature in the neighbourhood is
// left out by the plane before the quadric could bend to it), Welsch's weights at three noise
// levels, the noise from the median residual.
LocalBase fit_base(const std::vector<Vec3>& pts, const PointSetDistance& tree, const Vec3& center, double radius) {
  LocalBase b;
  b.center = center;
  b.radius = radius;
  std::vector<std::size_t> near = tree.within(center, radius);
  if (near.size() < kBaseMinPoints) return b;
  std::sort(near.begin(), near.end()); // (the search's order is its own)
  if (near.size() > kBasePoints) {
    std::vector<std::size_t> kept;
    kept.reserve(kBasePoints);
    for (std::size_t k = 0; k < kBasePoints; ++k) kept.push_back(near[k * near.size() / kBasePoints]);
    near.swap(kept);
  }
  const Principal pc = principal(pts, near);
  if (pc.values[1] <= 0) return b;
  b.n = pc.vectors.col(0);
  b.e1 = pc.vectors.col(2);
  b.e2 = b.n.cross(b.e1);
  const std::size_t m = near.size();
  Eigen::MatrixXd A(static_cast<Eigen::Index>(m), 6);
  Eigen::VectorXd z(static_cast<Eigen::Index>(m)), w = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(m));
  for (std::size_t k = 0; k < m; ++k) {
    const Vec3 d = pts[near[k]] - center;
    const double x = d.dot(b.e1) / radius, y = d.dot(b.e2) / radius;
    A.row(static_cast<Eigen::Index>(k)) << x * x, x * y, y * y, x, y, 1;
    z[static_cast<Eigen::Index>(k)] = d.dot(b.n);
  }
  const double floor = kNoiseFloor * radius;
  Eigen::Matrix<double, 6, 1> q = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<double> abs_res(m);
  double noise = 0;
  for (int it = 0; it < 14; ++it) {
    const int columns = it < 6 ? 3 : 6; // plane (x, y, 1), then the quadric
    Eigen::MatrixXd M(static_cast<Eigen::Index>(m), columns);
    if (columns == 3)
      M << A.col(3), A.col(4), A.col(5);
    else
      M = A;
    const Eigen::MatrixXd Mw = w.asDiagonal() * M;
    const Eigen::MatrixXd N = M.transpose() * Mw + 1e-12 * Eigen::MatrixXd::Identity(columns, columns);
    const Eigen::VectorXd sol = N.ldlt().solve(Mw.transpose() * z);
    q.setZero();
    if (columns == 3)
      q[3] = sol[0], q[4] = sol[1], q[5] = sol[2];
    else
      q = sol;
    const Eigen::VectorXd r = z - A * q;
    for (std::size_t k = 0; k < m; ++k) abs_res[k] = std::abs(r[static_cast<Eigen::Index>(k)]);
    noise = std::max(1.4826 * median_of(abs_res), floor);
    const double c = 3 * noise;
    for (std::size_t k = 0; k < m; ++k) w[static_cast<Eigen::Index>(k)] = std::exp(-std::pow(abs_res[k] / c, 2));
  }
  b.q = q;
  b.noise = noise;
  b.ok = std::isfinite(noise) && q.allFinite();
  return b;
}

// Union-find over indices.
struct Parts {
  std::vector<std::size_t> up;
  explicit Parts(std::size_t n) : up(n) { std::iota(up.begin(), up.end(), std::size_t{0}); }
  std::size_t find(std::size_t i) {
    while (up[i] != i) i = up[i] = up[up[i]];
    return i;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a), b = find(b);
    if (a != b) up[std::max(a, b)] = std::min(a, b);
  }
};

// The connected parts of the flagged points, each linked to its flagged neighbours within `link`;
// each part's points in increasing order, the parts by their first point.
std::vector<std::vector<std::size_t>> parts_of(const std::vector<char>& flagged, const PointSetDistance& tree,
                                               double link) {
  const std::size_t n = flagged.size();
  std::vector<std::vector<std::size_t>> near(n);
  parallel_for(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      if (flagged[i])
        for (std::size_t j : tree.within(tree.point(i), link))
          if (j > i && flagged[j]) near[i].push_back(j);
  });
  Parts parts(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j : near[i]) parts.join(i, j);
  std::unordered_map<std::size_t, std::size_t> slot;
  std::vector<std::vector<std::size_t>> out;
  for (std::size_t i = 0; i < n; ++i) {
    if (!flagged[i]) continue;
    const std::size_t root = parts.find(i);
    auto it = slot.find(root);
    if (it == slot.end()) it = slot.emplace(root, out.size()).first, out.emplace_back();
    out[it->second].push_back(i);
  }
  return out;
}

// A cell of a grid, as a key.
struct CellKey {
  long long x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    return static_cast<std::size_t>(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL);
  }
};
CellKey cell_of(const Vec3& p, const Vec3& origin, double size) {
  const Vec3 c = (p - origin) / size;
  return {static_cast<long long>(std::floor(c.x())), static_cast<long long>(std::floor(c.y())),
          static_cast<long long>(std::floor(c.z()))};
}

// A candidate proposed by the screening.
struct Proposal {
  std::vector<std::size_t> points; // screening points
  Vec3 center = Vec3::Zero();
  double extent = 0; // its footprint's estimate
  double scale = 0;  // 0 for a border
  std::string seed;
};

// Points of the screening sample off every local base fitted about them at radius r.
std::vector<char> off_base(const std::vector<Vec3>& pts, const PointSetDistance& tree, const Vec3& origin, double r,
                           double threshold) {
  const double cell = r / 2;
  // one centre a cell: its first point
  std::unordered_map<CellKey, std::size_t, CellHash> first;
  std::vector<std::size_t> centres;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (first.emplace(cell_of(pts[i], origin, cell), centres.size()).second) centres.push_back(i);
  std::vector<LocalBase> bases(centres.size());
  parallel_for(
      centres.size(),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) bases[k] = fit_base(pts, tree, pts[centres[k]], r);
      },
      8);
  // the scale's noise level: the bases' median (a base across an edge or over a feature, whose own
  // level is far above it, explains nothing)
  std::vector<double> levels;
  for (const LocalBase& b : bases)
    if (b.ok) levels.push_back(b.noise);
  const double level = median_of(levels);
  std::vector<char> flagged(pts.size(), 0);
  parallel_for(pts.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const CellKey c = cell_of(pts[i], origin, cell);
      double best = std::numeric_limits<double>::infinity();
      bool seen = false;
      for (long long dx = -1; dx <= 1; ++dx)
        for (long long dy = -1; dy <= 1; ++dy)
          for (long long dz = -1; dz <= 1; ++dz) {
            const auto it = first.find({c.x + dx, c.y + dy, c.z + dz});
            if (it == first.end()) continue;
            const LocalBase& b = bases[it->second];
            if (!b.ok) continue;
            const bool own = dx == 0 && dy == 0 && dz == 0;
            if (!own && (pts[i] - b.center).norm() > 0.75 * r) continue;
            const double res = b.residual(pts[i]);
            if (res < 0) continue;
            seen = true; // (a base far noisier than the scale's explains nothing: it straddles something)
            if (b.noise <= 3 * level) best = std::min(best, res / std::max(b.noise, level));
          }
      flagged[i] = seen && best > threshold;
    }
  });
  return flagged;
}

// Points on the scan's border: their neighbours, seen in their tangent plane, leave a gap of more
// than a quarter turn.
// Isolated points (strays off the surface: their 10th neighbour beyond twice the median's
// distance) are on no border.
std::vector<char> on_border(const std::vector<Vec3>& pts, const PointSetDistance& tree) {
  std::vector<double> tenth(pts.size(), 0);
  parallel_for(pts.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::vector<std::size_t> near = tree.nearest(pts[i], 11);
      tenth[i] = (pts[near.back()] - pts[i]).norm();
    }
  });
  const double typical = median_of(tenth);
  std::vector<char> out(pts.size(), 0);
  parallel_for(pts.size(), [&](std::size_t begin, std::size_t end) {
    std::vector<double> angles;
    for (std::size_t i = begin; i < end; ++i) {
      if (tenth[i] > 2 * typical) continue;
      const std::vector<std::size_t> near = tree.nearest(pts[i], 24);
      if (near.size() < 8) continue;
      const Principal pc = principal(pts, near);
      const Vec3 n = pc.vectors.col(0), e1 = pc.vectors.col(2), e2 = n.cross(e1);
      angles.clear();
      for (std::size_t j : near) {
        const Vec3 d = pts[j] - pts[i];
        if (d.squaredNorm() == 0) continue;
        angles.push_back(std::atan2(d.dot(e2), d.dot(e1)));
      }
      if (angles.size() < 6) continue;
      std::sort(angles.begin(), angles.end());
      double gap = angles.front() + 2 * M_PI - angles.back();
      for (std::size_t k = 1; k < angles.size(); ++k) gap = std::max(gap, angles[k] - angles[k - 1]);
      out[i] = gap > kBorderGap;
    }
  });
  return out;
}

// Whether a part of the border encloses a void: it goes all about its centre (every sixteenth of a
// turn holds some of its points), and the scan has points all about it, beyond it.
bool encloses_void(const std::vector<Vec3>& pts, const std::vector<std::size_t>& part, const PointSetDistance& tree,
                   const Principal& ring, double radius, double spacing) {
  const Vec3 n = ring.vectors.col(0), e1 = ring.vectors.col(2), e2 = n.cross(e1);
  std::vector<char> sector(16, 0);
  for (std::size_t i : part) {
    const Vec3 d = pts[i] - ring.mean;
    const double a = std::atan2(d.dot(e2), d.dot(e1)) + M_PI;
    sector[std::min<std::size_t>(15, static_cast<std::size_t>(a / (2 * M_PI) * 16))] = 1;
  }
  if (std::count(sector.begin(), sector.end(), 1) < 14) return false;
  for (int k = 0; k < 8; ++k) {
    const double a = 2 * M_PI * k / 8;
    const Vec3 probe = ring.mean + 1.6 * radius * (std::cos(a) * e1 + std::sin(a) * e2);
    if (tree.within(probe, 0.5 * radius + 2 * spacing).empty()) return false;
  }
  return true;
}

// The footprint of a fitted feature: its largest extent (a bump's or hole's major radius, a
// ridge's or step's half-width).
double footprint(const FeatureTemplate& t) {
  const Eigen::VectorXd q = t.parameters();
  const std::vector<ParameterSpec>& specs = t.kind().intrinsics();
  double f = 0;
  for (std::size_t k = 0; k < specs.size(); ++k)
    if (specs[k].role == ParameterRole::extent) f = std::max(f, std::abs(q[static_cast<Eigen::Index>(6 + k)]));
  return f;
}

Roi sphere(const Vec3& c, double r) {
  Roi roi;
  roi.kind = Roi::Kind::sphere;
  roi.center = c;
  roi.radius = r;
  return roi;
}

// Whether `b` is `a` again further along its axis: a kind that slides along it (a ridge, a
// step), the same type, axes within 15 degrees, b's centre within a's footprint of a's line, and
// each intrinsic parameter within a quarter of a's (of its footprint, for one near 0).
bool further_along(const FeatureTemplate& a, const FeatureTemplate& b) {
  if (a.type() != b.type() || a.kind().slides().empty()) return false;
  const Pose pa = a.pose(), pb = b.pose();
  if (std::abs(pa.axis().dot(pb.axis())) < std::cos(15 * M_PI / 180)) return false;
  const Vec3 d = pb.center - pa.center;
  const double f = footprint(a);
  if ((d - d.dot(pa.axis()) * pa.axis()).norm() > f) return false;
  const Eigen::VectorXd qa = a.parameters(), qb = b.parameters();
  for (Eigen::Index i = 6; i < qa.size(); ++i)
    if (std::abs(qa[i] - qb[i]) > 0.25 * std::max(std::abs(qa[i]), f)) return false;
  return true;
}

// A fit's template moved along `by` with its patch, its noise and score kept (to ask which points
// it explains there).
FitResult shifted(const FitResult& fit, const Vec3& by) {
  FitResult out;
  out.type = fit.type;
  out.score = fit.score;
  out.fitted = fit.fitted->clone();
  Eigen::VectorXd q = out.fitted->parameters();
  q.head<3>() += by;
  out.fitted->set_parameters(q);
  out.fitted->move_support(Mat3::Identity(), by, 1);
  return out;
}

// A recognition in a region of the scan, or none where the region cannot be fitted.
struct Attempt {
  std::optional<Recognition> rec;
  std::size_t chosen = 0;
};
Attempt recognize_in(const Geometry& scan, const std::string& source, const Roi& roi, const RecognizeOptions& ro,
                     Engine engine) {
  Attempt a;
  try {
    Geometry surface;
    RegionSampling how;
    const Geometry g = region_of(scan, roi, source, 20000, &how, &surface);
    const Region region = prepare_region(g, source, engine, &surface);
    a.rec = recognize(region, ro);
  } catch (const InvalidInput&) {
    return a;
  }
  for (std::size_t k = 0; k < a.rec->candidates.size(); ++k)
    if (a.rec->type && a.rec->candidates[k].type == *a.rec->type) a.chosen = k;
  return a;
}

} // namespace

Detection detect(const Geometry& scan, const std::string& source, const DetectOptions& options) {
  const Engine engine = options.fit.engine;
  if (options.screen_points < 1000) throw InvalidArgument("detect: screen_points must be at least 1000");
  if (!(options.threshold > 0) || !std::isfinite(options.threshold))
    throw InvalidArgument("detect: threshold must be a positive number");
  if (options.max_candidates < 1) throw InvalidArgument("detect: max_candidates must be at least 1");
  const auto t0 = std::chrono::steady_clock::now();
  Detection out;
  run_controlled(options.control, [&] {
    // the screening sample: the point set's points (a mesh's surface by area), thinned evenly
    Geometry screen = region_of(scan, Roi{}, source, options.screen_points);
    std::vector<Vec3> world;
    {
      const std::size_t n = screen.points.size(), t = std::min(n, options.screen_points);
      world.reserve(t);
      for (std::size_t k = 0; k < t; ++k) {
        const Point& p = screen.points[k * n / t];
        world.emplace_back(p.x(), p.y(), p.z());
      }
    }
    // the screening works in a frame of the points (their median, their median distance to it),
    // so that its squares neither overflow nor underflow at any magnitude
    const Frame frame = robust_frame(world);
    if (!(frame.scale > 0)) throw InvalidInput(source, "has no two distinct points to detect on");
    std::vector<Vec3> pts(world.size());
    for (std::size_t i = 0; i < world.size(); ++i) pts[i] = frame.to_local(world[i]);
    const PointSetDistance tree(pts);
    double h = 0; // the median spacing (local units)
    {
      std::vector<double> nn;
      const std::size_t stride = std::max<std::size_t>(1, pts.size() / 2000);
      for (std::size_t i = 0; i < pts.size(); i += stride) {
        const std::vector<std::size_t> k = tree.nearest(pts[i], 2);
        if (k.size() == 2) nn.push_back((pts[k[1]] - pts[i]).norm());
      }
      h = median_of(nn);
    }
    out.spacing = h * frame.scale;
    out.screened = pts.size();
    Vec3 lo = pts.front(), hi = pts.front();
    for (const Vec3& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const double reach = (hi - lo).norm();
    if (!(h > 0)) throw InvalidInput(source, "has no two distinct points near each other to detect on");
    report_progress(0.02);

    // parts off their base, each at the largest scale that sees it whole
    std::vector<Proposal> proposals;
    std::vector<char> claimed(pts.size(), 0), ever_off(pts.size(), 0);
    std::vector<double> scales;
    for (double r = kSmallestScale * h; r <= reach / 3; r *= kScaleRatio) scales.push_back(r);
    for (double r : scales) out.scales.push_back(r * frame.scale);
    // the largest scales first: a feature is one part at a scale a few times its size, and in
    // fragments at smaller ones (the bases there follow it), which its part has claimed by then
    for (auto at = scales.rbegin(); at != scales.rend(); ++at) {
      const double r = *at;
      throw_if_stop_requested();
      const std::vector<char> flagged = off_base(pts, tree, lo, r, options.threshold);
      for (const std::vector<std::size_t>& part : parts_of(flagged, tree, 4 * h)) {
        if (part.size() < kMinPart) continue;
        const Principal pc = principal(pts, part);
        const double extent = std::sqrt(3 * pc.values[1]);
        if (r < kScaleOverExtent * extent) continue;
        std::size_t seen = 0;
        for (std::size_t i : part) seen += claimed[i];
        for (std::size_t i : part) ever_off[i] = 1;
        if (seen > kExplainedShare * static_cast<double>(part.size())) continue;
        for (std::size_t i : part) claimed[i] = 1;
        proposals.push_back({part, frame.to_world(pc.mean), extent * frame.scale, r * frame.scale, "off_base"});
      }
      report_progress(0.02 + 0.08 * static_cast<double>(at - scales.rbegin() + 1) / static_cast<double>(scales.size()));
    }
    // voids: parts of the border small against the scan and enclosed by it
    {
      const std::vector<char> border = on_border(pts, tree);
      for (const std::vector<std::size_t>& part : parts_of(border, tree, 8 * h)) {
        if (part.size() < kMinBorder) continue;
        const Principal pc = principal(pts, part);
        const double radius = std::sqrt(2 * pc.values[1]);
        if (!(radius > 2 * h) || radius > reach / 5) continue;
        if (!encloses_void(pts, part, tree, pc, radius, h)) continue;
        proposals.push_back({part, frame.to_world(pc.mean), radius * frame.scale, 0, "border"});
      }
    }
    std::stable_sort(proposals.begin(), proposals.end(),
                     [](const Proposal& a, const Proposal& b) { return a.points.size() > b.points.size(); });
    if (proposals.size() > static_cast<std::size_t>(options.max_candidates))
      proposals.resize(static_cast<std::size_t>(options.max_candidates));
    report_progress(0.1);

    RecognizeOptions ro;
    ro.types = options.types.empty() ? region_types() : options.types;
    ro.fit = options.fit;
    ro.fit.control = {};
    std::vector<int> screen_label(pts.size(), -1);
    std::vector<char> explained(pts.size(), 0); // by a kept feature's surface, its base too
    // the screening points in a region, and which of them a fit explains on its footprint (`on`)
    // and on its surface, its base too (`near`)
    struct Seen {
      std::vector<std::size_t> inside;
      std::vector<Vec3> at;
      std::vector<char> on, near;
    };
    const auto seen_by = [&](const Roi& roi, const FitResult& fit) {
      Seen v;
      for (std::size_t i = 0; i < pts.size(); ++i)
        if (roi.contains(world[i])) v.inside.push_back(i), v.at.push_back(world[i]);
      v.on = explained_points(v.at, fit, true);
      v.near = explained_points(v.at, fit, false);
      return v;
    };
    // a kept feature's points: labelled where on its footprint and not labelled yet; explained
    // where on its surface (its base too) or anywhere on its footprint (a scan's facets and the
    // feature's own departures from its template seed nothing more)
    const auto claim = [&](const Seen& v, const FitResult& fit, int id) {
      for (std::size_t j = 0; j < v.inside.size(); ++j) {
        if (v.on[j] && screen_label[v.inside[j]] < 0) screen_label[v.inside[j]] = id;
        if (v.near[j] || fit.fitted->kind().supports(*fit.fitted, v.at[j])) explained[v.inside[j]] = 1;
      }
    };
    const auto tried = [&](const DetectCandidate& c) {
      out.candidates.push_back(c);
      if (options.on_candidate) options.on_candidate(c, out.candidates.size(), proposals.size(), out.features.size());
    };
    for (std::size_t k = 0; k < proposals.size(); ++k) {
      const Proposal& p = proposals[k];
      DetectCandidate cand;
      cand.seed = p.seed;
      cand.points = p.points.size();
      cand.scale = p.scale;
      const double first_radius = p.scale > 0 ? kFirstRegion * p.extent : kRuleFootprints * p.extent;
      cand.region = sphere(p.center, std::max(first_radius, kLeastRegion * out.spacing));
      std::size_t done = 0;
      for (std::size_t i : p.points) done += explained[i];
      const double from = 0.1 + 0.9 * static_cast<double>(k) / static_cast<double>(proposals.size());
      const double to = 0.1 + 0.9 * static_cast<double>(k + 1) / static_cast<double>(proposals.size());
      if (done > kExplainedShare * static_cast<double>(p.points.size())) {
        cand.outcome = "explained";
        tried(cand);
        report_progress(to);
        continue;
      }
      Attempt second;
      Roi rule_region;
      progress_span(from, to, [&] {
        const Attempt first = recognize_in(scan, source, cand.region, ro, engine);
        if (!first.rec) {
          cand.outcome = "too_few_points";
          return;
        }
        if (!first.rec->type) {
          cand.outcome = "none";
          return;
        }
        const FitResult& f = first.rec->candidates[first.chosen];
        // about its centre; a ridge's or step's, which slides along its axis, where it passes
        // nearest the candidate
        Vec3 centre = f.fitted->pose().center;
        if (!f.fitted->kind().slides().empty()) {
          const Vec3 axis = f.fitted->pose().axis();
          centre += (cand.region.center - centre).dot(axis) * axis;
        }
        // (a sharp step's footprint is below the scan's spacing: its region holds a few spacings)
        rule_region = sphere(centre, std::max(kRuleFootprints * footprint(*f.fitted), kLeastRegion * out.spacing));
        second = recognize_in(scan, source, rule_region, ro, engine);
        if (!second.rec)
          cand.outcome = "too_few_points";
        else if (second.rec->type != first.rec->type)
          cand.outcome = second.rec->type ? "disagrees" : "none";
        else
          cand.outcome = "feature";
      });
      if (cand.outcome != "feature") {
        tried(cand);
        continue;
      }
      FitResult& fit = second.rec->candidates[second.chosen];
      // its points among the screening sample's, in its region
      const Seen seen = seen_by(rule_region, fit);
      std::size_t support = 0, taken = 0;
      for (std::size_t j = 0; j < seen.inside.size(); ++j)
        if (seen.on[j]) ++support, taken += screen_label[seen.inside[j]] >= 0;
      // a feature whose centre is on one kept already is that one again
      bool again = false;
      for (const DetectedFeature& f : out.features)
        again = again || (f.region.contains(fit.fitted->pose().center) &&
                          f.fit.fitted->kind().supports(*f.fit.fitted, fit.fitted->pose().center));
      DetectedFeature* along = nullptr;
      for (DetectedFeature& f : out.features)
        if (!along && further_along(*f.fit.fitted, *fit.fitted)) along = &f;
      if (along) { // the same ridge or step further along: a piece of it
        claim(seen, fit, along->id);
        for (std::size_t i : p.points) explained[i] = 1;
        cand.outcome = "piece";
        cand.feature = along->id;
        along->pieces.push_back(std::move(fit));
        along->piece_regions.push_back(rule_region);
        tried(cand);
        continue;
      }
      if (again || support == 0 || taken > kExplainedShare * static_cast<double>(support)) {
        cand.outcome = "duplicate";
        tried(cand);
        continue;
      }
      DetectedFeature feature;
      feature.id = static_cast<int>(out.features.size());
      feature.type = fit.type;
      feature.margin = second.rec->margin;
      feature.ambiguous = second.rec->ambiguous;
      feature.region = rule_region;
      feature.seed = p.seed;
      feature.fit = std::move(fit);
      claim(seen, feature.fit, feature.id);
      for (std::size_t i : p.points) explained[i] = 1;
      // a ridge or a step continued straight along its axis as far as the scan follows it
      if (!feature.fit.fitted->kind().slides().empty()) {
        const Vec3 axis = feature.fit.fitted->pose().axis();
        const double R = feature.region.radius;
        for (int dir : {1, -1})
          for (int k = 1; k <= kMaxContinued; ++k) {
            const double offset = dir * k * R;
            const FitResult probe = shifted(feature.fit, offset * axis);
            const Seen there = seen_by(sphere(feature.region.center + offset * axis, R), probe);
            std::size_t footprint_points = 0, followed = 0;
            for (std::size_t j = 0; j < there.inside.size(); ++j) {
              footprint_points += probe.fitted->kind().supports(*probe.fitted, there.at[j]);
              followed += there.on[j];
            }
            if (footprint_points < kMinPart || followed < kExplainedShare * static_cast<double>(footprint_points))
              break;
            claim(there, probe, feature.id);
            feature.continued.push_back(offset);
          }
      }
      cand.feature = feature.id;
      out.features.push_back(std::move(feature));
      tried(cand);
    }

    // every point of the scan labelled by the first feature to explain it
    std::vector<Vec3> all(scan.points.size());
    for (std::size_t i = 0; i < all.size(); ++i)
      all[i] = Vec3(scan.points[i].x(), scan.points[i].y(), scan.points[i].z());
    out.labels.assign(all.size(), -1);
    // the scan's points in a region, not labelled yet, that a fit explains on its footprint
    const auto label = [&](const Roi& roi, const FitResult& fit, DetectedFeature& f) {
      std::vector<std::size_t> inside;
      std::vector<Vec3> at;
      for (std::size_t i = 0; i < all.size(); ++i)
        if (out.labels[i] < 0 && roi.contains(all[i])) inside.push_back(i), at.push_back(all[i]);
      const std::vector<char> on = explained_points(at, fit, true);
      for (std::size_t j = 0; j < inside.size(); ++j)
        if (on[j]) out.labels[inside[j]] = f.id, ++f.labelled;
    };
    for (DetectedFeature& f : out.features) {
      throw_if_stop_requested();
      label(f.region, f.fit, f);
      for (double offset : f.continued) {
        const Vec3 by = offset * f.fit.fitted->pose().axis();
        label(sphere(f.region.center + by, f.region.radius), shifted(f.fit, by), f);
      }
      for (std::size_t k = 0; k < f.pieces.size(); ++k) label(f.piece_regions[k], f.pieces[k], f);
    }
    // the points off every base and on no feature: each point of the scan as its nearest screening point
    std::vector<char> off(all.size(), 0);
    parallel_for(all.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        if (out.labels[i] >= 0) continue;
        const std::vector<std::size_t> k = tree.nearest(frame.to_local(all[i]), 1);
        off[i] = !k.empty() && ever_off[k[0]] && screen_label[k[0]] < 0;
      }
    });
    out.unexplained = static_cast<std::size_t>(std::count(off.begin(), off.end(), 1));
    report_progress(1);
  });
  out.time_s = seconds_since(t0);
  return out;
}

} // namespace ffit
