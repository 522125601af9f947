#include "ident/io/bench_log.h"

#include <algorithm>
#include <cmath>

#include "runtime/model/polynomial.h"

namespace flt {

bool IsInputName(const std::string& name) {
  return std::find(kInputNames.begin(), kInputNames.end(), name) != kInputNames.end();
}
bool IsMeasuredName(const std::string& name) {
  return std::find(kMeasuredNames.begin(), kMeasuredNames.end(), name) != kMeasuredNames.end();
}

std::string UnitOf(const std::string& name) {
  if (name == "eta1" || name == "eta2") return "1";
  if (IsInputName(name)) return "deg";
  if (name.size() == 2 && name[0] == 'F') return "N";
  if (name.size() == 2 && name[0] == 'T') return "N*m";
  if (name.rfind("Fx_", 0) == 0 || name.rfind("Fy_", 0) == 0 || name.rfind("Fz_", 0) == 0) return "N";
  if (name == "t") return "s";
  if (name == "vbat") return "V";
  if (name == "temp") return "degC";
  return "";
}

ColumnSpec BenchColumnSpec(std::string_view n) {
  std::string name(n);
  ColumnSpec s;
  if (name == "eta1" || name == "eta2") {
    s.kind = ColumnSpec::kRequired;
    s.min = 0.0;
    s.max = 1.0;
    s.unit = "(throttle fraction)";
  } else if (IsInputName(name)) {
    s.kind = ColumnSpec::kRequired;
    s.min = -kMaxDeflectionDeg;
    s.max = kMaxDeflectionDeg;
    s.unit = "deg";
  } else if (IsMeasuredName(name)) {
    s.kind = ColumnSpec::kOptional;
  } else {
    s.kind = ColumnSpec::kAuxiliary;
  }
  return s;
}

static bool CheckBenchLog(const std::string& source, CsvTable* log, std::string* error);

bool ParseBenchLog(std::string_view text, const std::string& source, CsvTable* log, std::string* error) {
  if (!ParseCsv(text, source, BenchColumnSpec, log, error)) return false;
  return CheckBenchLog(source, log, error);
}

bool CheckBenchColumns(const std::vector<std::string>& names, const std::string& source, std::string* error) {
  auto has = [&](const std::string& n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  if (!has("eta1")) {
    *error = source + ": missing required column 'eta1' (inputs are eta1 eta2 theta1 theta2 delta1 delta2)";
    return false;
  }
  if (std::none_of(kMeasuredNames.begin(), kMeasuredNames.end(), has)) {
    *error = source + ": missing required column: no measured column (any of Fx Fy Fz Tx Ty Tz)";
    return false;
  }
  return true;
}

std::string RowWithoutMeasurement(const std::string& source, int line) {
  return source + ":" + std::to_string(line) + ":1: row has no measurement (all of the measured columns are empty)";
}

static bool CheckBenchLog(const std::string& source, CsvTable* log, std::string* error) {
  if (!CheckBenchColumns(log->names, source, error)) return false;
  std::vector<int> measured;
  for (const auto& m : kMeasuredNames)
    if (log->has(m)) measured.push_back(log->find(m));
  for (size_t r = 0; r < log->rows(); ++r) {
    bool any = false;
    for (int c : measured) any |= !std::isnan(log->cols[c][r]);
    if (!any) {
      *error = RowWithoutMeasurement(source, log->line_of_row[r]);
      return false;
    }
  }
  return true;
}

bool ReadBenchLog(const std::string& path, CsvTable* log, std::string* error) {
  // Streamed from the file (plain, .gz or .zst): no copy of the whole text.
  if (!ReadCsvFile(path, BenchColumnSpec, log, error)) return false;
  return CheckBenchLog(path, log, error);
}

std::vector<std::string> AuxiliaryNames(const CsvTable& log) {
  std::vector<std::string> out;
  for (const auto& n : log.names)
    if (!IsInputName(n) && !IsMeasuredName(n)) out.push_back(n);
  return out;
}

}  // namespace flt
