#pragma once
// `float-ident diagnose-flight`: what the simulation (a plant file) gets wrong on a flight log,
// which physical effect explains it, the plant file extended with it, and the gain.
//
// The flight replay (flight_replay.h) gives the residual wrench per axis. The pieces, each in
// its own file:
//   flight_hypotheses.h  every hypothesis: a plant-file key (or a world change), how it
//                        perturbs the plant, its sensitivity on the replay (families)
//   flight_sizing.h      sizes on the replay itself (Gauss-Newton for the nonlinear ones) and
//                        standard errors from the residual's own autocorrelation
//   flight_screen.h      the candidates: per axis the bench diagnosis engine (engine.h) with
//                        the hypotheses as its dictionary, and the largest six-axis gains
//   flight_selection.h   the selection by the replay: singles and small combinations on the
//                        held-out six-axis replay, with a parsimony penalty
//   flight_ambiguity.h   a cause acts on all six axes: ruled out by an axis, as good as another
//                        (ambiguous), the manoeuvre that separates them
//   flight_unexplained.h the noise floor; what no hypothesis explains, reported as unexplained
// The hypotheses (each fitted coefficient is the parameter's change):
//   rotor_gain[i]      constant thrust gain of rotor i, and of both rotors
//   ground_effect      gain of rotor i changing with h/R: c * exp(-(h/R)/s), s = 0.5, 1, 2, or
//                      c times the Cheeseman-Bennett increment; written as a table law
//   drag               linear -c v_j and quadratic -c |v_j| v_j in body airspeed; angular -c w_j
//   cg_offset_m        torque -c e_j x F of a centre-of-mass offset along body axis j
//   mass_kg            the measured force scales with the mass (the column -F_predicted / m:
//                      never the measured acceleration, which shares the residual's noise)
//   motor_tau_s, servo_tau_s   actuator lag (secant of the replay), per actuator, both motors,
//                      both theta servos, both delta servos
//   events             a mass and a centre-of-mass shift at a time (a payload: no plant key)
//   time, vbat         conditions without a plant key (a drift; the battery model)
// Channel roles: only conditions (heights, airspeed, rates, time, voltage, commands as inputs
// of the plant) enter hypotheses; responses (sigma_*, wd_*, wc_*, wa_*, status, solve time, and
// any channel a "# roles:" comment marks as a response) are never causes.
// Rows: the flight in 1 s blocks, half of them held out in the Thue-Morse order (blocks 1, 2, 4,
// 7, 8, 11, ...: no period, so a manoeuvre repeated every 2 or 4 s appears in both halves; rows
// within the low-pass kernel of a block edge in neither). No
// finding has an intercept to hide behind: the base is empty.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ident/diagnose/engine.h"
#include "ident/diagnose/flight_replay.h"

namespace flt::diagnose {

struct FlightDiagnoseOptions {
  Options engine;               // engine.alpha bounds false findings over the whole flight
  double min_force_n = 0.05;    // smallest effect (RMS) worth a finding on a force axis
  double min_torque_nm = 0.004; // on a torque axis
  double block_s = 1.0;         // held-out blocks (a flight shorter than 8 of them: at least 8, of at least 0.5 s)
  double warmup_s = 0.3;        // first intervals left out: the replay's actuators start from the first command
  int horizon_rows = 20;        // short-horizon prediction (0.2 s at 100 Hz)
  // The bandwidth of the wrench comparison (flight_replay.h): measured and predicted wrench
  // and every sensitivity through the same zero-phase low-pass, -3 dB at smooth_hz. 5 Hz keeps
  // the actuator lags' signatures (corners 1.6 to 8 Hz) and removes most of the noise that the
  // differentiation of an estimator's velocities and rates adds (it rises with frequency).
  double smooth_hz = 5.0;
  // How late the logged state is (the estimator's or motion capture's latency, s): the state is
  // moved onto the commands' time line before the replay (AlignStateTime). Left at 0 on a log
  // whose state is late, the latency shows as a lag of every actuator.
  double state_latency_s = 0;
  int screen_top = 10;          // candidates: the engine's and this many of the largest six-axis gains
};

struct FlightFinding {
  std::string axis;             // Fx ... Tz
  std::string param;            // e.g. "ground_effect:lower:exp1", "drag.quadratic[0]"
  std::vector<std::string> plant_keys;
  std::string cause, law, unit;
  double value = 0, se = 0;     // the parameter change and its standard error
  Finding engine;               // the engine's record (tests, alternatives, evidence)
  std::string experiment;       // how to tell it from its alternatives, as a manoeuvre
  // An ambiguous finding: the plant with every other named cause (base), with this cause too
  // (chosen) and with each alternative in its place instead (parallel to engine.alternatives;
  // null where it is a world change), each at its fitted size: what the experiment design
  // (flight_experiment.h) flies and compares.
  std::shared_ptr<const sim::PlantParams> base_plant, chosen_plant;
  std::vector<std::shared_ptr<const sim::PlantParams>> alternative_plants;
};

// A residual above the noise floor that no hypothesis explains (DESIGN.md "unexplained").
struct FlightUnexplained {
  std::string axis;
  double rms = 0, noise_rms = 0;  // held-out residual RMS after the named causes; the noise floor
  std::string note;               // size against the floor, when in the flight, what it correlates with
};

struct SigmaCheck {
  double sigma_mean = 0, residual_mean = 0, rms_diff = 0, correlation = 0;
  bool agrees = true;
};

struct FlightDiagnosis {
  FlightReplay before, after;     // nominal and extended plant
  std::vector<bool> heldout;      // per interval
  std::vector<FlightFinding> findings;
  std::vector<FlightUnexplained> unexplained;
  double noise_rms[6] = {};       // per axis: the noise floor (flight_unexplained.h)
  double noise_dof_rows = 1;      // rows per effectively independent sample of its sum of squares
  sim::PlantParams extended;
  double heldout_rmse_before[6] = {}, heldout_rmse_after[6] = {};
  double horizon_before_m = 0, horizon_after_m = 0;
  SigmaCheck sigma[6];
  std::vector<std::string> notes;
};

bool DiagnoseFlight(const CsvTable& log, const sim::PlantParams& plant, const FlightDiagnoseOptions& opt,
                    FlightDiagnosis* out, std::string* error);

// Per axis, the residual's RMS over the intervals where mask holds (0 where none).
void HeldoutRmseOf(const FlightReplay& r, const std::vector<bool>& mask, double out[6]);

// DESIGN.md "diagnose-flight ... --json": findings with "component" = axis and "plant_keys".
nlohmann::json FlightFindingsJson(const FlightDiagnosis& d);
std::string FormatFlightDiagnosis(const FlightDiagnosis& d);

}  // namespace flt::diagnose
