#pragma once
// Selection of flight findings: which hypotheses explain the residual, axis by axis, and which
// of them (and of which estimate) go into the extended plant.
//
// A screen: per axis the bench diagnosis engine (engine.h) runs with the flight hypotheses as its
// dictionary, on the fitted rows, and with the hypotheses of the largest six-axis gain gives the
// candidates. The selection itself is by the replay over all six axes (SelectCauses).
#include <set>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_ambiguity.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/diagnose/flight_sizing.h"

namespace flt::diagnose {

// The per-axis engine as a screen: its findings (with their alternatives) per axis, and notes.
bool DiagnoseAxes(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                  const std::set<std::string>& responses, const FlightDiagnoseOptions& opt, double kernel_sigma_rows,
                  std::vector<FlightFinding>* screened, std::vector<std::string>* notes, std::string* error);

// The candidates: the engine's findings and their alternatives, and the `top` hypotheses of the
// largest weighted six-axis linear gain on the fitted rows; never a condition without a plant key.
std::vector<int> ScreenCandidates(const std::vector<FlightHypothesis>& ps, const FlightRows& rows, const Eigen::MatrixXd& residual,
                                  const std::vector<FlightFinding>& screened, int top);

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
