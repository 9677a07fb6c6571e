/// \file
/// The feature templates of docs/templates.md, what every type shares. Each type is a plain parameter
/// struct (names exactly as docs/templates.md gives them) wrapped in a small template interface:
/// parameter vector in and out, digitizing into `T^I` and `T^O` meshes at an `N x N` density,
/// and the derivative of a surface point with respect to every parameter, pose included.
///
/// A digitized template is built in two steps: a `Layout` (the domain coordinates of the samples
/// and the triangles between them) and the evaluation of every sample at the current parameters.
/// Holding a layout fixed while the parameters change keeps the samples where they are in the
/// template's domain, so a fit sees a smooth objective (FITTING-NOTES.md, "The landscape").
#pragma once

#include <any>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ffit/kernel/pose.h"
#include "ffit/kernel/types.h"

namespace ffit {

/// A template type: a value whose home, a `TemplateKind` (`ffit/templates/kind.h`), is in the
/// registry (`template_kinds()`). The enumerators name the types ffit ships, for callers to spell;
/// generic code asks the registry, and a new type declares its own value in its own header
/// (`inline constexpr TemplateType ribs{5};`: the underlying type is fixed, so any int is a value).
enum class TemplateType : int { bump, ridge, hole, tube, step };

class TemplateKind;

/// The type's name (its kind's `name()`, the name of docs/templates.md).
std::string to_string(TemplateType type);
/// Inverse of `to_string`. \throw InvalidArgument for any other name.
TemplateType template_type_from_string(const std::string& name);

/// The patch (docs/templates.md, "The patch"): the rectangle `|s| <= length_x/2, |t| <= length_y/2`
/// of the template's base plane, fixed for one fit. It follows the base plane as the normal
/// tilts, but neither moves with the template's origin nor turns with its axis.
struct Patch {
  Vec3 center = Vec3::Zero();     ///< a point the patch center projects from (data units)
  Vec3 reference = Vec3::UnitX(); ///< the patch's first in-plane direction, before projection
  double length_x = 1;            ///< side along the projected `reference` (data units, > 0)
  double length_y = 1;            ///< side along `normal x reference` (data units, > 0)
};

/// The surface a feature sits on (docs/templates.md, "Bases"): a height field `z_B(x, y)` in
/// the template's own frame (x along its axis, y along `normal x axis`, z along its normal), zero
/// with zero slope at the template's center, to which the feature's own height field (or plate,
/// for a hole) is added along the normal: heights, depths and radii are measured from the base.
/// With `xa = cos(a) x + sin(a) y`, `ya = -sin(a) x + cos(a) y`:
/// - plane: `z_B = 0` (the paper's);
/// - cylinder: `z_B = k1 xa^2 / (1 + sqrt(1 - k1^2 xa^2))`, a circle of radius `1/|k1|` across
///   its axis (the direction `ya`), `k2 = 0`;
/// - sphere: `z_B = k1 r^2 / (1 + sqrt(1 - k1^2 r^2))`, `r^2 = x^2 + y^2`, radius `1/|k1|`, `k2 = k1`;
/// - quadric: `z_B = (k1 xa^2 + k2 ya^2) / 2`, principal curvatures k1 along `xa` and k2 along `ya`.
/// A curvature is positive where the base bends towards the normal (the template seen from the
/// inside of a pipe), negative where it bends away (a feature on a pipe's outside).
enum class BaseType { plane, cylinder, sphere, quadric };

/// "plane", "cylinder", "sphere", "quadric".
std::string to_string(BaseType type);
/// Inverse of `to_string`. \throw InvalidArgument for any other name.
BaseType base_type_from_string(const std::string& name);

/// A template's base. A curved one adds three entries to the template's parameter vector, after
/// its intrinsics: `base_k1`, `base_k2`, `base_angle` (a sphere's `base_k2` and `base_angle`, a
/// cylinder's `base_k2`, are held: the fit does not move them).
struct Base {
  BaseType type = BaseType::plane; ///< which surface
  double k1 = 0;                   ///< the first principal curvature (1 / data units), along `xa`
  double k2 = 0;                   ///< the second, along `ya` (0 for a cylinder, k1 for a sphere)
  double angle = 0; ///< a: the turn of the first principal direction from the axis about the normal (radians)
};

/// The base's height `z_B(x, y)` at a point of the template's own frame, and its slopes.
double base_height(const Base& base, double x, double y, double* slope_x = nullptr, double* slope_y = nullptr);
/// Signed distances of points to a base alone at a pose (the hypothesis without a feature on a
/// curved base), positive on the normal's side, and (if `jacobian`) their derivatives with
/// respect to `[center (3), rotation vector (3), k1, k2, angle]`. A plane's are exact; a curved
/// base's from the foot point by two Gauss-Newton steps, as a template's.
void base_distances(const Pose& pose, const Base& base, const std::vector<Vec3>& points, Eigen::VectorXd& d,
                    Eigen::MatrixXd* jacobian = nullptr);
/// A point of the template's own frame raised by the base's height: `(x, y, z + z_B(x, y))`.
Vec3 lifted(const Base& base, const Vec3& local);
/// The height of a point of the template's own frame above its base: `z - z_B(x, y)`.
double above_base(const Base& base, const Vec3& local);

/// A point of a template's domain. `piece` selects the part of the surface and the meaning of
/// the coordinates (documented per template in templates.cpp); for patch pieces `(s, t)` are
/// patch coordinates.
struct Sample {
  int piece = 0; ///< which part of the surface (per template, in its file's comment)
  double s = 0;  ///< first domain coordinate (a patch's s, a tube's axial position)
  double t = 0;  ///< second domain coordinate (a patch's t, a tube's angle)
  double w = 0;  ///< third, where a piece has one (a hole's ring or wall fraction)
};

/// Samples and triangles of one part (`T^I` or `T^O`); face indices refer to `samples`.
struct PartLayout {
  std::vector<Sample> samples; ///< where the vertices sit in the template's domain
  std::vector<Face> faces;     ///< triangles, by sample index
};

/// The digitizing of a template: where its samples lie in its domain.
struct Layout {
  PartLayout inner; ///< T^I
  PartLayout outer; ///< T^O (empty for bump and ridge)
};

/// A digitized template. Vertex `i` of `inner` is `layout.inner.samples[i]` (the same for
/// `outer`), so a Jacobian per vertex is `point(layout.inner.samples[i], J)`.
struct Digitized {
  Mesh inner;    ///< T^I, consistently oriented (normal side = the template's `normal` side)
  Mesh outer;    ///< T^O
  Layout layout; ///< where the vertices sit in the domain
};

/// The template interface. Parameter vector layout: `[center (3), rotation vector (3),
/// intrinsic parameters in the order of docs/templates.md]`.
class FeatureTemplate {
 public:
  virtual ~FeatureTemplate() = default;

  /// The surface the template sits on (a plane unless a fit chose a curved one). A tube has none.
  Base base;

  /// The template's type.
  virtual TemplateType type() const = 0;
  /// The type's name ("bump", ...).
  std::string name() const { return to_string(type()); }
  /// The type's home: its parameters' roles, start, canonical form, objective terms, edits.
  const TemplateKind& kind() const;

  /// Names of the entries of `parameters()`: "center_x" ... "rotation_z", then the intrinsic
  /// names of docs/templates.md ("height", "radius_u", ...).
  virtual std::vector<std::string> parameter_names() const = 0;
  /// The parameter vector: center (3), rotation vector (3), the intrinsics in the order of docs/templates.md.
  virtual Eigen::VectorXd parameters() const = 0;
  /// \pre `q.size() == parameters().size()`.
  virtual void set_parameters(const Eigen::VectorXd& q) = 0;
  /// The template's pose (center, rotation).
  virtual Pose pose() const = 0;

  /// The patch of the template's base surface (a type fitted in a region), or null for a type
  /// laid out without one.
  virtual const Patch* base_patch() const { return nullptr; }
  /// The patch, to change it.
  Patch* base_patch() { return const_cast<Patch*>(static_cast<const FeatureTemplate*>(this)->base_patch()); }

  /// The sample layout at density `n` (>= 2) for the current parameters: an `n x n` grid over
  /// the patch (or `(s, t)` for a tube), its spacing adapted so that the feature itself gets
  /// samples even at `n = 5`. \throw InvalidArgument when `n < 2`.
  virtual Layout layout(int n) const = 0;

  /// The surface point of a sample at the current parameters.
  virtual Vec3 point(const Sample& sample) const = 0;
  /// The surface point and its 3 x P derivative with respect to `parameters()` (exact: forward
  /// automatic differentiation of the same formula).
  virtual Vec3 point(const Sample& sample, Eigen::Matrix3Xd& jacobian) const = 0;
  /// `point(sample, J)` for every sample at once: `points[i]`, and its 3 x P derivative in rows
  /// `3 i .. 3 i + 2` of `jacobians` (a `PatchTemplate` differentiates its pose and patch
  /// frame once for all the samples; the values are those of `point`, bit for bit).
  virtual void points(const std::vector<Sample>& samples, std::vector<Vec3>& points, Eigen::MatrixXd& jacobians) const;
  /// `point(sample)` for every sample at once (the pose and patch frame computed once; the
  /// values are those of `point`, bit for bit).
  virtual void points(const std::vector<Sample>& samples, std::vector<Vec3>& points) const;

  /// Distances from points to `T^I` (the reverse direction, data to template): for bump and
  /// ridge the distance to the height field in the local frame, its foot point found by two
  /// Gauss-Newton steps from the vertical projection (signed: positive on the normal's side;
  /// exact on the flat surround); for a hole, to first order, the distance to the plate outside the rim and to the rim
  /// or wall inside it; for a tube `|distance to the axis| - radius` (signed). `d` receives one
  /// value per point; `jacobian` (if given) the n x P derivatives with respect to `parameters()`.
  virtual void surface_distances(const std::vector<Vec3>& points, Eigen::VectorXd& d,
                                 Eigen::MatrixXd* jacobian = nullptr) const = 0;

  /// A copy of the template.
  virtual std::unique_ptr<FeatureTemplate> clone() const = 0;

  /// The type's own parameter struct (its `params`), for `typed_parameters`
  /// (`ffit/templates/parameters.h`); none for a class without one.
  virtual std::any typed_parameters() const { return {}; }

  /// Moves what the template is laid out on, not among its parameters, by the similarity
  /// `world = o + s R local`: a patch (its center, reference and sides), a tube's segment length.
  virtual void move_support(const Mat3& R, const Vec3& o, double s);

  /// `T^I` and `T^O` at density `n`: `digitize(layout(n))`.
  Digitized digitize(int n) const { return digitize(layout(n)); }
  /// `T^I` and `T^O` with the samples of `layout` evaluated at the current parameters.
  Digitized digitize(const Layout& layout) const;
};

/// A template on a patch of its base: its parameters (`Params`, whose `pose` is the template's) and
/// the patch they are laid out on. Its surface's points, their derivatives and the distances to it
/// are written here once for every such type, over the type's own formulas (its `Shape`
/// specialization, in its source, which also instantiates this class).
template <class Derived, class Params>
class PatchTemplate : public FeatureTemplate {
 public:
  Params params; ///< its parameters
  Patch patch;   ///< the patch it covers

  /// A template of default parameters on a default patch.
  PatchTemplate() = default;
  /// A template of these parameters on this patch.
  PatchTemplate(const Params& p, const Patch& patch) : params(p), patch(patch) {}
  /// Its patch.
  const Patch* base_patch() const override { return &patch; }
  /// Its parameters' pose.
  Pose pose() const override { return params.pose; }
  /// The surface point of a sample (the type's formula).
  Vec3 point(const Sample& sample) const override;
  /// The surface point and its exact derivative (the batch of one sample).
  Vec3 point(const Sample& sample, Eigen::Matrix3Xd& jacobian) const override;
  /// Every sample's point and derivative, the pose and patch frame differentiated once.
  void points(const std::vector<Sample>& samples, std::vector<Vec3>& points, Eigen::MatrixXd& jacobians) const override;
  /// Every sample's point, the pose and patch frame computed once.
  void points(const std::vector<Sample>& samples, std::vector<Vec3>& points) const override;
  /// The distances of points to `T^I` (the type's formula), and their exact derivatives.
  void surface_distances(const std::vector<Vec3>& points, Eigen::VectorXd& d, Eigen::MatrixXd* jacobian) const override;
  /// A copy, of the type's own class.
  std::unique_ptr<FeatureTemplate> clone() const override {
    return std::make_unique<Derived>(static_cast<const Derived&>(*this));
  }
  /// Its `params`.
  std::any typed_parameters() const override { return params; }
};

/// The profile `phi(t) = (1 - t^2)^3` for `|t| < 1`, else 0.
double profile(double t);

/// The base-plane frame of a patch at a pose: the projected patch center `c`, in-plane axes
/// `e1`, `e2` (`e1 x e2 = normal`). A patch point `(s, t)` sits at `c + s e1 + t e2`.
struct PatchFrame {
  Vec3 c;  ///< the projected patch center
  Vec3 e1; ///< the first in-plane axis
  Vec3 e2; ///< the second, `normal x e1`
};
/// The patch's base-plane frame at a pose.
PatchFrame patch_frame(const Patch& patch, const Pose& pose);

/// A template moved by a similarity transform, `world = o + s R local`: its pose, its lengths
/// (radii, widths, heights, depth, a tube's length) and its patch.
std::unique_ptr<FeatureTemplate> transformed(const FeatureTemplate& t, const Mat3& R, const Vec3& o, double s);

/// A template in a frame, `world = offset + scale * local` undone: `transformed` by
/// `-offset / scale` and `1 / scale`, or where `1 / scale` overflows (a frame of data below
/// 5.6e-309) moved first and scaled in two factors, so that nothing overflows at any scale.
std::unique_ptr<FeatureTemplate> to_frame(const FeatureTemplate& t, const Vec3& offset, double scale);

/// `t` digitized at `density` in the working frame of `points` (frame.h: the data it was fitted
/// to), its vertices moved back: at magnitudes whose squares a double cannot hold the surfaces
/// are built where they can be, and below them this is `t.digitize(density)`.
Digitized digitize_in_frame(const FeatureTemplate& t, int density, const std::vector<Point>& points);

} // namespace ffit
