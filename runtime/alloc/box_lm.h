#pragma once
// The in-house solver of the fast backend: bounded weighted nonlinear least squares over the
// six actuators,
//   min_u  sum_i weight_i * (w_i(u) - w_cmd_i)^2     s.t.  lo <= u <= hi,
// by Levenberg-Marquardt steps that each solve the box-constrained linearised problem exactly
// (BoxQp below: a primal active-set method, finite in 6 dimensions), so saturation is handled
// inside the step rather than by clipping it afterwards. Variables are scaled by `scale`
// (actuator ranges) for conditioning. Accepts a step by the ratio of actual to predicted
// decrease (Nielsen's damping update). Stops on a small projected gradient, a small step, an
// exact fit, the iteration budget or the deadline; the result is always the best iterate and
// within [lo, hi]. Fixed-size Eigen only: never allocates, never throws.
#include <chrono>

#include "runtime/alloc/compiled_wrench.h"

namespace flt {

// min 0.5 x'Ax + b'x  s.t. l <= x <= h, l <= 0 <= h, A symmetric and positive definite on
// the variables it frees (else it stops at the last feasible iterate, which never increases
// the objective from x = 0). Variables with l == h stay there. Returns the iterations
// used, or -1 when A is not positive definite on the starting free set (x is then 0).
int BoxQp(const Mat6& A, const Vec6& b, const Vec6& l, const Vec6& h, Vec6* x) noexcept;

struct BoxLmProblem {
  const CompiledWrench* model = nullptr;
  const double* aux = nullptr;
  Vec6 w_cmd = Vec6::Zero();
  Vec6 weights = Vec6::Ones();
  Vec6 lo = Vec6::Zero(), hi = Vec6::Zero();
  Vec6 scale = Vec6::Ones();  // typical range of each actuator
};

struct BoxLmOptions {
  int max_iterations = 30;
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  // Stop at an exact fit (cost units: weighted N^2; 1e-12 is a wrench error of ~1e-6 N, far
  // below sensor noise), or when the local model predicts a relative decrease below
  // rel_decrease_tol (far below the 1e-6 relative by which the benchmark compares optima), or
  // a step below step_tol.
  double cost_exact = 1e-12;
  double rel_decrease_tol = 1e-9;
  double gradient_tol = 1e-13;
  // Above this cost the exact Hessian (Newton) is used where it is convex; below it the
  // residual is too small for its second-order part to matter (Gauss-Newton).
  double newton_cost = 1e-6;
  // Initial damping (relative to the Gauss-Newton diagonal): tiny for a warm start that is
  // close; larger for a cold start, whose first steps then follow the gradient more closely.
  double lambda0 = 1e-9;
  double step_tol = 1e-11;  // in scaled units
};

struct BoxLmResult {
  Vec6 u = Vec6::Zero();
  Vec6 w = Vec6::Zero();  // the model's wrench at u
  double cost = 0;  // sum weight_i * e_i^2
  int iterations = 0;
  bool deadline_hit = false;
  bool converged = false;
  bool eval_failed = false;
};

BoxLmResult SolveBoxLm(const BoxLmProblem& p, const Vec6& start, const BoxLmOptions& opt) noexcept;

// The weighted cost at u (infinite when the model cannot be evaluated).
double WeightedCost(const BoxLmProblem& p, const Vec6& u) noexcept;

}  // namespace flt
