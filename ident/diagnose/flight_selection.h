#pragma once
// Selection of flight findings: which hypotheses explain the residual, axis by axis, and which
// of them (and of which estimate) go into the extended plant.
//
// Per axis the bench diagnosis engine (engine.h) runs with the flight hypotheses as its
// dictionary, on the fitted rows; the accepted ones are sized jointly (on the replay for the
// nonlinear ones, flight_sizing.h), a size beyond what the cause can be excludes that cause and
// the axis is diagnosed again without it. The extended plant then takes each effect once, in
// order of precision, the estimate with the best six-axis replay, only where the replay over
// all six axes gets better.
#include <set>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_ambiguity.h"
#include "ident/diagnose/flight_hypotheses.h"

namespace flt::diagnose {

// The per-axis engine: appends findings and notes to d, fills fits (contributions, residuals).
bool DiagnoseAxes(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                  const std::set<std::string>& responses, const FlightDiagnoseOptions& opt, double kernel_sigma_rows,
                  FlightDiagnosis* d, AxisFits* fits, std::string* error);

// The extended plant (d->extended) from d->findings, with notes on what was (not) written.
bool ChooseExtension(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                     const AxisFits& fits, const FlightDiagnoseOptions& opt, FlightDiagnosis* d, std::string* error);

}  // namespace flt::diagnose
