#include "ident/bench/doptimal.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <cmath>

namespace flt {

namespace {

Eigen::MatrixXd Information(const Eigen::MatrixXd& f, const std::vector<int>& rows, double ridge) {
  Eigen::MatrixXd m = ridge * Eigen::MatrixXd::Identity(f.cols(), f.cols());
  for (int r : rows) m.noalias() += f.row(r).transpose() * f.row(r);
  return m;
}

// Inverse and log det of a symmetric positive definite matrix; false when it is not.
bool InvertSpd(const Eigen::MatrixXd& m, Eigen::MatrixXd* inv, double* log_det) {
  Eigen::LLT<Eigen::MatrixXd> llt(m);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::MatrixXd l = llt.matrixL();
  double ld = 0;
  for (int i = 0; i < l.rows(); ++i) {
    if (!(l(i, i) > 1e-12)) return false;
    ld += 2 * std::log(l(i, i));
  }
  *inv = llt.solve(Eigen::MatrixXd::Identity(m.rows(), m.cols()));
  *log_det = ld;
  return true;
}

void RankOne(Eigen::MatrixXd* a, const Eigen::VectorXd& f, double sign) {
  // (M + s f f^T)^-1 = A - s A f f^T A / (1 + s f^T A f)
  const Eigen::VectorXd af = *a * f;
  const double den = 1.0 + sign * f.dot(af);
  *a -= (sign / den) * af * af.transpose();
}

}  // namespace

bool DesignVariance(const std::vector<Eigen::MatrixXd>& blocks, const std::vector<int>& rows, std::vector<double>* var,
                    double* log_det) {
  var->clear();
  *log_det = 0;
  for (const auto& f : blocks) {
    Eigen::MatrixXd inv;
    double ld = 0;
    if (!InvertSpd(Information(f, rows, 0.0), &inv, &ld)) return false;
    *log_det += ld;
    for (int i = 0; i < inv.rows(); ++i) var->push_back(inv(i, i));
  }
  return true;
}

bool OptimalSelect(const std::vector<Eigen::MatrixXd>& blocks, int n, Criterion crit, std::vector<int>* chosen,
                   std::string* error) {
  chosen->clear();
  const char* name = crit == Criterion::kD ? "D-optimal" : "A-optimal";
  if (blocks.empty() || blocks[0].rows() == 0) {
    *error = std::string(name) + ": no candidates";
    return false;
  }
  const int nc = static_cast<int>(blocks[0].rows());
  int pmax = 0;
  for (const auto& b : blocks) pmax = std::max<int>(pmax, static_cast<int>(b.cols()));
  if (n < pmax) {
    *error = std::string(name) + ": a budget of " + std::to_string(n) + " design units cannot determine " +
             std::to_string(pmax) + " coefficients (need at least that many)";
    return false;
  }
  const size_t nb = blocks.size();
  // Improvement of the criterion when candidate i is added to the design with inverses `inv`.
  auto gains = [&](const std::vector<Eigen::MatrixXd>& inv, Eigen::VectorXd* s) {
    s->setZero(nc);
    for (size_t b = 0; b < nb; ++b) {
      const Eigen::MatrixXd af = blocks[b] * inv[b];
      const Eigen::ArrayXd d = (af.array() * blocks[b].array()).rowwise().sum();
      if (crit == Criterion::kD)
        *s += d.log1p().matrix();
      else
        *s += (af.array().square().rowwise().sum() / (1.0 + d)).matrix();
    }
  };
  // Loss of the criterion when the row `r` is removed; false if the design cannot lose it.
  auto loss_of = [&](const std::vector<Eigen::MatrixXd>& inv, int r, double* loss) {
    *loss = 0;
    for (size_t b = 0; b < nb; ++b) {
      const Eigen::VectorXd f = blocks[b].row(r).transpose();
      const Eigen::VectorXd af = inv[b] * f;
      const double d = f.dot(af);
      if (1.0 - d < 1e-9) return false;
      *loss += crit == Criterion::kD ? -std::log1p(-d) : af.squaredNorm() / (1.0 - d);
    }
    return true;
  };
  std::vector<Eigen::MatrixXd> inv(nb);
  const double ridge = 1e-6;
  for (size_t b = 0; b < nb; ++b) inv[b] = Eigen::MatrixXd::Identity(blocks[b].cols(), blocks[b].cols()) / ridge;
  Eigen::VectorXd s;
  for (int k = 0; k < n; ++k) {
    gains(inv, &s);
    int best;
    s.maxCoeff(&best);
    chosen->push_back(best);
    for (size_t b = 0; b < nb; ++b) RankOne(&inv[b], blocks[b].row(best).transpose(), +1);
  }
  double prev = -INFINITY;
  for (int pass = 0; pass < 30; ++pass) {
    double value = 0;
    for (size_t b = 0; b < nb; ++b) {
      double ld;
      if (!InvertSpd(Information(blocks[b], *chosen, 0.0), &inv[b], &ld)) {
        *error = std::string(name) + ": the information matrix is singular (too few distinct candidates for the basis)";
        return false;
      }
      value += crit == Criterion::kD ? ld : -inv[b].trace();
    }
    if (value <= prev + 1e-9 * std::abs(prev)) break;
    prev = value;
    for (int k = 0; k < n; ++k) {
      const int out = (*chosen)[k];
      double loss;
      if (!loss_of(inv, out, &loss)) continue;
      std::vector<Eigen::MatrixXd> trial = inv;
      for (size_t b = 0; b < nb; ++b) RankOne(&trial[b], blocks[b].row(out).transpose(), -1);
      gains(trial, &s);
      int best;
      const double gain = s.maxCoeff(&best);
      if (best == out || gain - loss <= 1e-10 * (1.0 + std::abs(loss))) continue;
      (*chosen)[k] = best;
      for (size_t b = 0; b < nb; ++b) RankOne(&trial[b], blocks[b].row(best).transpose(), +1);
      inv.swap(trial);
    }
  }
  return true;
}

}  // namespace flt
