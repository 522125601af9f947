#include "ident/diagnose/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flt::diagnose {

namespace {

// Continued fraction of the incomplete beta function (modified Lentz evaluation).
double BetaContinuedFraction(double a, double b, double x) {
  const double tiny = 1e-300;
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::abs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 500; ++m) {
    const double m2 = 2.0 * m;
    double num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    d = 1.0 + num * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1.0 + num / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    h *= d * c;
    num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    d = 1.0 + num * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1.0 + num / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1.0) < 1e-14) break;
  }
  return h;
}

// I_x(a, b), the regularized incomplete beta function.
double IncompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0.0;
  if (x >= 1) return 1.0;
  const double lnfront = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1.0) / (a + b + 2.0)) return std::exp(lnfront) * BetaContinuedFraction(a, b, x) / a;
  return 1.0 - std::exp(lnfront) * BetaContinuedFraction(b, a, 1.0 - x) / b;
}

}  // namespace

double FSurvival(double f, double d1, double d2) {
  if (!(f > 0)) return 1.0;
  if (!std::isfinite(f)) return 0.0;
  // P(F > f) = I_{d2/(d2 + d1 f)}(d2/2, d1/2)
  return IncompleteBeta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f));
}

double NormalTwoSided(double z) { return std::erfc(std::abs(z) / std::sqrt(2.0)); }

Projector::Projector(const Eigen::MatrixXd& C, double rel_tol) {
  const int n = static_cast<int>(C.rows());
  if (C.cols() == 0) {
    Q_.resize(n, 0);
    return;
  }
  Eigen::MatrixXd S = C;
  for (int j = 0; j < S.cols(); ++j) {
    const double rms = std::sqrt(S.col(j).squaredNorm() / std::max(n, 1));
    if (rms > 0) S.col(j) /= rms;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(S);
  qr.setThreshold(rel_tol);
  rank_ = static_cast<int>(qr.rank());
  Eigen::MatrixXd full = qr.householderQ() * Eigen::MatrixXd::Identity(n, rank_);
  Q_ = full;
}

Eigen::MatrixXd Projector::Residual(const Eigen::MatrixXd& v) const {
  if (rank_ == 0) return v;
  return v - Q_ * (Q_.transpose() * v);
}

Eigen::VectorXd SolveLeastSquares(const Eigen::MatrixXd& C, const Eigen::VectorXd& y) {
  if (C.cols() == 0) return Eigen::VectorXd();
  Eigen::VectorXd scale(C.cols());
  Eigen::MatrixXd S = C;
  for (int j = 0; j < S.cols(); ++j) {
    const double rms = std::sqrt(S.col(j).squaredNorm() / std::max<Eigen::Index>(S.rows(), 1));
    scale[j] = rms > 0 ? rms : 1.0;
    S.col(j) /= scale[j];
  }
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(S);
  cod.setThreshold(1e-10);
  Eigen::VectorXd c = cod.solve(y);
  return c.cwiseQuotient(scale);
}

Eigen::MatrixXd NeweyWestMeat(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, int min_lag, int* lag_out) {
  const int n = static_cast<int>(X.rows());
  const double ee = e.squaredNorm();
  int L = std::max(min_lag, 0);
  if (ee > 0) {
    const double lim = 2.0 / std::sqrt(std::max(n, 1));
    int l = 1;
    for (; l < n / 4; ++l)
      if (std::abs(e.head(n - l).dot(e.tail(n - l)) / ee) < lim) break;
    L = std::max(L, l);
  }
  L = std::clamp(L, 0, std::max(n / 4, 0));
  if (lag_out) *lag_out = L;
  const Eigen::MatrixXd Xe = X.array().colwise() * e.array();
  Eigen::MatrixXd S = Xe.transpose() * Xe;
  for (int l = 1; l <= L; ++l) {
    const Eigen::MatrixXd G = Xe.topRows(n - l).transpose() * Xe.bottomRows(n - l);
    S += (1.0 - l / (L + 1.0)) * (G + G.transpose());
  }
  return S;
}

Eigen::MatrixXd NeweyWestCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, int min_lag, int* lag_out) {
  const int n = static_cast<int>(X.rows()), p = static_cast<int>(X.cols());
  const Eigen::MatrixXd S = NeweyWestMeat(X, e, min_lag, lag_out);
  const Eigen::MatrixXd B = (X.transpose() * X).completeOrthogonalDecomposition().pseudoInverse();
  return B * S * B * (static_cast<double>(n) / std::max(n - p, 1));
}

Eigen::MatrixXd HCat(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.cols() == 0) return b;
  if (b.cols() == 0) return a;
  Eigen::MatrixXd m(a.rows(), a.cols() + b.cols());
  m << a, b;
  return m;
}

}  // namespace flt::diagnose
