#include "ident/diagnose/flight_ambiguity.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "ident/diagnose/flight_sizing.h"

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
  if (has("mass_kg") && has("rotor_gain:both"))
    return "no flight manoeuvre separates them: the force the vehicle needs scales with its mass as its thrust with a "
           "gain of both rotors, in every manoeuvre and on every axis; weigh the vehicle (the gain is then what remains)";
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

void ResolveAcrossAxes(const std::vector<FlightHypothesis>& ps, const std::vector<int>& train, const AxisFits& fits,
                       const FlightDiagnoseOptions& opt, double kernel_sigma_rows, FlightDiagnosis* d) {
  const int nt = static_cast<int>(train.size());
  auto find = [&](const std::string& id) -> const FlightHypothesis* {
    for (const FlightHypothesis& P : ps)
      if (P.id == id) return &P;
    return nullptr;
  };
  const char* const* axes = kFlightAxis;
  for (FlightFinding& ff : d->findings) {
    if (!ff.engine.ambiguous) continue;
    std::vector<const FlightHypothesis*> cand = {find(ff.param)};
    for (const auto& al : ff.engine.alternatives) cand.push_back(find(al.id));
    if (std::find(cand.begin(), cand.end(), nullptr) != cand.end()) continue;
    std::set<std::string> ids;  // by effect: a ground-effect shape found on another axis is the same effect
    for (const FlightHypothesis* P : cand) ids.insert(EffectGroup(P->id));
    double w[6];
    Eigen::VectorXd y[6];
    for (int a = 0; a < 6; ++a) {
      w[a] = a < 3 ? opt.min_force_n : opt.min_torque_nm;
      y[a] = fits.resid_after[a];
      for (const auto& [id, v] : fits.contrib[a])
        if (ids.count(EffectGroup(id))) y[a] += v;
    }
    const int m = static_cast<int>(cand.size());
    std::vector<std::array<double, 6>> misfit(m);
    std::vector<double> size(m);
    for (int c = 0; c < m; ++c) {
      double num = 0, den = 0;
      Eigen::VectorXd S[6];
      for (int a = 0; a < 6; ++a) {
        S[a].resize(nt);
        for (int i = 0; i < nt; ++i) S[a][i] = cand[c]->S(train[i], a);
        num += S[a].dot(y[a]) / (w[a] * w[a]);
        den += S[a].squaredNorm() / (w[a] * w[a]);
      }
      size[c] = den > 0 ? num / den : 0.0;
      for (int a = 0; a < 6; ++a) misfit[c][a] = std::sqrt((y[a] - size[c] * S[a]).squaredNorm() / std::max(nt, 1));
    }
    std::vector<bool> out(m, false);
    std::vector<std::string> why(m);
    for (int c = 0; c < m; ++c)
      for (int o = 0; o < m && !out[c]; ++o) {
        if (o == c) continue;
        bool worse = false, better = false;
        int at = -1;
        for (int a = 0; a < 6; ++a) {
          if (misfit[c][a] - misfit[o][a] >= w[a]) worse = true, at = a;
          if (misfit[o][a] - misfit[c][a] >= w[a]) better = true;
        }
        if (worse && !better) {
          out[c] = true;
          why[c] = cand[c]->id + " leaves " + FmtG(misfit[c][at]) + (at < 3 ? " N" : " N*m") + " RMS on " + axes[at] +
                   " where " + cand[o]->id + " leaves " + FmtG(misfit[o][at]);
        }
      }
    int survivors = 0, first = -1;
    for (int c = 0; c < m; ++c)
      if (!out[c]) survivors += 1, first = first < 0 ? c : first;
    if (survivors == 0 || survivors == m) continue;
    std::string note = ff.axis + ": " + ff.param + " is ambiguous on " + ff.axis + " alone; across the axes:";
    for (int c = 0; c < m; ++c)
      if (out[c]) note += " " + why[c] + ";";
    if (out[0]) {  // the engine's choice is ruled out: the finding is the survivor
      const FlightHypothesis& P = *cand[first];
      ff.param = P.id;
      ff.plant_keys = P.keys;
      ff.cause = P.cause;
      ff.law = P.law;
      ff.unit = P.unit;
      // Its size on this axis, with the other findings' parts removed; the standard error scaled
      // from the engine's by the ratio of the columns' norms (same residual, same rows).
      const int a = static_cast<int>(std::find_if(axes, axes + 6, [&](const char* s) { return ff.axis == s; }) - axes);
      Eigen::VectorXd S(nt);
      for (int i = 0; i < nt; ++i) S[i] = P.S(train[i], a);
      const double sn = S.squaredNorm();
      const double v = sn > 0 ? S.dot(y[a]) / sn : 0.0;
      const Eigen::VectorXd e = y[a] - v * S;
      ff.se = sn > 0 ? std::sqrt(std::max(HacCovariance(S, e, kernel_sigma_rows)(0, 0), 0.0)) : 0.0;
      ff.value = v;
      note += " the finding is " + P.id;
    }
    d->notes.push_back(note);
    std::vector<Alternative> keep;
    for (int c = 1; c < m; ++c)
      if (!out[c]) keep.push_back(ff.engine.alternatives[c - 1]);
    if (out[0]) {  // the former choice is no alternative; the survivors other than the new choice are
      keep.clear();
      for (int c = 1; c < m; ++c)
        if (!out[c] && c != first) keep.push_back(ff.engine.alternatives[c - 1]);
    }
    ff.engine.alternatives = keep;
    ff.engine.ambiguous = !keep.empty();
    ff.experiment = keep.empty() ? std::string() : Manoeuvre(ff.param, keep.front().id);
  }
}

}  // namespace flt::diagnose
