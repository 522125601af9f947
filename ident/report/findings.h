#pragma once
// The findings of `float-ident diagnose --json` (DESIGN.md, "diagnose"): an object with
// "findings", an array; each finding has "component", "cause", "variables", "terms" and
// "heldout" {"rmse_before", "rmse_after", "r2_before", "r2_after"}. Every field is optional
// here (a report shows what the file has); unknown fields are kept in `raw` and listed.
// Evidence, when the file carries it (optional, read if present):
//   "evidence": {"variable": "vbat", "x": [...], "before": [...], "after": [...]}
// with the residuals before and after the extension against that variable. Without it the
// report computes the evidence itself (see model_report.h).
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace flt::report {

struct Finding {
  std::string component, cause;
  std::vector<std::string> variables, terms;
  double rmse_before = std::numeric_limits<double>::quiet_NaN();
  double rmse_after = std::numeric_limits<double>::quiet_NaN();
  double r2_before = std::numeric_limits<double>::quiet_NaN();
  double r2_after = std::numeric_limits<double>::quiet_NaN();
  std::string evidence_variable;
  std::vector<double> evidence_x, evidence_before, evidence_after;
  nlohmann::json raw;
};

// What the file says beyond the findings: the designed experiment ("experiment_design", with
// its "predictions" on the plan's rows) and a joint run's verdicts ("resolutions"); null where absent.
struct FindingsExtras {
  nlohmann::json experiment_design, resolutions;
};

bool ParseFindings(const std::string& text, const std::string& source, std::vector<Finding>* out, std::string* error,
                   FindingsExtras* extras = nullptr);
bool LoadFindings(const std::string& path, std::vector<Finding>* out, std::string* error, FindingsExtras* extras = nullptr);

}  // namespace flt::report
