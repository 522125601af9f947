#include "ident/steady.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ident/io/bench_log.h"
#include "runtime/io/csv_reader.h"
#include "runtime/model/polynomial.h"

namespace flt {

namespace {

struct Stats {
  double mean = 0, sd = 0;
  int n = 0;
};

Stats Summarize(const std::vector<double>& v, size_t b, size_t e) {
  Stats s;
  s.n = static_cast<int>(e - b);
  if (s.n == 0) return s;
  double m = 0;
  for (size_t i = b; i < e; ++i) m += v[i];
  m /= s.n;
  double ss = 0;
  for (size_t i = b; i < e; ++i) ss += (v[i] - m) * (v[i] - m);
  s.mean = m;
  s.sd = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0;
  return s;
}

double Lag1(const std::vector<double>& v, double mean) {
  double num = 0, den = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    den += (v[i] - mean) * (v[i] - mean);
    if (i) num += (v[i] - mean) * (v[i - 1] - mean);
  }
  return den > 0 ? num / den : 0;
}

std::string Fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

bool SameValue(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

int Find(const std::vector<std::string>& names, std::string_view n) {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == n) return static_cast<int>(i);
  return -1;
}

// The value of a "# key: value" comment, or "" when absent.
std::string CommentValue(const std::vector<std::string>& comments, const std::string& key) {
  for (const auto& c : comments)
    if (c.rfind(key + ":", 0) == 0) {
      std::string v = c.substr(key.size() + 1);
      while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.erase(v.begin());
      while (!v.empty() && (v.back() == ' ' || v.back() == '\t')) v.pop_back();
      return v;
    }
  return "";
}

}  // namespace

bool SteadyExtractor::Begin(const std::vector<std::string>& names, const std::vector<std::string>& comments,
                            const std::string& source, const SteadyOptions& opt, std::string* error) {
  *this = SteadyExtractor{};
  opt_ = opt;
  source_ = source;
  t_col_ = Find(names, "t");
  if (t_col_ < 0) {
    *error = source + ": steady-state extraction needs a time column 't' (seconds)";
    return false;
  }
  step_col_ = Find(names, "step");
  settling_col_ = Find(names, "settling");
  oor_col_ = Find(names, "out_of_range");
  for (auto n : kInputNames)
    if (Find(names, n) >= 0) in_cols_.push_back(Find(names, n));
  rep_.rig = CommentValue(comments, "rig");
  if (rep_.rig == "vertical") {
    for (const char* n : {"Fz", "Tz"})
      if (Find(names, n) >= 0) meas_cols_.push_back(Find(names, n)), meas_names_.push_back(n);
  } else if (rep_.rig == "lateral") {
    std::string ch = CommentValue(comments, "lateral channel");
    if (ch.empty()) ch = "Fx";
    if (Find(names, ch) >= 0) meas_cols_.push_back(Find(names, ch)), meas_names_.push_back("Fx");
  } else {
    for (const auto& n : kMeasuredNames)
      if (Find(names, n) >= 0) meas_cols_.push_back(Find(names, n)), meas_names_.push_back(n);
  }
  for (size_t c = 0; c < names.size(); ++c)
    if (!IsInputName(names[c]) && !IsMeasuredName(names[c]) && names[c] != "t" && names[c] != "settling")
      aux_cols_.push_back(static_cast<int>(c));
  if (in_cols_.empty() || meas_cols_.empty()) {
    *error = source + ": needs input columns (eta1 ...) and measured columns (Fx ... Tz" +
             (rep_.rig.empty() ? std::string(")") : "; for the " + rep_.rig + " rig: " +
                                                        (rep_.rig == "vertical" ? "Fz, Tz)" : "the lateral channel)"));
    return false;
  }
  out_.source = source + " (steady)";
  for (int c : in_cols_) out_.add_column(names[c], {});
  for (const auto& n : meas_names_) {
    out_.add_column(n, {});
    out_.add_column(n + "_sd", {});
  }
  out_.add_column("samples", {});
  out_.add_column("t", {});
  for (int c : aux_cols_) out_.add_column(names[c], {});
  seg_meas_.assign(meas_cols_.size(), {});
  seg_aux_.assign(aux_cols_.size(), {});
  return true;
}

void SteadyExtractor::Add(const double* row, int line) {
  if (!seg_t_.empty()) {
    bool same = step_col_ < 0 || SameValue(row[step_col_], seg_step_);
    for (size_t k = 0; k < in_cols_.size() && same; ++k) same = row[in_cols_[k]] == seg_inputs_[k];
    if (!same) CloseSegment();
  }
  if (seg_t_.empty()) {
    seg_inputs_.clear();
    for (int c : in_cols_) seg_inputs_.push_back(row[c]);
    seg_step_ = step_col_ >= 0 ? row[step_col_] : 0;
    seg_line_ = line;
  }
  ++rep_.rows;
  seg_t_.push_back(row[t_col_]);
  if (settling_col_ >= 0) seg_settling_.push_back(row[settling_col_]);
  if (oor_col_ >= 0) seg_oor_.push_back(row[oor_col_]);
  for (size_t m = 0; m < meas_cols_.size(); ++m) seg_meas_[m].push_back(row[meas_cols_[m]]);
  for (size_t a = 0; a < aux_cols_.size(); ++a) seg_aux_[a].push_back(row[aux_cols_[a]]);
}

void SteadyExtractor::CloseSegment() {
  const size_t e = seg_t_.size();
  if (e == 0) return;
  rep_.longest_segment_rows = std::max(rep_.longest_segment_rows, e);
  ++rep_.segments;
  const auto& t = seg_t_;
  const bool by_log = settling_col_ >= 0 && opt_.settle_from_log;
  // Window: after the settling rows, optionally only the last window_s seconds.
  size_t wb = 0;
  if (by_log) {
    while (wb < e && seg_settling_[wb] != 0) ++wb;
  } else {
    while (wb < e && t[wb] - t[0] < opt_.settle_s) ++wb;
  }
  if (opt_.window_s > 0)
    while (wb < e && t[e - 1] - t[wb] > opt_.window_s) ++wb;
  std::string why;
  if (static_cast<int>(e - wb) < opt_.min_samples) {
    why = "too short: " + std::to_string(e - wb) + " samples after " +
          (by_log ? std::string("the settling rows the log marks") : "the " + Fmt(opt_.settle_s) + " s settling time") +
          " (need " + std::to_string(opt_.min_samples) + ")";
  }
  auto flagged = [&](size_t r) { return oor_col_ >= 0 && seg_oor_[r] != 0 && !std::isnan(seg_oor_[r]); };
  std::vector<Stats> stats(meas_cols_.size());
  std::vector<double> vals;
  int present = 0;
  for (size_t m = 0; m < meas_cols_.size() && why.empty(); ++m) {
    vals.clear();
    const auto& col = seg_meas_[m];
    for (size_t r = wb; r < e; ++r)
      if (!std::isnan(col[r]) && !flagged(r)) vals.push_back(col[r]);
    if (static_cast<int>(vals.size()) < opt_.min_samples) {
      stats[m].n = 0;
      continue;
    }
    ++present;
    stats[m] = Summarize(vals, 0, vals.size());
    const size_t h = vals.size() / 2;
    const Stats a = Summarize(vals, 0, h), c = Summarize(vals, h, vals.size());
    const double rho = std::clamp(Lag1(vals, stats[m].mean), 0.0, 0.99);
    const double neff = std::max(2.0, vals.size() * (1 - rho) / (1 + rho));
    const double se = 2.0 * stats[m].sd / std::sqrt(neff);
    const double d = c.mean - a.mean;
    if (std::abs(d) > opt_.drift_sigma * se && std::abs(d) > 1e-12) {
      why = "not settled: " + meas_names_[m] + " changes by " + Fmt(d) + " " + UnitOf(meas_names_[m]) +
            " between the halves of the window (" + Fmt(std::abs(d) / se) + " standard errors, limit " +
            Fmt(opt_.drift_sigma) + ")";
    }
  }
  if (why.empty() && present == 0) why = "no measured channel has enough samples";
  if (!why.empty()) {
    rep_.dropped.push_back({seg_line_, why});
  } else {
    ++rep_.kept;
    size_t col = 0;
    for (double v : seg_inputs_) out_.cols[col++].push_back(v);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (size_t m = 0; m < meas_cols_.size(); ++m) {
      out_.cols[col++].push_back(stats[m].n ? stats[m].mean : nan);
      out_.cols[col++].push_back(stats[m].n ? stats[m].sd : nan);
    }
    out_.cols[col++].push_back(static_cast<double>(e - wb));
    out_.cols[col++].push_back(0.5 * (t[wb] + t[e - 1]));
    for (const auto& a : seg_aux_) {
      double s = 0;
      int k = 0;
      for (size_t r = wb; r < e; ++r)
        if (!std::isnan(a[r])) s += a[r], ++k;
      out_.cols[col++].push_back(k ? s / k : nan);
    }
    out_.line_of_row.push_back(seg_line_);
  }
  // Release the segment (the capacity stays: the longest segment's).
  seg_t_.clear();
  seg_settling_.clear();
  seg_oor_.clear();
  for (auto& v : seg_meas_) v.clear();
  for (auto& v : seg_aux_) v.clear();
}

bool SteadyExtractor::Finish(const std::vector<bool>& drop_columns, CsvTable* steady, SteadyReport* report,
                             std::string* error) {
  CloseSegment();
  *report = rep_;
  if (rep_.kept == 0) {
    *error = source_ + ": no segment settled (" + std::to_string(rep_.segments) + " segments, all dropped" +
             (rep_.dropped.empty() ? std::string(")")
                                   : "; first: line " + std::to_string(rep_.dropped[0].first_line) + ": " +
                                         rep_.dropped[0].reason + ")");
    return false;
  }
  *steady = std::move(out_);
  // Auxiliary columns found to hold text are left out, as the table reader leaves them out.
  const size_t first_aux = steady->names.size() - aux_cols_.size();
  for (size_t a = aux_cols_.size(); a-- > 0;)
    if (static_cast<size_t>(aux_cols_[a]) < drop_columns.size() && drop_columns[aux_cols_[a]]) {
      steady->names.erase(steady->names.begin() + static_cast<long>(first_aux + a));
      steady->cols.erase(steady->cols.begin() + static_cast<long>(first_aux + a));
    }
  if (!rep_.rig.empty()) steady->comments.push_back("rig: " + rep_.rig);
  return true;
}

bool ExtractSteady(const CsvTable& raw, const SteadyOptions& opt, CsvTable* steady, SteadyReport* report,
                   std::string* error) {
  *report = SteadyReport{};
  SteadyExtractor x;
  if (!x.Begin(raw.names, raw.comments, raw.source, opt, error)) return false;
  std::vector<double> row(raw.names.size());
  for (size_t r = 0; r < raw.rows(); ++r) {
    for (size_t c = 0; c < row.size(); ++c) row[c] = raw.cols[c][r];
    x.Add(row.data(), raw.line_of_row[r]);
  }
  return x.Finish({}, steady, report, error);
}

bool ExtractSteadyFromFile(const std::string& path, const SteadyOptions& opt, int threads,
                           const std::function<void(uint64_t, uint64_t, uint64_t)>& progress, CsvTable* steady,
                           SteadyReport* report, std::string* error) {
  *report = SteadyReport{};
  uint64_t size = 0;
  auto src = OpenByteSource(path, &size, error);
  if (!src) return false;
  CsvReader reader(std::move(src), path);
  return ExtractSteadyFromReader(&reader, opt, threads, size, progress, steady, report, error);
}

bool ExtractSteadyFromReader(CsvReader* rd, const SteadyOptions& opt, int threads, uint64_t size,
                             const std::function<void(uint64_t, uint64_t, uint64_t)>& progress, CsvTable* steady,
                             SteadyReport* report, std::string* error) {
  *report = SteadyReport{};
  CsvReader& reader = *rd;
  const std::string& path = reader.source();
  // The columns the segmentation relies on must be numbers (a text cell is an error, not a
  // column dropped after the segments were cut).
  auto spec = [](std::string_view n) {
    ColumnSpec s = BenchColumnSpec(n);
    if (n == "t" || n == "step" || n == "settling" || n == "out_of_range") s.kind = ColumnSpec::kOptional;
    return s;
  };
  if (!reader.ReadHeader(spec, error)) return false;
  if (!CheckBenchColumns(reader.names(), path, error)) return false;
  // The comments before the header carry the rig; later ones (events) do not change it.
  SteadyExtractor x;
  if (!x.Begin(reader.names(), reader.comments(), path, opt, error)) return false;
  std::vector<int> measured;
  for (const auto& m : kMeasuredNames)
    if (Find(reader.names(), m) >= 0) measured.push_back(Find(reader.names(), m));
  const bool ok = ForEachCsvBlock(&reader, 16384, threads, [&](const CsvRowBlock& b, std::string* err) {
    for (size_t r = 0; r < b.rows(); ++r) {
      const double* v = b.row(r);
      bool any = false;
      for (int c : measured) any |= !std::isnan(v[c]);
      if (!any) {
        *err = RowWithoutMeasurement(path, b.lines[r]);
        return false;
      }
      x.Add(v, b.lines[r]);
    }
    if (progress) progress(x.rows(), b.bytes, size);
    return true;
  }, error);
  if (!ok) return false;
  if (x.rows() == 0) {
    *error = path + ": no data rows after the header";
    return false;
  }
  return x.Finish(reader.text_columns(), steady, report, error);
}

}  // namespace flt
