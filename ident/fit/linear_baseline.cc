#include "ident/fit/linear_baseline.h"

#include <cmath>

#include "ident/fit/least_squares.h"

namespace flt {

namespace {

struct LinearShape {
  const char* name;
  const char* unit;
  int deflection;  // multiplies every term, or -1 (affine in the throttles)
};

constexpr LinearShape kShapes[] = {
    {"Fz", "N", -1}, {"Tz", "N*m", -1}, {"Fx_upper", "N", kTheta1}, {"Fx_lower", "N", kTheta2}};

std::string TermName(int deflection, int eta) {
  std::string s = eta < 0 ? "" : kInputNames[eta];
  if (deflection >= 0) s = s.empty() ? kInputNames[deflection] : s + "*" + kInputNames[deflection];
  return s.empty() ? "1" : s;
}

bool FitOne(const ComponentData& d, const LinearShape& shape, nlohmann::json* out, std::string* error) {
  const int n = static_cast<int>(d.y.size());
  const int etas[3] = {-1, kEta1, kEta2};
  if (n < 6) {
    *error = std::string(shape.name) + ": " + std::to_string(n) + " rows, too few for 3 linear coefficients";
    return false;
  }
  // The terms as the runtime evaluates them: a surface force is odd in its deflection (TermValue;
  // each term is linear in it, so sign(d) * |d| = d and the odd form is the plain one).
  Monomial mono[3];
  for (int k = 0; k < 3; ++k) {
    if (etas[k] >= 0) mono[k] = MakeMonomial({{etas[k], 1}});
    if (shape.deflection >= 0) mono[k] = etas[k] >= 0 ? MakeMonomial({{etas[k], 1}, {shape.deflection, 1}})
                                                      : MakeMonomial({{shape.deflection, 1}});
  }
  Eigen::MatrixXd X(n, 3);
  double x[kMaxVars] = {};
  for (int r = 0; r < n; ++r) {
    for (int v = 0; v < kNumInputs && v < d.x.cols(); ++v) x[v] = d.x(r, v);
    for (int k = 0; k < 3; ++k) X(r, k) = TermValue(mono[k], x, shape.deflection);
  }
  Eigen::Vector3d scale;
  for (int k = 0; k < 3; ++k) {
    scale[k] = X.col(k).cwiseAbs().maxCoeff();
    if (!(scale[k] > 0)) {
      *error = std::string(shape.name) + ": column " + TermName(shape.deflection, etas[k]) +
               " is zero in the data; the linear baseline cannot be determined";
      return false;
    }
    X.col(k) /= scale[k];
  }
  if (IndependentColumns(X).size() != 3) {
    *error = std::string(shape.name) + ": the data do not separate the throttles (" + TermName(shape.deflection, -1) +
             ", eta1, eta2 terms are collinear); the linear baseline needs both throttles varied";
    return false;
  }
  LsqResult fit;
  if (!SolveSubset(Reduce(X, d.y), {0, 1, 2}, true, &fit, error)) {
    *error = std::string(shape.name) + ": " + *error;
    return false;
  }
  nlohmann::json terms = nlohmann::json::array();
  for (int k = 0; k < 3; ++k) {
    nlohmann::json t = {{"monomial", TermName(shape.deflection, etas[k])}, {"coef", fit.coef[k] / scale[k]}};
    if (std::isfinite(fit.se[k])) t["se"] = fit.se[k] / scale[k];
    terms.push_back(t);
  }
  const double mean = d.y.mean();
  const double tss = (d.y.array() - mean).square().sum();
  const double rss = (X * fit.coef - d.y).squaredNorm();
  *out = {{"unit", shape.unit},
          {"n", n},
          {"r2", tss > 0 ? 1.0 - rss / tss : 0.0},
          {"rmse", std::sqrt(rss / n)},
          {"terms", terms}};
  return true;
}

}  // namespace

bool FitLinearBaseline(const std::vector<ComponentData>& data, nlohmann::json* out, std::string* error) {
  nlohmann::json comps = nlohmann::json::object();
  for (const LinearShape& shape : kShapes) {
    const ComponentData* d = nullptr;
    for (const auto& c : data)
      if (c.name == shape.name) d = &c;
    if (d == nullptr) {
      *error = std::string("no ") + shape.name +
               " data (the linear baseline needs Fz and Tz rows and reversed theta1 pairs for Fx_upper/Fx_lower)";
      return false;
    }
    if (!FitOne(*d, shape, &comps[shape.name], error)) return false;
  }
  *out = {{"format", kLinearBaselineFormat},
          {"version", kLinearBaselineVersion},
          {"definition",
           "Fz = fz0 + fz1*eta1 + fz2*eta2; Tz = tz0 + tz1*eta1 + tz2*eta2; "
           "Fx_upper = theta1*(cu0 + cu1*eta1 + cu2*eta2); Fx_lower = theta2*(cl0 + cl1*eta1 + cl2*eta2); "
           "composed into the 6-DoF wrench as the nonlinear model (DESIGN.md)"},
          {"components", comps}};
  return true;
}

}  // namespace flt
