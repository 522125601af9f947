#pragma once
// The noise floor of a flight's wrench comparison, and what no hypothesis explains.
//
// Noise: the measured wrench differentiates the logged velocities and rates, so an estimator's
// white noise on them is differenced white noise, whose spectrum rises with frequency. The part
// of the unfiltered residual above the low-pass band is nearly all that noise (model errors live
// below it); its variance there, scaled by the ratio of the low-pass's and the high-pass's gains
// for differenced white noise, is the noise left after the low-pass: the floor a model cannot
// go below. The same kernel says how many rows make one effectively independent sample of a
// sum of squared noise (the sum over lags of the squared autocorrelation).
//
// Unexplained: after the named causes, an axis whose held-out residual stands above its noise
// floor, by more than the noise's own sampling can give and by half the smallest effect worth a
// finding, is reported with its size against the floor, when in the flight it is largest and
// what it correlates with; it is never forced onto a named cause.
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/diagnose/flight_sizing.h"

namespace flt::diagnose {

// rows->noise (per axis) and rows->dof_rows, from the flight's unfiltered replay residual.
bool EstimateNoiseFloor(const FlightContext& ctx, const std::vector<int>& used, FlightRows* rows, std::string* error);

// d->unexplained from the residual after the named causes (fit.e).
void FindUnexplained(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                     const CauseFit& fit, FlightDiagnosis* d);

}  // namespace flt::diagnose
