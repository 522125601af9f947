#pragma once
// The screen of diagnose-flight: which hypotheses are worth sizing on the replay. Per axis the
// bench diagnosis engine (engine.h) runs with the flight hypotheses as its dictionary on the
// fitted rows (its findings and their alternatives), and the hypotheses of the largest weighted
// six-axis linear gain join them. The selection itself is flight_selection.h.
#include <set>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/diagnose/flight_sizing.h"

namespace flt::diagnose {

// The per-axis engine as a screen: its findings (with their alternatives) per axis, and notes.
bool DiagnoseAxes(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                  const std::set<std::string>& responses, const FlightDiagnoseOptions& opt, double kernel_sigma_rows,
                  std::vector<FlightFinding>* screened, std::vector<std::string>* notes, std::string* error);

// The candidates: the engine's findings and their alternatives, the `top` hypotheses of the
// largest weighted six-axis linear gain on the fitted rows, and the two of the largest gain on
// each axis alone; never a condition without a plant key.
std::vector<int> ScreenCandidates(const std::vector<FlightHypothesis>& ps, const FlightRows& rows, const Eigen::MatrixXd& residual,
                                  const std::vector<FlightFinding>& screened, int top);

}  // namespace flt::diagnose
