#include "ident/steady.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ident/io/bench_log.h"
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

}  // namespace

bool ExtractSteady(const CsvTable& raw, const SteadyOptions& opt, CsvTable* steady, SteadyReport* report,
                   std::string* error) {
  *report = SteadyReport{};
  const int tc = raw.find("t");
  if (tc < 0) {
    *error = raw.source + ": steady-state extraction needs a time column 't' (seconds)";
    return false;
  }
  std::vector<int> in_cols, meas_cols, aux_cols;
  for (auto n : kInputNames)
    if (raw.has(n)) in_cols.push_back(raw.find(n));
  for (const auto& n : kMeasuredNames)
    if (raw.has(n)) meas_cols.push_back(raw.find(n));
  for (const auto& n : AuxiliaryNames(raw))
    if (n != "t") aux_cols.push_back(raw.find(n));
  if (in_cols.empty() || meas_cols.empty()) {
    *error = raw.source + ": needs input columns (eta1 ...) and measured columns (Fx ... Tz)";
    return false;
  }
  *steady = CsvTable{};
  steady->source = raw.source + " (steady)";
  for (int c : in_cols) steady->add_column(raw.names[c], {});
  for (int c : meas_cols) {
    steady->add_column(raw.names[c], {});
    steady->add_column(raw.names[c] + "_sd", {});
  }
  steady->add_column("samples", {});
  steady->add_column("t", {});
  for (int c : aux_cols) steady->add_column(raw.names[c], {});

  const auto& t = raw.cols[tc];
  const size_t n = raw.rows();
  size_t b = 0;
  std::vector<double> vals;
  while (b < n) {
    size_t e = b + 1;
    auto same = [&](size_t r) {
      for (int c : in_cols)
        if (raw.cols[c][r] != raw.cols[c][b]) return false;
      return true;
    };
    while (e < n && same(e)) ++e;
    ++report->segments;
    const int line = raw.line_of_row[b];
    // Window: after the settling time, optionally only the last window_s seconds.
    size_t wb = b;
    while (wb < e && t[wb] - t[b] < opt.settle_s) ++wb;
    if (opt.window_s > 0)
      while (wb < e && t[e - 1] - t[wb] > opt.window_s) ++wb;
    std::string why;
    if (static_cast<int>(e - wb) < opt.min_samples) {
      why = "too short: " + std::to_string(e - wb) + " samples after the " + Fmt(opt.settle_s) + " s settling time (need " +
            std::to_string(opt.min_samples) + ")";
    }
    std::vector<Stats> stats(meas_cols.size());
    int present = 0;
    for (size_t m = 0; m < meas_cols.size() && why.empty(); ++m) {
      vals.clear();
      for (size_t r = wb; r < e; ++r)
        if (!std::isnan(raw.cols[meas_cols[m]][r])) vals.push_back(raw.cols[meas_cols[m]][r]);
      if (static_cast<int>(vals.size()) < opt.min_samples) {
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
      if (std::abs(d) > opt.drift_sigma * se && std::abs(d) > 1e-12) {
        why = "not settled: " + raw.names[meas_cols[m]] + " changes by " + Fmt(d) + " " + UnitOf(raw.names[meas_cols[m]]) +
              " between the halves of the window (" + Fmt(std::abs(d) / se) + " standard errors, limit " +
              Fmt(opt.drift_sigma) + ")";
      }
    }
    if (why.empty() && present == 0) why = "no measured channel has enough samples";
    if (!why.empty()) {
      report->dropped.push_back({line, why});
      b = e;
      continue;
    }
    ++report->kept;
    size_t col = 0;
    for (int c : in_cols) steady->cols[col++].push_back(raw.cols[c][b]);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (size_t m = 0; m < meas_cols.size(); ++m) {
      steady->cols[col++].push_back(stats[m].n ? stats[m].mean : nan);
      steady->cols[col++].push_back(stats[m].n ? stats[m].sd : nan);
    }
    steady->cols[col++].push_back(static_cast<double>(e - wb));
    steady->cols[col++].push_back(0.5 * (t[wb] + t[e - 1]));
    for (int c : aux_cols) {
      double s = 0;
      int k = 0;
      for (size_t r = wb; r < e; ++r)
        if (!std::isnan(raw.cols[c][r])) s += raw.cols[c][r], ++k;
      steady->cols[col++].push_back(k ? s / k : nan);
    }
    steady->line_of_row.push_back(line);
    b = e;
  }
  if (report->kept == 0) {
    *error = raw.source + ": no segment settled (" + std::to_string(report->segments) + " segments, all dropped" +
             (report->dropped.empty() ? std::string(")") : "; first: line " + std::to_string(report->dropped[0].first_line) + ": " + report->dropped[0].reason + ")");
    return false;
  }
  return true;
}

}  // namespace flt
