#pragma once
// Fitting one wrench component: a pruned second-order polynomial (paper, Section V-C).
//
// Basis: every monomial of degree <= max_degree in the component's inputs; a component that
// is odd in a deflection keeps only the monomials that contain it (it is then evaluated as
// sign(d) * P(|d|), see runtime/model/polynomial.h). Inputs constant in the data, and columns
// that the data cannot separate, are excluded and reported.
// Conditioning: each variable is divided by its largest magnitude in the data (no centring,
// so a pruned term is the same term in physical units and the file stays readable).
// Pruning rule: backward elimination by t-statistic, stopped by BIC = n ln(RSS/n) + p ln n:
// the term with the smallest |t| is removed while that lowers BIC. The intercept is kept.
// Quality: R^2, adjusted R^2, k-fold cross-validated R^2 and RMSE (interleaved folds; the
// CV refits the selected basis, the selection itself is not repeated per fold).
// Robust loss (off by default): Huber with width huber_k times the residual scale of an
// ordinary fit (MAD); pruning and CV use the Huber weights, the final fit is Ceres' robust fit.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "runtime/model/model_file.h"

namespace flt {

struct FitSettings {
  int max_degree = 2;
  bool prune = true;
  bool robust = false;
  double huber_k = 1.345;
  int cv_folds = 5;
  double r2_warn = 0.93;  // the paper's figure
};

struct PruneStep {
  std::string monomial;
  double t = 0;         // its t-statistic when it was removed
  double r2_after = 0;  // R^2 of the model without it
  double bic_after = 0;
};

struct ComponentData {
  std::string name;
  std::string unit;
  std::vector<int> inputs;   // variable indices the basis may use
  int odd_var = -1;          // variable the component is odd in, or -1
  Eigen::MatrixXd x;         // n x (number of variables), columns by variable index
  Eigen::VectorXd y;
};

struct ComponentFit {
  ComponentInfo info;             // what goes into the model file
  std::vector<PruneStep> pruned;  // in removal order
  double r2_full = 0;             // before pruning
  std::vector<std::string> excluded;  // inputs or terms left out, with the reason
  int downweighted = 0;           // robust: rows whose Huber weight is below 1
  Eigen::VectorXd residuals;      // y - prediction of the final fit, per row of the data
};

bool FitComponent(const ComponentData& data, const std::vector<std::string>& var_names, const FitSettings& settings,
                  ComponentFit* out, std::string* error);

// Basis of all monomials of degree 1..max_degree (plus "1" unless odd) in `inputs`.
std::vector<Monomial> SecondOrderBasis(const std::vector<int>& inputs, int max_degree, int odd_var);

}  // namespace flt
