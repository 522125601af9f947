#pragma once
// Ambiguity of flight findings and the experiments that separate them.
//
// A cause is one plant parameter and acts on all six axes at once: a hypothesis that predicts an
// error on an axis where the residual has none is ruled out (RuledOutByAxis), and one that
// explains the flight as well as the chosen cause (AsGood) makes the finding ambiguous, with the
// manoeuvre (Manoeuvre) that would tell them apart.
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/diagnose/flight_sizing.h"

namespace flt::diagnose {

// The manoeuvre that separates hypotheses a and b (ids), in plain words.
std::string Manoeuvre(const std::string& a, const std::string& b);

// The effect a hypothesis belongs to: the ground-effect shapes of one rotor are one effect (seen
// on several axes, or in other shapes); every other hypothesis is its own effect.
std::string EffectGroup(const std::string& id);

// A cause acts on all six axes with one size. Sized on its strongest axis alone (the linear
// fit on the fitted rows, weights 1 / scale^2), a hypothesis that then predicts on another axis
// an error worth a finding that the residual there does not have is not the cause: the note
// (returned; empty when it stands) names the axis that rules it out.
// S: the sensitivity to judge it by (P.S, or the secant over a large change for a nonlinear one).
std::string RuledOutByAxis(const FlightHypothesis& P, const Eigen::MatrixXd& S, const Eigen::MatrixXd& residual, const FlightRows& rows);

// Whether `alt` (the chosen fit with an alternative in place of a cause) explains the flight as
// well as `chosen`: the held-out log-likelihood within log_ratio (delta_loglik: chosen minus
// alt, in effectively independent samples, with alt's extra parsimony price), or residuals (over
// the fitted and held-out rows) that differ by less than the smallest effect worth a finding on
// every axis.
bool AsGood(const CauseFit& chosen, const CauseFit& alt, const FlightRows& rows, double log_ratio, double price,
            double* delta_loglik);

// The finding a hypothesis makes on one axis, its size and standard error: the fields it
// carries from the hypothesis (the engine's part is the caller's).
FlightFinding FindingOf(const FlightHypothesis& P, const char* axis, double value, double se);

}  // namespace flt::diagnose
