#pragma once
// The physical aerodynamic truth of one FLOAT Drone (both rotor units), used by the bench
// simulator (float-ident simulate-bench) and by the flight simulator: one implementation.
//
// It is deliberately not a polynomial, so an identified second-order model is an
// approximation of it, as on the real bench. Per unit i (1 = upper, 2 = lower):
//   rotor thrust     T_i = k1*eta_i + k2*eta_i^2 (N); the lower rotor works in the upper
//                    rotor's wake and loses a share coax_loss * T1/(T1+T2) of its thrust
//   wake strength    q_1 = T_1 (upper surfaces);  q_2 = wake_mix*T_1 + T_2 (lower surfaces):
//                    by momentum theory the slipstream dynamic pressure is proportional to thrust
//   surface lift     L = lift_gain_i * q_i * CL(d), CL(d) = sin(pi/2 * d/d_peak) for
//                    |d| <= 2 d_peak (odd in d, peaks at d_peak = 40 deg), falling after it
//   thrust loss      each surface takes drag_gain_i * q_i * sin^2(d) from Fz
//   yaw torque       rotor reaction Q_i = kq * T_i^1.5 (counter-rotating: +Q1 - Q2), reduced by
//                    swirl recovery of deflected surfaces, plus lift times a small lateral
//                    offset of each surface's centre of pressure
// Inputs: throttle fraction 0..1, deflections in degrees. Output: body wrench [F; tau] at the
// centre of mass, N and N*m, with the units at heights z_upper, z_lower (DESIGN.md).
#include <array>
#include <cmath>

namespace flt {

struct AeroParams {
  double thrust_k1 = 4.0;     // N per unit throttle
  double thrust_k2 = 30.0;    // N per unit throttle^2
  double coax_loss = 0.18;    // share of lower-rotor thrust lost in the upper wake
  double wake_mix = 0.5;      // share of the upper rotor's wake reaching the lower surfaces
  double lift_gain_upper = 0.265;
  double lift_gain_lower = 0.22;
  double peak_deg = 40.0;
  double drag_gain = 0.12;
  double torque_kq = 0.0047;  // N*m per N^1.5
  double swirl_recovery = 0.25;
  double cp_offset_m = 0.012;  // lateral offset of a surface's centre of pressure
  double z_upper_m = 0.075;
  double z_lower_m = -0.105;
  // Multiplicative thrust gain on each rotor (1 = nominal); the flight simulator uses it for
  // battery sag and slowly varying actuator mismatch.
  std::array<double, 2> rotor_gain = {1.0, 1.0};
};

struct UnitForces {
  double thrust = 0;     // rotor thrust, N (+z)
  double lift_x = 0;     // surface force along body x, N
  double lift_y = 0;     // along body y
  double loss = 0;       // thrust loss, N (>= 0)
  double yaw = 0;        // yaw torque, N*m
};

class FloatAero {
 public:
  FloatAero() = default;
  explicit FloatAero(const AeroParams& p) : p_(p) {}
  const AeroParams& params() const { return p_; }
  AeroParams& mutable_params() { return p_; }

  static double LiftCoefficient(double deg, double peak_deg) {
    const double a = std::abs(deg);
    const double s = deg < 0 ? -1.0 : 1.0;
    if (a <= 2 * peak_deg) return s * std::sin(M_PI / 2 * a / peak_deg);
    return 0.0;
  }

  // u = [eta1, eta2, theta1, theta2, delta1, delta2]; w = [Fx, Fy, Fz, Tx, Ty, Tz].
  void Wrench(const double* u, double* w, std::array<UnitForces, 2>* units = nullptr) const {
    const double deg = M_PI / 180.0;
    double t1 = p_.rotor_gain[0] * (p_.thrust_k1 * u[0] + p_.thrust_k2 * u[0] * u[0]);
    double t2raw = p_.rotor_gain[1] * (p_.thrust_k1 * u[1] + p_.thrust_k2 * u[1] * u[1]);
    t1 = std::max(t1, 0.0);
    t2raw = std::max(t2raw, 0.0);
    const double share = (t1 + t2raw) > 1e-9 ? t1 / (t1 + t2raw) : 0.0;
    const double t2 = t2raw * (1.0 - p_.coax_loss * share);
    const double q[2] = {t1, p_.wake_mix * t1 + t2};
    const double gain[2] = {p_.lift_gain_upper, p_.lift_gain_lower};
    const double thr[2] = {t1, t2};
    const double spin[2] = {1.0, -1.0};
    std::array<UnitForces, 2> f;
    for (int i = 0; i < 2; ++i) {
      const double th = u[2 + i], de = u[4 + i];
      f[i].thrust = thr[i];
      f[i].lift_x = gain[i] * q[i] * LiftCoefficient(th, p_.peak_deg);
      f[i].lift_y = gain[i] * q[i] * LiftCoefficient(de, p_.peak_deg);
      const double s2 = std::sin(th * deg) * std::sin(th * deg) + std::sin(de * deg) * std::sin(de * deg);
      f[i].loss = p_.drag_gain * q[i] * s2;
      const double qrot = p_.torque_kq * std::pow(thr[i], 1.5);
      f[i].yaw = spin[i] * qrot * (1.0 - p_.swirl_recovery * s2) +
                 p_.cp_offset_m * (f[i].lift_x - f[i].lift_y) * (i == 0 ? 1.0 : -1.0);
    }
    w[0] = f[0].lift_x + f[1].lift_x;
    w[1] = f[0].lift_y + f[1].lift_y;
    w[2] = f[0].thrust + f[1].thrust - f[0].loss - f[1].loss;
    w[3] = -(p_.z_upper_m * f[0].lift_y + p_.z_lower_m * f[1].lift_y);
    w[4] = p_.z_upper_m * f[0].lift_x + p_.z_lower_m * f[1].lift_x;
    w[5] = f[0].yaw + f[1].yaw;
    if (units) *units = f;
  }

 private:
  AeroParams p_;
};

}  // namespace flt
