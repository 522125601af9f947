#pragma once
// Linear least squares solved with Ceres, with coefficient standard errors from Ceres'
// covariance estimation.
//
// Ordinary fits go through an exact reduction: with [X y] = Q R~ (Householder QR, once per
// data set), ||X_S c - y||^2 = ||R~_S c - R~_y||^2 for ANY subset S of the columns, so pruning
// and cross-validation refit a (p+1)-row system instead of the n-row one. Robust fits (Huber
// loss) use one residual block per row, since the loss acts per row.
// Columns are expected to be scaled to unit magnitude by the caller (conditioning).
#include <Eigen/Core>
#include <string>
#include <vector>

namespace flt {

struct ReducedSystem {
  Eigen::MatrixXd R;  // (p+1) x (p+1) upper triangular; last column is the response
  int n = 0;          // rows it stands for
  int p() const { return static_cast<int>(R.cols()) - 1; }
};

ReducedSystem Reduce(const Eigen::MatrixXd& X, const Eigen::VectorXd& y);
ReducedSystem Stack(const std::vector<const ReducedSystem*>& parts);
// Residual sum of squares of coefficients `coef` on columns `cols` (exact, from the reduction).
double SubsetRss(const ReducedSystem& sys, const std::vector<int>& cols, const Eigen::VectorXd& coef);

struct LsqResult {
  Eigen::VectorXd coef;  // on the chosen columns, in their order
  Eigen::VectorXd se;    // standard errors (NaN when the covariance is not available)
  double rss = 0;        // residual sum of squares (robust: of the plain residuals)
  double sigma = 0;      // residual scale used for the standard errors
};

// Fits y ~ X_S c for the columns S of a reduced system. `want_se` computes standard errors.
bool SolveSubset(const ReducedSystem& sys, const std::vector<int>& cols, bool want_se, LsqResult* out,
                 std::string* error);

// Robust fit with Huber loss of width `huber_delta` (in response units), per-row blocks.
bool SolveRobust(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const std::vector<int>& cols,
                 double huber_delta, bool want_se, LsqResult* out, std::string* error);

// Columns of X that are linearly independent (greedy, by column-pivoted QR, tolerance relative
// to the largest pivot); the others are not identifiable from the data.
std::vector<int> IndependentColumns(const Eigen::MatrixXd& X, double rel_tol = 1e-9);

}  // namespace flt
