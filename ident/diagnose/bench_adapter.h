#pragma once
// `float-ident diagnose`: a model file and a bench log (DESIGN.md) into diagnosis problems, the
// findings JSON, and the extended model file. This is the only FLOAT-specific part of the
// diagnosis; the engine (engine.h) sees generic named columns.
//   Fz, Tz, Fy, Tx, Ty, Fx   rows where that column is measured, diagnosed directly
//   Fx_upper, Fx_lower       through the differential split of the lateral rows (split.h):
//                            one row per reversed pair, auxiliary channels averaged over it
// Every auxiliary column of the log (t, vbat, temp, or any other numeric column) is a
// candidate cause; the time channel (default "t") also drives the drift hypotheses.
// A model/log pair that does not belong together (inputs or auxiliaries missing, input ranges
// in other units, a prediction worse than a constant) is refused with a clear error.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ident/diagnose/engine.h"
#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"

namespace flt::diagnose {

struct BenchOptions {
  Options engine;  // engine.alpha bounds false findings in the whole log (split over components)
  std::string time_column = "t";
  double split_tol = 1e-6;
  std::vector<std::string> only;  // components to diagnose (empty: all the log measures)
};

struct BenchDiagnosis {
  std::vector<Diagnosis> components;
  std::vector<std::string> notes;
};

// Checks that the log can be used with the model; the error says what does not match.
bool CheckModelMatchesLog(const ModelFile& model, const CsvTable& log, std::string* error);
bool BuildBenchProblems(const ModelFile& model, const CsvTable& log, const BenchOptions& opt,
                        std::vector<Problem>* problems, std::vector<std::string>* notes, std::string* error);
bool DiagnoseBench(const ModelFile& model, const CsvTable& log, const BenchOptions& opt, BenchDiagnosis* out,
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
