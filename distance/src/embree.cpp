// The Embree back end (see embree.h); without FFIT_HAVE_EMBREE only a constructor that says so.
#include "ffit/distance/embree.h"

#include "ffit/kernel/error.h"

#ifdef FFIT_HAVE_EMBREE
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include "triangle.h"

namespace ffit {
namespace {

// One closest-point traversal of a scene from `local` (in its frame), unbounded at first; the
// geometry's callback narrows it, with `search` as its user data.
void point_query(RTCScene scene, const Vec3& local, void* search) {
  RTCPointQuery query;
  query.x = static_cast<float>(local.x()), query.y = static_cast<float>(local.y()),
  query.z = static_cast<float>(local.z());
  query.time = 0;
  query.radius = std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(scene, &query, &context, nullptr, search);
}

// An Embree device and scene, released with it; `attach` commits a geometry into the scene.
struct Scene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Scene() {
    device = rtcNewDevice(nullptr);
    if (!device)
      throw InvalidArgument("Embree: rtcNewDevice failed (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
    scene = rtcNewScene(device);
  }
  ~Scene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  void attach(RTCGeometry geom) {
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
  }
};

} // namespace

struct EmbreeMeshDistance::Impl {
  Scene embree;
  Vec3 origin = Vec3::Zero();       // the bounding box's centre: Embree's frame is relative to it
  std::vector<Vec3> a, b, c;        // the triangles in double precision, relative to origin
  std::vector<std::size_t> face_of; // input face index of each triangle

  explicit Impl(const Geometry& g) {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const Point& p : g.points) lo = lo.cwiseMin(to_eigen(p)), hi = hi.cwiseMax(to_eigen(p));
    origin = 0.5 * (lo + hi);
    for (std::size_t i = 0; i < g.faces.size(); ++i) {
      const Face& f = g.faces[i];
      if (CGAL::collinear(g.points[f[0]], g.points[f[1]], g.points[f[2]])) continue;
      a.push_back(to_eigen(g.points[f[0]]) - origin);
      b.push_back(to_eigen(g.points[f[1]]) - origin);
      c.push_back(to_eigen(g.points[f[2]]) - origin);
      face_of.push_back(i);
    }
    if (a.empty()) throw InvalidArgument("a mesh distance needs at least one non-degenerate face");
    RTCGeometry geom = rtcNewGeometry(embree.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    const std::size_t n = a.size();
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3 * n));
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n));
    for (std::size_t t = 0; t < n; ++t) {
      const Vec3* corner[3] = {&a[t], &b[t], &c[t]};
      for (int k = 0; k < 3; ++k) {
        for (int d = 0; d < 3; ++d) v[9 * t + 3 * k + d] = static_cast<float>((*corner[k])[d]);
        idx[3 * t + k] = static_cast<unsigned>(3 * t + k);
      }
    }
    rtcSetGeometryPointQueryFunction(geom, &Impl::query_triangle);
    embree.attach(geom);
  }

  // What one query carries into the callback: the query in double precision, the best so far.
  struct Search {
    const Impl* mesh;
    Vec3 query;
    Vec3 best = Vec3::Zero();
    double best_d2 = std::numeric_limits<double>::infinity();
    unsigned prim = 0;
  };

  static bool query_triangle(RTCPointQueryFunctionArguments* args) {
    auto* s = static_cast<Search*>(args->userPtr);
    const unsigned t = args->primID;
    const Vec3 p = detail::closest_on_triangle(s->query, s->mesh->a[t], s->mesh->b[t], s->mesh->c[t]);
    const double d2 = (p - s->query).squaredNorm();
    if (d2 >= s->best_d2) return false;
    s->best_d2 = d2, s->best = p, s->prim = t;
    // shrink the search, rounded up so that float pruning stays conservative
    const float r = std::nextafter(static_cast<float>(std::sqrt(d2)), std::numeric_limits<float>::infinity());
    if (r < args->query->radius) {
      args->query->radius = r;
      return true;
    }
    return false;
  }
};

EmbreeMeshDistance::EmbreeMeshDistance(const Geometry& g) : impl_(std::make_unique<Impl>(g)) {}
EmbreeMeshDistance::~EmbreeMeshDistance() = default;
std::size_t EmbreeMeshDistance::face_count() const { return impl_->a.size(); }
bool EmbreeMeshDistance::available() { return true; }

Closest EmbreeMeshDistance::closest(const Vec3& q) const {
  count_query();
  Impl::Search s{impl_.get(), q - impl_->origin};
  point_query(impl_->embree.scene, s.query, &s);
  Closest c;
  c.point = s.best + impl_->origin;
  c.distance = (c.point - q).norm();
  c.index = impl_->face_of[s.prim];
  return c;
}

struct EmbreePointSetDistance::Impl {
  Scene embree;
  Vec3 origin = Vec3::Zero(); // the bounding box's centre: Embree's frame is relative to it
  std::vector<Vec3> p;        // the points in double precision, relative to origin
  std::vector<Vec3> exact;    // and as given (the answers: bit for bit what CGAL's kd-tree returns)

  explicit Impl(const std::vector<Point>& points) {
    if (points.empty()) throw InvalidArgument("a point-set distance needs at least one point");
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const Point& q : points) lo = lo.cwiseMin(to_eigen(q)), hi = hi.cwiseMax(to_eigen(q));
    origin = 0.5 * (lo + hi);
    p.reserve(points.size());
    exact.reserve(points.size());
    for (const Point& q : points) p.push_back(to_eigen(q) - origin), exact.push_back(to_eigen(q));
    // each point a box of a few float roundings of the set's extent about it: its float box
    // holds the double-precision point (a user geometry: Embree 3's built-in points take no
    // point queries)
    const double extent = std::max((hi - lo).cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());
    margin = static_cast<float>(4e-7 * extent);
    RTCGeometry geom = rtcNewGeometry(embree.device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geom, static_cast<unsigned>(p.size()));
    rtcSetGeometryUserData(geom, this);
    rtcSetGeometryBoundsFunction(geom, &Impl::bounds, nullptr);
    rtcSetGeometryPointQueryFunction(geom, &Impl::query_point);
    embree.attach(geom);
  }
  float margin = 0;

  static void bounds(const RTCBoundsFunctionArguments* args) {
    const Impl* set = static_cast<const Impl*>(args->geometryUserPtr);
    const Vec3& q = set->p[args->primID];
    RTCBounds* b = args->bounds_o;
    b->lower_x = static_cast<float>(q.x()) - set->margin, b->lower_y = static_cast<float>(q.y()) - set->margin;
    b->lower_z = static_cast<float>(q.z()) - set->margin;
    b->upper_x = static_cast<float>(q.x()) + set->margin, b->upper_y = static_cast<float>(q.y()) + set->margin;
    b->upper_z = static_cast<float>(q.z()) + set->margin;
  }

  struct Search {
    const Impl* set;
    Vec3 query;
    double best_d2 = std::numeric_limits<double>::infinity();
    unsigned prim = 0;
  };

  static bool query_point(RTCPointQueryFunctionArguments* args) {
    auto* s = static_cast<Search*>(args->userPtr);
    const unsigned i = args->primID;
    const double d2 = (s->set->p[i] - s->query).squaredNorm();
    if (d2 > s->best_d2 || (d2 == s->best_d2 && i > s->prim))
      return false; // ties: the lowest index, as the kd-tree's order may not be
    s->best_d2 = d2, s->prim = i;
    const float r = std::nextafter(static_cast<float>(std::sqrt(d2)), std::numeric_limits<float>::infinity());
    if (r < args->query->radius) {
      args->query->radius = r;
      return true;
    }
    return false;
  }
};

EmbreePointSetDistance::EmbreePointSetDistance(const std::vector<Point>& points)
    : impl_(std::make_unique<Impl>(points)) {}
EmbreePointSetDistance::~EmbreePointSetDistance() = default;
std::size_t EmbreePointSetDistance::size() const { return impl_->p.size(); }

Closest EmbreePointSetDistance::closest(const Vec3& q) const {
  count_query();
  Impl::Search s{impl_.get(), q - impl_->origin};
  point_query(impl_->embree.scene, s.query, &s);
  Closest c;
  c.point = impl_->exact[s.prim];
  c.distance = (c.point - q).norm();
  c.index = s.prim;
  return c;
}

} // namespace ffit

#else

namespace ffit {

struct EmbreeMeshDistance::Impl {};

EmbreeMeshDistance::EmbreeMeshDistance(const Geometry&) {
  throw InvalidArgument(
      "this ffit was built without Embree (configure with -DFFIT_WITH_EMBREE=ON, needs libembree-dev)");
}
EmbreeMeshDistance::~EmbreeMeshDistance() = default;
std::size_t EmbreeMeshDistance::face_count() const { return 0; }
bool EmbreeMeshDistance::available() { return false; }
Closest EmbreeMeshDistance::closest(const Vec3&) const { return {}; }

struct EmbreePointSetDistance::Impl {};

EmbreePointSetDistance::EmbreePointSetDistance(const std::vector<Point>&) {
  throw InvalidArgument(
      "this ffit was built without Embree (configure with -DFFIT_WITH_EMBREE=ON, needs libembree-dev)");
}
EmbreePointSetDistance::~EmbreePointSetDistance() = default;
std::size_t EmbreePointSetDistance::size() const { return 0; }
Closest EmbreePointSetDistance::closest(const Vec3&) const { return {}; }

} // namespace ffit

#endif
