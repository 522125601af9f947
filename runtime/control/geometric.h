#pragma once
// Nominal SE(3) geometric control of the paper (Section VI-A), wrench level:
//   a_d   = a_r + K_v (v_r + K_p (p_r - p) - v)
//   T_d   = m R^T (a_d - g)                         body-frame force, g = [0, 0, -g]
//   R_e   = 1/2 (R_r^T R - R^T R_r)^vee             attitude error on SO(3)
//   w_d   = K_R R_e,  w_e = w_d - w                  (sign: see AttitudeError)
//   tau_d = K_P w_e + K_I int(w_e) + K_D d(w_e)/dt   rate PID with anti-windup
// Underactuated form (gains.underactuated: a multirotor whose rotors all push along body z):
//   f = m (a_d - g),  R_d = [b2 x b3, b2, b3] with b3 = f/|f|, b2 = b3 x (R_r e1)/|...|
//   T_d = [0, 0, f . R e3],  R_e against R_d (the reference's attitude gives the heading only).
// Configure() may allocate; Step() never allocates, never throws and returns a status.
//
// Sign convention. With R_e as written, R = R_r exp(e^) gives R_e = +e (body rotated by e
// from the reference), so the rate that removes the error is w_d = -K_R R_e (as in Lee et al.'s
// geometric control, M = -k_R e_R - ...). The paper's "w_d = K_R R_e" is this with the error
// taken reference-minus-body; tests/control_geometric_test.cc pins the sign by a hand case.
#include <array>
#include <cstdint>

#include "runtime/control/vehicle_params.h"

namespace flt {

enum class ControlStatus : uint8_t {
  kOk = 0,
  kInvalidInput,     // NaN/Inf in state or reference: previous output held
  kNotConfigured,
  kAllocatorLimited,  // the allocator could not produce the command (saturation/deadline)
  kAllocatorError,    // the allocator refused the command or is not configured
};
const char* ToString(ControlStatus s);

struct ControlState {    // what the estimator provides
  Vec3 p = Vec3::Zero();  // inertial position, m (z up)
  Vec3 v = Vec3::Zero();  // inertial velocity, m/s
  Mat3 R = Mat3::Identity();  // body -> inertial
  Vec3 w = Vec3::Zero();  // body rates, rad/s
};

struct ControlReference {
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), a = Vec3::Zero();
  Mat3 R = Mat3::Identity();
};

// (M)^vee for a skew-symmetric M, and the attitude error of the paper.
Vec3 Vee(const Mat3& m);
Mat3 Hat(const Vec3& v);
Vec3 AttitudeError(const Mat3& R_ref, const Mat3& R);

// Rate PID with conditional-integration anti-windup: a channel the allocator reported as
// saturated (sat = +1 wanted more than it got, -1 less) does not integrate further in the
// direction that deepens the saturation; the integral term is also bounded.
class RatePid {
 public:
  void Configure(const GeometricGains& g, double dt);
  void Reset();
  Vec3 Step(const Vec3& rate_error, const std::array<int8_t, 3>& sat);
  const Vec3& integral_term() const { return i_term_; }

 private:
  GeometricGains g_;
  double dt_ = 0.01, d_alpha_ = 1.0;
  Vec3 i_term_ = Vec3::Zero();
  Vec3 prev_error_ = Vec3::Zero();
  Vec3 d_filtered_ = Vec3::Zero();
  bool have_prev_ = false;
};


class GeometricController {
 public:
  void Configure(const VehicleParams& p);
  void Reset();
  // One control period. `sat` is the allocator's saturation per torque channel from the
  // previous step (all zero when unknown). Writes w_d = [T_d; tau_d].
  ControlStatus Step(const ControlState& x, const ControlReference& r,
                     const std::array<int8_t, 3>& sat, Eigen::Matrix<double, 6, 1>* w_d) noexcept;
  const Vec3& last_attitude_error() const { return att_err_; }

 private:
  VehicleParams p_;
  RatePid pid_;
  Vec3 att_err_ = Vec3::Zero();
  bool configured_ = false;
};

}  // namespace flt
