#include "ident/import/stand_table.h"

#include <charconv>
#include <cmath>
#include <limits>

namespace flt {

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits one line into fields (double quotes protect separators; "" is a literal quote).
// Records each field's 1-based character column.
bool SplitLine(std::string_view line, char sep, std::vector<std::string>* fields, std::vector<int>* cols) {
  fields->clear();
  cols->clear();
  size_t i = 0;
  for (;;) {
    cols->push_back(static_cast<int>(i) + 1);
    std::string f;
    if (i < line.size() && line[i] == '"') {
      ++i;
      bool closed = false;
      while (i < line.size()) {
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            f += '"';
            i += 2;
            continue;
          }
          ++i;
          closed = true;
          break;
        }
        f += line[i++];
      }
      if (!closed) return false;
      while (i < line.size() && line[i] != sep) f += line[i++];  // text after the quote
    } else {
      while (i < line.size() && line[i] != sep) f += line[i++];
    }
    fields->push_back(std::string(Trim(f)));
    if (i >= line.size()) break;
    ++i;  // the separator
  }
  return true;
}

bool ParseNumber(std::string_view s, char sep, double* v) {
  std::string tmp;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (sep == ';' && s.find(',') != std::string_view::npos && s.find('.') == std::string_view::npos) {
    tmp = std::string(s);
    for (char& c : tmp)
      if (c == ',') c = '.';
    s = tmp;
  }
  if (s.empty()) return false;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(*v);
}

}  // namespace

void SplitHeaderUnit(std::string_view header, std::string* name, std::string* unit) {
  header = Trim(header);
  name->assign(header);
  unit->clear();
  if (header.empty() || (header.back() != ')' && header.back() != ']')) return;
  const char open = header.back() == ')' ? '(' : '[';
  const auto p = header.rfind(open);
  if (p == std::string_view::npos || p == 0) return;
  std::string u(Trim(header.substr(p + 1, header.size() - p - 2)));
  // Micro sign (U+00B5) and Greek mu (U+03BC) both mean "micro".
  for (const char* mu : {"\xC2\xB5", "\xCE\xBC"}) {
    size_t q;
    while ((q = u.find(mu)) != std::string::npos) u.replace(q, 2, "u");
  }
  *unit = u;
  name->assign(Trim(header.substr(0, p)));
}

std::string SanitizeName(std::string_view s) {
  std::string out;
  bool sep = false;
  for (unsigned char c : s) {
    const bool alnum = (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
    if (alnum) {
      if (sep && !out.empty()) out += '_';
      sep = false;
      out += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
    } else {
      sep = true;
    }
  }
  if (out.empty()) out = "col";
  if (out[0] >= '0' && out[0] <= '9') out = "c_" + out;
  return out;
}

bool ParseStandTable(std::string_view text, const std::string& source, StandTable* out, std::string* error) {
  *out = StandTable{};
  out->source = source;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") {
    text.remove_prefix(3);
    out->had_bom = true;
  }
  // Lines, without their ends.
  std::vector<std::pair<int, std::string_view>> lines;
  int lineno = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t e = text.find('\n', pos);
    if (e == std::string_view::npos) e = text.size();
    std::string_view l = text.substr(pos, e - pos);
    ++lineno;
    if (!l.empty() && l.back() == '\r') {
      l.remove_suffix(1);
      out->had_crlf = true;
    }
    pos = e + 1;
    if (Trim(l).empty() || l[0] == '#') continue;
    lines.push_back({lineno, l});
  }
  if (lines.empty()) {
    *error = source + ": no header line";
    return false;
  }
  const std::string_view head = lines[0].second;
  size_t best = 0;
  for (char c : {',', ';', '\t'}) {
    size_t n = 0;
    for (char h : head) n += h == c;
    if (n > best) {
      best = n;
      out->separator = c;
    }
  }
  std::vector<std::string> f;
  std::vector<int> fc;
  if (!SplitLine(head, out->separator, &f, &fc)) {
    *error = source + ":" + std::to_string(lines[0].first) + ": unterminated quote in the header";
    return false;
  }
  if (f.size() > 1 && f.back().empty()) {  // "a,b,c," : the trailing separator
    out->trailing_separator = true;
    f.pop_back();
  }
  for (size_t i = 0; i < f.size(); ++i) {
    if (f[i].empty()) {
      *error = source + ":" + std::to_string(lines[0].first) + ":" + std::to_string(fc[i]) + ": empty column name";
      return false;
    }
    StandColumn c;
    c.header = f[i];
    SplitHeaderUnit(f[i], &c.name, &c.unit);
    out->columns.push_back(std::move(c));
  }
  const size_t nc = out->columns.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t li = 1; li < lines.size(); ++li) {
    const auto [ln, l] = lines[li];
    if (!SplitLine(l, out->separator, &f, &fc)) {
      *error = source + ":" + std::to_string(ln) + ": unterminated quote";
      return false;
    }
    if (out->trailing_separator && f.size() == nc + 1 && f.back().empty()) f.pop_back();
    if (f.size() != nc) {
      *error = source + ":" + std::to_string(ln) + ": " + std::to_string(f.size()) + " fields, the header has " +
               std::to_string(nc);
      return false;
    }
    for (size_t i = 0; i < nc; ++i) {
      StandColumn& c = out->columns[i];
      double v = nan;
      if (!f[i].empty() && !ParseNumber(f[i], out->separator, &v) && c.kind != StandColumn::kText) {
        c.kind = StandColumn::kText;
        c.first_text_line = ln;
      }
      c.values.push_back(v);
    }
    out->line_of_row.push_back(ln);
  }
  for (auto& c : out->columns) {
    if (c.kind == StandColumn::kText) continue;
    bool any = false;
    for (double v : c.values) any |= !std::isnan(v);
    if (!any) c.kind = StandColumn::kEmpty;
  }
  return true;
}

}  // namespace flt
