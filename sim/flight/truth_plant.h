#pragma once
// The truth plant of the flight simulator, deliberately richer than any identified model:
//  - aerodynamics: sim/aero FloatAero, the same implementation the bench simulator
//    (float-ident simulate-bench) measures, so the identified model approximates it;
//  - actuators: first-order motor lag, servo slew-rate limit plus first-order servo lag;
//  - battery: open-circuit voltage falling with charge drawn, internal-resistance sag with
//    load; rotor thrust scales with (V / V_start)^exponent (1 at the start of the flight);
//  - slowly varying per-rotor actuator mismatch (multiplicative gain, scenario-defined);
//  - ground effect per rotor from its height above the highest surface below it (floor and
//    table tops), Cheeseman-Bennett T_IGE/T = 1 / (1 - (R/4h)^2), held at h >= R/2;
//  - body drag (linear in velocity and rate);
//  - a payload that attaches at a given time (mass, body offset, own inertia): total mass in
//    translation, the payload's gravity torque about the vehicle CoM, inertia by parallel axes
//    (the coupling terms of the CoM shift are neglected: a few cm for at most 10% of the mass);
//  - attachments (tether, drawer) evaluated at every RK4 stage.
#include <array>
#include <memory>
#include <vector>

#include "runtime/model/wrench_model.h"
#include "sim/aero/float_aero.h"
#include "sim/flight/environment.h"

namespace flt::sim {

struct BatteryParams {
  double v_full = 16.4;          // open-circuit voltage at the start, V (4S)
  double v_per_ah = 2.0;         // open-circuit drop per Ah drawn, V/Ah
  double r_internal = 0.035;     // ohm
  double power_per_n15 = 4.8;    // W per N^1.5 of rotor thrust (momentum theory, FM 0.6)
  double power_base_w = 10.0;    // electronics
  double thrust_exponent = 1.0;  // thrust ~ (V/V_start)^exponent (ESCs without compensation)
};

struct MismatchParams {  // rotor_gain_i(t) = 1 + bias_i + amp_i * sin(2 pi t / period + phase_i)
  std::array<double, 2> bias = {0, 0};
  std::array<double, 2> amp = {0, 0};
  std::array<double, 2> phase = {0, 0};
  double period_s = 60.0;
};

struct PayloadParams {
  bool enabled = false;
  double t_attach = 0;
  double mass = 0.1;
  Vec3 offset_body = Vec3(0, 0, -0.12);  // below the vehicle, slightly off-centre by scenario
  Mat3 inertia = Mat3::Zero();           // about its own centre
};

struct PlantParams {
  AeroParams aero;
  MassProperties body;  // vehicle without payload
  double gravity = 9.81;
  double motor_tau_s = 0.035;
  double servo_rate_dps = 250.0;
  double servo_tau_s = 0.02;
  double drag_linear = 0.25;   // N per m/s
  double drag_angular = 0.003; // N*m per rad/s
  BatteryParams battery;
  bool battery_sag = true;
  MismatchParams mismatch;
  bool ground_effect = true;
  double rotor_radius_m = 0.12;
  std::vector<Surface> surfaces;
  PayloadParams payload;
};

class TruthPlant {
 public:
  explicit TruthPlant(const PlantParams& p);
  void AddAttachment(std::unique_ptr<Attachment> a) { attachments_.push_back(std::move(a)); }
  const std::vector<std::unique_ptr<Attachment>>& attachments() const { return attachments_; }

  void Reset(const BodyState& s, const Vec6& u0);
  // Advances by dt (physics step) with actuator command u_cmd held; t is the time at the
  // start of the step.
  void Step(const Vec6& u_cmd, double t, double dt);

  const BodyState& state() const { return s_; }
  const Vec6& actuators() const { return u_act_; }
  const Vec6& wrench() const { return w_; }  // true aero body wrench at the CoM, last step
  double vbat() const { return vbat_; }
  double height_upper() const { return h_[0]; }
  double height_lower() const { return h_[1]; }
  double payload_mass() const { return attached_ ? p_.payload.mass : 0.0; }
  const MassProperties& mass_properties() const { return mp_; }

 private:
  void UpdateBattery(double dt);
  PlantParams p_;
  FloatAero aero_;
  std::vector<std::unique_ptr<Attachment>> attachments_;
  BodyState s_;
  Vec6 u_act_ = Vec6::Zero(), w_ = Vec6::Zero();
  MassProperties mp_;
  double vbat_ = 0, v_start_ = 0, ah_used_ = 0;
  std::array<double, 2> h_ = {0, 0};
  bool attached_ = false;
};

}  // namespace flt::sim
