#pragma once
// Small statistics used by the diagnosis: distribution tails for the nested tests and a
// least-squares projector for "what is left of v once the columns of C are fitted".
#include <Eigen/Core>
#include <Eigen/QR>

namespace flt::diagnose {

// P(F > f) for an F(d1, d2) variable (regularized incomplete beta, continued fraction).
double FSurvival(double f, double d1, double d2);
// P(|Z| > |z|) for a standard normal Z.
double NormalTwoSided(double z);

// Orthogonal projection onto the column space of C (columns rescaled to unit RMS first, rank
// decided by column-pivoted QR with a relative tolerance, so collinear columns are harmless).
class Projector {
 public:
  Projector() = default;
  explicit Projector(const Eigen::MatrixXd& C, double rel_tol = 1e-10);
  int rank() const { return rank_; }
  int rows() const { return static_cast<int>(Q_.rows()); }
  // v minus its least-squares fit on C.
  Eigen::MatrixXd Residual(const Eigen::MatrixXd& v) const;

 private:
  Eigen::MatrixXd Q_;  // n x rank, orthonormal
  int rank_ = 0;
};

// The columns of a, then those of b (either may have none).
Eigen::MatrixXd HCat(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

// Least-squares coefficients of y on C (minimum-norm for rank-deficient C), for prediction.
Eigen::VectorXd SolveLeastSquares(const Eigen::MatrixXd& C, const Eigen::VectorXd& y);

// Covariance of the least-squares coefficients of a fit with design X and residual e, from the
// residual's own autocorrelation (Newey-West: the score's autocovariances up to lag L with
// Bartlett weights), not white noise. L: the first lag at which the residual's autocorrelation
// is within its noise (2/sqrt(n)), at least min_lag, at most n/4. *lag_out: the L used.
Eigen::MatrixXd NeweyWestCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, int min_lag = 0,
                                    int* lag_out = nullptr);
// Its middle factor (the "meat"): the score's autocovariances with Bartlett weights, same lag rule.
Eigen::MatrixXd NeweyWestMeat(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, int min_lag = 0, int* lag_out = nullptr);

}  // namespace flt::diagnose
