#pragma once
// The bench experiment that settles an ambiguous finding (`float-ident diagnose ... --experiment
// plan.csv`), and the joint diagnosis' verdict on it (several logs).
//
// The ambiguity (the only one the bench diagnosis reports between a history and a shape cause):
// servo backlash on an odd surface input x (theta1: the side each deflection was reached from)
// against a stall-like change of shape in x through the differential split. It is there when
//   (a) the raw Fx rows show a history effect in x and the split a shape term in x (the note of
//       bench_adapter.cc, "may be one effect"), or
//   (b) the split shows a shape term in x and the log reaches every +d from below and every -d
//       from above (the direction of approach is the sign of the command on every row with
//       x != 0): backlash then looks through the split exactly like a change of shape.
// The alternatives' predictions on the raw lateral rows (Fx = Fx_upper + Fx_lower):
//   shape     S = the split's shape findings with their fitted coefficients, plus, for a raw
//               history finding of size c, c * sign(x) (what a one-sided plan shows of it);
//   backlash  H = b * B with B = -dir_x * dFx_upper/dx (the model's own slope: the surface rests
//               b degrees behind the command, against its last move), b fitted so that H
//               explains S on the diagnosed log as well as it can (both explain that log).
// Separation on a set of rows: each alternative fitted by the other at its best size, together
// with the model's own family (the refit of a joint diagnosis absorbs what lies in it); the
// norm of what remains over the noise of the raw rows, i.e. RMS / noise * sqrt(rows) (the rows
// of a steady table are independent samples), the smaller of S-by-H and H-by-S.
// The plan: the log's lateral settings (eta1, eta2, theta2) with their |x| levels, within the
// log's range of x. Per setting the rows start at x = 0 and visit every +d and -d once from a
// smaller and once from a larger value, in a seeded random order (the range's ends as the
// approach where nothing else is on the needed side; the largest level at the range's end is
// reached from inside only); the split pairs each +d with its nearest -d. Settings are added
// one by one (in random order, each as the best of `candidates` random orders by the
// separation it adds) until the predicted separation reaches the target, in at most
// `max_passes` passes over the settings. Target: at least kMinSeparationSe, and enough that the
// joint test below names the true cause with probability `power` (z_{1-alpha/4} + z_power).
// Joint verdict (ResolveBenchAmbiguities, several logs whose raw rows reach x from both sides):
// on the raw rows of all logs, the backlash column B (dir_x per log) and the shape columns
// (sign(x), the odd cube of x, the split's shape findings) are each tested given the other and
// the model's family (nested F-tests, alpha/2 each, and an effect worth a finding): one that
// counts and not the other names it; B's coefficient is the backlash in degrees, with its SE.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ident/bench/plan.h"
#include "ident/diagnose/bench_adapter.h"

namespace flt::diagnose {

constexpr double kMinBenchSeparationSe = 3.0;

struct BenchAmbiguity {
  std::string input;             // the surface input, "theta1"
  std::string shape_component;   // the split part with the shape finding ("Fx_upper"), or ""
  std::string shape_id, history_id;  // hypothesis ids (either may be empty)
  bool one_sided = false;        // every row with x != 0 reached from the side of its sign
};

// The ambiguities of a diagnosis of `logs` (see above).
std::vector<BenchAmbiguity> FindBenchAmbiguities(const ModelFile& model, const std::vector<CsvTable>& logs,
                                                 const BenchDiagnosis& d);

struct BenchExperimentOptions {
  double target_se = 0;   // 0: from alpha and power (see above), at least kMinBenchSeparationSe
  double alpha = 0.01;
  double power = 0.95;
  int candidates = 8;     // random orders tried per setting
  int max_passes = 4;
  uint64_t seed = 1;
};

struct BenchExperiment {
  std::string input;
  std::string chosen, alternative;          // hypothesis ids
  std::string chosen_cause, alternative_cause;
  bool designed = false;
  double predicted_separation_se = 0, target_se = 0;
  double log_separation_se = 0;             // the same measure on the diagnosed log(s)
  double backlash_deg = 0;                  // the backlash that explains the shape on the log
  double noise = 0;                         // N, of the raw Fx rows
  int rows = 0, settings = 0, passes = 0, both_sides = 0;  // both_sides: setpoints reached from both sides
  Plan plan;
  PlanOptions plan_options;
  std::string note;
  // On the plan's rows (in order): the input, and what each alternative predicts of the raw Fx
  // (N) beyond the model's own family, each at its size on the diagnosed log: the report's plot.
  std::vector<double> plan_x, predicted_shape, predicted_backlash;
};

// False only on error; an ambiguity that cannot be designed for is designed = false with a note.
bool DesignBenchExperiment(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchDiagnosis& d,
                           const BenchExperimentOptions& opt, BenchExperiment* out, std::string* error);

// The joint verdicts (BenchDiagnosis::resolutions); called by DiagnoseBench for several logs.
// A term counts only where it is significant and its effect (the RMS of what it adds) is at
// least min_effect times the noise: the engine's smallest effect worth a finding.
bool ResolveBenchAmbiguities(const ModelFile& model, const std::vector<CsvTable>& logs, double alpha, double min_effect,
                             BenchDiagnosis* d, std::string* error);

// The plan file's text, the JSON object "experiment_design" and the terminal lines.
std::string BenchExperimentCsv(const BenchExperiment& e);
nlohmann::json BenchExperimentJson(const BenchExperiment& e, const std::string& file);
std::string FormatBenchExperiment(const BenchExperiment& e);

}  // namespace flt::diagnose
