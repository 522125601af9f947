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

// d_b(x) = f^T A f for every candidate.
Eigen::VectorXd Leverage(const Eigen::MatrixXd& f, const Eigen::MatrixXd& a) {
  return ((f * a).array() * f.array()).rowwise().sum();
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

bool DOptimalSelect(const std::vector<Eigen::MatrixXd>& blocks, int n, std::vector<int>* chosen, std::string* error) {
  chosen->clear();
  if (blocks.empty() || blocks[0].rows() == 0) {
    *error = "D-optimal: no candidates";
    return false;
  }
  const int nc = static_cast<int>(blocks[0].rows());
  int pmax = 0;
  for (const auto& b : blocks) pmax = std::max<int>(pmax, static_cast<int>(b.cols()));
  if (n < pmax) {
    *error = "D-optimal: a budget of " + std::to_string(n) + " design units cannot determine " + std::to_string(pmax) +
             " coefficients (need at least that many)";
    return false;
  }
  const size_t nb = blocks.size();
  auto score = [&](const std::vector<Eigen::MatrixXd>& inv, Eigen::VectorXd* s) {
    s->setZero(nc);
    for (size_t b = 0; b < nb; ++b) *s += Leverage(blocks[b], inv[b]).array().log1p().matrix();
  };
  // Greedy construction from a small ridge.
  std::vector<Eigen::MatrixXd> inv(nb);
  const double ridge = 1e-6;
  for (size_t b = 0; b < nb; ++b) inv[b] = Eigen::MatrixXd::Identity(blocks[b].cols(), blocks[b].cols()) / ridge;
  Eigen::VectorXd s;
  for (int k = 0; k < n; ++k) {
    score(inv, &s);
    int best;
    s.maxCoeff(&best);
    chosen->push_back(best);
    for (size_t b = 0; b < nb; ++b) RankOne(&inv[b], blocks[b].row(best).transpose(), +1);
  }
  // Exchange passes.
  double crit_prev = -INFINITY;
  for (int pass = 0; pass < 30; ++pass) {
    double crit = 0;
    bool ok = true;
    for (size_t b = 0; b < nb && ok; ++b) {
      double ld;
      ok = InvertSpd(Information(blocks[b], *chosen, 0.0), &inv[b], &ld);
      crit += ld;
    }
    if (!ok) {
      *error = "D-optimal: the information matrix is singular (too few distinct candidates for the basis)";
      return false;
    }
    if (crit <= crit_prev + 1e-9) break;
    crit_prev = crit;
    for (int k = 0; k < n; ++k) {
      const int out = (*chosen)[k];
      // Removing `out` first: skip rows the design cannot lose (leverage ~ 1).
      bool removable = true;
      for (size_t b = 0; b < nb; ++b) {
        const Eigen::VectorXd f = blocks[b].row(out).transpose();
        if (1.0 - f.dot(inv[b] * f) < 1e-9) removable = false;
      }
      if (!removable) continue;
      std::vector<Eigen::MatrixXd> trial = inv;
      double loss = 0;
      for (size_t b = 0; b < nb; ++b) {
        const Eigen::VectorXd f = blocks[b].row(out).transpose();
        loss += std::log1p(-f.dot(inv[b] * f));
        RankOne(&trial[b], f, -1);
      }
      score(trial, &s);
      int best;
      const double gain = s.maxCoeff(&best);
      if (best == out || gain + loss <= 1e-10) continue;
      (*chosen)[k] = best;
      for (size_t b = 0; b < nb; ++b) RankOne(&trial[b], blocks[b].row(best).transpose(), +1);
      inv.swap(trial);
    }
  }
  return true;
}

}  // namespace flt
