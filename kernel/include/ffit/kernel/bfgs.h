/// \file
/// A dense BFGS quasi-Newton minimizer with a line search that satisfies the strong Wolfe
/// conditions (Nocedal & Wright, Numerical Optimization, Algorithms 6.1, 3.5 and 3.6). The
/// paper minimizes its template objective with a quasi-Newton method; this is that method.
#pragma once

#include <functional>
#include <string>

#include <Eigen/Core>

namespace ffit {

/// The objective contract: returns f(x) and writes the gradient into `grad` (sized like x).
using Objective = std::function<double(const Eigen::VectorXd& x, Eigen::VectorXd& grad)>;

/// Why a minimization stopped. Never an exception: every outcome is a status.
enum class BfgsStatus {
  converged,         ///< the gradient norm (or the relative decrease of f) fell below tolerance
  max_iterations,    ///< the iteration limit was reached first
  line_search_stall, ///< no step along the search direction satisfied the Wolfe conditions
  non_finite         ///< the objective or its gradient became NaN or infinite
};

/// "converged", "max_iterations", "line_search_stall", "non_finite".
std::string to_string(BfgsStatus status);

/// Options of `bfgs_minimize`.
struct BfgsOptions {
  int max_iterations = 200;         ///< outer iterations (default 200)
  double gradient_tolerance = 1e-8; ///< stop when |grad|_inf <= this * max(1, |x|_inf)
  /// Stop when (f_prev - f) <= this * max(1, |f|). The line search also stops on it: once what
  /// the rest of its bracket could gain, the bracket's width times the slope at its low end, is
  /// below this, it takes the low end (a sufficient decrease); at a kink of the objective, where
  /// no point meets the curvature condition, it ran all its evaluations before.
  double f_tolerance = 1e-12;
  double c1 = 1e-4;         ///< sufficient-decrease constant of the Wolfe conditions
  double c2 = 0.9;          ///< curvature constant (0.9 for quasi-Newton methods)
  int max_line_search = 40; ///< objective evaluations per line search
  /// Initial inverse Hessian (empty: the identity, scaled after the first step). Carry it over
  /// from a coarse stage to a fine one.
  Eigen::MatrixXd inverse_hessian;
};

/// What `bfgs_minimize` returns.
struct BfgsResult {
  Eigen::VectorXd x;                              ///< the best point found
  double f = 0;                                   ///< f(x)
  Eigen::VectorXd gradient;                       ///< the gradient at x
  int iterations = 0;                             ///< outer iterations done
  int evaluations = 0;                            ///< objective evaluations (each with its gradient)
  BfgsStatus status = BfgsStatus::max_iterations; ///< why it stopped
  Eigen::MatrixXd inverse_hessian;                ///< the final inverse-Hessian approximation
};

/// Minimizes `f` from `x0`.
BfgsResult bfgs_minimize(const Objective& f, const Eigen::VectorXd& x0, const BfgsOptions& options = {});

} // namespace ffit
