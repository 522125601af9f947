#pragma once
// What the diagnosis works on: one model component and the rows that observe it. Generic: a
// table of named numeric columns (the model's inputs and any other logged channel), the
// measured response, and the model's prediction given as its terms, so that the engine can
// re-fit them and can express an extension in the same vocabulary. Nothing here knows the
// FLOAT column names; ident/diagnose/bench_adapter.h builds problems from a bench log.
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace flt::diagnose {

// A factor of a term: column `var` (index into Problem::names) to a power.
struct Factor {
  int var = 0;
  int pow = 1;
  bool operator==(const Factor& o) const { return var == o.var && pow == o.pow; }
};
// coef * prod(factors); no factor: the constant 1.
struct Term {
  std::vector<Factor> factors;  // sorted by var, one entry per variable
  double coef = 0;
};

struct Problem {
  std::string component;  // name used in messages and findings
  std::string unit;       // of the response
  std::vector<std::string> names;  // column names of x
  std::vector<std::string> units;  // per column ("" unknown)
  std::vector<std::string> words;  // per column: what it is, in plain words ("" = the name)
  Eigen::MatrixXd x;               // rows in measurement order (that order is data)
  Eigen::VectorXd y;               // measured response
  std::vector<Term> model;         // the model's terms with the file's coefficients
  // Terms the fit considered and pruned: part of the model's family. They enter every test's
  // base (so a hypothesis is not credited for standing in for one), and the extension
  // re-admits those that are significant once the findings are accounted for.
  std::vector<std::vector<Factor>> pruned;
  std::vector<int> inputs;         // columns the model is a function of
  std::vector<int> channels;       // other logged channels: conditions, candidate causes
  // Channel roles (roles.h): responses are outcomes of the commands; they are tested only as
  // the mechanism of a finding (mediators), never named as its cause. `undeclared` lists the
  // channels whose role the log did not declare: the engine tests whether the data show them
  // driven by the commands and the response (engine.h) and moves those to `responses`.
  std::vector<int> responses;
  std::vector<int> undeclared;
  // Inputs a supply can scale (actuator commands such as a throttle): the supply-scaling
  // hypothesis substitutes u -> u * c / c_ref in the model's own polynomial for these.
  std::vector<int> scalable;
  bool input_shape = true;         // offer higher-order and coupling hypotheses in the inputs
  // More columns of the control basis (engine.h), for a model whose family is not a plain
  // polynomial in `inputs` (the composed Fx: odd parts as sign * polynomial in |deflection|).
  std::vector<std::vector<Factor>> control_extra;
  int time = -1;                   // time channel (s), or -1; drift hypotheses use it
  int odd = -1;                    // model odd in this input: evaluated as sign(x)*P(|x|)
  std::vector<int> line;           // source line of each row (messages), may be empty
  double noise_sd = std::numeric_limits<double>::quiet_NaN();  // known sensor noise, if any
  // The base gets a constant when the model has no terms. Off for responses whose constant is
  // itself a physical hypothesis (a flight residual: a centre-of-mass torque, a mass error).
  bool intercept = true;
  // Rows where another log begins (sorted, > 0; empty: one log). Several logs of one rig are
  // diagnosed jointly: a log's first row has no previous setpoint (the command history starts
  // again there), and every log contributes rows to every held-out fold.
  std::vector<int> segment_starts;

  int index_of_name(const std::string& name) const;  // column index or -1
};

// Value of a product of factors in row r (odd symmetry applied by the caller).
double EvalFactors(const Problem& p, const std::vector<Factor>& f, int r);
// Column of a term over all rows, with the problem's odd symmetry (sign(x_odd) * P(|x_odd|)).
Eigen::VectorXd TermColumn(const Problem& p, const std::vector<Factor>& f);
// The model's prediction over all rows.
Eigen::VectorXd Prediction(const Problem& p);
std::string FormatFactors(const Problem& p, const std::vector<Factor>& f);
// Whether row r is the first row of a log (row 0, or one of segment_starts).
bool SegmentStart(const Problem& p, int r);

}  // namespace flt::diagnose
