#include "sim/flight/truth_plant.h"

#include <algorithm>
#include <cmath>

namespace flt::sim {

TruthPlant::TruthPlant(const PlantParams& p) : p_(p), aero_(p.aero), mp_(p.body) {}

static double Current(const BatteryParams& b, const std::array<UnitForces, 2>& units, double v) {
  double power = b.power_base_w;
  for (const auto& u : units) power += b.power_per_n15 * std::pow(std::max(u.thrust, 0.0), 1.5);
  return power / std::max(v, 1.0);
}

void TruthPlant::Reset(const BodyState& s, const Vec6& u0) {
  s_ = s;
  u_act_ = u0;
  mp_ = p_.body;
  attached_ = false;
  ah_used_ = 0;
  // Loaded voltage at the start (fixed point of V = V_oc - R I(V)); thrust gain 1 there.
  std::array<UnitForces, 2> units;
  double w[6];
  aero_.Wrench(u0.data(), w, &units);
  double v = p_.battery.v_full;
  for (int i = 0; i < 20; ++i) v = p_.battery.v_full - p_.battery.r_internal * Current(p_.battery, units, v);
  vbat_ = v_start_ = v;
  w_.setZero();
}

void TruthPlant::UpdateBattery(double dt) {
  std::array<UnitForces, 2> units;
  double w[6];
  aero_.Wrench(u_act_.data(), w, &units);
  const double i = Current(p_.battery, units, vbat_);
  ah_used_ += i * dt / 3600.0;
  const double v_oc = p_.battery.v_full - p_.battery.v_per_ah * ah_used_;
  vbat_ = v_oc - p_.battery.r_internal * i;
}

void TruthPlant::Step(const Vec6& u_cmd, double t, double dt) {
  if (p_.payload.enabled && !attached_ && t >= p_.payload.t_attach) {
    attached_ = true;
    const double m = p_.payload.mass;
    const Vec3 r = p_.payload.offset_body;
    mp_.mass = p_.body.mass + m;
    mp_.inertia = p_.body.inertia + p_.payload.inertia +
                  m * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
  }
  // Actuators: motors first-order; servos slew-limited then first-order.
  const double am = 1.0 - std::exp(-dt / p_.motor_tau_s);
  const double as = 1.0 - std::exp(-dt / p_.servo_tau_s);
  const double max_step = p_.servo_rate_dps * dt;
  for (int i = 0; i < 2; ++i) u_act_[i] += am * (u_cmd[i] - u_act_[i]);
  for (int i = 2; i < 6; ++i) {
    const double target = u_act_[i] + as * (u_cmd[i] - u_act_[i]);
    u_act_[i] += std::clamp(target - u_act_[i], -max_step, max_step);
  }
  // Rotor gains: battery, mismatch, ground effect.
  AeroParams& ap = aero_.mutable_params();
  const double batt = p_.battery_sag ? std::pow(vbat_ / v_start_, p_.battery.thrust_exponent) : 1.0;
  const Vec3 rotor_z[2] = {Vec3(0, 0, p_.aero.z_upper_m), Vec3(0, 0, p_.aero.z_lower_m)};
  for (int i = 0; i < 2; ++i) {
    const auto& m = p_.mismatch;
    const double mis = 1.0 + m.bias[i] + m.amp[i] * std::sin(2 * M_PI * t / m.period_s + m.phase[i]);
    h_[i] = HeightAboveSurface(p_.surfaces, s_.p + s_.q * rotor_z[i]);
    double ge = 1.0;
    if (p_.ground_effect) {
      const double h = std::max(h_[i], p_.rotor_radius_m / 2);
      const double k = p_.rotor_radius_m / (4 * h);
      ge = 1.0 / (1.0 - k * k);
    }
    ap.rotor_gain[i] = p_.aero.rotor_gain[i] * batt * mis * ge;
  }
  double w[6];
  aero_.Wrench(u_act_.data(), w, nullptr);
  for (int i = 0; i < 6; ++i) w_[i] = w[i];
  const double payload_m = attached_ ? p_.payload.mass : 0.0;
  const Vec3 payload_r = p_.payload.offset_body;
  const double g = p_.gravity;
  auto external = [&](const BodyState& s) {
    ExternalWrench e;
    e.force_inertial = -p_.drag_linear * s.v;
    e.torque_body = -p_.drag_angular * s.w;
    if (payload_m > 0)  // gravity of the payload acts at its offset; its m*g is in the total mass
      e.torque_body += payload_r.cross(s.q.conjugate() * Vec3(0, 0, -payload_m * g));
    for (const auto& a : attachments_) {
      const ExternalWrench ea = a->Evaluate(s, t);
      e.force_inertial += ea.force_inertial;
      e.torque_body += ea.torque_body;
    }
    return e;
  };
  s_ = Rk4Step(s_, mp_, w_.head<3>(), w_.tail<3>(), g, dt, external);
  for (auto& a : attachments_) a->Commit(s_, t + dt, dt);
  if (p_.battery_sag) UpdateBattery(dt);
}

}  // namespace flt::sim
