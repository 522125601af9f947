#pragma once
// The dictionary of named physical hypotheses. Each hypothesis adds one column (a sum of
// terms over the problem's columns) with a label, a family and the channels it involves:
//   higher_order    a power of one input the model lacks (stall, saturation: theta1^3)
//   coupling        a product of inputs the model lacks (rotor wake on a surface: eta1*theta1^2)
//   aux_offset      a logged channel shifts the measurement (c * vbat)
//   aux_gain        a channel scales the predicted force (c * vbat * prediction: battery sag)
//   aux_interaction a channel changes the slope of one input (c * temp * eta1)
//   drift           time: linear drift, warm-up 1-exp(-t/tau), gain drift t * prediction
//   supply_scaling  a supply scales what an actuator does: the model's own polynomial with
//                   u -> u * c / c_ref (the rotor sees eta * vbat / v_ref, the form of ArduPilot's
//                   battery-voltage compensation). Linear in the refitted coefficients: every
//                   model term u^k * m becomes u^k * c^k * m (c_ref is absorbed into them); the
//                   substituted terms replace the model's terms in u (Hypothesis::replaces)
//   order           the command history of every input: the direction of approach (the sign of
//                   the last change of x, held while x stays: hysteresis, servo backlash) and the
//                   previous setpoint x_prev (memory)
//   custom          whatever a DictionaryExtension adds (DictionaryOptions::extensions)
// Every numeric channel of the problem is a candidate, so a new logged column needs no code.
// History and warm-up features are derived columns appended to the problem (named
// "dir_<x>", "prev_<x>", "warmup_<t>_<tau>s"); an extended model that uses one needs its value
// at run time like any auxiliary variable. For a model odd in an input, every added column
// contains that input so the extension keeps the symmetry.
// Hypotheses in channels other than the model's inputs are tested against a "control" basis
// (all input monomials up to a degree): a channel that is itself a function of the inputs
// (bench-supply voltage sagging with load) then gets no credit for the model's own misfit.
#include <functional>
#include <string>
#include <vector>

#include "ident/diagnose/problem.h"

namespace flt::diagnose {

enum class Family { kHigherOrder, kCoupling, kAuxOffset, kAuxGain, kAuxInteraction, kDrift, kOrder, kCustom, kSupply };
const char* FamilyName(Family f);

struct Hypothesis {
  std::string id;      // unique and stable, e.g. "gain:vbat"
  Family family = Family::kHigherOrder;
  std::string cause;   // plain words
  std::string form;    // formula in words/monomials, e.g. "c * vbat * prediction"
  std::vector<int> vars;   // columns involved (derived columns name their source here)
  std::vector<Term> terms; // the added column = sum of coef * factors (coef: fixed multiplier)
  // More than one added column, each with a free coefficient (supply_scaling); when set,
  // `terms` is unused. `replaces`: indices into Problem::model of the terms they replace.
  std::vector<std::vector<Factor>> columns;
  std::vector<int> replaces;
  bool needs_control = false;
  // Involves a response channel: tested as the mechanism of a finding, never accepted as one.
  bool mediator = false;
};

struct DerivedColumn {
  std::string name, unit, definition;
  int source = -1;
};

// A user extension of the dictionary: may append derived columns to the problem (recording
// them in `derived`) and hypotheses over any column.
using DictionaryExtension = std::function<void(Problem*, std::vector<Hypothesis>*, std::vector<DerivedColumn>*)>;

struct DictionaryOptions {
  int input_degree = 3;  // highest degree of input monomials offered
  std::vector<double> warmup_fractions = {0.1, 0.25, 0.5};  // tau as a share of the log's duration
  bool order = true;     // offer command-history hypotheses
  std::vector<DictionaryExtension> extensions;  // run after the built-in families
};

// Appends the derived columns to *p (rows keep their order) and returns the hypotheses.
std::vector<Hypothesis> BuildDictionary(Problem* p, const DictionaryOptions& opt, std::vector<DerivedColumn>* derived);

// Input monomials (factors) of degree 1..max_degree over `inputs` (odd: must contain `odd`).
std::vector<std::vector<Factor>> InputMonomials(const std::vector<int>& inputs, int max_degree, int odd);

}  // namespace flt::diagnose
