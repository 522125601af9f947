#include "ident/diagnose/flight_ambiguity.h"

#include <algorithm>
#include <cmath>

namespace flt::diagnose {

std::string Manoeuvre(const std::string& a, const std::string& b) {
  auto has = [&](const char* k) { return a.find(k) != std::string::npos || b.find(k) != std::string::npos; };
  if (has("ground_effect") && a.find("ground_effect") != std::string::npos && b.find("ground_effect") != std::string::npos)
    return "both rotors reach the surface together in this flight; fly over the obstacle at two or more heights (and "
           "with only the lower rotor over its edge) so that the rotors' heights over the surface change separately";
  if (has("ground_effect") && has("rotor_gain"))
    return "at one height over a surface a rotor's thrust gain and its ground effect scale its thrust alike: change the "
           "height, e.g. steps between 1.5 and 4 rotor radii over the floor (float-sim scenario ground-steps) or the same "
           "manoeuvre away from any surface and over it (the gain stays, the ground effect changes with h/R)";
  if (has("mass_kg") && (has("rotor_gain:both") || has("rotor_gain:all")))
    return "no translation separates them: the force the vehicle needs scales with its mass as its thrust with a gain of "
           "every rotor, on every force axis; only the rotors' reaction torque does, where it scales with their thrust (air "
           "density, an ESC's calibration, not a changed propeller): yaw steps (Tz); or weigh the vehicle (the gain is then "
           "what remains)";
  if (has("mass_kg") && has("rotor_gain"))
    return "the force the vehicle needs scales with its mass as its thrust with a rotor's gain, in every manoeuvre; one "
           "rotor's gain also changes the yaw torque (Tz): fly long enough for Tz to show it (yaw steps)";
  if (has("drag") && has("condition:t"))
    return "fly the same path at two speeds, in both directions, early and late in the flight";
  if (has("cg_offset") && has("drag"))
    return "hover still (no airspeed) and then fly at constant speed along the axis";
  if (has("motor_tau_s") && a.find("motor_tau_s") != std::string::npos && b.find("motor_tau_s") != std::string::npos)
    return "climb and descent steps change both rotors' thrust together: a yaw step changes them apart (Tz), which tells "
           "one motor's lag from the other's";
  if (has("tau"))
    return "command steps of the actuator in question at hover (a lag shows in the response to fast commands only)";
  return "fly a manoeuvre in which " + a + " and " + b + " change independently";
}

std::string EffectGroup(const std::string& id) {
  return id.rfind("ground_effect:", 0) == 0 ? id.substr(0, id.rfind(':')) : id;
}

std::string RuledOutByAxis(const FlightHypothesis& P, const Eigen::MatrixXd& S, const Eigen::MatrixXd& residual, const FlightRows& rows) {
  const int nt = static_cast<int>(rows.train.size());
  if (nt == 0) return "";
  double sy[6] = {}, ss[6] = {}, yy[6] = {};
  for (int k : rows.train)
    for (int a = 0; a < 6; ++a) {
      sy[a] += S(k, a) * residual(k, a);
      ss[a] += S(k, a) * S(k, a);
      yy[a] += residual(k, a) * residual(k, a);
    }
  int best = -1;
  double gain = 0;
  for (int a = 0; a < 6; ++a) {
    if (!(ss[a] > 0)) continue;
    const double g = sy[a] * sy[a] / ss[a] / (rows.scale[a] * rows.scale[a]);
    if (g > gain) gain = g, best = a;
  }
  if (best < 0) return "";
  const double c = sy[best] / ss[best];
  for (int b = 0; b < 6; ++b) {
    if (b == best) continue;
    const double before = std::sqrt(yy[b] / nt);
    const double after = std::sqrt(std::max(yy[b] - 2 * c * sy[b] + c * c * ss[b], 0.0) / nt);
    if (after - before < rows.floor[b]) continue;
    const char* u = b < 3 ? " N" : " N*m";
    return P.id + " fitted on " + kFlightAxis[best] + " (c = " + FmtG(c) + " " + P.unit + ") predicts " +
           FmtG(std::sqrt(c * c * ss[b] / nt)) + u + " RMS on " + kFlightAxis[b] + ", where the residual is " + FmtG(before) + u +
           ": not this cause (" + kFlightAxis[b] + " rules it out)";
  }
  return "";
}

bool AsGood(const CauseFit& chosen, const CauseFit& alt, const FlightRows& rows, double log_ratio, double price,
            double* delta_loglik) {
  *delta_loglik = 0.5 * ((alt.q_held - chosen.q_held) / rows.dof_rows + price);
  if (*delta_loglik < log_ratio) return true;
  for (int a = 0; a < 6; ++a) {
    double s = 0;
    int m = 0;
    for (const std::vector<int>* rs : {&rows.train, &rows.held})
      for (int k : *rs) s += std::pow(alt.e(k, a) - chosen.e(k, a), 2), ++m;
    if (m && std::sqrt(s / m) >= rows.floor[a]) return false;
  }
  return true;
}

FlightFinding FindingOf(const FlightHypothesis& P, const char* axis, double value, double se) {
  FlightFinding ff;
  ff.axis = axis;
  ff.param = P.id;
  ff.plant_keys = P.keys;
  ff.cause = P.cause;
  ff.law = P.law;
  ff.unit = P.unit;
  ff.value = value;
  ff.se = se;
  return ff;
}

}  // namespace flt::diagnose
