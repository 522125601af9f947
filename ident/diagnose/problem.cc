#include "ident/diagnose/problem.h"

#include <algorithm>
#include <cmath>

#include "runtime/model/polynomial.h"

namespace flt::diagnose {

bool SegmentStart(const Problem& p, int r) {
  return r == 0 || std::binary_search(p.segment_starts.begin(), p.segment_starts.end(), r);
}

// The odd rule is the runtime's (runtime/model/polynomial.h: FactorValue, OddSign).
double EvalFactors(const Problem& p, const std::vector<Factor>& f, int r) {
  double v = 1.0;
  for (const auto& k : f) v *= FactorValue(p.x(r, k.var), k.pow, p.odd == k.var);
  return v;
}

Eigen::VectorXd TermColumn(const Problem& p, const std::vector<Factor>& f) {
  const int n = static_cast<int>(p.x.rows());
  Eigen::VectorXd c(n);
  for (int r = 0; r < n; ++r) {
    const double s = p.odd >= 0 ? OddSign(p.x(r, p.odd)) : 1.0;
    c[r] = s * EvalFactors(p, f, r);
  }
  return c;
}

Eigen::VectorXd Prediction(const Problem& p) {
  Eigen::VectorXd pred = Eigen::VectorXd::Zero(p.x.rows());
  for (const auto& t : p.model) pred += t.coef * TermColumn(p, t.factors);
  return pred;
}

std::string FormatFactors(const Problem& p, const std::vector<Factor>& f) {
  if (f.empty()) return "1";
  std::string s;
  for (const auto& k : f) {
    if (!s.empty()) s += "*";
    s += p.names[k.var];
    if (k.pow != 1) s += "^" + std::to_string(k.pow);
  }
  return s;
}

}  // namespace flt::diagnose
