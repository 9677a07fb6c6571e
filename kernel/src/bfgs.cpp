#include "ffit/kernel/bfgs.h"

#include <algorithm>
#include <cmath>

#include "ffit/kernel/stop.h"

namespace ffit {

std::string to_string(BfgsStatus status) {
  switch (status) {
    case BfgsStatus::converged:
      return "converged";
    case BfgsStatus::max_iterations:
      return "max_iterations";
    case BfgsStatus::line_search_stall:
      return "line_search_stall";
    case BfgsStatus::non_finite:
      return "non_finite";
  }
  return "unknown";
}

namespace {

struct LinePoint {
  double alpha = 0, f = 0, slope = 0; // phi(alpha), phi'(alpha)
  Eigen::VectorXd x, g;
};

// Minimizer of the cubic through (a, fa, da) and (b, fb, db), kept inside the bracket.
double cubic_step(const LinePoint& a, const LinePoint& b) {
  const double d1 = a.slope + b.slope - 3 * (a.f - b.f) / (a.alpha - b.alpha);
  const double disc = d1 * d1 - a.slope * b.slope;
  const double lo = std::min(a.alpha, b.alpha), hi = std::max(a.alpha, b.alpha);
  if (disc >= 0) {
    const double d2 = std::copysign(std::sqrt(disc), b.alpha - a.alpha);
    const double t = b.alpha - (b.alpha - a.alpha) * (b.slope + d2 - d1) / (b.slope - a.slope + 2 * d2);
    if (std::isfinite(t) && t > lo + 0.1 * (hi - lo) && t < hi - 0.1 * (hi - lo)) return t;
  }
  return 0.5 * (a.alpha + b.alpha);
}

class LineSearch {
 public:
  LineSearch(const Objective& f, const BfgsOptions& o, int& evaluations) : f_(f), o_(o), evaluations_(evaluations) {}

  // Strong-Wolfe line search along p from (x0, f0, g0). Returns false on a stall.
  bool run(const Eigen::VectorXd& x0, double f0, const Eigen::VectorXd& g0, const Eigen::VectorXd& p, double alpha1,
           LinePoint& out) {
    x0_ = &x0, p_ = &p;
    LinePoint zero;
    zero.alpha = 0, zero.f = f0, zero.slope = g0.dot(p), zero.x = x0, zero.g = g0;
    slope0_ = zero.slope, f0_ = f0;
    LinePoint prev = zero;
    double alpha = alpha1;
    for (int i = 0; i < o_.max_line_search; ++i) {
      LinePoint cur = eval(alpha);
      if (!std::isfinite(cur.f)) { // step too long: shrink
        alpha = 0.5 * (prev.alpha + alpha);
        continue;
      }
      if (cur.f > f0 + o_.c1 * alpha * slope0_ || (i > 0 && cur.f >= prev.f)) return zoom(prev, cur, out);
      if (std::abs(cur.slope) <= -o_.c2 * slope0_) return out = cur, true;
      if (cur.slope >= 0) return zoom(cur, prev, out);
      prev = cur;
      alpha *= 2;
    }
    return false;
  }

 private:
  LinePoint eval(double alpha) {
    LinePoint pt;
    pt.alpha = alpha;
    pt.x = *x0_ + alpha * *p_;
    pt.g.resize(pt.x.size());
    pt.f = f_(pt.x, pt.g);
    ++evaluations_;
    pt.slope = pt.g.dot(*p_);
    if (!pt.g.allFinite()) pt.f = std::numeric_limits<double>::infinity();
    return pt;
  }

  bool zoom(LinePoint lo, LinePoint hi, LinePoint& out) {
    for (int i = 0; i < o_.max_line_search; ++i) {
      const double alpha = cubic_step(lo, hi);
      if (std::abs(hi.alpha - lo.alpha) < 1e-16 * std::max(1.0, std::abs(lo.alpha))) break;
      LinePoint cur = eval(alpha);
      if (cur.f > f0_ + o_.c1 * alpha * slope0_ || cur.f >= lo.f) {
        hi = cur;
      } else {
        if (std::abs(cur.slope) <= -o_.c2 * slope0_) return out = cur, true;
        if (cur.slope * (hi.alpha - lo.alpha) >= 0) hi = lo;
        lo = cur;
      }
      // Once what the rest of the bracket could gain (its width times the slope at its low end) is
      // below the decrease the outer loop counts as none (`f_tolerance`), its low end (a sufficient
      // decrease) is taken. It is a kink of the objective (a rough one's, at its optimum) that
      // brings this about: no point there meets the curvature condition and the bracket closes on
      // the kink (on a smooth objective a point meeting it is mostly found first).
      if (lo.alpha > 0 && lo.f < f0_ &&
          std::abs(lo.slope * (hi.alpha - lo.alpha)) <= o_.f_tolerance * std::max(1.0, std::abs(f0_)))
        return out = lo, true;
    }
    // No strong-Wolfe point; accept a sufficient decrease if one was found.
    if (lo.alpha > 0 && lo.f < f0_) return out = lo, true;
    return false;
  }

  const Objective& f_;
  const BfgsOptions& o_;
  int& evaluations_;
  const Eigen::VectorXd* x0_ = nullptr;
  const Eigen::VectorXd* p_ = nullptr;
  double slope0_ = 0, f0_ = 0;
};

} // namespace

BfgsResult bfgs_minimize(const Objective& f, const Eigen::VectorXd& x0, const BfgsOptions& o) {
  const Eigen::Index n = x0.size();
  BfgsResult r;
  r.x = x0;
  r.gradient.resize(n);
  r.f = f(r.x, r.gradient);
  r.evaluations = 1;
  if (!std::isfinite(r.f) || !r.gradient.allFinite()) {
    r.status = BfgsStatus::non_finite;
    return r;
  }
  const bool given_h = o.inverse_hessian.rows() == n && o.inverse_hessian.cols() == n;
  Eigen::MatrixXd H = given_h ? o.inverse_hessian : Eigen::MatrixXd::Identity(n, n);
  LineSearch search(f, o, r.evaluations);
  auto converged = [&](const Eigen::VectorXd& g, const Eigen::VectorXd& x) {
    return g.lpNorm<Eigen::Infinity>() <= o.gradient_tolerance * std::max(1.0, x.lpNorm<Eigen::Infinity>());
  };
  r.status = BfgsStatus::max_iterations;
  for (r.iterations = 0; r.iterations < o.max_iterations; ++r.iterations) {
    throw_if_stop_requested();
    if (converged(r.gradient, r.x)) {
      r.status = BfgsStatus::converged;
      break;
    }
    Eigen::VectorXd p = -H * r.gradient;
    if (p.dot(r.gradient) >= 0) { // H lost positive definiteness: restart from steepest descent
      H.setIdentity();
      p = -r.gradient;
    }
    // First iteration without a given H: a step of unit length in x.
    const double alpha1 = (r.iterations == 0 && !given_h) ? std::min(1.0, 1.0 / p.norm()) : 1.0;
    LinePoint next;
    if (!search.run(r.x, r.f, r.gradient, p, alpha1, next)) {
      r.status = BfgsStatus::line_search_stall;
      break;
    }
    const Eigen::VectorXd s = next.x - r.x, y = next.g - r.gradient;
    const double f_prev = r.f;
    r.x = next.x, r.f = next.f, r.gradient = next.g;
    const double sy = s.dot(y);
    if (sy > 1e-12 * s.norm() * y.norm()) {
      if (r.iterations == 0 && !given_h) H *= sy / y.squaredNorm(); // Nocedal & Wright (6.20)
      const double rho = 1 / sy;
      const Eigen::MatrixXd V = Eigen::MatrixXd::Identity(n, n) - rho * s * y.transpose();
      H = V * H * V.transpose() + rho * s * s.transpose();
    }
    if (f_prev - r.f <= o.f_tolerance * std::max(1.0, std::abs(r.f))) {
      ++r.iterations;
      r.status = BfgsStatus::converged; // f no longer decreases measurably
      break;
    }
  }
  r.inverse_hessian = H;
  return r;
}

} // namespace ffit
