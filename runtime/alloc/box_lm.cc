#include "runtime/alloc/box_lm.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flt {

namespace {

// Cholesky factorisation and solve of a 6x6 SPD system in plain loops of fixed trip count,
// which the compiler unrolls. Eigen::LLT<Mat6> solves through its general triangular-solve
// path, a fifth of this solver's profile; with these loops float-bench-alloc's fast mean went
// from about 4.5 to 4.0 us. False when a pivot is not positive (M is not positive definite).
bool SolveSpd6(const Mat6& M, const Vec6& r, Vec6* x) noexcept {
  double L[6][6] = {};
  double inv_diag[6];
  for (int j = 0; j < 6; ++j) {
    double d = M(j, j);
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0)) return false;
    const double ljj = std::sqrt(d);
    L[j][j] = ljj;
    inv_diag[j] = 1.0 / ljj;
    for (int i = j + 1; i < 6; ++i) {
      double v = M(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v * inv_diag[j];
    }
  }
  double z[6];
  for (int i = 0; i < 6; ++i) {
    double v = r[i];
    for (int k = 0; k < i; ++k) v -= L[i][k] * z[k];
    z[i] = v * inv_diag[i];
  }
  for (int i = 5; i >= 0; --i) {
    double v = z[i];
    for (int k = i + 1; k < 6; ++k) v -= L[k][i] * (*x)[k];
    (*x)[i] = v * inv_diag[i];
  }
  return true;
}

}  // namespace

int BoxQp(const Mat6& A, const Vec6& b, const Vec6& l, const Vec6& h, Vec6* x_out) noexcept {
  // state: 0 free, -1 at lower bound, +1 at upper bound, 2 fixed (l == h)
  int st[6];
  Vec6 x;
  for (int i = 0; i < 6; ++i) {
    if (!(l[i] < h[i])) {
      st[i] = 2;
      x[i] = l[i];
    } else if (l[i] == 0 && b[i] > 0) {  // at the bound, and descent (-b) points out of the box
      st[i] = -1;
      x[i] = 0;
    } else if (h[i] == 0 && b[i] < 0) {
      st[i] = 1;
      x[i] = 0;
    } else {
      st[i] = 0;
      x[i] = 0;
    }
  }
  int it = 0;
  bool factored = false;
  for (; it < 40; ++it) {
    // Minimiser over the free variables with the others held: a reduced SPD system, written
    // as a 6x6 one with identity rows for the held variables (no dynamic sizes).
    Mat6 M = A;
    Vec6 r = -b;
    for (int c = 0; c < 6; ++c) {
      if (st[c] == 0) continue;
      for (int i = 0; i < 6; ++i)
        if (st[i] == 0) r[i] -= A(i, c) * x[c];
    }
    for (int c = 0; c < 6; ++c) {
      if (st[c] == 0) continue;
      M.row(c).setZero();
      M.col(c).setZero();
      M(c, c) = 1;
      r[c] = x[c];
    }
    Vec6 y;
    if (!SolveSpd6(M, r, &y)) break;  // not convex on this set: keep the last iterate
    factored = true;
    double alpha = 1;
    int block = -1, block_side = 0;
    for (int i = 0; i < 6; ++i) {
      if (st[i] != 0) continue;
      const double p = y[i] - x[i];
      if (y[i] < l[i] && p < 0) {
        const double a = (l[i] - x[i]) / p;
        if (a < alpha) alpha = a, block = i, block_side = -1;
      } else if (y[i] > h[i] && p > 0) {
        const double a = (h[i] - x[i]) / p;
        if (a < alpha) alpha = a, block = i, block_side = 1;
      }
    }
    alpha = std::max(alpha, 0.0);
    for (int i = 0; i < 6; ++i)
      if (st[i] == 0) x[i] += alpha * (y[i] - x[i]);
    if (block >= 0) {
      st[block] = block_side;
      x[block] = block_side < 0 ? l[block] : h[block];
      continue;
    }
    // Full step: release the held variable whose multiplier has the wrong sign, if any.
    const Vec6 g = A * x + b;
    int release = -1;
    double worst = 0;
    for (int i = 0; i < 6; ++i) {
      const double v = st[i] == -1 ? -g[i] : st[i] == 1 ? g[i] : 0.0;
      if (v > worst) worst = v, release = i;
    }
    if (release < 0) break;
    st[release] = 0;
  }
  for (int i = 0; i < 6; ++i) x[i] = std::clamp(x[i], l[i], h[i]);
  *x_out = x;
  return factored ? it + 1 : -1;
}

namespace {

bool Evaluate(const BoxLmProblem& p, const Vec6& sqrt_w, const Vec6& u, Vec6* w, Vec6* r, Mat6* J) {
  if (!p.model->Eval(u, p.aux, w, J, nullptr, nullptr)) return false;
  *r = sqrt_w.cwiseProduct(*w - p.w_cmd);
  return r->allFinite() && J->allFinite();
}

}  // namespace

double WeightedCost(const BoxLmProblem& p, const Vec6& u) noexcept {
  Vec6 w;
  Mat6 J;
  if (!p.model->Eval(u, p.aux, &w, &J, nullptr, nullptr)) return std::numeric_limits<double>::infinity();
  const double c = (w - p.w_cmd).cwiseAbs2().dot(p.weights);
  return std::isfinite(c) ? c : std::numeric_limits<double>::infinity();
}

BoxLmResult SolveBoxLm(const BoxLmProblem& p, const Vec6& start, const BoxLmOptions& opt) noexcept {
  BoxLmResult res;
  const Vec6 sqrt_w = p.weights.cwiseSqrt();
  Vec6 u = start.cwiseMax(p.lo).cwiseMin(p.hi);
  Vec6 r, w_u;
  Mat6 J;
  res.u = u;
  if (!Evaluate(p, sqrt_w, u, &w_u, &r, &J)) {
    res.eval_failed = true;
    res.cost = std::numeric_limits<double>::infinity();
    return res;
  }
  double cost = r.squaredNorm();
  // Start as (Gauss-)Newton: a warm start is usually close. The first rejected step jumps to
  // a damping that is felt, after which Nielsen's update takes over.
  double lambda = opt.lambda0, nu = 2;
  bool fresh = true;  // g, H belong to u
  // Gauss-Newton first; the exact Hessian once a step shows linear convergence (the cost fell
  // by less than a factor 10), the sign of a residual that will not vanish.
  bool newton = false;
  Mat6 H, Hgn;
  Vec6 g;
  bool has_s = false;  // H holds the second-order part
  while (res.iterations < opt.max_iterations) {
    if (cost <= opt.cost_exact) {
      res.converged = true;
      break;
    }
    // The clock every fourth iteration: an iteration is about 0.5 us, so the deadline is
    // overrun by at most a few microseconds.
    if ((res.iterations & 3) == 0 && opt.deadline != std::chrono::steady_clock::time_point::max() &&
        std::chrono::steady_clock::now() >= opt.deadline) {
      res.deadline_hit = true;
      break;
    }
    if (fresh) {
      // f = 0.5 * cost in scaled variables: gradient g, Hessian H = J'WJ + S (exact); the
      // second-order part matters when the command is not attainable (nonzero residual).
      const Mat6 Js = sqrt_w.asDiagonal() * J * p.scale.asDiagonal();
      g = Js.transpose() * r;
      Hgn = Js.transpose() * Js;
      H = Hgn;
      has_s = false;
      Mat6 S;
      const Vec6 e = sqrt_w.cwiseProduct(r);
      if (newton && cost > opt.newton_cost && p.model->Hessian(u, p.aux, e, &S)) {
        H += p.scale.asDiagonal() * S * p.scale.asDiagonal();
        has_s = true;
      }
      fresh = false;
    }
    const Vec6 l = (p.lo - u).cwiseQuotient(p.scale), h = (p.hi - u).cwiseQuotient(p.scale);
    double pg = 0;
    for (int i = 0; i < 6; ++i) {
      if (!(p.lo[i] < p.hi[i])) continue;
      if ((l[i] >= 0 && g[i] > 0) || (h[i] <= 0 && g[i] < 0)) continue;
      pg = std::max(pg, std::abs(g[i]));
    }
    if (pg <= opt.gradient_tol * (1 + std::sqrt(Hgn.trace() * cost))) {
      res.converged = true;
      break;
    }
    const double dmax = std::max(Hgn.diagonal().maxCoeff(), 1e-300);
    // Newton model (exact Hessian) where it is convex on the variables the step can move
    // (BoxQp fails its first factorisation otherwise), else Gauss-Newton.
    const Mat6* Hm = has_s ? &H : &Hgn;
    Vec6 d;
    for (;;) {
      Mat6 A = *Hm;
      for (int i = 0; i < 6; ++i) A(i, i) += lambda * std::max(Hgn(i, i), 1e-9 * dmax) + 1e-15 * dmax;
      if (BoxQp(A, g, l, h, &d) >= 0 || !has_s) break;
      Hm = &Hgn;
      has_s = false;
    }
    const double pred = -(g.dot(d) + 0.5 * d.dot(*Hm * d));  // in units of f = 0.5 * cost
    ++res.iterations;
    if (!(pred > 0.5 * opt.rel_decrease_tol * cost) || d.cwiseAbs().maxCoeff() < opt.step_tol) {
      res.converged = true;  // no decrease left that the local model can see
      break;
    }
    const Vec6 u_new = (u + p.scale.cwiseProduct(d)).cwiseMax(p.lo).cwiseMin(p.hi);
    Vec6 r_new, w_new;
    Mat6 J_new;
    const bool ok = Evaluate(p, sqrt_w, u_new, &w_new, &r_new, &J_new);
    const double cost_new = ok ? r_new.squaredNorm() : std::numeric_limits<double>::infinity();
    const double rho = 0.5 * (cost - cost_new) / pred;
    if (rho > 1e-4) {
      newton = newton || cost_new > 0.1 * cost;
      u = u_new;
      w_u = w_new;
      r = r_new;
      J = J_new;
      cost = cost_new;
      fresh = true;
      const double t = 2 * rho - 1;
      lambda *= std::max(1.0 / 3.0, 1 - t * t * t);
      lambda = std::max(lambda, 1e-12);
      nu = 2;
    } else {
      lambda = std::max(lambda * nu, 1e-3);
      nu *= 2;
      if (lambda > 1e12) {
        res.converged = true;
        break;
      }
    }
  }
  res.u = u;
  res.w = w_u;
  res.cost = cost;
  return res;
}

}  // namespace flt
