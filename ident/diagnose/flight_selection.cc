#include "ident/diagnose/flight_selection.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "ident/diagnose/flight_sizing.h"
#include "ident/diagnose/stats.h"

namespace flt::diagnose {

bool DiagnoseAxes(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                  const std::set<std::string>& responses, const FlightDiagnoseOptions& opt, double kernel_sigma_rows,
                  std::vector<FlightFinding>* screened, std::vector<std::string>* notes, std::string* error) {
  const FlightReplay& r = ctx.replay;
  const int nt = static_cast<int>(train.size());
  constexpr int kAttempts = 4;
  for (int ax = 0; ax < 6; ++ax) {
    std::set<std::string> excluded;  // hypotheses whose fitted size no such cause can have
    for (int attempt = 0; attempt < kAttempts; ++attempt) {
      Problem pb;
      pb.component = kFlightAxis[ax];
      pb.unit = ax < 3 ? "N" : "N*m";
      pb.intercept = false;
      pb.y.resize(nt);
      for (int i = 0; i < nt; ++i) pb.y[i] = r.residual(train[i], ax);
      std::map<std::string, int> var_col;
      std::vector<Eigen::VectorXd> cols;
      std::vector<int> hyp_param, hyp_col, hyp_var;
      for (size_t q = 0; q < ps.size(); ++q) {
        const FlightHypothesis& P = ps[q];
        if (responses.count(P.var) || excluded.count(P.id)) continue;
        Eigen::VectorXd s(nt);
        for (int i = 0; i < nt; ++i) s[i] = P.S(train[i], ax);
        if (s.cwiseAbs().maxCoeff() < 1e-12) continue;
        if (!var_col.count(P.var)) {
          var_col[P.var] = static_cast<int>(pb.names.size());
          pb.names.push_back(P.var);
          pb.units.push_back(P.var_unit);
          pb.words.push_back(P.var);
          Eigen::VectorXd x(nt);
          for (int i = 0; i < nt; ++i) x[i] = P.x[train[i]];
          cols.push_back(x);
        }
        hyp_var.push_back(var_col[P.var]);
        hyp_col.push_back(static_cast<int>(pb.names.size()));
        pb.names.push_back("d" + std::string(kFlightAxis[ax]) + "/d" + P.id);
        pb.units.push_back(pb.unit + " per " + P.unit);
        pb.words.push_back("sensitivity of " + std::string(kFlightAxis[ax]) + " to " + P.id);
        cols.push_back(s);
        hyp_param.push_back(static_cast<int>(q));
      }
      if (hyp_param.empty()) break;
      pb.x.resize(nt, static_cast<int>(cols.size()));
      for (size_t c = 0; c < cols.size(); ++c) pb.x.col(static_cast<int>(c)) = cols[c];
      Options eo = opt.engine;
      eo.alpha = opt.engine.alpha / 6;
      eo.min_effect_abs = ax < 3 ? opt.min_force_n : opt.min_torque_nm;
      eo.dictionary.order = false;
      eo.dictionary.warmup_fractions.clear();
      eo.dictionary.extensions = {[&](Problem* p, std::vector<Hypothesis>* hs, std::vector<DerivedColumn>*) {
        for (size_t h = 0; h < hyp_param.size(); ++h) {
          const FlightHypothesis& P = ps[hyp_param[h]];
          Hypothesis y;
          y.id = P.id;
          y.family = Family::kCustom;
          y.cause = P.cause;
          y.form = P.law;
          y.vars = {hyp_var[h]};
          y.terms = {{{{hyp_col[h], 1}}, 1.0}};
          hs->push_back(y);
        }
        (void)p;
      }};
      Diagnosis dg;
      if (!Diagnose(pb, eo, &dg, error)) return false;
      for (const auto& n2 : dg.notes) notes->push_back(std::string(kFlightAxis[ax]) + ": " + n2);
      if (dg.findings.empty()) break;
      // Standard errors from the joint fit of the accepted columns and the residual's own
      // autocorrelation (HacCovariance).
      Eigen::MatrixXd X(nt, dg.findings.size());
      std::vector<int> fparam;
      for (size_t f = 0; f < dg.findings.size(); ++f) {
        int q = -1;
        for (size_t h = 0; h < hyp_param.size(); ++h)
          if (ps[hyp_param[h]].id == dg.findings[f].hypothesis.id) q = static_cast<int>(h);
        X.col(static_cast<int>(f)) = pb.x.col(hyp_col[q]);
        fparam.push_back(hyp_param[q]);
      }
      Eigen::VectorXd beta = SolveLeastSquares(X, pb.y), z;
      if (!RefineNonlinear(ctx, ps, fparam, train, ax, pb.y, &X, &beta, &z, error)) return false;
      const Eigen::VectorXd b = SolveLeastSquares(X, z);
      for (size_t f = 0; f < fparam.size(); ++f) beta[static_cast<int>(f)] = ps[fparam[f]].nonlinear ? beta[static_cast<int>(f)] + b[static_cast<int>(f)] : b[static_cast<int>(f)];
      const Eigen::VectorXd e = z - X * b;
      const Eigen::MatrixXd cov = HacCovariance(X, e, kernel_sigma_rows);
      // A size beyond what the cause can be says the residual is not that cause: the axis is
      // diagnosed again without it (an obstacle moves both rotors' heights together, and a shape
      // of the far rotor scaled by 13 can fit the near rotor's effect best).
      bool retry = false;
      for (size_t f = 0; f < dg.findings.size() && attempt + 1 < kAttempts; ++f) {
        const FlightHypothesis& P = ps[fparam[f]];
        if (P.InBounds(beta[static_cast<int>(f)])) continue;
        notes->push_back(std::string(kFlightAxis[ax]) + ": the residual is best fitted by " + P.id + " but with c = " +
                           FmtG(beta[static_cast<int>(f)]) + " " + P.unit + ", beyond what that cause can be (" + P.bound +
                           "): not this cause; the axis is diagnosed again without it");
        excluded.insert(P.id);
        retry = true;
      }
      if (retry) continue;
      for (size_t f = 0; f < dg.findings.size(); ++f) {
        const FlightHypothesis& P = ps[fparam[f]];
        if (!P.InBounds(beta[static_cast<int>(f)])) {
          notes->push_back(std::string(kFlightAxis[ax]) + ": the residual is best fitted by " + P.id + " but with c = " +
                             FmtG(beta[static_cast<int>(f)]) + " " + P.unit + ", beyond what that cause can be (" + P.bound +
                             "): not a finding; the cause is something the dictionary lacks");
          continue;
        }
        FlightFinding ff;
        ff.axis = kFlightAxis[ax];
        ff.param = P.id;
        ff.plant_keys = P.keys;
        ff.cause = P.cause;
        ff.law = P.law;
        ff.unit = P.unit;
        ff.value = beta[static_cast<int>(f)];
        ff.se = std::sqrt(std::max(cov(f, f), 0.0));
        ff.engine = dg.findings[f];
        if (ff.engine.ambiguous && !ff.engine.alternatives.empty())
          ff.experiment = Manoeuvre(P.id, ff.engine.alternatives.front().id);
        screened->push_back(ff);
      }
      break;
    }
  }
  return true;
}


namespace {

// Linear singles sized on the replay after the screen: the best this many.
constexpr size_t kResized = 4;
// Causes whose weighted sensitivities correlate more than this are not combined.
constexpr double kCollinear = 0.95;
// A size within this many standard errors of no change is no cause.
constexpr double kSignificant = 3.0;
// A candidate whose linear fit changes no axis by this fraction of an effect worth a finding is
// not sized on the replay (a lag far from the plant's can be larger than its secant says).
constexpr double kNear = 0.3;

// The chi-square (1 dof) quantile exceeded with probability p.
double ChiSquare1Above(double p) {
  double lo = 0, hi = 40;
  for (int i = 0; i < 100; ++i) {
    const double z = 0.5 * (lo + hi);
    (NormalTwoSided(z) > p ? lo : hi) = z;
  }
  return lo * lo;
}

// What `to` changes against `from`: per axis, the RMS over the fitted and held-out rows of the
// difference of their residuals (the predicted effect, free of the measurement's noise).
void Contribution(const CauseFit& from, const CauseFit& to, const FlightRows& rows, double out[6]) {
  for (int a = 0; a < 6; ++a) {
    double s2 = 0;
    int cnt = 0;
    for (const std::vector<int>* rs : {&rows.train, &rows.held})
      for (int k : *rs) s2 += std::pow(from.e(k, a) - to.e(k, a), 2), ++cnt;
    out[a] = cnt ? std::sqrt(s2 / cnt) : 0.0;
  }
}

// An effect worth a finding: on some axis it changes the residual by the smallest effect worth
// a finding (RMS); *axis: where it changes most against that.
bool WorthAFinding(const CauseFit& from, const CauseFit& to, const FlightRows& rows, int* axis) {
  double c[6], best = 0;
  Contribution(from, to, rows, c);
  *axis = 0;
  for (int a = 0; a < 6; ++a)
    if (c[a] / rows.floor[a] > best) best = c[a] / rows.floor[a], *axis = a;
  return best >= 1.0;
}

// A parameter's price in the parsimony penalty: an event also chooses its time on a grid.
int Parameters(const std::vector<FlightHypothesis>& ps, const std::vector<int>& hyp) {
  int k = 0;
  for (int h : hyp) k += ps[h].id.rfind("event:", 0) == 0 ? 2 : 1;
  return k;
}

// The held-out evidence for `to` over `from` in effectively independent samples (2 x the
// log-likelihood ratio), less the BIC's price of the parameters it adds.
double Evidence(const CauseFit& from, const CauseFit& to, const FlightRows& rows, double price) {
  return (from.q_held - to.q_held) / rows.dof_rows - price;
}

// The weighted six-axis linear size of P on the fitted rows against the residual y, and its gain.
double LinearSizeOf(const Eigen::MatrixXd& S, const Eigen::MatrixXd& y, const FlightRows& rows, double* gain) {
  double num = 0, den = 0;
  for (int a = 0; a < 6; ++a) {
    const double w = 1.0 / (rows.scale[a] * rows.scale[a]);
    for (int k : rows.train) num += w * S(k, a) * y(k, a), den += w * S(k, a) * S(k, a);
  }
  *gain = den > 0 ? num * num / den : 0.0;
  return den > 0 ? num / den : 0.0;
}

// The same with the better of a hypothesis's secants (*S: the one used).
double LinearSize(const FlightHypothesis& P, const Eigen::MatrixXd& y, const FlightRows& rows, double* gain,
                  const Eigen::MatrixXd** S = nullptr) {
  double c = LinearSizeOf(P.S, y, rows, gain), g2 = 0;
  if (S) *S = &P.S;
  if (P.S_large.size() == 0) return c;
  const double c2 = LinearSizeOf(P.S_large, y, rows, &g2);
  if (g2 <= *gain) return c;
  *gain = g2;
  if (S) *S = &P.S_large;
  return c2;
}

std::string Names(const std::vector<FlightHypothesis>& ps, const std::vector<int>& hyp) {
  std::string s;
  for (int h : hyp) s += (s.empty() ? "" : " + ") + ps[h].id;
  return s;
}

}  // namespace

std::vector<int> ScreenCandidates(const std::vector<FlightHypothesis>& ps, const FlightRows& rows, const Eigen::MatrixXd& residual,
                                  const std::vector<FlightFinding>& screened, int top) {
  std::set<int> out;
  auto index = [&](const std::string& id) {
    for (size_t i = 0; i < ps.size(); ++i)
      if (ps[i].id == id) return static_cast<int>(i);
    return -1;
  };
  auto causal = [&](int i) { return i >= 0 && (ps[i].apply || ps[i].keys.empty()) && ps[i].id.rfind("condition:", 0) != 0; };
  for (const FlightFinding& f : screened) {
    if (causal(index(f.param))) out.insert(index(f.param));
    for (const auto& al : f.engine.alternatives)
      if (causal(index(al.id))) out.insert(index(al.id));
  }
  std::vector<std::pair<double, int>> ranked;
  for (size_t i = 0; i < ps.size(); ++i) {
    if (!causal(static_cast<int>(i))) continue;
    double g = 0;
    LinearSize(ps[i], residual, rows, &g);
    ranked.push_back({g, static_cast<int>(i)});
  }
  std::sort(ranked.begin(), ranked.end(), std::greater<>());
  for (int i = 0; i < std::min<int>(top, static_cast<int>(ranked.size())); ++i)
    if (ranked[i].first > 0) out.insert(ranked[i].second);
  return std::vector<int>(out.begin(), out.end());
}

bool SelectCauses(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                  const std::vector<int>& candidates, const FlightDiagnoseOptions& opt, FlightDiagnosis* d, CauseFit* chosen,
                  std::string* error) {
  CauseFit null;
  null.e = ctx.replay.residual;
  ScoreResidual(rows, &null);
  *chosen = null;
  d->extended = ctx.plant;
  const int m = std::max<int>(1, static_cast<int>(candidates.size()));
  const double n_eff = std::max(2.0, rows.held.size() / rows.dof_rows);
  // A cause must give, beyond the BIC's price of its parameters, more than the noise can give
  // to the best of m candidates (Bonferroni); a second cause more than the noise can give to
  // the best of m^2 pairs.
  const double t_single = ChiSquare1Above(opt.engine.alpha / m);
  const double t_more = ChiSquare1Above(opt.engine.alpha / (double(m) * m));
  // Singles, each sized on the replay over the six axes.
  // A single cause stands unless its size sits at its bound or it makes some axis worse.
  auto stands = [&](const CauseFit& f) {
    const FlightHypothesis& P = ps[f.hyp[0]];
    if (f.at_bound >= 0) {
      d->notes.push_back(P.id + ": the replay fits best at c = " + FmtG(f.size[0]) + " " + P.unit + ", the bound of what it can be (" +
                         P.bound + "): not this cause");
      return false;
    }
    if (std::abs(f.size[0]) < kSignificant * f.se[0]) return false;  // no change, within its standard error
    for (int a = 0; a < 6; ++a)
      if (f.held_rms[a] - null.held_rms[a] >= 0.5 * rows.floor[a]) {
        d->notes.push_back(P.id + " (c = " + FmtG(f.size[0]) + " " + P.unit + ") makes the held-out residual on " + kFlightAxis[a] +
                           " worse, " + FmtG(null.held_rms[a]) + " -> " + FmtG(f.held_rms[a]) + ": not this cause (" + kFlightAxis[a] +
                           " rules it out)");
        return false;
      }
    return true;
  };
  // Singles: the nonlinear ones sized on the replay, the linear ones first by their sensitivity
  // (a screen) and the best of those again on the replay.
  std::vector<CauseFit> single;
  for (int h : candidates) {
    const FlightHypothesis& P = ps[h];
    double g = 0;
    const Eigen::MatrixXd* S = nullptr;
    const double c0 = LinearSize(P, null.e, rows, &g, &S);
    if (!(g > 0)) continue;
    const std::string axis_note = RuledOutByAxis(P, *S, null.e, rows);
    if (!axis_note.empty()) {
      d->notes.push_back(axis_note);
      continue;
    }
    // Linearly it would not come near an effect worth a finding on any axis: not sized.
    bool near = false;
    for (int a = 0; a < 6 && !near; ++a) {
      double s2 = 0;
      for (int k : rows.train) s2 += (*S)(k, a) * (*S)(k, a);
      near = std::abs(c0) * std::sqrt(s2 / rows.train.size()) >= kNear * rows.floor[a];
    }
    if (!near) continue;
    CauseFit f;
    if (P.nonlinear) {
      if (!SizeOnReplay(ctx, ps, rows, {h}, {c0}, &f, error)) return false;
    } else {
      SizeLinear(ps, rows, null.e, {h}, &f);
    }
    if (stands(f)) single.push_back(std::move(f));
  }
  const double log_n = std::log(n_eff);
  auto penalised = [&](const CauseFit& f) { return f.q_held / rows.dof_rows + log_n * Parameters(ps, f.hyp); };
  auto by_score = [&](const CauseFit& a, const CauseFit& b) { return penalised(a) < penalised(b); };
  std::sort(single.begin(), single.end(), by_score);
  {
    std::vector<CauseFit> resized;
    for (size_t i = 0; i < single.size(); ++i) {
      const FlightHypothesis& P = ps[single[i].hyp[0]];
      if (i >= kResized || P.nonlinear || !P.apply) {
        resized.push_back(std::move(single[i]));
        continue;
      }
      CauseFit f;
      if (!SizeOnReplay(ctx, ps, rows, single[i].hyp, single[i].size, &f, error)) return false;
      if (stands(f)) resized.push_back(std::move(f));
    }
    single = std::move(resized);
    std::sort(single.begin(), single.end(), by_score);
  }
  if (single.empty()) return true;
  int axis = -1;
  const double e1 = Evidence(null, single[0], rows, log_n * Parameters(ps, single[0].hyp));
  const std::string best = ps[single[0].hyp[0]].id;
  if (!WorthAFinding(null, single[0], rows, &axis) || e1 < t_single) {
    d->notes.push_back("the best single cause, " + best + " (c = " + FmtG(single[0].size[0]) + " " + ps[single[0].hyp[0]].unit +
                       "), " + (e1 < t_single ? "is not significant on the held-out blocks (evidence " + FmtG(e1) + " < " + FmtG(t_single) + ")"
                                              : std::string("explains less than the smallest effect worth a finding on every axis")) +
                       ": no cause named");
    return true;
  }
  CauseFit M = single[0];
  // More causes only where they beat the chosen ones by more than the noise can give.
  for (int round = 0; round < 4; ++round) {
    CauseFit best_more;
    double e_best = 0;
    int tried = 0;
    // The additions in the order of what each explains of the chosen causes' residual (not of
    // the nominal one, where a large first effect ranks its own look-alikes first).
    std::vector<std::pair<double, size_t>> order;
    for (size_t i = 0; i < single.size(); ++i) {
      double g = 0;
      LinearSize(ps[single[i].hyp[0]], M.e, rows, &g);
      order.push_back({-g, i});
    }
    std::stable_sort(order.begin(), order.end());
    for (const auto& [neg_gain, si] : order) {
      const CauseFit& s = single[si];
      const int h = s.hyp[0];
      bool same = false;
      for (int c : M.hyp) same |= EffectGroup(ps[c].id) == EffectGroup(ps[h].id);
      if (same) continue;
      if (++tried > 5) break;
      std::vector<int> hyp = M.hyp;
      std::vector<double> init = M.size;
      hyp.push_back(h);
      init.push_back(s.size[0]);
      CauseFit f;
      if (!SizeOnReplay(ctx, ps, rows, hyp, init, &f, error)) return false;
      if (f.at_bound >= 0) continue;
      // Two causes the flight cannot tell apart fitted together cancel each other at any size.
      if (f.collinearity > kCollinear) continue;
      bool zero = false;
      for (size_t j = 0; j < f.size.size(); ++j) zero |= std::abs(f.size[j]) < kSignificant * f.se[j];
      if (zero) continue;
      const double e = Evidence(M, f, rows, log_n * (Parameters(ps, f.hyp) - Parameters(ps, M.hyp)));
      if (e > e_best) e_best = e, best_more = std::move(f);
    }
    // What the added cause itself does in the combination: the combination without it, at the
    // combination's sizes (the others' sizes move too when it is added).
    bool worth = false;
    if (!best_more.hyp.empty()) {
      CauseFit without;
      std::vector<int> h = best_more.hyp;
      std::vector<double> c = best_more.size;
      h.pop_back(), c.pop_back();
      if (!EvaluateCauses(ctx, ps, h, c, &without.e, error)) return false;
      worth = WorthAFinding(without, best_more, rows, &axis);
    }
    if (best_more.hyp.empty() || !worth || e_best < t_more) {
      if (!best_more.hyp.empty())
        d->notes.push_back(Names(ps, best_more.hyp) + " is not named over " + Names(ps, M.hyp) + ": evidence " + FmtG(e_best) +
                           (e_best < t_more ? " < " + FmtG(t_more) : std::string(", less than an effect worth a finding")));
      break;
    }
    M = std::move(best_more);
  }
  *chosen = M;
  // Each cause: its alternatives (the chosen fit with another single cause in its place, as
  // good), the axes it shows on, the finding per axis.
  for (size_t j = 0; j < M.hyp.size(); ++j) {
    const FlightHypothesis& P = ps[M.hyp[j]];
    std::vector<Alternative> alts;
    int sized = 0;
    for (const CauseFit& s : single) {
      const int h = s.hyp[0];
      bool in = false;
      for (int c : M.hyp) in |= EffectGroup(ps[c].id) == EffectGroup(ps[h].id);
      if (in) continue;
      if (M.hyp.size() > 1 && ++sized > 4) break;  // the best four singles: the others fit worse alone
      CauseFit alt;
      if (M.hyp.size() == 1) {
        alt = s;
      } else {
        std::vector<int> hyp = M.hyp;
        std::vector<double> init = M.size;
        hyp[j] = h;
        init[j] = s.size[0];
        if (!SizeOnReplay(ctx, ps, rows, hyp, init, &alt, error)) return false;
      }
      double dl = 0;
      if (!AsGood(M, alt, rows, opt.engine.ambiguity_log_ratio, log_n * (Parameters(ps, alt.hyp) - Parameters(ps, M.hyp)), &dl))
        continue;
      Alternative al;
      al.id = ps[h].id;
      al.cause = ps[h].cause;
      al.form = ps[h].law;
      al.delta_loglik = dl;
      alts.push_back(al);
    }
    // What this cause adds: the residual without it, against the residual with it.
    std::vector<int> rest_h;
    std::vector<double> rest_c;
    for (size_t i = 0; i < M.hyp.size(); ++i)
      if (i != j) rest_h.push_back(M.hyp[i]), rest_c.push_back(M.size[i]);
    CauseFit without;
    if (!EvaluateCauses(ctx, ps, rest_h, rest_c, &without.e, error)) return false;
    ScoreResidual(rows, &without);
    double contrib[6], best_ratio = 0;
    Contribution(without, M, rows, contrib);
    int best_axis = 0;
    for (int a = 0; a < 6; ++a)
      if (contrib[a] / rows.floor[a] > best_ratio) best_ratio = contrib[a] / rows.floor[a], best_axis = a;
    const double ev = Evidence(without, M, rows, log_n * (Parameters(ps, M.hyp) - Parameters(ps, rest_h)));
    for (int a = 0; a < 6; ++a) {
      if (a != best_axis && contrib[a] < rows.floor[a]) continue;
      FlightFinding ff;
      ff.axis = kFlightAxis[a];
      ff.param = P.id;
      ff.plant_keys = P.keys;
      ff.cause = P.cause;
      ff.law = P.law;
      ff.unit = P.unit;
      ff.value = M.size[j];
      ff.se = M.se[j];
      Finding& en = ff.engine;
      en.hypothesis.id = P.id;
      en.hypothesis.cause = P.cause;
      en.hypothesis.form = P.law;
      en.variables = {P.var};
      en.f_stat = ev;
      en.threshold = M.hyp.size() > 1 ? t_more : t_single;
      en.p_value = NormalTwoSided(std::sqrt(std::max(ev, 0.0)));
      en.hypotheses_tested = m;
      en.effect_rms = contrib[a];
      en.noise = rows.noise[a];
      en.coef = M.size[j];
      en.coefs = {M.size[j]};
      en.rmse_before = without.held_rms[a];
      en.rmse_after = M.held_rms[a];
      en.ambiguous = !alts.empty();
      en.alternatives = alts;
      en.evidence_variable = P.var;
      for (int k : rows.train) {
        en.evidence_x.push_back(P.x[k]);
        en.evidence_before.push_back(without.e(k, a));
        en.evidence_after.push_back(M.e(k, a));
      }
      if (en.ambiguous) ff.experiment = Manoeuvre(P.id, alts.front().id);
      d->findings.push_back(ff);
    }
    if (P.apply)
      P.apply(&d->extended, M.size[j]);
    else
      d->notes.push_back(P.id + " is a world change, not a plant key: the extended plant does not carry it");
  }
  if (M.hyp.size() > 1) d->notes.push_back("a combination, " + Names(ps, M.hyp) + ", sized together on the replay");
  return true;
}

}  // namespace flt::diagnose
