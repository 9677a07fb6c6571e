/// \file
/// A template type's home. Everything particular to one type of docs/templates.md is a
/// `TemplateKind`: its intrinsic parameters (names, what they are, how the optimizer sees them),
/// its surface (the `FeatureTemplate` it makes), the automatic start in a region, the canonical
/// form, the terms it adds to the objective (a hole's void) and the refinement after the staged
/// fit (a hole's rim), whether a fit found it, and what `deform` does to the points it covers.
/// The kinds are found by type or name in one registry (`template_kind`, `template_kinds`);
/// fitting, recognition, tracking's instances, swept surfaces, the report reader and writer and
/// `deform` go through it and name no type. A kind depends only on the kernel's interfaces (distance fields, BFGS), not
/// on an engine.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ffit/kernel/bfgs.h"
#include "ffit/kernel/distance_field.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/templates/region.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// What an intrinsic parameter is: how the optimizer maps it onto an interval, how a report's
/// value is checked, and how an automatic start that found nothing sets it.
enum class ParameterRole {
  extent, ///< a length > 0 of the footprint (radius, width): at most half the patch's smaller side L/2
  height, ///< a signed length along the normal: within 2L
  depth   ///< a length >= 0 below the base (a hole's wall): within L, or 0 kept 0 (a hole in a sheet)
};

/// One intrinsic parameter: its name in docs/templates.md and reports, and its role.
struct ParameterSpec {
  std::string name;                           ///< its name
  ParameterRole role = ParameterRole::extent; ///< what it is
  /// the value a report written without it means (a parameter added to its type later: a
  /// hole's `chamfer`, 0), or none where a report must have it
  std::optional<double> if_absent = std::nullopt;
};

/// How BFGS sees a template's parameters: x with `q = bound / (1 + exp(-x))` for the positive
/// ones (logistic onto (0, bound)), `q = bound tanh(x / bound)` for the signed ones, the frozen
/// ones held at a value, the rest (the pose) as they are.
struct ParameterMap {
  std::vector<std::pair<int, double>> positive;  ///< index and upper bound
  std::vector<std::pair<int, double>> symmetric; ///< index and bound
  std::vector<std::pair<int, double>> frozen;    ///< index and the value it keeps

  /// q of x, and `dq/dx` per entry (the maps are diagonal).
  Eigen::VectorXd to_q(const Eigen::VectorXd& x, Eigen::VectorXd* dq_dx = nullptr) const;
  /// x of q (q clamped into the open intervals).
  Eigen::VectorXd to_x(const Eigen::VectorXd& q) const;
};

/// What a type's own objective term sees in one stage of a fit. The stage works in the frame
/// of its start (the start's pose is the identity there).
struct StageContext {
  const Region& region;                     ///< the region fitted
  Direction direction = Direction::reverse; ///< the objective minimized
  int density = 5;                          ///< the stage's template density
  double scale = 1;                         ///< the robust scale c of the stage's loss (local units)
  double lambda = 1;                        ///< the stage's weight of the T^O term
  /// The nearest of the region's inlier points to a point given in the stage's frame, in that frame.
  std::function<Closest(const Vec3&)> closest;
};

/// A term a type adds to the objective of each stage.
class ObjectiveTerm {
 public:
  virtual ~ObjectiveTerm() = default;
  /// Adds the term at the template's current parameters `q` (stage frame) into the objective
  /// `f`, and its derivative with respect to q into `grad`.
  virtual void add_to(const FeatureTemplate& t, const Eigen::VectorXd& q, double& f, Eigen::VectorXd& grad) = 0;
};

/// A stage a type runs after the staged fit (a hole's rim), for the report.
struct Refinement {
  std::string name;                          ///< the stage's name in the report ("rim")
  std::size_t points = 0;                    ///< region points used
  double robust_scale = 0;                   ///< its scale (local units)
  double objective = 0;                      ///< its objective at the end
  int iterations = 0;                        ///< BFGS iterations
  int evaluations = 0;                       ///< objective evaluations
  BfgsStatus status = BfgsStatus::converged; ///< why it stopped
  double time_s = 0;                         ///< its time
};

/// What a fit measured, for the decision whether its feature is there: the Bayesian information
/// criterion of the fitted template and of its base alone, on the same points with the same
/// residual (`ffit/fitting/fit.h`, `Score`).
struct Evidence {
  double bic = 0;         ///< the fitted template's BIC
  double base_bic = 0;    ///< the base surface's alone (the flat hypothesis)
  double sigma = 0;       ///< robust sigma of the points against the fitted T^I (world units), for messages
  double plane_sigma = 0; ///< the same against the flat base plane
};

/// The void a fitted template claims in its region (a hole's disk): where its base would hold
/// points and the template holds none (local units).
struct VoidEvidence {
  double area = 0;        ///< the void's area on the base, its rim's blur left out
  std::size_t inside = 0; ///< the region's points (not isolated) in it, near the base
  double density = 0;     ///< the points per unit area of the base around it
  std::size_t wall = 0;   ///< the points on a hole's wall down to its end (its depth's measure), 0 for none
};

/// Whether a fitted feature is there, and why not.
struct Verdict {
  bool found = true;   ///< the feature is there
  std::string failure; ///< "" when found
};

/// A cross-section of an instance across its axis at its center (for swept surfaces): samples of
/// its domain in order around (closed) or across (open), such that rows of them joined along the
/// path, sample k to k + 1, face the template's normal side.
struct Section {
  std::vector<Sample> samples; ///< the samples, in order
  bool closed = false;         ///< around (the last joins the first), or across
};

/// A template type (see the file's comment).
class TemplateKind {
 public:
  virtual ~TemplateKind() = default;

  /// The type.
  virtual TemplateType type() const = 0;
  /// The name of docs/templates.md and of reports ("bump", ...).
  virtual std::string name() const = 0;
  /// The intrinsic parameters, in the order of docs/templates.md (after the six of the pose).
  virtual const std::vector<ParameterSpec>& intrinsics() const = 0;
  /// Names `deform --scale` takes beside the parameters' own, and the parameters each scales
  /// (a bump's "radius": both radii).
  virtual std::vector<std::pair<std::string, std::vector<std::string>>> scale_aliases() const { return {}; }
  /// Whether `fit_template` and `recognize` fit it in a region (it has a base patch); a tube is
  /// tracked instead.
  virtual bool fitted_in_region() const { return true; }
  /// How long a fit of this type in a region takes against a bump's, as a rule (the phases of
  /// benchmarks/REPORT.md): a hint for scheduling alone, with no effect on any answer
  /// (recognition starts the longest fits first, so that the last to start are the shortest).
  virtual double fit_cost() const { return 1; }

  /// A template of this type: its pose, intrinsics in the order of `intrinsics()`, and its
  /// patch (for a type without one, `length_x` is the segment length). \pre the sizes match.
  virtual std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& intrinsic,
                                                const Patch& patch) const = 0;
  /// The automatic start in a region (local units). It may hold non-finite numbers where the
  /// region gives nothing to go on; the fitter replaces them from the roles.
  /// \throw InvalidArgument for a type not `fitted_in_region`.
  virtual std::unique_ptr<FeatureTemplate> start(const Region& region) const;
  /// Puts a fitted template into the canonical form of docs/templates.md (sign and axis
  /// conventions). `oriented`: the input carries oriented normals (the height's sign is data).
  virtual void canonicalize(FeatureTemplate& t, bool oriented) const;
  /// The optimizer's maps for a template of this type in a patch (by default from the roles).
  virtual ParameterMap parameter_map(const FeatureTemplate& t, const Patch& patch) const;
  /// The type's own term of a stage's objective (a hole's void), or null.
  virtual std::unique_ptr<ObjectiveTerm> objective_term(const StageContext& context,
                                                        const FeatureTemplate& stage_start) const;
  /// A refinement after the stages, on the fitted template in local units; none by default.
  virtual std::optional<Refinement> refine(const Region& region, FeatureTemplate& local, Direction direction) const;
  /// Whether the fitted feature (world units) is there: by default, it explains the points
  /// better than its base alone by the information criterion (`bic < base_bic`).
  virtual Verdict judge(const Region& region, const FeatureTemplate& world, const Evidence& evidence) const;
  /// Indices of parameters along which the surface does not change at all (a ridge's or step's
  /// center slides along its axis: 0 in the template's own frame, whose axes are u, v, n). They
  /// are not free parameters of the decision, and have no standard error.
  virtual std::vector<int> slides() const { return {}; }
  /// Indices of parameters (in the template's own frame) that the points' distances to the surface
  /// do not determine, and that `boundary_variances` gives the variance of (a hole's rim: its
  /// center in the plane, its turn about the normal, its radii, fitted to where the points end).
  virtual std::vector<int> boundary_parameters() const { return {}; }
  /// The variances of `boundary_parameters()` (local units; the template in its own frame, where
  /// its pose is the identity), written into `variance` at their indices.
  virtual void boundary_variances(const Region& region, const FeatureTemplate& own, const VoidEvidence* void_evidence,
                                  Eigen::VectorXd& variance) const;
  /// The void a template (local units) claims in the region, where its base would hold points;
  /// none for a type without one.
  virtual std::optional<VoidEvidence> void_evidence(const Region& region, const FeatureTemplate& local) const;
  /// `count` points (in the frame of `t`) on the border of the feature's footprint on its base,
  /// where the data must reach for the feature to lie inside the region; none by default.
  virtual std::vector<Vec3> footprint_border(const FeatureTemplate& t, int count) const;
  /// Whether a point (in the frame of `t`) lies on the feature, off its flat surround: the
  /// points that support the fit of its intrinsic parameters.
  virtual bool supports(const FeatureTemplate& t, const Vec3& p) const;
  /// A point off the feature (in the frame of `t`) moved onto the base the feature stands on,
  /// along its normal: a step's upper level lowered by its height; the point itself by default
  /// (a bump's, ridge's or hole's surround is their base).
  virtual Vec3 onto_base(const FeatureTemplate& t, const Vec3& p) const;
  /// The smallest radius of curvature of the feature's surface (a bump's at its apex); infinite
  /// for one without curvature (a hole's plate). Where the noise comes near it, orthogonal
  /// distances are biased.
  virtual double curvature_radius(const FeatureTemplate& t) const;
  /// The width of the zone where the surface bends that sharply (a step's or ridge's half-width,
  /// a bump's smaller radius); infinite by default. Where the noise is wider than it, the bend is
  /// a sharp edge to the data: the points it biases are a sliver about the edge, not the feature.
  virtual double bend_width(const FeatureTemplate& t) const;

  /// The points moved by an edit of the fitted template: `factors` holds, for every intrinsic
  /// parameter, the new value over the fitted one (aliases folded in, 1 where unchanged).
  /// Points in the patch follow the surface, fading out over `falloff` of the patch at its
  /// border. \throw InvalidArgument where the type cannot be edited so.
  virtual std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted,
                                   const std::map<std::string, double>& factors, double falloff) const;

  /// The cross-section of an instance at its center: `count` samples (around a closed one, or
  /// across an open one spanning `extent` widths either side). The instance's patch (if any) is
  /// centred on its center along its axis. \throw InvalidArgument for a type without one (by
  /// default: one that runs across its patch has one, a bump or hole has none).
  virtual Section section(const FeatureTemplate& instance, int count, double extent) const;
  /// Whether a turn about its axis leaves the surface as it is (a tube): a swept surface then
  /// turns its sections with the path's rotation-minimizing frames, not with the instances'
  /// normals.
  virtual bool turns_freely() const { return false; }
  /// Whether a turn about its axis leaves this instance as it is: `turns_freely()` by default; a
  /// tube's only while its section is round.
  virtual bool turns_freely(const FeatureTemplate& instance) const;
  /// The length of an instance along its axis, as a track lays it out (docs/templates.md's
  /// segment length): its patch's side along the axis by default, 0 for one without a patch.
  virtual double segment_length(const FeatureTemplate& instance) const;
  /// Sets that length (a patch's side along the axis by default; nothing for one without a patch).
  virtual void set_segment_length(FeatureTemplate& instance, double length) const;
  /// The size that sets a track's step (0.8 of it, docs/templates.md): the instance's first
  /// extent by default.
  virtual double step_size(const FeatureTemplate& instance) const;
};

/// The kind of a type.
const TemplateKind& template_kind(TemplateType type);
/// The kind of a name. \throw InvalidArgument naming the known types for any other name.
const TemplateKind& template_kind(const std::string& name);
/// Every kind, in the order of `TemplateType`.
const std::vector<const TemplateKind*>& template_kinds();
/// The types `fit_template` and `recognize` fit in a region, in registry order.
std::vector<TemplateType> region_types();

/// Whether a template's slides (`TemplateKind::slides`) leave its surface as it is on its base:
/// on a plane, or on a cylinder whose axis runs along the template's axis (a sphere, a quadric or
/// a cylinder across it is centred where the template is).
bool base_keeps_slides(const FeatureTemplate& t);

/// The base of a template whose pose was turned or flipped from `before` (a canonical form),
/// expressed in its new frame: the principal direction kept in space, the curvatures' signs
/// turned with the normal, the angle in (-90, 90] degrees.
void carry_base(FeatureTemplate& t, const Pose& before);

/// The fitted template with its intrinsics multiplied by `factors` (by name; missing ones 1).
std::unique_ptr<FeatureTemplate> scaled(const FeatureTemplate& fitted, const std::map<std::string, double>& factors);

/// The points of a scan moved by a height-field template's edit: each point in the patch moves
/// along the normal by `w (z_after(x, y) - z_before(x, y))`, `(x, y)` its local coordinates in
/// the pose of `before` and `w` the patch falloff weight at its offset from `before`'s surface.
/// For the height-field kinds. \throw Interrupted when a stop is asked.
std::vector<Vec3> deform_height_field(const std::vector<Vec3>& points, const FeatureTemplate& before, double falloff,
                                      const std::function<double(double x, double y)>& z_before,
                                      const std::function<double(double x, double y)>& z_after);

/// The weight of a point in a patch: 1 inside, falling smoothly to 0 over a band of `falloff`
/// of the patch's sides at its border, and where the point's offset from the template's surface
/// (`offset`, along its normal) nears half the patch's smaller side (another surface of the scan
/// beside the feature's: the far side of a thin part). Measured from the surface, not from the
/// base plane: a step's far level and a tall bump's apex are on it.
double patch_weight(const PatchFrame& frame, const Patch& patch, const Vec3& p, double offset, double falloff);

} // namespace ffit
