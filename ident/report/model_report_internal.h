#pragma once
// Pieces shared by the files of the model report (not an interface for other code).
#include <string>
#include <vector>

#include "ident/report/findings.h"
#include "ident/report/html.h"
#include "ident/report/model_samples.h"
#include "runtime/model/model_file.h"

namespace flt::report::internal {

std::string WithUnit(const std::string& what, const std::string& unit);  // "Fz [N]"
std::string VarUnit(const ModelFile& model, const std::string& name);
std::vector<std::string> ModelTerms(const ModelFile& model, const ComponentInfo& c);  // kept monomials

}  // namespace flt::report::internal

namespace flt::report {

// Section 7 of the model report (findings_section.cc).
void AddFindingsSection(const ModelFile& model, const SampleSet& set, const std::vector<Finding>& findings,
                        HtmlPage* page);
// The designed experiment (its alternatives' predictions on the plan) and a joint run's
// verdicts, from the findings file; nothing where the file has neither.
void AddExperimentSection(const FindingsExtras& extras, HtmlPage* page);

}  // namespace flt::report
