#include "ident/fit/least_squares.h"

#include <ceres/ceres.h>

#include <Eigen/QR>
#include <cmath>
#include <limits>

namespace flt {

ReducedSystem Reduce(const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
  const int p = static_cast<int>(X.cols());
  Eigen::MatrixXd A(X.rows(), p + 1);
  A.leftCols(p) = X;
  A.col(p) = y;
  ReducedSystem s;
  s.n = static_cast<int>(X.rows());
  const int m = std::min<int>(static_cast<int>(A.rows()), p + 1);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  s.R = Eigen::MatrixXd::Zero(p + 1, p + 1);
  s.R.topRows(m) = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
  return s;
}

ReducedSystem Stack(const std::vector<const ReducedSystem*>& parts) {
  int rows = 0, n = 0;
  const int c = static_cast<int>(parts.front()->R.cols());
  for (auto* p : parts) rows += static_cast<int>(p->R.rows()), n += p->n;
  Eigen::MatrixXd A(rows, c);
  int r = 0;
  for (auto* p : parts) {
    A.middleRows(r, p->R.rows()) = p->R;
    r += static_cast<int>(p->R.rows());
  }
  ReducedSystem s = Reduce(A.leftCols(c - 1), A.col(c - 1));
  s.n = n;
  return s;
}

double SubsetRss(const ReducedSystem& sys, const std::vector<int>& cols, const Eigen::VectorXd& coef) {
  Eigen::VectorXd r = -sys.R.col(sys.p());
  for (size_t k = 0; k < cols.size(); ++k) r += sys.R.col(cols[k]) * coef[k];
  return r.squaredNorm();
}

namespace {

// Residuals A c - b for a dense block of rows (A row-major copied once).
class DenseLinearCost : public ceres::CostFunction {
 public:
  DenseLinearCost(Eigen::MatrixXd A, Eigen::VectorXd b) : A_(std::move(A)), b_(std::move(b)) {
    set_num_residuals(static_cast<int>(A_.rows()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(A_.cols()));
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    Eigen::Map<const Eigen::VectorXd> c(params[0], A_.cols());
    Eigen::Map<Eigen::VectorXd>(residuals, A_.rows()) = A_ * c - b_;
    if (jacobians && jacobians[0])
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jacobians[0], A_.rows(),
                                                                                          A_.cols()) = A_;
    return true;
  }

 private:
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

ceres::Solver::Options SolverOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 50;
  o.function_tolerance = 1e-15;
  o.gradient_tolerance = 1e-15;
  o.parameter_tolerance = 1e-14;
  o.logging_type = ceres::SILENT;
  o.num_threads = 1;
  return o;
}

bool Covariance(ceres::Problem* problem, double* c, int p, Eigen::VectorXd* var, std::string* error) {
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.min_reciprocal_condition_number = 1e-14;
  co.num_threads = 1;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks = {{c, c}};
  if (!cov.Compute(blocks, problem)) {
    *error = "covariance is not computable (design rank deficient)";
    return false;
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(p, p);
  cov.GetCovarianceBlock(c, c, m.data());
  *var = m.diagonal();
  return true;
}

}  // namespace

bool SolveSubset(const ReducedSystem& sys, const std::vector<int>& cols, bool want_se, LsqResult* out,
                 std::string* error) {
  const int p = static_cast<int>(cols.size());
  if (p == 0) {
    out->coef.resize(0);
    out->se.resize(0);
    out->rss = sys.R.col(sys.p()).squaredNorm();
    out->sigma = std::sqrt(out->rss / std::max(1, sys.n));
    return true;
  }
  Eigen::MatrixXd A(sys.R.rows(), p);
  for (int k = 0; k < p; ++k) A.col(k) = sys.R.col(cols[k]);
  Eigen::VectorXd b = sys.R.col(sys.p());
  std::vector<double> c(p, 0.0);
  ceres::Problem::Options po;
  ceres::Problem problem(po);
  problem.AddResidualBlock(new DenseLinearCost(A, b), nullptr, c.data());
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(), &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    *error = "Ceres did not converge: " + summary.message;
    return false;
  }
  out->coef = Eigen::Map<Eigen::VectorXd>(c.data(), p);
  out->rss = SubsetRss(sys, cols, out->coef);
  const int dof = sys.n - p;
  out->sigma = dof > 0 ? std::sqrt(out->rss / dof) : std::numeric_limits<double>::quiet_NaN();
  out->se = Eigen::VectorXd::Constant(p, std::numeric_limits<double>::quiet_NaN());
  if (want_se && dof > 0) {
    Eigen::VectorXd var;
    std::string why;
    if (Covariance(&problem, c.data(), p, &var, &why)) out->se = (var.array() * out->sigma * out->sigma).sqrt();
  }
  return true;
}

bool SolveRobust(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const std::vector<int>& cols,
                 double huber_delta, bool want_se, LsqResult* out, std::string* error) {
  const int p = static_cast<int>(cols.size());
  const int n = static_cast<int>(X.rows());
  Eigen::MatrixXd Xs(n, p);
  for (int k = 0; k < p; ++k) Xs.col(k) = X.col(cols[k]);
  // Start from the ordinary solution: the Huber problem is convex, this only saves iterations.
  std::vector<int> all(p);
  for (int k = 0; k < p; ++k) all[k] = k;
  LsqResult ols;
  if (!SolveSubset(Reduce(Xs, y), all, false, &ols, error)) return false;
  std::vector<double> c(ols.coef.data(), ols.coef.data() + p);
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss loss(huber_delta);
  for (int r = 0; r < n; ++r)
    problem.AddResidualBlock(new DenseLinearCost(Xs.row(r), y.segment(r, 1)), &loss, c.data());
  ceres::Solver::Options o = SolverOptions();
  o.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    *error = "Ceres did not converge (robust fit): " + summary.message;
    return false;
  }
  out->coef = Eigen::Map<Eigen::VectorXd>(c.data(), p);
  Eigen::VectorXd res = Xs * out->coef - y;
  out->rss = res.squaredNorm();
  // Residual scale from the median absolute deviation: insensitive to the outliers.
  std::vector<double> a(n);
  for (int r = 0; r < n; ++r) a[r] = std::abs(res[r]);
  std::nth_element(a.begin(), a.begin() + n / 2, a.end());
  out->sigma = 1.4826 * a[n / 2];
  out->se = Eigen::VectorXd::Constant(p, std::numeric_limits<double>::quiet_NaN());
  if (want_se) {
    Eigen::VectorXd var;
    std::string why;
    // Ceres' covariance of the robustified problem is (J' W J)^-1 with the Huber weights.
    if (Covariance(&problem, c.data(), p, &var, &why)) out->se = (var.array()).sqrt() * out->sigma;
  }
  return true;
}

std::vector<int> IndependentColumns(const Eigen::MatrixXd& X, double rel_tol) {
  std::vector<int> keep;
  if (X.cols() == 0) return keep;
  // Greedy in the given order: a column is kept when it adds a direction not yet spanned.
  Eigen::MatrixXd basis(X.rows(), 0);
  const double scale = X.colwise().norm().maxCoeff();
  for (int j = 0; j < X.cols(); ++j) {
    Eigen::VectorXd v = X.col(j);
    if (basis.cols() > 0) v -= basis * (basis.transpose() * v);
    if (basis.cols() > 0) v -= basis * (basis.transpose() * v);  // re-orthogonalise
    const double nv = v.norm();
    if (nv > std::sqrt(rel_tol) * std::max(scale, 1e-300) && nv > 1e-12 * X.col(j).norm()) {
      basis.conservativeResize(Eigen::NoChange, basis.cols() + 1);
      basis.col(basis.cols() - 1) = v / nv;
      keep.push_back(j);
    }
  }
  return keep;
}

}  // namespace flt
