#pragma once
// Selection of flight findings: which hypotheses explain the residual, axis by axis, and which
// of them (and of which estimate) go into the extended plant.
//
// The candidates come from the screen (flight_screen.h); the selection is by the replay over all
// six axes.
#include <set>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_ambiguity.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/diagnose/flight_sizing.h"

namespace flt::diagnose {

// Selection by the replay: each candidate sized alone on the replay over the six axes (ruled out
// when an axis rules it out or its size sits at its physical bound); the best on the held-out
// blocks named when it beats the nominal plant by more than the noise can give (evidence in
// effectively independent samples: the weighted sum of squares over dof_rows) and by an effect
// worth a finding; up to four more causes, each only where the combination, sized together,
// beats the chosen ones in the same way (the additions tried in the order of what each explains
// of the chosen causes' residual). Writes d->findings (one per axis the cause shows on), alternatives
// as good as a cause (ambiguous), d->extended, and notes; `chosen` is the final fit.
bool SelectCauses(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                  const std::vector<int>& candidates, const FlightDiagnoseOptions& opt, FlightDiagnosis* d, CauseFit* chosen,
                  std::string* error);

}  // namespace flt::diagnose
