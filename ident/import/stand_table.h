#pragma once
// Reading thrust-stand exports as they come (Tyto/RCbenchmark and similar tables), before any
// mapping: the quirks are handled here, not in the canonical CSV reader.
//  - UTF-8 byte-order mark; CRLF or LF line ends; ',' ';' or tab separators (detected from
//    the header); a trailing separator on every line (an empty, nameless last column);
//    double-quoted fields; a decimal comma in ';'-separated files.
//  - Units in the header: "Thrust (gf)", "T(N)", "ESC signal (µs)" -> name + unit ("µs" is
//    normalised to "us").
//  - Columns that are empty in every row (unused servo channels) and columns with any
//    non-numeric cell ("App message") are classified, not parsed as numbers.
// Errors name the source, line and column ("file:12:5: ...").
#include <string>
#include <string_view>
#include <vector>

namespace flt {

struct StandColumn {
  std::string header;  // as written (BOM and spaces trimmed)
  std::string name;    // header without the unit part
  std::string unit;    // "" when none was given
  enum Kind { kNumeric, kEmpty, kText } kind = kNumeric;
  std::vector<double> values;  // kNumeric: one per row, NaN for an empty cell
  int first_text_line = 0;     // kText: where the first non-number was found
};

struct StandTable {
  std::string source;
  char separator = ',';
  bool had_bom = false, had_crlf = false, trailing_separator = false;
  std::vector<StandColumn> columns;
  std::vector<int> line_of_row;
  size_t rows() const { return line_of_row.size(); }
};

bool ParseStandTable(std::string_view text, const std::string& source, StandTable* out, std::string* error);

// "Thrust (gf)" -> ("Thrust", "gf"); "T(N)" -> ("T", "N"); "RPM" -> ("RPM", "").
void SplitHeaderUnit(std::string_view header, std::string* name, std::string* unit);
// Lower-case identifier: letters, digits and '_' ("Motor Electrical Speed" -> "motor_electrical_speed").
std::string SanitizeName(std::string_view s);

}  // namespace flt
