#pragma once
// From a bench log to a model file: which components the log supports, the differential
// split of the lateral rows, a pruned fit per component, quality figures and warnings.
//   Fz, Tz        rows with that column measured; basis in all six inputs present
//   Fx_upper      from the split of the Fx rows: eta1, eta2, theta1, odd in theta1
//   Fx_lower      from the split: eta1, eta2, theta2, odd in theta2
//   Fx (direct)   when the Fx rows contain no reversed pairs
//   Fy, Tx, Ty    fitted directly when measured
#include <map>
#include <string>

#include "ident/fit/component_fit.h"
#include "ident/split.h"
#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"

namespace flt {

struct IdentifyOptions {
  FitSettings fit;
  double z_upper_m = 0.075;
  double z_lower_m = -0.105;
  double split_tol = 1e-6;
};

struct IdentifyResult {
  ModelFile model;
  std::map<std::string, ComponentFit> fits;
  bool split_used = false;
  SplitResult split;
  std::vector<std::string> notes;  // what a user should know (excluded inputs, unpaired rows, ...)
};

bool Identify(const CsvTable& log, const std::string& data_sha256, const IdentifyOptions& opt, IdentifyResult* out,
              std::string* error);

// The table the CLI prints: component, terms kept/total, R^2, adj R^2, CV R^2, RMSE, n.
std::string FormatFitTable(const ModelFile& model);

}  // namespace flt
