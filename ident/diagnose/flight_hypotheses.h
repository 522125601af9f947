#pragma once
// The hypotheses of diagnose-flight: each is one plant-file key path (or a world change without
// a key, such as a payload attached at a time) and how a change of it perturbs the plant. Its
// sensitivity S (n x 6: d(predicted wrench)/d(change), per interval and body axis, through the
// replay's low-pass) says what it would do to every axis; `apply` writes a change into a plant,
// so every hypothesis can be sized on the nonlinear replay itself.
//
// A family of hypotheses is a function of the flight (the log, the plant, its replay); the
// families are listed once (FlightHypothesisFamilies) and a new plant key, or another
// airframe's actuators, is one more family. Where the sensitivity has a closed form (a drag
// term, a centre-of-mass torque) the family writes it; otherwise ReplaySecant takes it from
// two replays, the nominal one and one with the change applied.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "ident/diagnose/flight_replay.h"

namespace flt::diagnose {

struct FlightHypothesis {
  std::string id;                  // e.g. "drag.quadratic[0]", "motor_tau_s[both]"
  std::string cause, law, unit;    // plain words, the law with its coefficient c, the unit of c
  std::string var, var_unit;       // the variable it is named by (evidence), and its unit
  std::vector<std::string> keys;   // plant-file keys the change sets (empty: a world change)
  // What the cause can physically be (FlightBounds): lo <= c <= hi, and the bound in words.
  double lo = -1e300, hi = 1e300;
  std::string bound;
  double nominal = 0;              // the parameter's value in the plant (NaN: no single value)
  double step = 0;                 // finite-difference step of a nonlinear size (its unit): step + 0.1 |c|
  Eigen::MatrixXd S;               // n x 6 sensitivity
  Eigen::MatrixXd S_large;         // a nonlinear one's secant over a large change (empty: none), for the screen
  Eigen::VectorXd x;               // the named variable per interval
  std::function<void(sim::PlantParams*, double)> apply;  // the plant with the change c
  bool nonlinear = false;          // S is a secant: the size is refined on the replay
  bool smoothed = false;           // S already went through the replay's low-pass
  // Where the column is exact in u = to_linear(c), not in c: a linear fit's coefficient is u, the
  // size of_linear(u) (an inertia: the measured torque moves as -c / (J + c) of the torque); on
  // the replay such a size is iterated to convergence.
  std::function<double(double)> to_linear, of_linear;
  double SizeOfLinear(double u) const { return of_linear ? of_linear(u) : u; }
  double LinearOfSize(double c) const { return to_linear ? to_linear(c) : c; }
  bool InBounds(double c) const { return c >= lo && c <= hi; }
};

// The one table of physical bounds: a size outside its bound is not that cause. Each row bounds
// the hypotheses whose id starts with `prefix`: kValue the parameter after the change (nominal
// + c), kChange the change c, kFraction the change over the nominal value.
struct FlightBound {
  const char* prefix;
  enum Kind { kValue, kChange, kFraction } kind;
  double lo, hi;
  const char* why;
};
const std::vector<FlightBound>& FlightBounds();
// Sets P->lo, P->hi and P->bound from the table (no row: unbounded).
void ApplyFlightBound(FlightHypothesis* P);

// What a family of hypotheses sees of the flight.
struct FlightContext {
  const CsvTable& log;             // state aligned onto the commands' time line
  const sim::PlantParams& plant;   // the plant under diagnosis
  const FlightReplay& replay;      // its replay of the log
};

using HypothesisFamily = std::function<bool(const FlightContext&, std::vector<FlightHypothesis>*, std::string*)>;

// Every family, in the order their hypotheses are offered to the engine.
const std::vector<HypothesisFamily>& FlightHypothesisFamilies();

// All hypotheses of the flight, each sensitivity through the replay's low-pass. Empty on error.
std::vector<FlightHypothesis> BuildFlightHypotheses(const FlightContext& ctx, std::string* error);

// The secant sensitivity of the replay to a change `step` applied by `apply`: (nominal residual -
// residual with the change) / step, i.e. what the change adds to the prediction (or takes from
// the measurement), already low-passed (a difference of two low-passed replays).
bool ReplaySecant(const FlightContext& ctx, const std::function<void(sim::PlantParams*, double)>& apply, double step,
                  Eigen::MatrixXd* S, std::string* error);

// Small shared helpers of the flight diagnosis.
extern const char* const kFlightAxis[6];  // Fx Fy Fz Tx Ty Tz
std::string FmtG(double v, const char* f = "%.4g");
Eigen::VectorXd ColOf(const std::vector<double>& v);
double RmsOf(const Eigen::VectorXd& v);

}  // namespace flt::diagnose
