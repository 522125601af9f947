#pragma once
// Diagnosis of one model component: where the model errs, which named hypothesis explains
// it, and what that is worth on data not used to fit.
//
// Residual analysis: r = y - prediction; bias and RMSE; mean residual in quantile bins of
// every input and channel, and in blocks of the row order (time); lag-1 autocorrelation and
// the Durbin-Watson statistic in row order (are the residuals white?); the noise floor from
// repeated setpoints (rows with identical inputs), when the log has them.
//
// Selection (greedy, with a guarantee): the model's own terms are re-fitted (base). Each round
// tests every hypothesis of the dictionary against base + accepted findings (channel, time and
// order hypotheses also against the input control basis, see dictionary.h) with a nested
// F-test. The best one is accepted only if
//   p < alpha / m               Bonferroni over the m hypotheses of the dictionary: when the
//                               model is right and the noise white, P(any finding) <= alpha
//   effect >= min_effect*noise  RMS of its fitted contribution, against the noise floor
//   held-out gain               the RMSE on K time-blocked folds (contiguous in row order,
//                               each predicted from the others) decreases by min_heldout_gain
// After each acceptance every earlier finding is re-tested given the others and dropped if
// no longer significant. Ambiguity: a hypothesis in other channels whose fit is about as
// good (log-likelihood within ambiguity_log_ratio, or, with min_effect_abs set, fitted values
// that differ by less than min_effect_abs RMS) is reported with the finding, the finding is
// marked ambiguous, and the experiment that would separate them is stated.
#include <string>
#include <vector>

#include "ident/diagnose/dictionary.h"
#include "ident/diagnose/problem.h"

namespace flt::diagnose {

struct Options {
  double alpha = 0.01;
  bool bonferroni = true;          // false: alpha per test (only for baselines; no guarantee)
  int folds = 5;
  double min_effect = 0.2;         // effect RMS / noise
  double min_effect_abs = 0;       // and at least this, in the response's unit (what matters physically)
  double min_heldout_gain = 0.01;  // relative held-out RMSE decrease
  int max_findings = 4;
  int control_degree = 3;
  double ambiguity_log_ratio = 3.0;  // ln-likelihood units (an evidence ratio of e^3 ~ 20)
  double role_r2 = 0.95;     // role test of undeclared channels (see above)
  double role_ratio = 0.25;
  int bins = 5;
  // How the held-out folds are cut. false: K contiguous ranges of the row order (time-blocked).
  // true: runs of rows as long as the residual stays correlated (the residual of the model's
  // family and the input control basis; 1 row for independent rows) dealt to the K folds in
  // turn. A table of steady averages of a sweep is ordered by its command: contiguous folds
  // would make every held-out fold an extrapolation in the command (the top steps, where a
  // supply sags, predicted from steps where it did not), not a prediction of rows not fitted.
  bool heldout_blocks_by_correlation = false;
  DictionaryOptions dictionary;
};

struct ResidualBin {
  double lo = 0, hi = 0;
  int n = 0;
  double mean = 0, se = 0;
};
struct ResidualReport {
  int n = 0;
  double bias = 0, rmse = 0, r2 = 0;
  double noise_floor = 0;          // NaN: not available
  int noise_dof = 0;               // degrees of freedom of the repeated-setpoint estimate
  std::string noise_source;
  double lag1 = 0, lag1_p = 1, durbin_watson = 2;
  std::vector<std::pair<std::string, std::vector<ResidualBin>>> bins;  // by column; "row order" too
  std::vector<std::string> notes;  // bins whose mean is significantly nonzero, etc.
};

struct Alternative {
  std::string id, cause, form;
  std::vector<std::string> variables;
  Family family = Family::kHigherOrder;
  double p_value = 1, delta_loglik = 0, correlation = 0;  // vs the chosen finding
};

struct FormScore {
  std::string id, form;
  Family family = Family::kAuxOffset;
  double p_value = 1, heldout_rmse = 0;
};

struct RoleCheck {
  std::string name;
  std::string declared;  // "condition", "response" or "undeclared"
  std::string role;      // the role used: declared, else the test's verdict
  double r2_drive = 0, r2_time = 0;  // interleaved 5-fold R^2 (NaN: not computed)
  std::string verdict;   // plain words
};

struct Finding {
  Hypothesis hypothesis;
  std::vector<std::string> variables;  // names of the columns involved
  double f_stat = 0, p_value = 1, threshold = 0;
  int hypotheses_tested = 0;
  double effect_rms = 0, noise = 0;
  double coef = 0;  // of the added column, in the final joint fit (the first, for several)
  std::vector<double> coefs;  // of every added column
  // The response through which the condition acts, when one explains the residual too.
  std::string mechanism;
  std::vector<std::string> mechanism_variables;
  double mechanism_p = 1, mechanism_partial_r = 0;
  std::vector<FormScore> forms;  // every form of this cause, held out (the winner first)
  double rmse_before = 0, rmse_after = 0, r2_before = 0, r2_after = 0;  // held out
  bool ambiguous = false;
  std::vector<Alternative> alternatives;
  std::string experiment;
  // Residuals against the finding's main variable, before and after adding it (per row).
  std::string evidence_variable;
  std::vector<double> evidence_x, evidence_before, evidence_after;
};

struct Diagnosis {
  std::string component;
  ResidualReport residuals;
  std::vector<Finding> findings;
  std::vector<std::string> notes;
  std::vector<DerivedColumn> derived;
  std::vector<RoleCheck> role_checks;  // every channel of the problem
  std::vector<std::string> mediators;  // significant response explanations when no condition was found
  Problem problem;  // with the derived columns appended
  // Final joint fit (all rows): base terms' coefficients and the findings' coefficients.
  std::vector<Term> refit_model;
  std::vector<std::string> readmitted;  // pruned terms put back into the extension
  double rmse_fit = 0, r2_fit = 0;
  double heldout_rmse_model = 0, heldout_rmse_extended = 0;  // model re-fit vs model + findings
  int heldout_block_rows = 0;  // rows per run dealt to the folds (0: contiguous folds)
};

bool Diagnose(const Problem& problem, const Options& opt, Diagnosis* out, std::string* error);

}  // namespace flt::diagnose
