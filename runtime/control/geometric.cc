#include "runtime/control/geometric.h"

#include <algorithm>
#include <cmath>

namespace flt {

const char* ToString(ControlStatus s) {
  switch (s) {
    case ControlStatus::kOk: return "ok";
    case ControlStatus::kInvalidInput: return "invalid_input";
    case ControlStatus::kNotConfigured: return "not_configured";
    case ControlStatus::kAllocatorLimited: return "allocator_limited";
    case ControlStatus::kAllocatorError: return "allocator_error";
  }
  return "unknown";
}

Vec3 Vee(const Mat3& m) { return Vec3(m(2, 1), m(0, 2), m(1, 0)); }

Mat3 Hat(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Vec3 AttitudeError(const Mat3& R_ref, const Mat3& R) {
  return 0.5 * Vee(R_ref.transpose() * R - R.transpose() * R_ref);
}

void RatePid::Configure(const GeometricGains& g, double dt) {
  g_ = g;
  dt_ = dt;
  // First-order low-pass on the derivative, discretised exactly at the control period.
  d_alpha_ = 1.0 - std::exp(-2.0 * M_PI * g.rate_d_cutoff_hz * dt);
  Reset();
}

void RatePid::Reset() {
  i_term_.setZero();
  prev_error_.setZero();
  d_filtered_.setZero();
  have_prev_ = false;
}

Vec3 RatePid::Step(const Vec3& e, const std::array<int8_t, 3>& sat) {
  for (int i = 0; i < 3; ++i) {
    const double inc = g_.rate_i[i] * e[i] * dt_;
    // Conditional integration: hold the integral when it would push further into saturation.
    if ((sat[i] > 0 && inc > 0) || (sat[i] < 0 && inc < 0)) continue;
    i_term_[i] = std::clamp(i_term_[i] + inc, -g_.rate_i_limit[i], g_.rate_i_limit[i]);
  }
  const Vec3 de = have_prev_ ? Vec3((e - prev_error_) / dt_) : Vec3::Zero();
  d_filtered_ += d_alpha_ * (de - d_filtered_);
  prev_error_ = e;
  have_prev_ = true;
  return g_.rate_p.cwiseProduct(e) + i_term_ + g_.rate_d.cwiseProduct(d_filtered_);
}

void GeometricController::Configure(const VehicleParams& p) {
  p_ = p;
  pid_.Configure(p.gains, 1.0 / p.control_rate_hz);
  configured_ = true;
}

void GeometricController::Reset() {
  pid_.Reset();
  att_err_.setZero();
}

ControlStatus GeometricController::Step(const ControlState& x, const ControlReference& r,
                                        const std::array<int8_t, 3>& sat,
                                        Eigen::Matrix<double, 6, 1>* w_d) noexcept {
  if (!configured_) return ControlStatus::kNotConfigured;
  if (!x.p.allFinite() || !x.v.allFinite() || !x.R.allFinite() || !x.w.allFinite() ||
      !r.p.allFinite() || !r.v.allFinite() || !r.a.allFinite() || !r.R.allFinite())
    return ControlStatus::kInvalidInput;
  const auto& g = p_.gains;
  Vec3 a_d = r.a + g.kv.cwiseProduct(r.v + g.kp.cwiseProduct(r.p - x.p) - x.v);
  const double n = a_d.norm();
  if (n > g.max_accel) a_d *= g.max_accel / n;
  const Vec3 gravity(0, 0, -p_.gravity);
  Vec3 T_d;
  if (g.underactuated) {
    // The thrust axis along the desired force, the heading of the reference's x axis, the
    // thrust the desired force's component along the current body z.
    const Vec3 f = p_.mass_kg * (a_d - gravity);
    const Vec3 b3 = f.norm() > 1e-9 ? Vec3(f.normalized()) : Vec3(x.R.col(2));
    Vec3 b2 = b3.cross(r.R.col(0));
    if (b2.norm() < 1e-6) b2 = b3.cross(x.R.col(0));
    b2.normalize();
    Mat3 R_d;
    R_d.col(0) = b2.cross(b3);
    R_d.col(1) = b2;
    R_d.col(2) = b3;
    T_d = Vec3(0, 0, f.dot(x.R.col(2)));
    att_err_ = AttitudeError(R_d, x.R);
  } else {
    T_d = p_.mass_kg * x.R.transpose() * (a_d - gravity);
    att_err_ = AttitudeError(r.R, x.R);
  }
  const Vec3 w_des = -g.kr.cwiseProduct(att_err_);
  const Vec3 tau_d = pid_.Step(w_des - x.w, sat);
  w_d->head<3>() = T_d;
  w_d->tail<3>() = tau_d;
  return ControlStatus::kOk;
}

}  // namespace flt
