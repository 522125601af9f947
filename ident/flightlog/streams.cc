#include "ident/flightlog/streams.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace flt::flightlog {

void Stream::add_row(double time, const std::vector<double>& row) {
  t.push_back(time);
  if (values.size() < row.size()) values.resize(row.size());
  for (size_t i = 0; i < row.size(); ++i) values[i].push_back(row[i]);
}

bool MergeStreams(const std::vector<Stream>& streams, size_t base, std::vector<double>* t,
                  std::vector<std::string>* names, std::vector<std::vector<double>>* cols, MergeReport* report,
                  std::string* error) {
  *report = MergeReport{};
  t->clear();
  names->clear();
  cols->clear();
  if (base >= streams.size() || streams[base].t.empty()) {
    *error = "no rows in the stream that carries the commands";
    return false;
  }
  double lo = -INFINITY, hi = INFINITY;
  for (const auto& s : streams) {
    if (s.t.empty()) continue;
    lo = std::max(lo, s.t.front());
    hi = std::min(hi, s.t.back());
    std::vector<double> dt;
    for (size_t i = 1; i < s.t.size(); ++i) dt.push_back(s.t[i] - s.t[i - 1]);
    double med = 0, worst = 0;
    int gaps = 0;
    if (!dt.empty()) {
      std::vector<double> d = dt;
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      med = d[d.size() / 2];
      for (double x : dt)
        if (x > 1.5 * med) ++gaps, worst = std::max(worst, x);
    }
    char b[256];
    std::snprintf(b, sizeof b, "%s: %zu rows, %.1f Hz (median interval), %d gaps over 1.5x it (longest %.3f s)",
                  s.name.c_str(), s.t.size(), med > 0 ? 1 / med : 0.0, gaps, worst);
    report->notes.push_back(b);
  }
  if (!(lo <= hi)) {
    *error = "the logged streams do not overlap in time";
    return false;
  }
  const Stream& b = streams[base];
  report->base_rows = b.t.size();
  for (double x : b.t)
    if (x >= lo && x <= hi) t->push_back(x);
  report->kept_rows = t->size();
  for (size_t si = 0; si < streams.size(); ++si) {
    const Stream& s = streams[si];
    for (size_t c = 0; c < s.channels.size(); ++c) {
      names->push_back(s.channels[c]);
      std::vector<double> v(t->size(), std::nan(""));
      if (!s.t.empty() && c < s.values.size()) {
        const auto& sv = s.values[c];
        size_t j = 0;
        for (size_t i = 0; i < t->size(); ++i) {
          const double x = (*t)[i];
          while (j + 1 < s.t.size() && s.t[j + 1] <= x) ++j;
          if (si == base || j + 1 >= s.t.size() || s.t[j] == x) {
            v[i] = sv[j];
          } else {
            const double w = (x - s.t[j]) / (s.t[j + 1] - s.t[j]);
            v[i] = sv[j] + w * (sv[j + 1] - sv[j]);
          }
        }
      }
      cols->push_back(std::move(v));
    }
  }
  return true;
}

}  // namespace flt::flightlog
