// Algorithm 2 grown into a tree of branches (`TrackOptions::branches`), for an extendable kind
// whose tracks branch: searched for where a branch ends or leaves wall beside it, tracked from
// there, split where it runs through a division.
#include <algorithm>
#include <cmath>

#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "tracking.h"

namespace ffit::tracking {
namespace {

// ---- trees ----------------------------------------------------------------------------------------

// Which of `pts` lie on the wall of a tube instance of `steps` (within `tol` of it, inside its
// segment): the points a track explains.
std::vector<bool> explained(const std::vector<Vec3>& pts, const std::vector<TrackStep>& steps, double tol) {
  std::vector<bool> out(pts.size(), false);
  if (pts.empty()) return out;
  Vec3 lo = pts[0], hi = pts[0];
  for (const Vec3& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Vec3 mid = 0.5 * (lo + hi);
  const double span = 0.5 * (hi - lo).norm();
  for (const TrackStep& e : steps) {
    const double half = 0.5 * segment_length(e) + 0.25 * e.local_radius();
    if ((e.center - mid).norm() > span + half + 2 * e.width()) continue;
    Eigen::VectorXd d;
    e.instance->surface_distances(pts, d, nullptr);
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (!out[i] && std::abs(d[static_cast<Eigen::Index>(i)]) <= tol &&
          std::abs((pts[i] - e.center).dot(e.axis)) <= half)
        out[i] = true;
  }
  return out;
}

// Algorithm 2 grown into a tree: where a branch ends at the gate, or its wall has
// points beside it that it does not explain, the region there is searched for tubes not yet
// tracked; each is tracked both ways from a start in it, away from the branch to its own end and
// back until it runs into the tracked tubes (the junction), and searched from in turn.
// Where branches meet, the steps whose sections span the crotch go (`clear_junction`); a path
// found from a division that runs on through it into another branch is split there. A closed
// track is not grown: a crossing is gone straight through (its section stays the tube's, so
// the track neither stops nor leaves unexplained wall beside it).
class TreeGrower {
 public:
  TreeGrower(const InstanceModel& model, const PointSetDistance& data, double spacing, const TrackOptions& o,
             const std::string& source, Track& track)
      : model_(model), data_(data), spacing_(spacing), o_(o), source_(source), track_(track) {}

  void grow() {
    TrackBranch root;
    root.id = 0, root.parent = -1, root.steps = track_.steps, root.stopped_because = track_.stopped_because,
    root.stopped_inward = track_.stopped_back;
    root.stop_detail = track_.stop_detail;
    branches_.push_back(root);
    for (const TrackStep& s : track_.steps) all_.push_back(s);
    counter_.steps = static_cast<int>(track_.steps.size());
    for (const TrackStep& s : track_.steps)
      counter_.covered += static_cast<double>(s.points) / (2 * model_.half_length_per_step);
    // the ends of the first branch where it may divide (`may_divide`), then each new branch's far end
    std::vector<std::pair<int, bool>> ends; // (branch, its last step: else its first)
    if (may_divide(track_.stopped_because)) ends.emplace_back(0, true);
    if (may_divide(track_.stopped_back)) ends.emplace_back(0, false);
    for (std::size_t k = 0; k < ends.size() && branches_.size() < kMaxTreeBranches; ++k) {
      const auto [id, last] = ends[k];
      TrackBranch& branch = branches_[static_cast<std::size_t>(id)];
      TrackStep end = last ? branch.steps.back() : branch.steps.front();
      if (!last) end.axis = -end.axis; // pointing out of the branch
      // A track that ends at the gate where its tube divides may have run on past the division
      // with sections that span its branches (an ellipse about both): its last steps whose major
      // semi-axis is 1.2 times the branch's median or more. The branches are searched for from
      // the step before them, without them, and those of its steps that lie inside the branches
      // found go (the overrun with them). (Not at an end where the data ended: a loft widens
      // to its end.)
      std::vector<double> majors;
      for (const TrackStep& s : branch.steps) majors.push_back(s.width());
      const double typical = median(majors);
      std::size_t overrun = 0;
      const bool at_gate = (last ? branch.stopped_because : branch.stopped_inward) == TrackStop::gate;
      while (at_gate && overrun + 2 < branch.steps.size() &&
             (last ? branch.steps[branch.steps.size() - 1 - overrun] : branch.steps[overrun]).width() >= 1.2 * typical)
        ++overrun;
      const TrackStep& kept_end = last ? branch.steps[branch.steps.size() - 1 - overrun] : branch.steps[overrun];
      end.center = kept_end.center;
      const double r = kept_end.local_radius();
      // (searched for along the axis of the step two radii before the end: where a tube divides,
      // its last steps may have turned into one of the branches, the other then lying behind them)
      {
        const std::size_t n = branch.steps.size();
        const std::size_t back = std::min<std::size_t>(
            n - 1 - overrun, static_cast<std::size_t>(std::ceil(2 * r / instances::step_for(o_, kept_end))) + overrun);
        const TrackStep& steady = last ? branch.steps[n - 1 - back] : branch.steps[back];
        end.axis = last ? steady.axis : Vec3(-steady.axis);
      }
      std::vector<TrackStep> keep;
      for (const TrackBranch& b : branches_)
        for (std::size_t i = 0; i < b.steps.size(); ++i)
          if (b.id != id || (last ? i + overrun < b.steps.size() : i >= overrun)) keep.push_back(b.steps[i]);
      // searched again with the branches found (one may have taken the first seeds), then over
      // twice the distance (a thin branch's end reaches into a wider trunk)
      std::vector<int> children;
      for (const double reach : {1.0, 2.0})
        for (bool more = true; more && branches_.size() < kMaxTreeBranches;) {
          const std::vector<int> found = search(id, end.center, end.axis, reach * r, true, keep);
          for (int child : found) {
            children.push_back(child);
            const std::vector<TrackStep>& st = branches_[static_cast<std::size_t>(child)].steps;
            keep.insert(keep.end(), st.begin(), st.end());
          }
          more = !found.empty();
        }
      if (children.empty()) continue;
      std::vector<TrackStep> theirs;
      for (int child : children) {
        const TrackBranch& c = branches_[static_cast<std::size_t>(child)];
        theirs.insert(theirs.end(), c.steps.begin(), c.steps.end());
        if (may_divide(c.stopped_because)) ends.emplace_back(child, true);
      }
      TrackBranch& trimmed = branches_[static_cast<std::size_t>(id)];
      for (std::size_t i = 0; i < overrun; ++i)
        last ? trimmed.steps.pop_back() : void(trimmed.steps.erase(trimmed.steps.begin()));
      while (trimmed.steps.size() > 2 &&
             inside_any(last ? trimmed.steps.back().center : trimmed.steps.front().center, theirs))
        last ? trimmed.steps.pop_back() : void(trimmed.steps.erase(trimmed.steps.begin()));
      (last ? trimmed.stopped_because : trimmed.stopped_inward) = TrackStop::junction;
      add_junction(id, last ? trimmed.steps.back().center : trimmed.steps.front().center, children);
      rebuild_all();
    }
    // side branches: walls beside a branch's steps that no branch explains
    for (std::size_t b = 0; b < branches_.size() && branches_.size() < kMaxTreeBranches; ++b) {
      const std::vector<TrackStep> st = branches_[b].steps;
      for (std::size_t i = 0; i < st.size() && branches_.size() < kMaxTreeBranches; ++i) {
        const TrackStep& s = st[i];
        const double r = s.local_radius();
        std::vector<Vec3> beside;
        for (std::size_t j : data_.within(s.center, 3 * s.width() + segment_length(s))) {
          const Vec3 d = data_.point(j) - s.center;
          const double along = d.dot(s.axis), radial = (d - along * s.axis).norm();
          if (std::abs(along) <= 0.5 * segment_length(s) && radial > 1.5 * s.width() && radial < 3 * s.width())
            beside.push_back(data_.point(j));
        }
        const std::vector<bool> known = explained(beside, all_, tol(r));
        std::vector<Vec3> unknown;
        for (std::size_t j = 0; j < beside.size(); ++j)
          if (!known[j]) unknown.push_back(beside[j]);
        if (static_cast<double>(unknown.size()) < std::max(20.0, 0.25 * static_cast<double>(s.points))) continue;
        Vec3 out = Vec3::Zero();
        for (const Vec3& p : unknown) out += p - s.center;
        out -= out.dot(s.axis) * s.axis;
        if (!(out.norm() > 0)) continue;
        const std::vector<int> children = search(static_cast<int>(b), s.center, out.normalized(), r, false, all_);
        if (children.empty()) continue;
        // (the junction between each child's first step and the branch's step nearest it)
        std::vector<int> ids{static_cast<int>(b)};
        Vec3 centre = Vec3::Zero();
        for (int child : children) {
          ids.push_back(child);
          const Vec3& first = branches_[static_cast<std::size_t>(child)].steps.front().center;
          centre += first + st[nearest(st, first)].center;
        }
        junctions_.push_back({centre / static_cast<double>(2 * children.size()), ids});
        for (int child : children)
          if (may_divide(branches_[static_cast<std::size_t>(child)].stopped_because)) {
            const TrackStep tip = branches_[static_cast<std::size_t>(child)].steps.back();
            const std::vector<int> grandchildren = search(child, tip.center, tip.axis, tip.local_radius(), true, all_);
            if (!grandchildren.empty()) add_junction(child, tip.center, grandchildren);
          }
      }
    }
    merge_junctions();
    for (const TrackJunction& j : junctions_) clear_junction(j);
    if (branches_.size() > 1) {
      for (TrackBranch& b : branches_)
        for (std::size_t i = 0; i < b.steps.size(); ++i) b.steps[i].index = static_cast<int>(i);
      // the first branch is the track's steps (trimmed where it divides); the track's own stops
      // keep why it ended there (INTERFACE.md's words: `junction` is a branch's, in `branches`)
      track_.steps = branches_[0].steps;
      track_.length = 0;
      for (std::size_t i = 1; i < track_.steps.size(); ++i)
        track_.length += (track_.steps[i].center - track_.steps[i - 1].center).norm();
      track_.branches = branches_;
      track_.junctions = junctions_;
      track_.branch_limit = branches_.size() >= kMaxTreeBranches;
    }
  }

 private:
  void rebuild_all() {
    all_.clear();
    for (const TrackBranch& b : branches_) all_.insert(all_.end(), b.steps.begin(), b.steps.end());
  }

  // The junction of `parent` (at its step `end`) and `children`: between that step and their
  // first steps.
  void add_junction(int parent, const Vec3& end, const std::vector<int>& children) {
    Vec3 centre = end;
    std::vector<int> ids{parent};
    for (int child : children)
      ids.push_back(child), centre += branches_[static_cast<std::size_t>(child)].steps.front().center;
    junctions_.push_back({centre / static_cast<double>(children.size() + 1), ids});
  }

  // An end where the tube may divide: the gate, or the data ending (a thin branch's region holds
  // few points where it opens into a wider trunk). Where the scan ends, nothing is found there.
  static bool may_divide(TrackStop stop) { return stop == TrackStop::gate || stop == TrackStop::left_region; }

  // The step of `st` nearest `at`.
  static std::size_t nearest(const std::vector<TrackStep>& st, const Vec3& at) {
    std::size_t k = 0;
    for (std::size_t i = 1; i < st.size(); ++i)
      if ((st[i].center - at).norm() < (st[k].center - at).norm()) k = i;
    return k;
  }
  // A junction's zone: two of the largest local radius of its branches' steps nearest it.
  double zone_of(const TrackJunction& j) const {
    double zone = 0;
    for (int id : j.branches) {
      const std::vector<TrackStep>& st = branches_[static_cast<std::size_t>(id)].steps;
      if (!st.empty()) zone = std::max(zone, 2 * st[nearest(st, j.center)].local_radius());
    }
    return zone;
  }
  // Junctions found apart that lie in each other's zone are one (a bifurcation found both from
  // the end of one branch and from the side of another): their branches together, the first
  // one's parent first, at the mean of their centers.
  void merge_junctions() {
    for (std::size_t a = 0; a < junctions_.size(); ++a)
      for (std::size_t b = a + 1; b < junctions_.size();) {
        if ((junctions_[a].center - junctions_[b].center).norm() <
            std::max(zone_of(junctions_[a]), zone_of(junctions_[b]))) {
          for (int id : junctions_[b].branches)
            if (std::find(junctions_[a].branches.begin(), junctions_[a].branches.end(), id) ==
                junctions_[a].branches.end())
              junctions_[a].branches.push_back(id);
          junctions_[a].center = 0.5 * (junctions_[a].center + junctions_[b].center);
          junctions_.erase(junctions_.begin() + static_cast<std::ptrdiff_t>(b));
        } else {
          ++b;
        }
      }
  }

  // Where branches meet, the wall is no tube's: a step there may fit a circle about two of them
  // (a branch's own radius runs on into the next, or spans the crotch). Of each branch meeting
  // at `j`, the steps within its zone are walked from either side of the junction inwards, from
  // the branch's section beyond the zone (the median radius of the three steps nearest it
  // there) towards the step nearest the junction: a step stays where its radius is within 10% of
  // the last one kept on its side (a vessel widening into its trunk stays; a trunk's radius run
  // on into a narrower branch goes), the nearest step where it follows either side. A side with
  // no steps beyond the zone keeps its steps.
  void clear_junction(const TrackJunction& j) {
    const double zone = zone_of(j);
    for (int id : j.branches) {
      std::vector<TrackStep>& st = branches_[static_cast<std::size_t>(id)].steps;
      if (st.size() < 4) continue;
      const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(st.size()),
                           k = static_cast<std::ptrdiff_t>(nearest(st, j.center));
      const auto inside = [&](std::ptrdiff_t i) {
        return (st[static_cast<std::size_t>(i)].center - j.center).norm() < zone;
      };
      const auto r_of = [&](std::ptrdiff_t i) { return st[static_cast<std::size_t>(i)].local_radius(); };
      std::vector<bool> keep(st.size(), true);
      bool nearest_follows = false, nearest_judged = false;
      for (const std::ptrdiff_t side : {std::ptrdiff_t{-1}, std::ptrdiff_t{1}}) {
        // the steps on this side, from the junction out; the first beyond the zone
        std::ptrdiff_t out = k + side;
        while (out >= 0 && out < n && inside(out)) out += side;
        std::vector<double> ref;
        for (std::ptrdiff_t i = out; i >= 0 && i < n && ref.size() < 3; i += side) ref.push_back(r_of(i));
        if (ref.size() < 3) continue; // (no section beyond the zone here: its steps stay)
        double last = median(ref);
        for (std::ptrdiff_t i = out - side; i != k - side; i -= side) {
          const bool follows = std::abs(r_of(i) / last - 1) <= 0.1;
          if (i == k) {
            nearest_judged = true, nearest_follows = nearest_follows || follows;
          } else if (follows) {
            last = r_of(i);
          } else {
            keep[static_cast<std::size_t>(i)] = false;
          }
        }
      }
      if (nearest_judged && !nearest_follows) keep[static_cast<std::size_t>(k)] = false;
      std::vector<TrackStep> kept;
      for (std::size_t i = 0; i < st.size(); ++i)
        if (keep[i]) kept.push_back(st[i]);
      if (kept.size() >= 3) st = std::move(kept);
    }
  }

  double tol(double r) const { return std::max(4 * track_.noise, 0.1 * r); }

  // Tubes not yet tracked in the region ahead of `from` along `out` (a branch's end, or a side
  // of one of its steps, local radius r): starts among the points there that no branch
  // explains, 1.5 to 3 radii out, each at least a radius from the others; a tube fitted at one
  // (of 0.15 to 4 times r, not inside a tracked tube) is tracked into a branch of `parent`.
  // Returns the new branches.
  std::vector<int> search(int parent, const Vec3& from, const Vec3& out, double r, bool ahead,
                          const std::vector<TrackStep>& tracked) {
    std::vector<Vec3> pts;
    for (std::size_t j : data_.within(from + 1.5 * r * out, 3 * r)) pts.push_back(data_.point(j));
    const std::vector<bool> known = explained(pts, tracked, tol(r));
    std::vector<Vec3> candidates;
    for (std::size_t j = 0; j < pts.size(); ++j) {
      const double dist = (pts[j] - from).norm();
      if (!known[j] && dist > 1.5 * r && dist < 3 * r && (pts[j] - from).dot(out) > (ahead ? 0.5 : 1.0) * r)
        candidates.push_back(pts[j]);
    }
    std::vector<int> found;
    if (candidates.size() < 30) return found;
    // farthest-point seeds, from the candidate farthest out
    std::vector<Vec3> seeds;
    std::size_t first = 0;
    for (std::size_t j = 1; j < candidates.size(); ++j)
      if ((candidates[j] - from).dot(out) > (candidates[first] - from).dot(out)) first = j;
    seeds.push_back(candidates[first]);
    while (seeds.size() < 6) {
      double best = 0;
      std::size_t at = 0;
      for (std::size_t j = 0; j < candidates.size(); ++j) {
        double d = std::numeric_limits<double>::infinity();
        for (const Vec3& q : seeds) d = std::min(d, (candidates[j] - q).norm());
        if (d > best) best = d, at = j;
      }
      if (best < r) break;
      seeds.push_back(candidates[at]);
    }
    std::vector<int> made;
    for (const Vec3& seed : seeds) {
      if (branches_.size() >= kMaxTreeBranches) break;
      // (a branch found from an earlier seed may have taken it)
      std::vector<TrackStep> now = tracked;
      for (int id : made)
        now.insert(now.end(), branches_[static_cast<std::size_t>(id)].steps.begin(),
                   branches_[static_cast<std::size_t>(id)].steps.end());
      if (explained({seed}, now, tol(r))[0]) continue;
      TrackStep child;
      try {
        child = model_.kind.first_instance(data_, seed, spacing_, o_, source_);
      } catch (const InvalidInput&) {
        continue;
      }
      const double rc = child.local_radius();
      if (!(rc > 0.15 * r && rc < 4 * r) || inside_any(child.center, now)) continue;
      for (int id : branch_from(parent, child, from, now)) made.push_back(id);
    }
    return made;
  }

  // A tube tracked both ways from a first instance (refitted twice; kept when it passes the gate
  // and lies in no tracked tube), the tracked tubes avoided: its path in order away from
  // `junction` and the two ends' stops. An empty path where it was not kept.
  struct Traced {
    std::vector<TrackStep> path;
    Direction1 inward, outward;
  };
  Traced trace(TrackStep first, const Vec3& junction, const std::vector<TrackStep>& tracked) {
    Traced t;
    const double c = std::max(3 * track_.noise, 0.02 * first.width());
    first.instance = instances::with_length(*first.instance, instances::step_for(o_, first));
    for (int pass = 0; pass < 2; ++pass) {
      const std::vector<Vec3> region =
          model_.region(first, model_.half_length_per_step * instances::step_for(o_, first));
      if (region.size() < 20) return t;
      first = model_.fit(region, first, c);
      first.instance = instances::with_length(*first.instance, instances::step_for(o_, first));
      first.points = region.size();
      first.objective = model_.objective(region, first, track_.noise);
    }
    if (!(first.objective <= track_.gate) || inside_any(first.center, tracked)) return t;
    const Vec3 away = (first.center - junction).dot(first.axis) >= 0 ? first.axis : Vec3(-first.axis);
    first.axis = away;
    first.instance = instances::moved(*first.instance, instances::pose_along(first.center, away, first.normal()));
    first.iterations = 0;
    const double step = instances::step_for(o_, first);
    t.outward =
        track_one_way(model_, first, away, step, o_.step > 0, track_.noise, track_.gate, o_, counter_, {}, tracked);
    TrackStep back = first;
    back.axis = -away;
    back.instance = instances::moved(*first.instance, instances::pose_along(first.center, -away, first.normal()));
    t.inward =
        track_one_way(model_, back, -away, step, o_.step > 0, track_.noise, track_.gate, o_, counter_, {}, tracked);
    for (auto it = t.inward.steps.rbegin(); it != t.inward.steps.rend(); ++it) {
      TrackStep s = *it;
      s.axis = -s.axis;
      s.instance = instances::moved(*s.instance, instances::pose_along(s.center, s.axis, s.normal()));
      t.path.push_back(s);
    }
    t.path.push_back(first);
    t.path.insert(t.path.end(), t.outward.steps.begin(), t.outward.steps.end());
    return t;
  }

  // Tracks a tube from a first instance at `seed` both ways, the tracked tubes avoided (it stops
  // where it runs into one). A path found from a division may run through it (from one of the other
  // branches into the next, running into no tracked tube): it is split at its step nearest
  // `junction`, and each piece of 3 steps or more becomes a branch of `parent`, in order from the
  // junction outwards. Returns them.
  std::vector<int> branch_from(int parent, const TrackStep& seed, const Vec3& junction,
                               const std::vector<TrackStep>& tracked) {
    Traced t = trace(seed, junction, tracked);
    if (t.path.empty()) return {};
    // Tracked again from its step farthest from the junction (a new start there, round): a start
    // near a division may take in the other branch's wall (an ellipse spanning the crotch) and
    // carry it on outwards; from the branch's far end its own section is tracked back to the
    // junction.
    std::size_t far = 0;
    for (std::size_t i = 1; i < t.path.size(); ++i)
      if ((t.path[i].center - junction).norm() > (t.path[far].center - junction).norm()) far = i;
    try {
      const TrackStep again = model_.kind.first_instance(data_, t.path[far].center, spacing_, o_, source_);
      if (again.local_radius() > 0.5 * seed.local_radius() && again.local_radius() < 2 * seed.local_radius()) {
        Traced u = trace(again, junction, tracked);
        if (u.path.size() >= 3) t = std::move(u);
      }
    } catch (const InvalidInput&) {
      // (no tube fits at the far end: the first pass stands)
    }
    const std::vector<TrackStep>& path = t.path;
    const Direction1& inward = t.inward;
    const Direction1& outward = t.outward;
    std::size_t k = 0;
    for (std::size_t i = 1; i < path.size(); ++i)
      if ((path[i].center - junction).norm() < (path[k].center - junction).norm()) k = i;
    // (not a path that ran into a tracked tube: it is one branch, from that end out; a tube
    // passing beside the one searched from, as a bifurcation's other branch does, is not split
    // where it passes nearest)
    if (inward.stopped_because == TrackStop::junction)
      k = 0;
    else if (outward.stopped_because == TrackStop::junction)
      k = path.size();
    std::vector<int> made;
    const auto add = [&](std::vector<TrackStep> steps, const Direction1& far_end) {
      if (steps.size() < 3) return;
      TrackBranch b;
      b.id = static_cast<int>(branches_.size());
      b.parent = parent;
      b.steps = std::move(steps);
      b.stopped_because = far_end.stopped_because;
      b.stop_detail = far_end.detail;
      b.stopped_inward = TrackStop::junction;
      for (const TrackStep& s : b.steps) all_.push_back(s);
      branches_.push_back(b);
      made.push_back(b.id);
    };
    // the piece before the nearest step, turned to run from the junction out
    std::vector<TrackStep> before;
    for (std::size_t i = k; i-- > 0;) {
      TrackStep s = path[i];
      s.axis = -s.axis;
      s.instance = instances::moved(*s.instance, instances::pose_along(s.center, s.axis, s.normal()));
      before.push_back(s);
    }
    add(before, inward);
    add(std::vector<TrackStep>(path.begin() + static_cast<std::ptrdiff_t>(k), path.end()), outward);
    return made;
  }

  const InstanceModel& model_;
  const PointSetDistance& data_;
  double spacing_;
  const TrackOptions& o_;
  const std::string& source_;
  Track& track_;
  std::vector<TrackBranch> branches_;
  std::vector<TrackJunction> junctions_;
  std::vector<TrackStep> all_;
  TrackProgress counter_;
};

} // namespace

void grow_tree(const InstanceModel& model, double spacing, const TrackOptions& o, const std::string& source,
               Track& track) {
  TreeGrower(model, model.data, spacing, o, source, track).grow();
}

} // namespace ffit::tracking
