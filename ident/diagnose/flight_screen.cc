#include "ident/diagnose/flight_screen.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "ident/diagnose/flight_ambiguity.h"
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
        FlightFinding ff = FindingOf(P, kFlightAxis[ax], beta[static_cast<int>(f)], std::sqrt(std::max(cov(f, f), 0.0)));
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
constexpr int kScreenPerAxis = 2;  // candidates of the largest gain on each axis alone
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
  // And per axis: where one axis's residual is far above its floor (a real flight's thrust gain
  // on Fz), every hypothesis of that axis outranks a torque effect in the six-axis gain, which
  // then is never sized although it is what explains Tx and Ty. The selection judges these on
  // the six-axis replay like any other candidate.
  for (int a = 0; a < 6; ++a) {
    std::vector<std::pair<double, int>> by_axis;
    for (size_t i = 0; i < ps.size(); ++i) {
      if (!causal(static_cast<int>(i))) continue;
      double num = 0, den = 0;
      for (int k : rows.train) num += ps[i].S(k, a) * residual(k, a), den += ps[i].S(k, a) * ps[i].S(k, a);
      if (den > 0) by_axis.push_back({num * num / den, static_cast<int>(i)});
    }
    std::sort(by_axis.begin(), by_axis.end(), std::greater<>());
    for (int i = 0; i < std::min<int>(kScreenPerAxis, static_cast<int>(by_axis.size())); ++i)
      if (by_axis[i].first > 0) out.insert(by_axis[i].second);
  }
  return std::vector<int>(out.begin(), out.end());
}

}  // namespace flt::diagnose
