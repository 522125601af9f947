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
    for (int i = 0; i < nt; ++i) (*out)[i] = rr.predicted(train[i], ax) - r.predicted(train[i], ax);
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
        const double lim = ps[fparam[f]].plausible;
        const double nc = std::clamp(c[static_cast<int>(f)] + b[static_cast<int>(f)], -lim, lim);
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

Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows) {
  const int n = static_cast<int>(X.rows()), p = static_cast<int>(X.cols());
  const double ee = e.squaredNorm();
  int L = static_cast<int>(std::ceil(8 * kernel_sigma_rows));
  if (ee > 0) {
    const double lim = 2.0 / std::sqrt(std::max(n, 1));
    int l = 1;
    for (; l < n / 4; ++l)
      if (std::abs(e.head(n - l).dot(e.tail(n - l)) / ee) < lim) break;
    L = std::max(L, l);
  }
  L = std::clamp(L, 0, std::max(n / 4, 0));
  const Eigen::MatrixXd Xe = X.array().colwise() * e.array();
  Eigen::MatrixXd S = Xe.transpose() * Xe;
  for (int l = 1; l <= L; ++l) {
    const Eigen::MatrixXd G = Xe.topRows(n - l).transpose() * Xe.bottomRows(n - l);
    S += (1.0 - l / (L + 1.0)) * (G + G.transpose());
  }
  const Eigen::MatrixXd B = (X.transpose() * X).completeOrthogonalDecomposition().pseudoInverse();
  return B * S * B * (static_cast<double>(n) / std::max(n - p, 1));
}

}  // namespace flt::diagnose
