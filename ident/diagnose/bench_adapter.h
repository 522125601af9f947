#pragma once
// `float-ident diagnose`: a model file and a bench log (DESIGN.md) into diagnosis problems, the
// findings JSON, and the extended model file. This is the only FLOAT-specific part of the
// diagnosis; the engine (engine.h) sees generic named columns.
//   Fz, Tz, Fy, Tx, Ty, Fx   rows where that column is measured, diagnosed directly
//   Fx_upper, Fx_lower       through the differential split of the lateral rows (split.h):
//                            one row per reversed pair, auxiliary channels averaged over it
//   Fx (composed)            when the model has Fx_upper and Fx_lower but no Fx: the raw Fx rows
//                            against Fx_upper + Fx_lower as the allocator composes them, so a
//                            row-level effect (servo backlash: the direction from which each
//                            deflection was reached) is tested before the pairing averages it
//                            away or turns it into a higher-order term. Only channel, time and
//                            history hypotheses here (input shapes belong to the split parts).
// Every auxiliary column of the log (t, vbat, temp, or any other numeric column) is a
// candidate cause unless its role (roles.h) is response: roles come from the log's
// "# roles:" comments, overridden by BenchOptions::roles (--role). The time channel (default
// "t") also drives the drift hypotheses. The throttles eta1/eta2 are the inputs a supply
// scales (supply_scaling hypotheses).
// Flight: an extension is usable in flight only when every auxiliary it needs is a channel the
// runtime reads (roles.h RuntimeReadableChannels), directly or through "# runtime: col=name";
// the extended model names it by its runtime name, and the findings say when it cannot.
// A model/log pair that does not belong together (inputs or auxiliaries missing, input ranges
// in other units, a prediction worse than a constant) is refused with a clear error.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ident/diagnose/engine.h"
#include "ident/diagnose/roles.h"
#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"

namespace flt::diagnose {

struct BenchOptions {
  // A bench log is a sweep of setpoints in row order: held-out folds are runs of the residual's
  // correlation length dealt in turn, not ranges of the sweep (engine.h).
  BenchOptions() { engine.heldout_blocks_by_correlation = true; }
  Options engine;  // engine.alpha bounds false findings in the whole log (split over components)
  std::string time_column = "t";
  double split_tol = 1e-6;
  std::vector<std::string> only;  // components to diagnose (empty: all the log measures)
  ChannelRoles roles;             // override the log's "# roles:" / "# runtime:" comments
  std::vector<std::string> scalable = {"eta1", "eta2"};
  bool composed_fx = true;        // also diagnose the raw Fx rows against the composed model
  // Joint diagnosis only (set by it): each log's input ranges are not checked alone but over all
  // the logs together (a short designed plan may cover a part of the range on purpose).
  bool ranges_checked = false;
};

// The joint diagnosis' verdict on backlash against a change of shape in one surface input
// (bench_experiment.h): each tested given the other on the raw rows of all logs.
struct BenchResolution {
  std::string input;     // "theta1"
  std::string verdict;   // "backlash", "shape", "both", "unresolved"
  std::string text;      // in words
  double backlash_deg = 0, backlash_se = 0;   // the backlash column's coefficient (deg)
  double history_se = 0, shape_se = 0;        // what each adds given the other, in noise SE
  double p_history = 1, p_shape = 1, threshold = 0;
  int rows = 0, both_sides_rows = 0;          // raw rows; rows whose side is not their sign
};

struct BenchDiagnosis {
  std::vector<Diagnosis> components;
  std::vector<std::string> notes;
  ChannelRoles roles;  // the roles used (log comments merged with the options)
  std::vector<BenchResolution> resolutions;  // several logs only
};

// The runtime name of a column (itself when it has none); "" when the runtime cannot read it.
std::string RuntimeNameOf(const ChannelRoles& roles, const std::string& column);

// Checks that the log can be used with the model; the error says what does not match.
bool CheckModelMatchesLog(const ModelFile& model, const CsvTable& log, std::string* error);
bool BuildBenchProblems(const ModelFile& model, const CsvTable& log, const BenchOptions& opt,
                        std::vector<Problem>* problems, std::vector<std::string>* notes, std::string* error);
bool DiagnoseBench(const ModelFile& model, const CsvTable& log, const BenchOptions& opt, BenchDiagnosis* out,
                   std::string* error);
// Several bench logs of one rig diagnosed jointly (DESIGN.md): one cause must explain all of
// them. Each log's problems are built alone (its own differential split: pairs never span two
// logs), on the columns every log has, and stacked per component; the command history
// (dir_x, prev_x) starts again at each log's first row, never across the seam; held-out folds
// take rows from every log. One log: exactly DiagnoseBench above.
bool DiagnoseBench(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchOptions& opt, BenchDiagnosis* out,
                   std::string* error);

// The findings document (DESIGN.md, "float-ident diagnose ... --json FILE").
nlohmann::json FindingsJson(const BenchDiagnosis& d, const BenchOptions& opt);
// Human-readable summary for the terminal.
std::string FormatDiagnosis(const BenchDiagnosis& d);

// The model extended with the findings: a normal model file whose terms may use auxiliary
// (and derived auxiliary) variables. Components without findings are unchanged.
bool ExtendModel(const ModelFile& model, const BenchDiagnosis& d, const std::string& data_sha256, ModelFile* out,
                 std::vector<std::string>* notes, std::string* error);

}  // namespace flt::diagnose
