#pragma once
// The model validation report (`float-ident report model.json data.csv -o report.html`): one
// self-contained HTML page a user looks at to accept or reject a model.
//   1 summary table: component, terms kept/total, R^2, CV R^2, RMSE and n from the fit, the
//     same figures recomputed on this log, and the warnings
//   2 measured against predicted per component with the identity line and R^2 (paper Fig. R2)
//   3 residual histograms (with the normal density of the same RMSE)
//   4 residual against every input and auxiliary channel and against row order, with a
//     binned-mean trend line (a trend is what a missing term looks like)
//   5 kept terms with coefficients, standard errors and t, and the pruned terms
//   6 the attainable wrench over the fitted input box (envelope.h)
//   7 with findings (diagnose): cause, variables, terms, held-out gain, and the evidence plot:
//     residual against the named variable before and after the extension. "After" comes from
//     the findings file's "evidence" when present, else from refitting the component's kept
//     terms plus the finding's terms on this log (in-sample, and said so)
//   8 provenance of the model, the log and the report
#include <string>
#include <vector>

#include "ident/report/envelope.h"
#include "ident/report/findings.h"
#include "ident/report/gnuplot.h"
#include "ident/report/model_samples.h"
#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"

namespace flt::report {

struct ModelReportOptions {
  GnuplotOptions gnuplot;
  EnvelopeOptions envelope;
  std::string model_path, data_path, findings_path;  // as given, for the provenance
  std::string model_sha256, data_sha256;
  double r2_accept = 0.93;  // the paper's acceptance figure
};

struct ModelReportSummary {
  int figures = 0;
  SampleSet samples;
  WrenchEnvelope envelope;
  std::vector<std::string> notes;
};

// extras (the findings file's designed experiment and joint verdicts): shown after the findings.
bool BuildModelReport(const ModelFile& model, const CsvTable& log, const std::vector<Finding>* findings,
                      const ModelReportOptions& opt, std::string* html, ModelReportSummary* summary,
                      std::string* error, const FindingsExtras* extras = nullptr);

// Residuals of `s` after refitting its model terms plus `extra_terms` (monomials over the
// sample's variables) by least squares on the samples. False when a term cannot be evaluated.
bool RefitResiduals(const ComponentSamples& s, const std::vector<std::string>& model_terms,
                    const std::vector<std::string>& extra_terms, std::vector<double>* residuals, std::string* error);

}  // namespace flt::report
