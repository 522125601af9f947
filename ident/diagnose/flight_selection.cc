#include "ident/diagnose/flight_selection.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "ident/diagnose/flight_sizing.h"
#include "ident/diagnose/stats.h"

namespace flt::diagnose {

bool DiagnoseAxes(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                  const std::set<std::string>& responses, const FlightDiagnoseOptions& opt, double kernel_sigma_rows,
                  FlightDiagnosis* d, AxisFits* fits, std::string* error) {
  const FlightReplay& r = ctx.replay;
  const int nt = static_cast<int>(train.size());
  for (int a = 0; a < 6; ++a) {
    fits->resid_after[a].resize(nt);
    for (int i = 0; i < nt; ++i) fits->resid_after[a][i] = r.residual(train[i], a);
  }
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
      for (const auto& n2 : dg.notes) d->notes.push_back(std::string(kFlightAxis[ax]) + ": " + n2);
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
        if (std::abs(beta[static_cast<int>(f)]) <= P.plausible) continue;
        d->notes.push_back(std::string(kFlightAxis[ax]) + ": the residual is best fitted by " + P.id + " but with c = " +
                           FmtG(beta[static_cast<int>(f)]) + " " + P.unit + ", beyond what that cause can be (|c| <= " +
                           FmtG(P.plausible) + "): not this cause; the axis is diagnosed again without it");
        excluded.insert(P.id);
        retry = true;
      }
      if (retry) continue;
      for (size_t f = 0; f < dg.findings.size(); ++f) {
        const FlightHypothesis& P = ps[fparam[f]];
        if (std::abs(beta[static_cast<int>(f)]) > P.plausible) {
          d->notes.push_back(std::string(kFlightAxis[ax]) + ": the residual is best fitted by " + P.id + " but with c = " +
                             FmtG(beta[static_cast<int>(f)]) + " " + P.unit + ", beyond what that cause can be (|c| <= " +
                             FmtG(P.plausible) + "): not a finding; the cause is something the dictionary lacks");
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
        d->findings.push_back(ff);
        fits->contrib[ax][P.id] = X.col(static_cast<int>(f)) * beta[static_cast<int>(f)];
      }
      fits->resid_after[ax] = e;
      break;
    }
  }
  return true;
}

bool ChooseExtension(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const std::vector<int>& train,
                     const AxisFits& fits, const FlightDiagnoseOptions& opt, FlightDiagnosis* d, std::string* error) {
  const FlightReplay& r = ctx.replay;
  const int nt = static_cast<int>(train.size());
  struct Estimate {
    std::string id;
    double value = 0, rel = 0;
  };
  std::map<std::string, std::vector<Estimate>> estimate;  // effect -> its estimates (axes, shapes)
  for (const FlightFinding& ff : d->findings) {
    const FlightHypothesis* pp = nullptr;
    for (const FlightHypothesis& P : ps)
      if (P.id == ff.param) pp = &P;
    if (!pp || !pp->apply) continue;
    // One effect, several estimates: the ground-effect shapes of one rotor are one effect
    // (seen on several axes, or in other shapes).
    const double rel = ff.se / std::max(std::abs(ff.value), 1e-300);
    estimate[EffectGroup(ff.param)].push_back({ff.param, ff.value, rel});
  }
  // The extended plant: each effect once. Each must make the replay better over all six axes
  // on the fitted blocks (an estimate from one axis that makes another worse is not the cause
  // there: two motors' lags seen as one on Fz show on Tz): effects in order of precision (the
  // smallest relative standard error of their estimates), of an effect's estimates the one
  // with the best replay over the six axes, kept when the sum over the axes of RSS / nominal
  // RSS falls (relative standard errors of different shapes fitted on different axes do not
  // say which shape fits the flight).
  d->extended = ctx.plant;
  std::vector<std::vector<Estimate>> order;
  for (const auto& [group, es] : estimate) order.push_back(es);
  auto best_rel = [](const std::vector<Estimate>& es) {
    double b = 1e300;
    for (const Estimate& e : es) b = std::min(b, e.rel);
    return b;
  };
  std::sort(order.begin(), order.end(), [&](const auto& a, const auto& b) { return best_rel(a) < best_rel(b); });
  double rss0[6];
  auto cost = [&](const FlightReplay& rr) {
    double c = 0;
    for (int a = 0; a < 6; ++a) {
      double s2 = 0;
      for (int k : train) s2 += rr.residual(k, a) * rr.residual(k, a);
      c += s2 / rss0[a];
    }
    return c;
  };
  for (int a = 0; a < 6; ++a) {
    rss0[a] = 1e-300;
    for (int k : train) rss0[a] += r.residual(k, a) * r.residual(k, a);
  }
  double c_now = 6.0;
  // A linear effect found on several axes: each of its shapes also with one size fitted to
  // all six axes at once (weights: the smallest effect worth a finding per axis), as a cause
  // acts on all axes with one value.
  auto joint_size = [&](const FlightHypothesis& P, const std::string& group) {
    double num = 0, den = 0;
    for (int a = 0; a < 6; ++a) {
      const double w = a < 3 ? opt.min_force_n : opt.min_torque_nm;
      Eigen::VectorXd y = fits.resid_after[a], S(nt);
      for (const auto& [id, v] : fits.contrib[a])
        if (EffectGroup(id) == group) y += v;
      for (int i = 0; i < nt; ++i) S[i] = P.S(train[i], a);
      num += S.dot(y) / (w * w);
      den += S.squaredNorm() / (w * w);
    }
    return den > 0 ? num / den : 0.0;
  };
  for (std::vector<Estimate> es : order) {
    if (es.size() > 1) {
      const std::string group = EffectGroup(es.front().id);
      const size_t n_est = es.size();
      for (size_t i = 0; i < n_est; ++i)
        for (const FlightHypothesis& P : ps)
          if (P.id == es[i].id && !P.nonlinear) {
            const double c = joint_size(P, group);
            if (std::abs(c) <= P.plausible) es.push_back({P.id, c, es[i].rel});
          }
    }
    double c_best = 1e300;
    sim::PlantParams q_best;
    std::string what;
    for (const Estimate& e : es)
      for (const FlightHypothesis& P : ps) {
        if (P.id != e.id) continue;
        sim::PlantParams q = d->extended;
        P.apply(&q, e.value);
        FlightReplay rr;
        if (!ReplayFlight(ctx.log, q, &rr, error, opt.smooth_hz)) return false;
        const double c = cost(rr);
        if (c < c_best) c_best = c, q_best = q, what = P.id + " = " + FmtG(e.value) + " " + P.unit;
      }
    if (c_best < c_now) {
      d->extended = q_best;
      c_now = c_best;
      if (es.size() > 1) d->notes.push_back(what + " is written to the extended plant: of the effect's " + std::to_string(es.size()) + " estimates the best replay over the six axes");
    } else if (!what.empty()) {
      d->notes.push_back(what + " is not written to the extended plant: with it the replay is worse over the six axes (sum of RSS / nominal RSS " + FmtG(c_now) + " -> " + FmtG(c_best) + ")");
    }
  }
  return true;
}

}  // namespace flt::diagnose
