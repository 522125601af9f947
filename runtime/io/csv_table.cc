#include "runtime/io/csv_table.h"

#include <algorithm>
#include <charconv>

#include "runtime/io/csv_reader.h"

namespace flt {

int CsvTable::find(std::string_view name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

void CsvTable::add_column(std::string name, std::vector<double> values) {
  names.push_back(std::move(name));
  cols.push_back(std::move(values));
}

bool ReadCsv(CsvReader* reader, const ColumnClassifier& classify, CsvTable* out, std::string* error) {
  *out = CsvTable{};
  out->source = reader->source();
  if (!reader->ReadHeader(classify, error)) return false;
  const size_t ncols = reader->names().size();
  out->cols.assign(ncols, {});
  const bool ok = ForEachCsvBlock(reader, 8192, 1, [&](const CsvRowBlock& b, std::string*) {
    for (size_t r = 0; r < b.rows(); ++r) {
      const double* v = b.row(r);
      for (size_t c = 0; c < ncols; ++c) out->cols[c].push_back(v[c]);
    }
    out->line_of_row.insert(out->line_of_row.end(), b.lines.begin(), b.lines.end());
    return true;
  }, error);
  if (!ok) return false;
  if (out->line_of_row.empty()) {
    *error = reader->source() + ": no data rows after the header";
    return false;
  }
  // Keep numeric columns only; text auxiliary columns are reported.
  out->comments = reader->comments();
  std::vector<std::vector<double>> cols = std::move(out->cols);
  out->cols.clear();
  for (size_t c = 0; c < ncols; ++c) {
    if (reader->text_columns()[c]) {
      out->dropped_text_columns.push_back(reader->names()[c]);
    } else {
      out->names.push_back(reader->names()[c]);
      out->cols.push_back(std::move(cols[c]));
    }
  }
  return true;
}

bool ParseCsv(std::string_view text, const std::string& source, const ColumnClassifier& classify,
              CsvTable* out, std::string* error) {
  CsvReader reader(MemoryByteSource(text), source, std::min<size_t>(size_t{4} << 20, text.size() + 64));
  return ReadCsv(&reader, classify, out, error);
}

bool ReadCsvFile(const std::string& path, const ColumnClassifier& classify, CsvTable* out,
                 std::string* error) {
  uint64_t size = 0;
  auto src = OpenByteSource(path, &size, error);
  if (!src) return false;
  CsvReader reader(std::move(src), path);
  return ReadCsv(&reader, classify, out, error);
}

void AppendNumber(std::string* s, double v) {
  if (std::isnan(v)) return;
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  s->append(buf, res.ptr);
}

std::string FormatCsv(const CsvTable& table, const std::vector<std::string>& comments) {
  std::string s;
  s.reserve(table.rows() * table.names.size() * 10 + 256);
  for (const auto& c : comments) s += "# " + c + "\n";
  for (size_t c = 0; c < table.names.size(); ++c) {
    if (c) s += ',';
    s += table.names[c];
  }
  s += '\n';
  for (size_t r = 0; r < table.rows(); ++r) {
    for (size_t c = 0; c < table.names.size(); ++c) {
      if (c) s += ',';
      AppendNumber(&s, table.cols[c][r]);
    }
    s += '\n';
  }
  return s;
}

}  // namespace flt
