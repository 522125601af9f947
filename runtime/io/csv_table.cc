#include "runtime/io/csv_table.h"

#include <charconv>
#include <unordered_map>

#include "runtime/io/atomic_file.h"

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

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::string Where(const std::string& source, int line, size_t col) {
  return source + ":" + std::to_string(line) + ":" + std::to_string(col) + ": ";
}

std::string FormatValue(double v) {
  std::string s;
  AppendNumber(&s, v);
  return s;
}

}  // namespace

bool ParseCsv(std::string_view text, const std::string& source, const ColumnClassifier& classify,
              CsvTable* out, std::string* error) {
  *out = CsvTable{};
  out->source = source;
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF &&
      static_cast<unsigned char>(text[1]) == 0xBB && static_cast<unsigned char>(text[2]) == 0xBF)
    text.remove_prefix(3);

  std::vector<ColumnSpec> specs;
  std::vector<bool> is_text;
  std::vector<std::string> all_names;
  size_t ncols = 0;
  bool have_header = false;
  int line_no = 0;
  size_t pos = 0;
  std::vector<double> row_values;

  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    std::string_view trimmed = Trim(line);
    if (trimmed.empty()) continue;
    if (trimmed.front() == '#') {
      std::string_view c = Trim(trimmed.substr(1));
      out->comments.emplace_back(c);
      continue;
    }

    if (!have_header) {
      have_header = true;
      std::unordered_map<std::string, size_t> seen;
      size_t start = 0;
      while (true) {
        size_t comma = line.find(',', start);
        std::string_view field = line.substr(start, comma == std::string_view::npos ? line.size() - start : comma - start);
        std::string name(Trim(field));
        size_t col = start + 1;
        if (name.empty()) {
          *error = Where(source, line_no, col) + "empty column name in the header (field " +
                   std::to_string(all_names.size() + 1) + ")";
          return false;
        }
        auto [it, inserted] = seen.emplace(name, all_names.size());
        if (!inserted) {
          *error = Where(source, line_no, col) + "duplicate column name '" + name + "' (fields " +
                   std::to_string(it->second + 1) + " and " + std::to_string(all_names.size() + 1) + ")";
          return false;
        }
        all_names.push_back(name);
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
      ncols = all_names.size();
      for (const auto& n : all_names) specs.push_back(classify(n));
      is_text.assign(ncols, false);
      out->cols.assign(ncols, {});
      continue;
    }

    row_values.assign(ncols, std::numeric_limits<double>::quiet_NaN());
    size_t start = 0;
    size_t field = 0;
    while (true) {
      size_t comma = line.find(',', start);
      size_t stop = comma == std::string_view::npos ? line.size() : comma;
      if (field >= ncols) {
        size_t count = ncols + 1;
        for (size_t p = stop; p < line.size(); ++p) count += line[p] == ',';
        *error = Where(source, line_no, start + 1) + "wrong column count: " + std::to_string(count) +
                 " fields, the header has " + std::to_string(ncols);
        return false;
      }
      std::string_view cell = Trim(line.substr(start, stop - start));
      std::string_view raw = line.substr(start, stop - start);
      size_t lead = raw.find_first_not_of(" \t");
      size_t col = start + 1 + (lead == std::string_view::npos ? 0 : lead);
      const ColumnSpec& spec = specs[field];
      const std::string& name = all_names[field];
      if (cell.empty()) {
        if (spec.kind == ColumnSpec::kRequired) {
          *error = Where(source, line_no, col) + "empty cell in column '" + name + "', where a number is required";
          return false;
        }
      } else if (!is_text[field]) {
        double v = 0;
        const char* b = cell.data();
        const char* e = cell.data() + cell.size();
        if (*b == '+') ++b;
        auto res = std::from_chars(b, e, v);
        if (res.ec != std::errc() || res.ptr != e) {
          if (res.ec == std::errc::result_out_of_range) {
            *error = Where(source, line_no, col) + "number out of range '" + std::string(cell) + "' in column '" + name + "'";
            return false;
          }
          if (spec.kind == ColumnSpec::kAuxiliary) {
            is_text[field] = true;
          } else {
            *error = Where(source, line_no, col) + "non-numeric value '" + std::string(cell) + "' in column '" + name + "'";
            return false;
          }
        } else if (!std::isfinite(v)) {
          *error = Where(source, line_no, col) + (std::isnan(v) ? "NaN" : "Inf") + " in column '" + name +
                   "', where a finite number is required";
          return false;
        } else if (v < spec.min || v > spec.max) {
          *error = Where(source, line_no, col) + "value " + FormatValue(v) + " in column '" + name +
                   "' is outside its physical range [" + FormatValue(spec.min) + ", " + FormatValue(spec.max) + "]" +
                   (spec.unit.empty() ? "" : " " + spec.unit);
          return false;
        } else {
          row_values[field] = v;
        }
      }
      ++field;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (field != ncols) {
      *error = Where(source, line_no, line.size() + 1) + "wrong column count: " + std::to_string(field) +
               " fields, the header has " + std::to_string(ncols);
      return false;
    }
    for (size_t c = 0; c < ncols; ++c) out->cols[c].push_back(row_values[c]);
    out->line_of_row.push_back(line_no);
  }
  if (!have_header) {
    *error = source + ": empty file: no header line";
    return false;
  }
  if (out->line_of_row.empty()) {
    *error = source + ": no data rows after the header";
    return false;
  }
  // Keep numeric columns only; text auxiliary columns are reported.
  CsvTable kept;
  kept.source = out->source;
  kept.line_of_row = std::move(out->line_of_row);
  kept.comments = std::move(out->comments);  // the '#' lines travel with the table
  for (size_t c = 0; c < ncols; ++c) {
    if (is_text[c]) {
      kept.dropped_text_columns.push_back(all_names[c]);
    } else {
      kept.names.push_back(all_names[c]);
      kept.cols.push_back(std::move(out->cols[c]));
    }
  }
  *out = std::move(kept);
  return true;
}

bool ReadCsvFile(const std::string& path, const ColumnClassifier& classify, CsvTable* out,
                 std::string* error) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  return ParseCsv(text, path, classify, out, error);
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
