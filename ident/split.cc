#include "ident/split.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "ident/io/bench_log.h"

namespace flt {

bool SplitLateral(const CsvTable& log, const std::string& column, double tol, SplitResult* out, std::string* error) {
  *out = SplitResult{};
  const int fc = log.find(column);
  if (fc < 0) {
    *error = log.source + ": no column '" + column + "' to split";
    return false;
  }
  auto get = [&](const char* name, size_t r) {
    int c = log.find(name);
    return c < 0 ? 0.0 : log.cols[c][r];
  };
  if (!log.has("theta1")) {
    *error = log.source + ": the lateral split needs column 'theta1' (upper deflection reversed in pairs)";
    return false;
  }
  out->aux_names = AuxiliaryNames(log);
  std::vector<int> aux_cols;
  for (const auto& a : out->aux_names) aux_cols.push_back(log.find(a));

  // Key: the commands other than theta1, quantised by the tolerance.
  auto q = [&](double v) { return static_cast<long long>(std::llround(v / tol)); };
  using Key = std::tuple<long long, long long, long long, long long, long long, long long>;
  std::map<Key, std::vector<int>> open;  // unmatched rows waiting for a partner
  std::vector<int> lateral;
  for (size_t r = 0; r < log.rows(); ++r) {
    if (std::isnan(log.cols[fc][r])) continue;
    const double th1 = get("theta1", r);
    if (std::abs(th1) <= tol) {
      out->zero_rows.push_back(static_cast<int>(r));
      continue;
    }
    Key k{q(get("eta1", r)), q(get("eta2", r)), q(get("theta2", r)), q(get("delta1", r)), q(get("delta2", r)),
          q(std::abs(th1))};
    auto& waiting = open[k];
    int partner = -1;
    for (size_t i = waiting.size(); i-- > 0;) {  // the nearest earlier row of opposite sign
      if ((get("theta1", waiting[i]) > 0) != (th1 > 0)) {
        partner = waiting[i];
        waiting.erase(waiting.begin() + static_cast<long>(i));
        break;
      }
    }
    if (partner < 0) {
      waiting.push_back(static_cast<int>(r));
      continue;
    }
    const int rp = th1 > 0 ? static_cast<int>(r) : partner;
    const int rm = th1 > 0 ? partner : static_cast<int>(r);
    SplitPair p;
    p.row_plus = rp;
    p.row_minus = rm;
    p.eta1 = get("eta1", rp);
    p.eta2 = get("eta2", rp);
    p.theta1 = std::abs(th1);
    p.theta2 = get("theta2", rp);
    const double fp = log.cols[fc][rp], fm = log.cols[fc][rm];
    p.upper = 0.5 * (fp - fm);
    p.lower = 0.5 * (fp + fm);
    for (int c : aux_cols) p.aux.push_back(0.5 * (log.cols[c][rp] + log.cols[c][rm]));
    out->pairs.push_back(std::move(p));
  }
  for (auto& [k, rows] : open)
    for (int r : rows) out->unpaired_rows.push_back(r);
  std::sort(out->unpaired_rows.begin(), out->unpaired_rows.end());

  // Oddness check per lower setting.
  using LKey = std::tuple<long long, long long, long long>;
  std::map<LKey, std::vector<double>> lower_by_setting;
  for (const auto& p : out->pairs) lower_by_setting[{q(p.eta1), q(p.eta2), q(p.theta2)}].push_back(p.lower);
  for (int r : out->zero_rows)
    lower_by_setting[{q(get("eta1", r)), q(get("eta2", r)), q(get("theta2", r))}].push_back(log.cols[fc][r]);
  double ss = 0;
  int m = 0;
  for (auto& [k, v] : lower_by_setting) {
    if (v.size() < 2) continue;
    double mean = 0;
    for (double x : v) mean += x;
    mean /= v.size();
    for (double x : v) {
      const double d = (x - mean) * std::sqrt(v.size() / (v.size() - 1.0));  // unbiased spread
      ss += d * d;
      out->odd_max = std::max(out->odd_max, std::abs(x - mean));
      ++m;
    }
  }
  out->n_checks = m;
  out->odd_rms = m ? std::sqrt(ss / m) : 0;

  // Lower symmetry: settings at +theta2 and -theta2 with the same throttles.
  double sym_ss = 0, inv_n = 0;
  for (const auto& [k, v] : lower_by_setting) {
    const auto& [e1, e2, t2] = k;
    if (t2 <= 0) continue;
    auto mirror = lower_by_setting.find({e1, e2, -t2});
    if (mirror == lower_by_setting.end()) continue;
    auto mean = [](const std::vector<double>& x) {
      double s = 0;
      for (double y : x) s += y;
      return s / double(x.size());
    };
    LowerSymmetry c;
    c.eta1 = double(e1) * tol;
    c.eta2 = double(e2) * tol;
    c.theta2 = double(t2) * tol;
    c.lower_plus = mean(v);
    c.lower_minus = mean(mirror->second);
    c.n_plus = static_cast<int>(v.size());
    c.n_minus = static_cast<int>(mirror->second.size());
    sym_ss += c.deviation() * c.deviation();
    inv_n += 1.0 / c.n_plus + 1.0 / c.n_minus;
    out->sym_max = std::max(out->sym_max, std::abs(c.deviation()));
    out->symmetry.push_back(c);
  }
  if (!out->symmetry.empty()) {
    out->sym_rms = std::sqrt(sym_ss / double(out->symmetry.size()));
    out->sym_noise = out->odd_rms * std::sqrt(inv_n / double(out->symmetry.size()));
  }
  return true;
}

}  // namespace flt
