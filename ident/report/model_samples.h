#pragma once
// What a model predicts for the rows of a bench log, per component, with the values of every
// input and auxiliary channel at those rows: the material of the report's figures.
//   Fz, Tz, Fy, Tx, Ty, Fx (direct fits)   rows where that column is measured
//   Fx_upper, Fx_lower                     the differential split of the log's Fx rows
//                                          (ident/split.h, as `float-ident fit` does it);
//                                          theta1 is then the magnitude |d| of the pair
//   "Fx (composed)"                        the full wrench model's Fx = Fx_upper + Fx_lower
//                                          against every measured Fx row (also unpaired ones)
// A model that uses auxiliary variables is evaluated with the log's columns of those names
// (for split pairs: the mean of the two rows); a missing one is an error.
#include <string>
#include <vector>

#include "ident/split.h"
#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"

namespace flt::report {

struct ComponentSamples {
  std::string name;  // component ("Fz", "Fx_upper", "Fx (composed)")
  std::string unit;
  std::string source;  // where the samples come from, in words
  std::vector<double> measured, predicted;
  std::vector<double> order;              // log row index (split pairs: the + row)
  std::string odd_in;                     // the model component is odd in this variable ("" none)
  std::vector<std::string> var_names;     // inputs present, then auxiliary channels
  std::vector<std::vector<double>> vars;  // [variable][sample]

  size_t n() const { return measured.size(); }
  double residual(size_t i) const { return measured[i] - predicted[i]; }
  std::vector<double> residuals() const;
  const std::vector<double>* var(const std::string& name) const;  // nullptr if absent
  double r2() const;                                              // 1 - RSS/TSS on these samples
  double rmse() const;
};

struct SampleSet {
  std::vector<ComponentSamples> components;
  std::vector<std::string> notes;  // components the log cannot check, split statistics, ...
  bool split = false;              // the log's Fx rows were split into upper and lower
  std::vector<LowerSymmetry> lower_symmetry;  // F_lower(-theta2) vs -F_lower(theta2) (ident/split.h)
  double sym_rms = 0, sym_max = 0;
  double estimate_sd = 0;  // spread of one lower-force estimate of a setting (SplitResult::odd_rms)
};

bool ComputeSamples(const ModelFile& model, const CsvTable& log, SampleSet* out, std::string* error);

// Evaluates a monomial text ("eta1*theta1^2") for the samples of `s`; variables by
// s.var_names, and as the runtime evaluates a term of a component odd in s.odd_in (TermValue:
// sign(d) * P(|d|)). Returns false when it names an unknown variable or cannot be parsed.
bool MonomialColumn(const std::string& monomial, const ComponentSamples& s, std::vector<double>* values,
                    std::string* error);

}  // namespace flt::report
