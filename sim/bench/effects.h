#pragma once
// Bench logs that hide one known effect, for testing what `float-ident diagnose` finds.
//
// The plan is the bench simulator's (vertical rig: random setpoints in shuffled order, Fz and
// Tz measured; lateral rig: per lower-surface setting a theta1 = 0 row and three reversed
// +d/-d pairs, Fx measured), one steady row per setpoint, 1.6 s apart, in the canonical CSV.
// Auxiliary channels are always present as distractors (their roles, all conditions, are
// written into CsvTable::comments as "roles: ..."):
//   t     s     time
//   vbat  V     battery: packs of different charge swapped every 20 rows (14.9..16.6 V), minus
//               a load sag of 0.35 V per 18 N of thrust, 0.01 V noise; with one_battery a single
//               discharge instead (linear in t: vbat and t are then confounded)
//   temp  degC  warm-up 1.5*(1-exp(-t/600 s)) plus a room cycle of 0.6 degC, period 300 s,
//               0.05 degC noise (so temp is not a function of t)
// The hidden effect is scaled so that its part a refitted second-order model cannot absorb
// (its residual after a least-squares fit on the component's second-order basis) has RMS
// size * sigma, where sigma is the noise of the component's observation: force_noise for
// Fz; force_noise/sqrt(2) for Fx_upper, which the differential split observes.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"
#include "runtime/model/wrench_model.h"
#include "sim/aero/float_aero.h"

namespace flt {

// Noise-free forces of one command: Fz, Tz, and the two lateral unit forces (Fx = sum).
struct BenchForces {
  double fz = 0, tz = 0, fx_upper = 0, fx_lower = 0;
};
using BenchTruth = std::function<BenchForces(const std::array<double, 6>& u)>;
BenchTruth AeroTruth(const FloatAero& aero);
// A polynomial truth: the forces a model predicts (the model must not use auxiliaries).
BenchTruth ModelTruth(const WrenchModel& model);

enum class HiddenEffect {
  kNone,
  kBatterySag,  // every force times 1 + k*(vbat - 15.8 V): thrust (and wake) follow the battery
  kStall,       // upper surface force loses c*theta1^3 (stall softening of the lift curve)
  kCoupling,    // Fz loses c*eta1*delta1^2 (upper y surface drag grows with the rotor wake)
  kTempDrift,   // Fz offset c*(temp - 22 degC) (load cell temperature coefficient)
  kTimeDrift,   // Fz zero drift c*t
  kHysteresis,  // Fz offset c*sign(eta1 - previous eta1) (rotor/ESC hysteresis)
  // A supply-limited stand (implies supply_stand): the rotors see eta * (1 + k*(vbat/v_ref - 1))
  // (k = 1 is the battery-voltage compensation form eta * vbat / v_ref), every force follows.
  kSupplyLimited,
  // Servo backlash (implies approach_both): the surface rests b degrees behind the command,
  // against the direction of its last move: theta_eff = theta - b * sign(last change of theta).
  kBacklashTheta1,
  kBacklashTheta2,
};
const char* HiddenEffectName(HiddenEffect e);

struct EffectLogOptions {
  HiddenEffect effect = HiddenEffect::kNone;
  double size = 1.0;  // visible RMS of the effect in units of the observation's noise
  bool one_battery = false;
  // The supply-limited stand's channels (with kSupplyLimited, or kNone for its null twin: the
  // same sagging voltage, thrust that does not follow it): a bench supply whose set point
  // changes every 20 rows (14.9..16.6 V) and sags 0.06 V/A with the current, down to a current
  // limit of 28 A beyond which the voltage falls to hold it; logged as vbat, plus the responses
  // current_a, power_w, speed_rpm (the rotors' speed, from the thrust) and efficiency_gf_w, with
  // their roles in a "# roles:" comment.
  bool supply_stand = false;
  // Lateral plan whose deflections are reached from both sides (with kBacklash*, or kNone for
  // the null twin): each setting's six reversed rows in random order and the lower deflection
  // of every setting drawn afresh, so the direction of approach is not the sign of the command.
  bool approach_both = false;
  // Backlash on the shipped plan instead (every +d reached from below, every -d from above):
  // the case the data cannot separate from a change of shape (diagnose_hidden_test shows it).
  bool shipped_plan = false;
  int vertical_samples = 240;
  int lateral_settings = 30;
  double eta_min = 0.40, eta_max = 0.60;
  double deflection_max_deg = 45.0;
  double force_noise_n = 0.05;
  double torque_noise_nm = 0.003;
  uint64_t seed = 1;
};

struct EffectLogInfo {
  std::string component;  // the component the effect is scaled on ("Fz", "Fx_upper", "")
  double amplitude = 0;   // the coefficient k or c after scaling
  double visible_rms = 0; // N: RMS of its non-absorbable part
};

CsvTable SimulateEffectBench(const BenchTruth& truth, const EffectLogOptions& opt, EffectLogInfo* info);

// A sweep plan's lateral setpoints (u in plan order, e.g. a plan file's points) run on the rig
// that SimulateEffectBench simulated: the same effect at the same amplitude (info.amplitude of
// that log: the stall coefficient, or the backlash in degrees), one steady Fx row per setpoint
// 1.6 s apart with opt.force_noise_n, the same channels (t from the plan's start, vbat, temp).
// The servo's direction of approach starts unknown (0) at the plan's first row. Effects other
// than kNone, kStall, kBacklashTheta1 and kBacklashTheta2 are not modelled here (an empty table).
CsvTable SimulateEffectPlan(const BenchTruth& truth, const std::vector<std::array<double, 6>>& plan,
                            const EffectLogOptions& opt, double amplitude);

}  // namespace flt
