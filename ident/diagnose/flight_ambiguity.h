#pragma once
// Ambiguity of flight findings and the experiments that separate them.
//
// The engine weighs a finding's alternatives on its own axis; a cause is one plant parameter
// and acts on all six axes at once, so ResolveAcrossAxes rules out an alternative that leaves an
// error worth a finding on some axis where another candidate does not. What survives stays
// ambiguous, with the manoeuvre (Manoeuvre) that would tell the candidates apart.
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_hypotheses.h"

namespace flt::diagnose {

// The manoeuvre that separates hypotheses a and b (ids), in plain words.
std::string Manoeuvre(const std::string& a, const std::string& b);

// The effect a hypothesis belongs to: the ground-effect shapes of one rotor are one effect (seen
// on several axes, or in other shapes); every other hypothesis is its own effect.
std::string EffectGroup(const std::string& id);

// Per axis, on the fitted rows: each finding's fitted part and the residual after the findings.
struct AxisFits {
  std::map<std::string, Eigen::VectorXd> contrib[6];
  Eigen::VectorXd resid_after[6];
};

// Across the axes: each ambiguous finding's candidates (its parameter and its alternatives) get
// one size fitted to every axis (weights: the smallest effect worth a finding per axis); a
// candidate is ruled out when on some axis it leaves an error worth a finding that another
// candidate does not leave (and never the reverse). Rewrites the findings and adds notes.
void ResolveAcrossAxes(const std::vector<FlightHypothesis>& ps, const std::vector<int>& train, const AxisFits& fits,
                       const FlightDiagnoseOptions& opt, double kernel_sigma_rows, FlightDiagnosis* d);

}  // namespace flt::diagnose
