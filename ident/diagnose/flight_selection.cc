#include "ident/diagnose/flight_selection.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <tuple>

#include "ident/diagnose/flight_sizing.h"
#include "ident/diagnose/stats.h"

namespace flt::diagnose {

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
// a finding (RMS); *axis: where it changes most against that, *ratio: by how much.
bool WorthAFinding(const CauseFit& from, const CauseFit& to, const FlightRows& rows, int* axis, double* ratio = nullptr) {
  double c[6], best = 0;
  Contribution(from, to, rows, c);
  *axis = 0;
  for (int a = 0; a < 6; ++a)
    if (c[a] / rows.floor[a] > best) best = c[a] / rows.floor[a], *axis = a;
  if (ratio) *ratio = best;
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
std::string Names(const std::vector<FlightHypothesis>& ps, const std::vector<int>& hyp) {
  std::string s;
  for (int h : hyp) s += (s.empty() ? "" : " + ") + ps[h].id;
  return s;
}

// An event is a change at one instant: named only where it beats, on the flight's own data,
// the slow drift it can be mistaken for (a battery sagging, a motor warming): the same axis
// following the time or the battery voltage, in its place in the combination M + event. True
// with *why empty when it does (or P is no event); *why says which drift is as good otherwise.
bool DistinctFromDrift(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                       const FlightDiagnoseOptions& opt, const CauseFit& M, int h, const CauseFit& with_event, double log_n,
                       std::string* why, std::string* error) {
  why->clear();
  const FlightHypothesis& P = ps[h];
  if (P.id.rfind("event:", 0) != 0) return true;
  int axis = 0;
  for (int a = 1; a < 6; ++a)
    if (P.S.col(a).squaredNorm() > P.S.col(axis).squaredNorm()) axis = a;
  for (const char* cond : {"t", "vbat"}) {
    const std::string id = std::string("condition:") + cond + ":" + kFlightAxis[axis];
    int g = -1;
    for (size_t i = 0; i < ps.size() && g < 0; ++i)
      if (ps[i].id == id) g = static_cast<int>(i);
    if (g < 0) continue;
    std::vector<int> hyp = M.hyp;
    std::vector<double> init = M.size;
    hyp.push_back(g);
    init.push_back(0.0);
    CauseFit alt;
    if (!SizeOnReplay(ctx, ps, rows, hyp, init, &alt, error)) return false;
    double dl = 0;
    if (AsGood(with_event, alt, rows, opt.engine.ambiguity_log_ratio,
               log_n * (Parameters(ps, alt.hyp) - Parameters(ps, with_event.hyp)), &dl)) {
      *why = std::string("a drift of ") + kFlightAxis[axis] + " with " + (std::string(cond) == "t" ? "time" : "the battery voltage") +
             " (" + id + ") explains the flight as well (a world change at one instant and a slow drift: no payload is claimed)";
      return true;
    }
  }
  return true;
}

}  // namespace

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
      d->notes.push_back(P.id + " alone: the replay fits best at c = " + FmtG(f.size[0]) + " " + P.unit + ", the bound of what it can be (" +
                         P.bound + "): not this cause on its own");
      return false;
    }
    if (std::abs(f.size[0]) < kSignificant * f.se[0]) return false;  // no change, within its standard error
    for (int a = 0; a < 6; ++a)
      if (f.held_rms[a] - null.held_rms[a] >= 0.5 * rows.floor[a]) {
        d->notes.push_back(P.id + " alone (c = " + FmtG(f.size[0]) + " " + P.unit + ") makes the held-out residual on " + kFlightAxis[a] +
                           " worse, " + FmtG(null.held_rms[a]) + " -> " + FmtG(f.held_rms[a]) + ": not this cause on its own (" +
                           kFlightAxis[a] + " rules it out)");
        return false;
      }
    return true;
  };
  // Singles: the nonlinear ones sized on the replay, the linear ones first by their sensitivity
  // (a screen) and the best of those again on the replay.
  std::vector<CauseFit> single;
  // What may join a chosen cause: every candidate no axis rules out, including those too small to
  // stand alone against the nominal residual (a small torque effect is hidden there under a large
  // first one, and shows only once that is taken out).
  std::vector<int> pool;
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
    pool.push_back(h);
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
  double worth_ratio = 0;
  const double e1 = Evidence(null, single[0], rows, log_n * Parameters(ps, single[0].hyp));
  const std::string best = ps[single[0].hyp[0]].id;
  if (!WorthAFinding(null, single[0], rows, &axis, &worth_ratio) || e1 < t_single) {
    d->notes.push_back("the best single cause, " + best + " (c = " + FmtG(single[0].size[0]) + " " + ps[single[0].hyp[0]].unit +
                       "), " + (e1 < t_single ? "is not significant on the held-out blocks (evidence " + FmtG(e1) + " < " + FmtG(t_single) + ")"
                                              : "explains less than the smallest effect worth a finding on every axis (at most " +
                                                    FmtG(worth_ratio) + " of it, on " + kFlightAxis[axis] + ")") +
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
    // the nominal one, where a large first effect ranks its own look-alikes first), started at
    // the size that residual gives them.
    std::vector<std::tuple<double, int, double>> order;  // -gain, hypothesis, initial size
    for (int h : pool) {
      bool same = false;
      for (int c : M.hyp) same |= EffectGroup(ps[c].id) == EffectGroup(ps[h].id);
      if (same) continue;
      double g = 0;
      double c0 = LinearSize(ps[h], M.e, rows, &g);
      if (ps[h].nonlinear)  // a lag is not its small-change derivative: start where it stood alone
        for (const CauseFit& f : single)
          if (f.hyp[0] == h) c0 = f.size[0];
      if (g > 0) order.push_back({-g, h, c0});
    }
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });
    for (const auto& [neg_gain, h, c0] : order) {
      if (++tried > 5) break;
      std::vector<int> hyp = M.hyp;
      std::vector<double> init = M.size;
      hyp.push_back(h);
      init.push_back(c0);
      CauseFit f;
      if (!SizeOnReplay(ctx, ps, rows, hyp, init, &f, error)) return false;
      if (f.at_bound >= 0) continue;
      // Two causes the flight cannot tell apart fitted together cancel each other at any size.
      if (f.collinearity > kCollinear) continue;
      bool zero = false;
      for (size_t j = 0; j < f.size.size(); ++j) zero |= std::abs(f.size[j]) < kSignificant * f.se[j];
      if (zero) continue;
      const double e = Evidence(M, f, rows, log_n * (Parameters(ps, f.hyp) - Parameters(ps, M.hyp)));
      if (e <= e_best) continue;
      std::string drift;
      if (!DistinctFromDrift(ctx, ps, rows, opt, M, h, f, log_n, &drift, error)) return false;
      if (!drift.empty()) {
        d->notes.push_back(ps[h].id + " is not named: " + drift);
        continue;
      }
      e_best = e, best_more = std::move(f);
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
    std::vector<std::shared_ptr<const sim::PlantParams>> alt_plants;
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
      std::shared_ptr<sim::PlantParams> alt_plant = std::make_shared<sim::PlantParams>(ctx.plant);
      for (size_t i = 0; i < alt.hyp.size() && alt_plant; ++i) {
        if (ps[alt.hyp[i]].apply) ps[alt.hyp[i]].apply(alt_plant.get(), alt.size[i]);
        else alt_plant.reset();
      }
      alt_plants.push_back(alt_plant);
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
    std::shared_ptr<const sim::PlantParams> base_plant, chosen_plant;
    for (int a = 0; a < 6; ++a) {
      if (a != best_axis && contrib[a] < rows.floor[a]) continue;
      FlightFinding ff = FindingOf(P, kFlightAxis[a], M.size[j], M.se[j]);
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
      if (en.ambiguous) {
        ff.experiment = Manoeuvre(P.id, alts.front().id);
        ff.alternative_plants = alt_plants;
        if (!base_plant) {
          auto b = std::make_shared<sim::PlantParams>(ctx.plant);
          bool world = false;
          for (size_t i = 0; i < rest_h.size(); ++i) {
            if (ps[rest_h[i]].apply) ps[rest_h[i]].apply(b.get(), rest_c[i]);
            else world = true;
          }
          if (!world && P.apply) {
            auto ch = std::make_shared<sim::PlantParams>(*b);
            P.apply(ch.get(), M.size[j]);
            base_plant = b, chosen_plant = ch;
          }
        }
        ff.base_plant = base_plant;
        ff.chosen_plant = chosen_plant;
      }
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
