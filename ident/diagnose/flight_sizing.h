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

// The rows and weights of a six-axis comparison of causes on the replay.
struct FlightRows {
  std::vector<int> train, held;  // interval indices: fitted blocks, held-out blocks
  std::vector<int> held_block;   // per held row: its held-out block, 0 .. held_blocks - 1
  int held_blocks = 0;
  double noise[6] = {};          // per axis: the noise floor (RMS through the low-pass)
  double scale[6] = {};          // per axis: the weight is 1 / scale^2 (the noise, at least the floor)
  double floor[6] = {};          // per axis: the smallest effect worth a finding (RMS)
  double dof_rows = 1;           // rows per effectively independent sample of a sum of squared noise
  double kernel_sigma_rows = 0;  // the low-pass kernel's standard deviation, rows
};

// A set of causes (hypotheses) sized together on the replay.
struct CauseFit {
  std::vector<int> hyp;             // indices into the hypotheses
  std::vector<double> size, se;     // per cause: the change and its standard error
  Eigen::MatrixXd e;                // n x 6: the residual with the changes applied
  double q_train = 0, q_held = 0;   // weighted sums of squares (1 / scale^2 per axis)
  std::vector<double> q_block;      // per held-out block
  double held_rms[6] = {};          // per axis, held-out
  int at_bound = -1;                // a cause whose size sits at its physical bound (index into hyp), or -1
  double collinearity = 0;          // the largest |correlation| of two causes' weighted sensitivities
};

// The residual (n x 6) with the changes `size` of the hypotheses `hyp` applied: a replay with the
// plant keys changed, minus S c of those without a plant key (world changes, linear).
bool EvaluateCauses(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& hyp,
                    const std::vector<double>& size, Eigen::MatrixXd* e, std::string* error);

// Sizes the hypotheses `hyp` together on the replay: Gauss-Newton on the weighted six-axis sum of
// squares over the fitted rows, from `init` (a linear estimate), each size kept within its
// physical bounds; Jacobians: -S for the linear hypotheses, replays for the nonlinear ones.
// Standard errors: per axis Newey-West on the weighted residual, summed over the axes.
bool SizeOnReplay(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                  const std::vector<int>& hyp, const std::vector<double>& init, CauseFit* out, std::string* error);

// The same for linear hypotheses without a replay: the weighted least-squares fit of `base` (a
// residual, n x 6) on their sensitivities; the residual base - S c. A screen: the chosen causes
// are sized on the replay.
void SizeLinear(const std::vector<FlightHypothesis>& ps, const FlightRows& rows, const Eigen::MatrixXd& base,
                const std::vector<int>& hyp, CauseFit* out);

// The weighted six-axis linear size of sensitivity S on the fitted rows against the residual y
// (n x 6), and its gain (the weighted sum of squares it removes).
double LinearSizeOf(const Eigen::MatrixXd& S, const Eigen::MatrixXd& y, const FlightRows& rows, double* gain);
// The same with the better of a hypothesis's secants (S, S_large); *S: the one used.
double LinearSize(const FlightHypothesis& P, const Eigen::MatrixXd& y, const FlightRows& rows, double* gain,
                  const Eigen::MatrixXd** S = nullptr);

// The weighted sums of squares of a residual (n x 6) over the rows (train, held, per block).
void ScoreResidual(const FlightRows& rows, CauseFit* fit);

// Covariance of least-squares coefficients (X, residual e) from the residual's own
// autocorrelation (Newey-West: the score's autocovariances up to lag L, Bartlett weights).
// L: the first lag at which the residual's autocorrelation is within its noise (2/sqrt(n)), at
// least the low-pass kernel's width (8 sigma), at most n/4.
Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows);
// Its middle: the scores' long-run covariance (without the n / (n - p) factor).
Eigen::MatrixXd HacMeat(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows);

}  // namespace flt::diagnose
