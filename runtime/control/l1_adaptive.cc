#include "runtime/control/l1_adaptive.h"

#include <algorithm>
#include <cmath>

namespace flt {

void L1Adaptive::Configure(const VehicleParams& p) {
  p_ = p;
  J_ = p.inertia;
  J_inv_ = J_.inverse();
  const double ts = 1.0 / p.control_rate_hz;
  ts_ = ts;
  for (int i = 0; i < 6; ++i) {
    const double a = -p.l1.as_poles[i];  // A_s entry (< 0)
    exp_as_[i] = std::exp(a * ts);
    phi_[i] = (exp_as_[i] - 1.0) / a;  // A_s^-1 (e^{A_s T_s} - I) > 0
    alpha_[i] = 1.0 - std::exp(-2.0 * M_PI * p.l1.cutoff_hz[i] * ts);
  }
  configured_ = true;
  started_ = false;
}

void L1Adaptive::Reset(const ControlState& x) {
  z_hat_.head<3>() = x.v;
  z_hat_.tail<3>() = x.w;
  sigma_.setZero();
  filtered_.setZero();
  started_ = true;
}

ControlStatus L1Adaptive::Update(const ControlState& x, Vec6d* w_l1) noexcept {
  if (!configured_) return ControlStatus::kNotConfigured;
  if (!x.v.allFinite() || !x.w.allFinite() || !x.R.allFinite()) return ControlStatus::kInvalidInput;
  if (!started_) Reset(x);
  Vec6d z;
  z << x.v, x.w;
  const Vec6d z_tilde = z_hat_ - z;
  // Acceleration-level mismatch over one period, then back to body wrench: G(R) = B(R)^-1.
  const Vec6d accel = -(exp_as_.cwiseProduct(z_tilde)).cwiseQuotient(phi_);
  sigma_.head<3>() = p_.mass_kg * x.R.transpose() * accel.head<3>();
  sigma_.tail<3>() = J_ * accel.tail<3>();
  sigma_ = sigma_.cwiseMax(-p_.l1.sigma_limit).cwiseMin(p_.l1.sigma_limit);
  filtered_ += alpha_.cwiseProduct(sigma_ - filtered_);
  *w_l1 = -filtered_;
  return ControlStatus::kOk;
}

void L1Adaptive::Propagate(const ControlState& x, const Vec6d& w_a) noexcept {
  if (!configured_ || !started_) return;
  Vec6d z;
  z << x.v, x.w;
  const Vec6d u = w_a + sigma_;
  Vec6d h;
  h.head<3>() = Vec3(0, 0, -p_.gravity) + x.R * u.head<3>() / p_.mass_kg;
  h.tail<3>() = -J_inv_ * x.w.cross(J_ * x.w) + J_inv_ * u.tail<3>();
  // Forward Euler over one period against the measured z. Euler, not the exact exponential,
  // on purpose: the measured velocity integrates gravity exactly as g*T over a period, so the
  // predictor must too, or the difference (Phi - T)*g is learnt as a spurious ~1 N disturbance.
  const Vec6d as = -p_.l1.as_poles;
  z_hat_ += ts_ * (h + as.cwiseProduct(z_hat_ - z));
}

}  // namespace flt
