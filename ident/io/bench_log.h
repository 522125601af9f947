#pragma once
// The canonical bench log (DESIGN.md, "Bench log"): inputs eta1..delta2, measured Fx..Tz
// (an empty cell: not measured in this row), any other numeric column an auxiliary channel.
// Physical ranges are enforced while reading: throttle 0..1, deflection -90..90 deg.
#include <string>
#include <vector>

#include "runtime/io/atomic_file.h"
#include "runtime/io/csv_table.h"

namespace flt {

inline const std::vector<std::string> kMeasuredNames = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
inline constexpr double kMaxDeflectionDeg = 90.0;

bool IsInputName(const std::string& name);
bool IsMeasuredName(const std::string& name);
std::string UnitOf(const std::string& name);  // "1", "deg", "N", "N*m", or "" (unknown)
ColumnSpec BenchColumnSpec(std::string_view name);

// Reads and checks a bench log: at least eta1 and one measured column must be present, and
// every row must carry at least one measurement.
bool ReadBenchLog(const std::string& path, CsvTable* log, std::string* error);
bool ParseBenchLog(std::string_view text, const std::string& source, CsvTable* log, std::string* error);

// The column checks of ReadBenchLog, on a header alone (for readers that stream the rows),
// and its message for a row without any measurement.
bool CheckBenchColumns(const std::vector<std::string>& names, const std::string& source, std::string* error);
std::string RowWithoutMeasurement(const std::string& source, int line);

// Auxiliary channel names of a log, in column order.
std::vector<std::string> AuxiliaryNames(const CsvTable& log);

}  // namespace flt
