#pragma once
// The flight-diagnosis report (float-ident diagnose-flight --report): one self-contained HTML
// page with the findings (cause, law, size, plant keys, held-out gain), the residual wrench per
// axis against time before and after the extension, the residual against each finding's named
// variable before and after, the L1 sigma next to the measured disturbance, and the measured
// against the simulated traces (nominal and extended plant) when the scenario was flown again;
// with an experiment designed (--experiment) the candidates and the alternatives' predictions
// on it; a joint diagnosis names each flight's place in the joined time line.
#include <string>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_again.h"
#include "ident/diagnose/flight_experiment.h"
#include "ident/report/gnuplot.h"

namespace flt::report {

bool FlightDiagnosisReport(const diagnose::FlightDiagnosis& d, const diagnose::FlownAgain* again,
                           const std::string& log_path, const GnuplotOptions& opt, std::string* html, std::string* error,
                           const diagnose::FlightExperiment* experiment = nullptr);

}  // namespace flt::report
