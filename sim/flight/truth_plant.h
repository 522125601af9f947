#pragma once
// The truth plant of the flight simulator, deliberately richer than any identified model:
//  - aerodynamics: sim/aero FloatAero, the same implementation the bench simulator
//    (float-ident simulate-bench) measures, so the identified model approximates it;
//    or an identified model file (PlantParams::aero_model), as a user's simulation of a real
//    vehicle has only that;
//  - actuators: first-order lag per motor, slew-rate limit plus first-order lag per servo;
//  - battery: open-circuit voltage falling with charge drawn, internal-resistance sag with
//    load; rotor thrust scales with (V / V_start)^exponent (1 at the start of the flight);
//  - slowly varying per-rotor actuator mismatch (multiplicative gain, scenario-defined);
//  - a constant thrust gain per rotor (rotor_gain), on top of the drifting mismatch;
//  - ground effect per rotor from its height above the highest surface below it (floor and
//    table tops): none, Cheeseman-Bennett T_IGE/T = 1 / (1 - (R/4h)^2) held at h >= R/2, or
//    a table of gain against h/R per rotor (linear between nodes, 1 above the last);
//  - body drag per body axis against the airspeed (velocity minus the wind), linear and
//    quadratic, and angular drag linear in the body rates;
//  - a centre of mass offset from the point the aerodynamic wrench is given about (the
//    vehicle parameters' centre of mass): the torque about the true CoM is tau - c x F;
//  - a payload that attaches at a given time (mass, body offset, own inertia): total mass in
//    translation, the payload's gravity torque about the vehicle CoM, inertia by parallel axes
//    (the coupling terms of the CoM shift are neglected: a few cm for at most 10% of the mass);
//    the vehicle's mount may move its point and add the rotor wake's download on it;
//  - attachments (tether, drawer) evaluated at every RK4 stage.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "runtime/airframe/airframe.h"
#include "runtime/model/model_file.h"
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

// How the vehicle carries a scenario's payload (plant file "payload_mount"): the scenario says
// what is attached and when (mass, time, its own guess of the point); the vehicle's hardware
// says where the magnet sits and what the rotor wake does to the payload. The defaults are the
// nominal plant: the scenario's point, no wake force.
struct PayloadMount {
  bool has_offset = false;
  Vec3 offset_body = Vec3::Zero();  // body frame from the nominal CoM, m: replaces the scenario's point
  // Download: a body hung in the slipstream feels F = C_D A_p f q, where by momentum theory
  // the far wake's dynamic pressure is q = T / A_disk (T the rotors' total thrust) and f is the
  // share of q the body sees (1 inside the slipstream, less at its edge). So F = k T with
  // k = C_D A_p f / A_disk, along body -z at the payload's point (a force and a torque).
  double download_per_thrust = 0.0;
};

enum class GroundEffectLaw { kNone, kCheesemanBennett, kTable };

struct GroundEffectParams {
  GroundEffectLaw law = GroundEffectLaw::kCheesemanBennett;
  double rotor_radius_m = 0.12;
  std::vector<double> h_over_r;              // table nodes, increasing
  std::array<std::vector<double>, 2> gain;   // per rotor (upper, lower), one per node
  // Thrust gain of rotor i (0 upper, 1 lower) at height h (m) above the surface below it.
  double Gain(int rotor, double h) const;
  // The same law for a rotor of radius radius_m whose table gains (law kTable) are table.
  double GainOf(const std::vector<double>& table, double radius_m, double h) const;
};

struct DragParams {  // body axes, against the airspeed
  Vec3 linear = Vec3::Constant(0.25);      // N per m/s
  Vec3 quadratic = Vec3::Zero();           // N per (m/s)^2
  Vec3 angular = Vec3::Constant(0.003);    // N*m per rad/s
  // The rotors' in-plane drag (H-force): N per m/s of body airspeed per N of rotor thrust, at
  // each rotor's hub (airframe plants; 0: none).
  Vec3 rotor = Vec3::Zero();
  // The rotors' flapping moment: an edgewise airflow tilts each disc away from it, and the tilted
  // thrust (and the flapping hinge's stiffness) pitch the nose up against the airspeed:
  // tau = c (v_y, -v_x, 0), body airspeed, N*m per m/s (0: none).
  double flapping = 0.0;
};

// Per rotor of an airframe plant (PlantParams::airframe), in the airframe's order.
struct RotorTruth {
  double gain = 1.0;     // multiplies the rotor's thrust (plant file "rotor_gain")
  double tau_s = 0.035;  // first-order motor lag ("motor_tau_s")
  std::vector<double> ge_table;  // ground_effect law "table": gain per h_over_r node
};

// The defaults are the nominal plant, data/plant.json (tests/plant_file_test.cc holds them equal).
struct PlantParams {
  AeroParams aero;  // aero.rotor_gain is the plant file's "rotor_gain"
  std::array<double, 2> surface_gain = {1.0, 1.0};  // lift of the upper / lower surfaces (built-in aero)
  std::shared_ptr<const ModelFile> aero_model;  // set: the aerodynamics are this model file's
  MassProperties body{1.85, Vec3(0.021, 0.019, 0.016).asDiagonal()};  // without payload
  Vec3 cg_offset = Vec3::Zero();  // body frame, from the point the wrench is given about, m
  double gravity = 9.81;
  std::array<double, 2> motor_tau_s = {0.035, 0.035};
  std::array<double, 4> servo_tau_s = {0.02, 0.02, 0.02, 0.02};  // theta1 theta2 delta1 delta2
  double servo_rate_dps = 250.0;
  DragParams drag;
  Vec3 wind = Vec3::Zero();  // world frame, m/s
  BatteryParams battery;
  bool battery_sag = true;
  MismatchParams mismatch;
  GroundEffectParams ground_effect;
  std::vector<Surface> surfaces;
  PayloadParams payload;
  PayloadMount payload_mount;
  // Set: the vehicle is this airframe (plant file "airframe"), not the FLOAT: its rotors' maps
  // replace aero/aero_model, `rotors` replaces rotor_gain and motor_tau_s, and the FLOAT's
  // surface keys (surface_gain, servo_*) do not apply.
  std::shared_ptr<const Airframe> airframe;
  std::vector<RotorTruth> rotors;
};

// The built-in truth's parameters of a plant: p.aero with the surfaces' lift scaled by
// surface_gain. What the plant flies with builtin aerodynamics, and what a bench of the same
// vehicle measures (float-ident simulate-bench --plant).
AeroParams BuiltinAeroParams(const PlantParams& p);

// The aerodynamic wrench of the plant (built-in truth or model file) at actuator positions u
// with per-rotor thrust gains; what the truth plant and the flight replay both evaluate.
// Model-file aerodynamics have no per-rotor thrust: a gain g on rotor i is applied as the
// throttle sqrt(g) * eta_i (exact for thrust quadratic in throttle, which the truth nearly is).
class PlantAero {
 public:
  explicit PlantAero(const PlantParams& p);
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  // aux: vbat, h_upper, h_lower (what a model file may name); units: rotor thrusts or nullptr.
  void Wrench(const Vec6& u, const std::array<double, 2>& gain, const double aux[3], Vec6* w,
              std::array<UnitForces, 2>* units = nullptr);

 private:
  FloatAero aero_;
  std::shared_ptr<const ModelFile> model_;
  WrenchModel wm_;
  std::vector<int> aux_map_;  // model auxiliary i <- aux[aux_map_[i]]
  bool ok_ = true;
  std::string error_;
};

// The actuators over dt towards u_cmd: motors first-order (motor_tau_s), servos first-order
// (servo_tau_s) and slew-limited (servo_rate_dps); an airframe's rotors first-order with their
// own lag (rotors[i].tau_s, u indexed by the airframe's actuators). The truth plant and the
// flight replay both step it.
void StepActuators(const PlantParams& p, const Vec6& u_cmd, double dt, Vec6* u_act);

// An airframe plant's rotors (p.airframe set), what the truth plant and the flight replay both
// evaluate. The thrust gain of rotor i: rotor_gain, times (vbat / v_start)^thrust_exponent for a
// map without vbat when the battery sags, times the ground effect at its hub height h.
double AirframeRotorGain(const PlantParams& p, int rotor, double vbat, double v_start, double h);
// The rotors' wrench about the true centre of mass (p.cg_offset) at actuator positions u and
// voltage vbat with per-rotor thrust gains: thrust along each axis at its hub, reaction torques
// by spin. thrust (optional): each rotor's thrust, N.
void AirframeWrench(const PlantParams& p, const Vec6& u, const double* gain, double vbat, Vec6* w,
                    double* thrust = nullptr);
// The rotors' in-plane drag (drag.rotor, the H-force): -k .* v_air_body * T_i at each hub, the
// force and its torque about the true centre of mass; zero when drag.rotor is zero.
void RotorDragWrench(const PlantParams& p, const double* thrust, const Vec3& air_body, Vec3* force, Vec3* torque);
// The rotors' flapping moment (drag.flapping) at body airspeed air_body; zero when it is zero.
Vec3 FlappingTorque(const PlantParams& p, const Vec3& air_body);
// Hub of rotor i from the true centre of mass, body frame.
Vec3 AirframeRotorOffset(const PlantParams& p, int rotor);

class TruthPlant {
 public:
  explicit TruthPlant(const PlantParams& p);
  // False (with the reason) when the plant cannot fly, e.g. a model file naming a channel the
  // simulator does not measure.
  bool ok(std::string* error) const;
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
  // An airframe plant: rotor i's hub height above the surface below it, m; its thrust, N.
  double rotor_height(int i) const { return h_af_[i]; }
  double rotor_thrust(int i) const { return thrust_af_[i]; }
  // The specific force an IMU at the centre of mass measures, body frame, m/s^2 (end of the last
  // step): the non-gravitational forces over the mass.
  const Vec3& specific_force() const { return specific_force_; }
  // Height of rotor i (0 upper, 1 lower; an airframe's rotor i) above the surface below it, m, for a pose the vehicle
  // believes (an estimate): the scene and the rotor's nominal position in the body (the vehicle
  // does not know its centre-of-mass offset). What a vehicle's log derives from its own state.
  double RotorHeightAt(int rotor, const Vec3& p, const Quat& q) const;
  double payload_mass() const { return attached_ ? p_.payload.mass : 0.0; }
  const MassProperties& mass_properties() const { return mp_; }

 private:
  void UpdateBattery(double dt);
  Vec3 RotorOffset(int i) const;
  Vec3 payload_offset() const {
    return p_.payload_mount.has_offset ? p_.payload_mount.offset_body : p_.payload.offset_body;
  }
  PlantParams p_;
  PlantAero aero_;
  std::vector<std::unique_ptr<Attachment>> attachments_;
  BodyState s_;
  Vec6 u_act_ = Vec6::Zero(), w_ = Vec6::Zero();
  MassProperties mp_;
  double vbat_ = 0, v_start_ = 0, ah_used_ = 0;
  std::array<double, 2> h_ = {0, 0};
  std::array<double, 2> gain_ = {1, 1};  // per-rotor thrust gain of the last step
  std::array<double, kMaxAirframeActuators> h_af_{}, thrust_af_{};
  Vec3 specific_force_ = Vec3::Zero();
  bool attached_ = false;
  void StepAirframe(const Vec6& u_cmd, double t, double dt);
};

}  // namespace flt::sim
