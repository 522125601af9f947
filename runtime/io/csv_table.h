#pragma once
// A numeric CSV table, read fast and checked cell by cell.
//
// Contract: first non-comment line is the header; lines starting with '#' and blank lines are
// skipped; fields are separated by ','; a UTF-8 byte-order mark and CRLF line ends are accepted.
// Every column is classified by the caller's ColumnSpec. Errors name the source, the line and
// the character column of the offending cell ("file:12:17: ..."), so an editor can jump there.
// Numbers are parsed with fast_float / std::from_chars (no locale, no streams). The streaming
// reader underneath (runtime/io/csv_reader.h) serves logs too large to hold in memory.
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace flt {

struct ColumnSpec {
  enum Kind {
    kRequired,   // a finite number in every row
    kOptional,   // a finite number or an empty cell (stored as NaN: "not measured")
    kAuxiliary,  // like kOptional; a column with any non-numeric cell is dropped as text
  };
  Kind kind = kAuxiliary;
  double min = -std::numeric_limits<double>::infinity();  // physical range, inclusive
  double max = std::numeric_limits<double>::infinity();
  std::string unit;  // shown in range errors
};

struct CsvTable {
  std::string source;
  std::vector<std::string> names;
  std::vector<std::vector<double>> cols;  // column-major; NaN marks an empty cell
  std::vector<int> line_of_row;           // 1-based source line of each row
  std::vector<std::string> dropped_text_columns;
  std::vector<std::string> comments;  // the '#' lines in order, without '#' and outer blanks

  size_t rows() const { return line_of_row.size(); }
  int find(std::string_view name) const;  // column index or -1
  bool has(std::string_view name) const { return find(name) >= 0; }
  const std::vector<double>& col(std::string_view name) const { return cols.at(find(name)); }
  void add_column(std::string name, std::vector<double> values);
};

using ColumnClassifier = std::function<ColumnSpec(std::string_view name)>;

// Parses `text`. On error returns false, sets *error and leaves *out unspecified.
bool ParseCsv(std::string_view text, const std::string& source, const ColumnClassifier& classify,
              CsvTable* out, std::string* error);
// A file, read in large blocks; gzip and zstd files ('.csv.gz', '.csv.zst') are decompressed.
bool ReadCsvFile(const std::string& path, const ColumnClassifier& classify, CsvTable* out,
                 std::string* error);

// Formats a table as CSV (shortest round-trip numbers, NaN as an empty cell), with optional
// leading comment lines (each written as "# ...").
std::string FormatCsv(const CsvTable& table, const std::vector<std::string>& comments = {});

// Appends the shortest round-trip representation of v (empty for NaN).
void AppendNumber(std::string* s, double v);

}  // namespace flt
