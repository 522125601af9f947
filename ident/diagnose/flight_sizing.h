#pragma once
// Sizing hypotheses on the replay itself, and their standard errors.
//
// A lag is not linear in its time constant: the sensitivity a hypothesis carries is a secant,
// good enough to name the cause, and its size is where the replay with the changed plant
// explains the residual best (Gauss-Newton on the replay, jointly with the linear findings of
// the same fit). Standard errors come from the residual's own autocorrelation (Newey-West),
// not white noise: the low-pass correlates neighbouring rows, differentiated estimator noise
// anti-correlates them, and a model error is correlated over seconds.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "ident/diagnose/flight_hypotheses.h"

namespace flt::diagnose {

// Gauss-Newton on the replay for the hypotheses fparam (indices into ps) fitted together on
// axis ax of the rows `train`, against the residual y. The nonlinear ones are moved on the
// replay (each clamped to its plausible size), the linear ones re-fitted each step. On return
// beta holds the nonlinear sizes, X the columns at the solution (the last linearisation) and
// z the residual with the nonlinear changes applied. Nothing nonlinear: z = y, X and beta kept.
bool RefineNonlinear(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& fparam,
                     const std::vector<int>& train, int ax, const Eigen::VectorXd& y, Eigen::MatrixXd* X,
                     Eigen::VectorXd* beta, Eigen::VectorXd* z_out, std::string* error);

// Covariance of least-squares coefficients (X, residual e) from the residual's own
// autocorrelation (Newey-West: the score's autocovariances up to lag L, Bartlett weights).
// L: the first lag at which the residual's autocorrelation is within its noise (2/sqrt(n)), at
// least the low-pass kernel's width (8 sigma), at most n/4.
Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows);

}  // namespace flt::diagnose
