#include "ident/diagnose/flight_sizing.h"

#include <algorithm>
#include <cmath>

#include "ident/diagnose/stats.h"

namespace flt::diagnose {

bool RefineNonlinear(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& fparam,
                     const std::vector<int>& train, int ax, const Eigen::VectorXd& y, Eigen::MatrixXd* X,
                     Eigen::VectorXd* beta, Eigen::VectorXd* z_out, std::string* error) {
  const FlightReplay& r = ctx.replay;
  std::vector<int> nl;
  for (size_t f = 0; f < fparam.size(); ++f)
    if (ps[fparam[f]].nonlinear) nl.push_back(static_cast<int>(f));
  const int nt = static_cast<int>(train.size());
  *z_out = y;
  if (nl.empty()) return true;
  Eigen::VectorXd c = *beta;
  auto predicted_axis = [&](const Eigen::VectorXd& cv, Eigen::VectorXd* out) {
    sim::PlantParams q = ctx.plant;
    for (int f : nl) ps[fparam[f]].apply(&q, cv[f]);
    FlightReplay rr;
    if (!ReplayFlight(ctx.log, q, &rr, error, r.smooth_hz)) return false;
    out->resize(nt);
    // What the change explains: the fall of the residual (for a lag the prediction moves; for an
    // inertia the measured torque, J dw/dt, does).
    for (int i = 0; i < nt; ++i) (*out)[i] = r.residual(train[i], ax) - rr.residual(train[i], ax);
    return true;
  };
  for (int it = 0; it < 6; ++it) {
    Eigen::VectorXd g0;
    if (!predicted_axis(c, &g0)) return false;
    for (int f : nl) {
      Eigen::VectorXd c2 = c, g1;
      const double h = 0.02 + 0.1 * std::abs(c[f]);  // s: a tenth of the change, at least 20 ms
      c2[f] += h;
      if (!predicted_axis(c2, &g1)) return false;
      X->col(f) = (g1 - g0) / h;
    }
    const Eigen::VectorXd z = y - g0;
    const Eigen::VectorXd b = SolveLeastSquares(*X, z);
    double step = 0;
    for (size_t f = 0; f < fparam.size(); ++f) {
      const bool is_nl = std::find(nl.begin(), nl.end(), static_cast<int>(f)) != nl.end();
      if (is_nl) {
        const FlightHypothesis& P = ps[fparam[f]];
        const double nc = std::clamp(c[static_cast<int>(f)] + b[static_cast<int>(f)], P.lo, P.hi);
        step = std::max(step, std::abs(nc - c[static_cast<int>(f)]));
        c[static_cast<int>(f)] = nc;
      } else {
        c[static_cast<int>(f)] = b[static_cast<int>(f)];
      }
    }
    if (step < 1e-4) break;
  }
  // At the solution: the residual with the lags applied (the caller re-fits the linear sizes and
  // the standard errors against X; the lags' coefficients there are the last Gauss-Newton step).
  Eigen::VectorXd g;
  if (!predicted_axis(c, &g)) return false;
  *z_out = y - g;
  for (int f : nl) (*beta)[f] = c[f];
  return true;
}

Eigen::MatrixXd HacMeat(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows) {
  return NeweyWestMeat(X, e, static_cast<int>(std::ceil(8 * kernel_sigma_rows)));
}

Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows) {
  const int n = static_cast<int>(X.rows()), p = static_cast<int>(X.cols());
  const Eigen::MatrixXd S = HacMeat(X, e, kernel_sigma_rows);
  const Eigen::MatrixXd B = (X.transpose() * X).completeOrthogonalDecomposition().pseudoInverse();
  return B * S * B * (static_cast<double>(n) / std::max(n - p, 1));
}

bool EvaluateCauses(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& hyp,
                    const std::vector<double>& size, Eigen::MatrixXd* e, std::string* error) {
  sim::PlantParams q = ctx.plant;
  bool changed = false;
  for (size_t j = 0; j < hyp.size(); ++j)
    if (ps[hyp[j]].apply) ps[hyp[j]].apply(&q, size[j]), changed = true;
  if (changed) {
    FlightReplay rr;
    if (!ReplayFlight(ctx.log, q, &rr, error, ctx.replay.smooth_hz)) return false;
    *e = rr.residual;
  } else {
    *e = ctx.replay.residual;
  }
  for (size_t j = 0; j < hyp.size(); ++j)
    if (!ps[hyp[j]].apply) *e -= ps[hyp[j]].S * size[j];
  return true;
}

void ScoreResidual(const FlightRows& rows, CauseFit* fit) {
  const Eigen::MatrixXd& e = fit->e;
  double w[6];
  for (int a = 0; a < 6; ++a) w[a] = 1.0 / (rows.scale[a] * rows.scale[a]);
  fit->q_train = fit->q_held = 0;
  fit->q_block.assign(rows.held_blocks, 0.0);
  for (int k : rows.train)
    for (int a = 0; a < 6; ++a) fit->q_train += w[a] * e(k, a) * e(k, a);
  double ss[6] = {};
  for (size_t i = 0; i < rows.held.size(); ++i) {
    const int k = rows.held[i];
    for (int a = 0; a < 6; ++a) {
      const double q = w[a] * e(k, a) * e(k, a);
      fit->q_held += q;
      fit->q_block[rows.held_block[i]] += q;
      ss[a] += e(k, a) * e(k, a);
    }
  }
  for (int a = 0; a < 6; ++a) fit->held_rms[a] = rows.held.empty() ? 0.0 : std::sqrt(ss[a] / rows.held.size());
}

namespace {

// Standard errors of sizes fitted on the weighted stacked rows A (6 nt x m, axis-major) with the
// weighted residual b: Newey-West per axis, summed over the axes.
double Collinearity(const Eigen::MatrixXd& A) {
  double worst = 0;
  for (int i = 0; i < A.cols(); ++i)
    for (int j = i + 1; j < A.cols(); ++j) {
      const double d = A.col(i).norm() * A.col(j).norm();
      if (d > 0) worst = std::max(worst, std::abs(A.col(i).dot(A.col(j))) / d);
    }
  return worst;
}

std::vector<double> StackedSe(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int nt, double kernel_sigma_rows) {
  const int m = static_cast<int>(A.cols());
  const Eigen::MatrixXd Binv = (A.transpose() * A).completeOrthogonalDecomposition().pseudoInverse();
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(m, m);
  for (int a = 0; a < 6; ++a) meat += HacMeat(A.middleRows(a * nt, nt), b.segment(a * nt, nt), kernel_sigma_rows);
  const Eigen::MatrixXd cov = Binv * meat * Binv * (static_cast<double>(6 * nt) / std::max(6 * nt - m, 1));
  std::vector<double> se(m);
  for (int j = 0; j < m; ++j) se[j] = std::sqrt(std::max(cov(j, j), 0.0));
  return se;
}

}  // namespace

void SizeLinear(const std::vector<FlightHypothesis>& ps, const FlightRows& rows, const Eigen::MatrixXd& base,
                const std::vector<int>& hyp, CauseFit* out) {
  const int m = static_cast<int>(hyp.size()), nt = static_cast<int>(rows.train.size());
  Eigen::MatrixXd A(6 * nt, m);
  Eigen::VectorXd b(6 * nt);
  for (int a = 0; a < 6; ++a) {
    const double sw = 1.0 / rows.scale[a];
    for (int i = 0; i < nt; ++i) {
      b[a * nt + i] = sw * base(rows.train[i], a);
      for (int j = 0; j < m; ++j) A(a * nt + i, j) = sw * ps[hyp[j]].S(rows.train[i], a);
    }
  }
  const Eigen::VectorXd c = SolveLeastSquares(A, b);
  out->hyp = hyp;
  out->size.resize(m);
  out->at_bound = -1;
  out->e = base;
  for (int j = 0; j < m; ++j) {
    const FlightHypothesis& P = ps[hyp[j]];
    const double want = P.SizeOfLinear(c[j]);
    out->size[j] = std::isfinite(want) ? std::clamp(want, P.lo, P.hi) : (c[j] > 0 ? P.hi : P.lo);
    if (out->size[j] != want) out->at_bound = j;
    out->e -= P.S * P.LinearOfSize(out->size[j]);
  }
  ScoreResidual(rows, out);
  for (int a = 0; a < 6; ++a)
    for (int i = 0; i < nt; ++i) b[a * nt + i] = out->e(rows.train[i], a) / rows.scale[a];
  out->se = StackedSe(A, b, nt, rows.kernel_sigma_rows);
  // Standard errors in c where the column is exact in u: times dc/du.
  for (int j = 0; j < m; ++j) {
    const FlightHypothesis& P = ps[hyp[j]];
    if (!P.of_linear || j >= static_cast<int>(out->se.size())) continue;
    const double u = P.LinearOfSize(out->size[j]), h = 1e-6 * std::max(std::abs(u), 1e-9);
    out->se[j] *= std::abs(P.SizeOfLinear(u + h) - P.SizeOfLinear(u - h)) / (2 * h);
  }
  out->collinearity = Collinearity(A);
}

bool SizeOnReplay(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                  const std::vector<int>& hyp, const std::vector<double>& init, CauseFit* out, std::string* error) {
  const int m = static_cast<int>(hyp.size()), nt = static_cast<int>(rows.train.size());
  std::vector<double> c(m);
  bool any_nonlinear = false;
  for (int j = 0; j < m; ++j) {
    const FlightHypothesis& P = ps[hyp[j]];
    c[j] = std::clamp(init[j], P.lo, P.hi);
    any_nonlinear |= P.nonlinear || static_cast<bool>(P.to_linear);
  }
  double sw[6];
  for (int a = 0; a < 6; ++a) sw[a] = 1.0 / rows.scale[a];
  Eigen::MatrixXd e, A(6 * nt, m);
  // One nonlinear cause: where on a coarse grid of its value (an eighth to 16 times the plant's,
  // within its bounds) the replay fits the fitted rows best, before Gauss-Newton: far from the
  // plant's value its secant says little (a lag of 0.4 s against the secant from 20 to 40 ms).
  if (m == 1 && ps[hyp[0]].nonlinear) {
    const FlightHypothesis& P = ps[hyp[0]];
    auto cost = [&](double c0, double* q) {
      Eigen::MatrixXd ec;
      if (!EvaluateCauses(ctx, ps, hyp, {c0}, &ec, error)) return false;
      *q = 0;
      for (int a = 0; a < 6; ++a)
        for (int k : rows.train) *q += sw[a] * sw[a] * ec(k, a) * ec(k, a);
      return true;
    };
    double best = 0;
    if (!cost(c[0], &best)) return false;
    std::vector<double> grid;
    if (std::isfinite(P.nominal) && P.nominal != 0)
      for (double f : {0.125, 0.25, 0.5, 2.0, 4.0, 8.0, 16.0}) grid.push_back(P.nominal * (f - 1));
    else
      for (double f : {-1.0, 0.5, 2.0, 4.0}) grid.push_back(c[0] * f);
    for (double g : grid) {
      const double cg = std::clamp(g, P.lo, P.hi);
      double q = 0;
      if (!cost(cg, &q)) return false;
      if (q < best) best = q, c[0] = cg;
    }
  }
  Eigen::VectorXd b(6 * nt);
  std::vector<bool> pushed(m, false);  // the last step wanted to leave the bounds
  const int iterations = any_nonlinear ? 6 : 1;
  for (int it = 0; it <= iterations; ++it) {
    if (!EvaluateCauses(ctx, ps, hyp, c, &e, error)) return false;
    if (it == iterations) break;
    for (int j = 0; j < m; ++j) {
      const FlightHypothesis& P = ps[hyp[j]];
      if (!P.nonlinear) {
        // The column is d e / d u; in c that is times du/dc at the current size.
        double du = 1.0;
        if (P.to_linear) {
          const double h = 1e-6 * std::max(std::abs(c[j]), 1e-9);
          du = (P.LinearOfSize(c[j] + h) - P.LinearOfSize(c[j] - h)) / (2 * h);
        }
        for (int a = 0; a < 6; ++a)
          for (int i = 0; i < nt; ++i) A(a * nt + i, j) = -sw[a] * P.S(rows.train[i], a) * du;
        continue;
      }
      std::vector<double> c2 = c;
      double h = P.step + 0.1 * std::abs(c[j]);
      if (c[j] + h > P.hi) h = -h;
      c2[j] += h;
      Eigen::MatrixXd e2;
      if (!EvaluateCauses(ctx, ps, hyp, c2, &e2, error)) return false;
      for (int a = 0; a < 6; ++a)
        for (int i = 0; i < nt; ++i) A(a * nt + i, j) = sw[a] * (e2(rows.train[i], a) - e(rows.train[i], a)) / h;
    }
    for (int a = 0; a < 6; ++a)
      for (int i = 0; i < nt; ++i) b[a * nt + i] = -sw[a] * e(rows.train[i], a);
    const Eigen::VectorXd delta = SolveLeastSquares(A, b);
    double moved = 0;
    for (int j = 0; j < m; ++j) {
      const FlightHypothesis& P = ps[hyp[j]];
      const double want = c[j] + delta[j];
      const double nc = std::clamp(want, P.lo, P.hi);
      pushed[j] = want != nc;
      const double scale = std::max(std::abs(nc), P.nonlinear ? P.step : 1e-9);
      moved = std::max(moved, std::abs(nc - c[j]) / scale);
      c[j] = nc;
    }
    if (moved < 3e-3 && it > 0) {
      if (!EvaluateCauses(ctx, ps, hyp, c, &e, error)) return false;
      break;
    }
  }
  out->hyp = hyp;
  out->size = c;
  out->e = e;
  out->at_bound = -1;
  for (int j = 0; j < m; ++j)
    if (pushed[j]) out->at_bound = j;
  ScoreResidual(rows, out);
  // Standard errors at the solution: the weighted stacked problem, Newey-West per axis.
  for (int a = 0; a < 6; ++a)
    for (int i = 0; i < nt; ++i) b[a * nt + i] = sw[a] * e(rows.train[i], a);
  out->se = StackedSe(A, b, nt, rows.kernel_sigma_rows);
  out->collinearity = Collinearity(A);
  return true;
}

double LinearSizeOf(const Eigen::MatrixXd& S, const Eigen::MatrixXd& y, const FlightRows& rows, double* gain) {
  double num = 0, den = 0;
  for (int a = 0; a < 6; ++a) {
    const double w = 1.0 / (rows.scale[a] * rows.scale[a]);
    for (int k : rows.train) num += w * S(k, a) * y(k, a), den += w * S(k, a) * S(k, a);
  }
  *gain = den > 0 ? num * num / den : 0.0;
  return den > 0 ? num / den : 0.0;
}

double LinearSize(const FlightHypothesis& P, const Eigen::MatrixXd& y, const FlightRows& rows, double* gain,
                  const Eigen::MatrixXd** S) {
  double c = LinearSizeOf(P.S, y, rows, gain), g2 = 0;
  if (S) *S = &P.S;
  if (P.S_large.size() == 0) return c;
  const double c2 = LinearSizeOf(P.S_large, y, rows, &g2);
  if (g2 <= *gain) return c;
  *gain = g2;
  if (S) *S = &P.S_large;
  return c2;
}

}  // namespace flt::diagnose
