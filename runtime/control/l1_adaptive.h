#pragma once
// L1 adaptive augmentation of the paper (Section VI-B). State z = [v; w] (inertial velocity,
// body rates); all six wrench channels are matched:
//   z_dot     = f(z) + B(R) (w_c + sigma)
//   f(z)      = [g; -J^-1 (w x J w)],   B(R) = blockdiag(R/m, J^-1)
//   predictor z_hat_dot = f(z) + B(R)(w_a + sigma_hat) + A_s (z_hat - z)
//   adaptation (piecewise constant, period T_s):
//             sigma_hat = -B(R)^-1 Phi^-1 mu,  mu = e^{A_s T_s} z_tilde,
//             Phi = A_s^-1 (e^{A_s T_s} - I),  z_tilde = z_hat - z
//   filter    w_L1 = -C(s) sigma_hat,  C(s) = diag(wc/(s + wc)), C(0) = I
// A_s is diagonal, so e^{A_s T_s} and Phi are exact elementwise. The law is deadbeat: for a
// constant sigma it settles in two periods at e^{A_s T_s} sigma, so slow poles (a few rad/s)
// keep that bias small (2% at 2 rad/s, 100 Hz). The predictor is fed the wrench
// w_a the allocator reports as achieved (not the one requested), so saturation is not learnt as
// a disturbance. Configure() may allocate; the rest never allocates nor throws.
#include "runtime/control/geometric.h"

namespace flt {

class L1Adaptive {
 public:
  using Vec6d = Eigen::Matrix<double, 6, 1>;
  void Configure(const VehicleParams& p);
  // Starts the predictor at the measured state with zero estimate.
  void Reset(const ControlState& x);
  // At the start of a control period: adaptation from the prediction error at measured x,
  // then the filter. Returns w_L1 = -C(s) sigma_hat (to be added to w_d).
  ControlStatus Update(const ControlState& x, Vec6d* w_l1) noexcept;
  // At the end of the period: propagate the predictor with the achieved wrench w_a.
  void Propagate(const ControlState& x, const Vec6d& w_a) noexcept;

  const Vec6d& sigma_hat() const { return sigma_; }
  const Vec6d& filtered() const { return filtered_; }  // C(s) sigma_hat
  const Vec6d& z_hat() const { return z_hat_; }

 private:
  VehicleParams p_;
  Mat3 J_ = Mat3::Identity(), J_inv_ = Mat3::Identity();
  Vec6d exp_as_ = Vec6d::Zero(), phi_ = Vec6d::Zero(), alpha_ = Vec6d::Zero();
  Vec6d z_hat_ = Vec6d::Zero(), sigma_ = Vec6d::Zero(), filtered_ = Vec6d::Zero();
  double ts_ = 0.01;
  bool configured_ = false, started_ = false;
};

}  // namespace flt
