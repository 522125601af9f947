#include "ident/fit/component_fit.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "ident/fit/least_squares.h"

namespace flt {

std::vector<Monomial> SecondOrderBasis(const std::vector<int>& inputs, int max_degree, int odd_var) {
  std::vector<Monomial> out;
  std::vector<int> vars = inputs;
  std::sort(vars.begin(), vars.end());
  std::vector<std::pair<int, int>> cur;
  std::function<void(size_t, int)> rec = [&](size_t start, int deg) {
    if (deg > 0) {
      Monomial m;
      for (auto [v, p] : cur) {
        m.var[m.num_factors] = static_cast<uint8_t>(v);
        m.pow[m.num_factors] = static_cast<uint8_t>(p);
        ++m.num_factors;
      }
      if (odd_var < 0 || m.power_of(odd_var) > 0) out.push_back(m);
    }
    if (deg == max_degree) return;
    for (size_t i = start; i < vars.size(); ++i) {
      for (int p = 1; deg + p <= max_degree; ++p) {
        cur.push_back({vars[i], p});
        rec(i + 1, deg + p);
        cur.pop_back();
      }
    }
  };
  rec(0, 0);
  std::sort(out.begin(), out.end());
  if (odd_var < 0) out.insert(out.begin(), Monomial{});
  return out;
}

namespace {

// Design-matrix entry: the term as the runtime evaluates it (TermValue: sign(d) * P(|d|) for a
// component odd in d), on inputs divided by their positive scales (which commutes with |.|
// and sign, so unscaling the coefficients by ScaleOf gives the physical-unit model).
double Column(const Monomial& m, const Eigen::MatrixXd& x, const std::vector<double>& scale, int odd_var, int r) {
  double xs[kMaxVars] = {};
  for (int i = 0; i < m.num_factors; ++i) xs[m.var[i]] = x(r, m.var[i]) / scale[m.var[i]];
  if (odd_var >= 0) xs[odd_var] = x(r, odd_var) / scale[odd_var];
  return TermValue(m, xs, odd_var);
}

double ScaleOf(const Monomial& m, const std::vector<double>& scale) {
  double s = 1.0;
  for (int i = 0; i < m.num_factors; ++i) s *= std::pow(scale[m.var[i]], m.pow[i]);
  return s;
}

}  // namespace

bool FitComponent(const ComponentData& data, const std::vector<std::string>& var_names, const FitSettings& settings,
                  ComponentFit* out, std::string* error) {
  *out = ComponentFit{};
  const int n = static_cast<int>(data.y.size());
  ComponentInfo& info = out->info;
  info.unit = data.unit;
  info.n = n;
  info.robust = settings.robust;
  if (data.odd_var >= 0) info.odd_in = var_names[data.odd_var];

  // Inputs that vary in the data; scale each by its largest magnitude.
  std::vector<int> inputs;
  std::vector<double> scale(data.x.cols(), 1.0);
  for (int v : data.inputs) {
    const double lo = data.x.col(v).minCoeff(), hi = data.x.col(v).maxCoeff();
    if (hi - lo <= 1e-12 * std::max(1.0, std::abs(hi))) {
      if (v == data.odd_var) {
        *error = data.name + ": '" + var_names[v] + "' does not vary in the data, nothing to fit";
        return false;
      }
      out->excluded.push_back(var_names[v] + " (constant at " + std::to_string(lo) + " in the data)");
      continue;
    }
    inputs.push_back(v);
    scale[v] = std::max(std::abs(lo), std::abs(hi));
    info.inputs.push_back(var_names[v]);
  }
  std::vector<Monomial> basis = SecondOrderBasis(inputs, settings.max_degree, data.odd_var);
  info.basis_size = static_cast<int>(basis.size());
  if (n < 3) {
    *error = data.name + ": only " + std::to_string(n) + " samples";
    return false;
  }

  Eigen::MatrixXd X(n, basis.size());
  for (size_t k = 0; k < basis.size(); ++k)
    for (int r = 0; r < n; ++r) X(r, k) = Column(basis[k], data.x, scale, data.odd_var, r);
  Eigen::VectorXd y = data.y;

  // X = Q R: the columns of R have the inner products of the columns of X, so independence
  // is decided on the small (p+1) x (p+1) factor instead of the n-row design.
  const ReducedSystem plain_sys = Reduce(X, y);
  std::vector<int> active = IndependentColumns(plain_sys.R.leftCols(basis.size()));
  for (size_t k = 0, a = 0; k < basis.size(); ++k) {
    if (a < active.size() && active[a] == static_cast<int>(k)) {
      ++a;
      continue;
    }
    out->excluded.push_back(FormatMonomial(basis[k], var_names) + " (not separable from the other terms in this data)");
    info.pruned.push_back(FormatMonomial(basis[k], var_names));
  }
  if (static_cast<int>(active.size()) >= n) {
    *error = data.name + ": " + std::to_string(n) + " samples cannot determine " + std::to_string(active.size()) + " terms";
    return false;
  }

  // Robust: Huber weights from a robust fit of the full basis, then weighted rows throughout.
  Eigen::VectorXd wsqrt = Eigen::VectorXd::Ones(n);
  double huber_delta = 0;
  if (settings.robust) {
    LsqResult ols;
    if (!SolveSubset(plain_sys, active, false, &ols, error)) return false;
    Eigen::VectorXd res = y;
    for (size_t k = 0; k < active.size(); ++k) res -= X.col(active[k]) * ols.coef[k];
    std::vector<double> a(n);
    for (int r = 0; r < n; ++r) a[r] = std::abs(res[r]);
    std::nth_element(a.begin(), a.begin() + n / 2, a.end());
    huber_delta = settings.huber_k * 1.4826 * std::max(a[n / 2], 1e-300);
    LsqResult rob;
    if (!SolveRobust(X, y, active, huber_delta, false, &rob, error)) return false;
    res = y;
    for (size_t k = 0; k < active.size(); ++k) res -= X.col(active[k]) * rob.coef[k];
    for (int r = 0; r < n; ++r) {
      const double e = std::abs(res[r]);
      if (e > huber_delta) {
        wsqrt[r] = std::sqrt(huber_delta / e);
        ++out->downweighted;
      }
    }
  }
  const Eigen::VectorXd yw = wsqrt.asDiagonal() * y;
  const ReducedSystem sys = settings.robust ? Reduce(wsqrt.asDiagonal() * X, yw) : plain_sys;
  const double ybar_w = yw.sum() / n;  // weighted rows: TSS of the weighted response
  const double tss = (yw.array() - ybar_w).square().sum();
  auto r2_of = [&](double rss) { return tss > 0 ? 1.0 - rss / tss : 0.0; };
  auto bic_of = [&](double rss, int p) { return n * std::log(std::max(rss, 1e-300) / n) + p * std::log(double(n)); };

  LsqResult fit;
  if (!SolveSubset(sys, active, true, &fit, error)) return false;
  out->r2_full = r2_of(fit.rss);
  double bic = bic_of(fit.rss, static_cast<int>(active.size()));
  const bool has_intercept = data.odd_var < 0;
  while (settings.prune && active.size() > 1) {
    int worst = -1;
    double tmin = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < active.size(); ++k) {
      if (has_intercept && active[k] == 0) continue;
      const double t = std::abs(fit.coef[k] / fit.se[k]);
      const double tt = std::isfinite(t) ? t : 0.0;
      if (tt < tmin) tmin = tt, worst = static_cast<int>(k);
    }
    if (worst < 0) break;
    std::vector<int> trial = active;
    trial.erase(trial.begin() + worst);
    LsqResult tf;
    if (!SolveSubset(sys, trial, true, &tf, error)) return false;
    const double tb = bic_of(tf.rss, static_cast<int>(trial.size()));
    if (tb >= bic) break;
    PruneStep st;
    st.monomial = FormatMonomial(basis[active[worst]], var_names);
    st.t = tmin;
    st.r2_after = r2_of(tf.rss);
    st.bic_after = tb;
    out->pruned.push_back(st);
    info.pruned.push_back(st.monomial);
    active = trial;
    fit = tf;
    bic = tb;
  }

  LsqResult final_fit = fit;
  if (settings.robust && !SolveRobust(X, y, active, huber_delta, true, &final_fit, error)) return false;
  // Plain (unweighted) residuals for the quality figures users compare.
  Eigen::VectorXd res = y;
  for (size_t k = 0; k < active.size(); ++k) res -= X.col(active[k]) * final_fit.coef[k];
  out->residuals = res;
  const double rss = res.squaredNorm();
  const double ybar = y.mean();
  const double tss_plain = (y.array() - ybar).square().sum();
  const int p = static_cast<int>(active.size());
  info.r2 = tss_plain > 0 ? 1.0 - rss / tss_plain : 0.0;
  info.r2_adj = n - p > 0 ? 1.0 - (1.0 - info.r2) * (n - 1) / double(n - p) : info.r2;
  info.rmse = std::sqrt(rss / n);

  // k-fold CV on the selected columns: exact fold residuals from per-fold reductions.
  const int k = std::max(2, std::min(settings.cv_folds, n / std::max(p + 1, 2)));
  if (n >= 2 * (p + 1)) {
    std::vector<ReducedSystem> folds(k);
    for (int f = 0; f < k; ++f) {
      std::vector<int> rows;
      for (int r = f; r < n; r += k) rows.push_back(r);
      Eigen::MatrixXd Xf(rows.size(), X.cols());
      Eigen::VectorXd yf(rows.size());
      for (size_t i = 0; i < rows.size(); ++i) Xf.row(i) = X.row(rows[i]), yf[i] = y[rows[i]];
      folds[f] = Reduce(Xf, yf);
    }
    double press = 0;
    bool ok = true;
    for (int f = 0; f < k && ok; ++f) {
      std::vector<const ReducedSystem*> train;
      for (int g = 0; g < k; ++g)
        if (g != f) train.push_back(&folds[g]);
      LsqResult cf;
      ok = SolveSubset(Stack(train), active, false, &cf, error);
      if (ok) press += SubsetRss(folds[f], active, cf.coef);
    }
    if (!ok) return false;
    info.r2_cv = tss_plain > 0 ? 1.0 - press / tss_plain : 0.0;
    info.rmse_cv = std::sqrt(press / n);
  }

  for (size_t j = 0; j < active.size(); ++j) {
    TermInfo t;
    t.monomial = basis[active[j]];
    const double s = ScaleOf(t.monomial, scale);
    t.coef = final_fit.coef[j] / s;
    t.se = final_fit.se[j] / s;
    info.terms.push_back(t);
  }
  if (info.r2 < settings.r2_warn) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "R^2 %.4f is below %.2f (the paper's acceptance figure)", info.r2, settings.r2_warn);
    info.warnings.push_back(buf);
  }
  if (std::isfinite(info.r2_cv) && info.r2 - info.r2_cv > 0.05) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "cross-validated R^2 %.4f is well below R^2 %.4f: the model may be over-fitted",
                  info.r2_cv, info.r2);
    info.warnings.push_back(buf);
  }
  if (settings.robust) {
    info.extra["robust_loss"] = {{"kind", "huber"}, {"delta", huber_delta}, {"rows_downweighted", out->downweighted}};
  }
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : out->pruned) steps.push_back({{"monomial", s.monomial}, {"t", s.t}, {"r2_after", s.r2_after}});
  info.extra["pruning"] = {{"rule", "backward elimination by |t|, stopped by BIC"},
                           {"r2_before", out->r2_full},
                           {"steps", steps}};
  return true;
}

}  // namespace flt
