#include "ident/diagnose/dictionary.h"

#include <algorithm>
#include <cmath>
#include <functional>

namespace flt::diagnose {

const char* FamilyName(Family f) {
  switch (f) {
    case Family::kHigherOrder: return "higher_order";
    case Family::kCoupling: return "coupling";
    case Family::kAuxOffset: return "aux_offset";
    case Family::kAuxGain: return "aux_gain";
    case Family::kAuxInteraction: return "aux_interaction";
    case Family::kDrift: return "drift";
    case Family::kOrder: return "order";
    case Family::kCustom: return "custom";
    case Family::kSupply: return "supply_scaling";
  }
  return "?";
}

namespace {

std::vector<Factor> Mul(std::vector<Factor> f, int var, int pow = 1) {
  for (auto& k : f)
    if (k.var == var) {
      k.pow += pow;
      return f;
    }
  f.push_back({var, pow});
  std::sort(f.begin(), f.end(), [](const Factor& a, const Factor& b) { return a.var < b.var; });
  return f;
}

bool Varies(const Eigen::VectorXd& c) { return c.size() > 1 && c.maxCoeff() - c.minCoeff() > 1e-12 * std::max(1.0, c.cwiseAbs().maxCoeff()); }

std::string Words(const Problem& p, int v) { return p.words.empty() || p.words[v].empty() ? p.names[v] : p.words[v]; }

std::string FmtG(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

}  // namespace

std::vector<std::vector<Factor>> InputMonomials(const std::vector<int>& inputs, int max_degree, int odd) {
  std::vector<std::vector<Factor>> out;
  std::vector<int> vars = inputs;
  std::sort(vars.begin(), vars.end());
  std::vector<Factor> cur;
  std::function<void(size_t, int)> rec = [&](size_t start, int deg) {
    if (deg > 0) {
      bool has_odd = odd < 0;
      for (const auto& f : cur) has_odd |= f.var == odd;
      if (has_odd) out.push_back(cur);
    }
    if (deg == max_degree) return;
    for (size_t i = start; i < vars.size(); ++i)
      for (int pw = 1; deg + pw <= max_degree; ++pw) {
        cur.push_back({vars[i], pw});
        rec(i + 1, deg + pw);
        cur.pop_back();
      }
  };
  rec(0, 0);
  return out;
}

std::vector<Hypothesis> BuildDictionary(Problem* p, const DictionaryOptions& opt, std::vector<DerivedColumn>* derived) {
  std::vector<Hypothesis> hs;
  const int n = static_cast<int>(p->x.rows());
  auto in_model = [&](const std::vector<Factor>& f) {
    for (const auto& t : p->model)
      if (t.factors == f) return true;
    for (const auto& q : p->pruned)
      if (q == f) return true;
    return false;
  };
  auto odd_wrap = [&](std::vector<Factor> f) { return p->odd >= 0 ? Mul(std::move(f), p->odd) : f; };
  auto add_column = [&](const std::string& name, const std::string& unit, const std::string& def, int source,
                        const Eigen::VectorXd& v) {
    Eigen::MatrixXd x(n, p->x.cols() + 1);
    x << p->x, v;
    p->x = x;
    p->names.push_back(name);
    p->units.resize(p->names.size() - 1);
    p->units.push_back(unit);
    p->words.resize(p->names.size() - 1);
    p->words.push_back(def);
    derived->push_back({name, unit, def, source});
    return static_cast<int>(p->names.size()) - 1;
  };

  // Inputs: powers and products the model does not have.
  std::vector<int> varying;
  for (int v : p->inputs)
    if (Varies(p->x.col(v))) varying.push_back(v);
  for (const auto& f : InputMonomials(varying, p->input_shape ? opt.input_degree : 0, p->odd)) {
    if (in_model(f)) continue;
    Hypothesis h;
    h.terms = {{f, 1.0}};
    for (const auto& k : f) h.vars.push_back(k.var);
    const std::string mono = FormatFactors(*p, f);
    h.form = mono;
    if (f.size() == 1) {
      h.family = Family::kHigherOrder;
      h.id = "higher_order:" + mono;
      h.cause = "the response is not the model's polynomial in " + Words(*p, f[0].var) + ": a " +
                (f[0].pow >= 3 ? "higher-order (stall, saturation) " : "missing ") + "term " + mono;
    } else {
      h.family = Family::kCoupling;
      h.id = "coupling:" + mono;
      std::string who;
      for (size_t i = 0; i < f.size(); ++i) who += (i ? (i + 1 == f.size() ? " and " : ", ") : "") + Words(*p, f[i].var);
      h.cause = "a coupling between " + who + " that the model lacks (" + mono + ")";
    }
    hs.push_back(h);
  }

  // Other channels: offset, gain on the prediction, interaction with each input; for a
  // condition also the supply that scales an actuator. Responses get the same forms, marked as
  // mediators (evidence for the mechanism, never a cause).
  std::vector<std::pair<int, bool>> chans;
  for (int a : p->channels) chans.push_back({a, false});
  for (int a : p->responses) chans.push_back({a, true});
  for (const auto& [a, mediator] : chans) {
    if (a == p->time || !Varies(p->x.col(a))) continue;
    const std::string an = p->names[a];
    const size_t first = hs.size();
    if (!mediator)
      for (int v : p->scalable) {
        if (std::find(varying.begin(), varying.end(), v) == varying.end()) continue;
        Hypothesis h;
        h.family = Family::kSupply;
        h.id = "supply:" + an + "*" + p->names[v];
        h.vars = {a, v};
        std::string cols;
        for (size_t k = 0; k < p->model.size(); ++k) {
          int pw = 0;
          for (const auto& f : p->model[k].factors)
            if (f.var == v) pw = f.pow;
          if (pw == 0) continue;
          h.columns.push_back(Mul(p->model[k].factors, a, pw));
          h.replaces.push_back(static_cast<int>(k));
          cols += (cols.empty() ? "" : " + ") + FormatFactors(*p, h.columns.back());
        }
        // The pruned terms are part of the model's family (the fit dropped them on data where
        // the supply sagged): substituted too, so the physical shape can be restored.
        for (const auto& q : p->pruned) {
          int pw = 0;
          for (const auto& f : q)
            if (f.var == v) pw = f.pow;
          if (pw == 0) continue;
          h.columns.push_back(Mul(q, a, pw));
          cols += (cols.empty() ? "" : " + ") + FormatFactors(*p, h.columns.back());
        }
        if (h.columns.empty()) continue;
        h.form = "the model with " + p->names[v] + " -> " + p->names[v] + " * " + an + " / " + an + "_ref: " + cols;
        h.cause = Words(*p, a) + " scales what " + Words(*p, v) + " does (the actuator sees " + p->names[v] + " * " + an +
                  " / " + an + "_ref, as a battery-voltage compensation assumes)";
        h.needs_control = true;
        hs.push_back(h);
      }
    {
      Hypothesis h;
      h.family = Family::kAuxOffset;
      h.id = "offset:" + an;
      h.vars = {a};
      h.terms = {{odd_wrap({{a, 1}}), 1.0}};
      h.form = FormatFactors(*p, h.terms[0].factors);
      h.cause = Words(*p, a) + " shifts the measured " + p->component + " (an offset proportional to " + an + ")";
      h.needs_control = true;
      hs.push_back(h);
    }
    if (!p->model.empty()) {
      Hypothesis h;
      h.family = Family::kAuxGain;
      h.id = "gain:" + an;
      h.vars = {a};
      for (const auto& t : p->model) h.terms.push_back({Mul(t.factors, a), t.coef});
      h.form = an + " * prediction";
      h.cause = Words(*p, a) + " changes the gain of " + p->component + " (force proportional to " + an +
                " times the predicted force, e.g. battery sag)";
      h.needs_control = true;
      hs.push_back(h);
    }
    for (int v : varying) {
      if (p->odd >= 0 && v == p->odd) continue;  // the offset already is a * odd
      Hypothesis h;
      h.family = Family::kAuxInteraction;
      const std::vector<Factor> f = odd_wrap(Mul({{a, 1}}, v));
      h.id = "interaction:" + FormatFactors(*p, f);
      h.vars = {a, v};
      h.terms = {{f, 1.0}};
      h.form = FormatFactors(*p, f);
      h.cause = Words(*p, a) + " changes the effect of " + Words(*p, v) + " (" + h.form + ")";
      h.needs_control = true;
      hs.push_back(h);
    }
    for (size_t k = first; k < hs.size(); ++k) hs[k].mediator = mediator;
  }

  // Time: linear drift, warm-up shapes, gain drift.
  if (p->time >= 0 && Varies(p->x.col(p->time))) {
    const int t = p->time;
    const std::string tn = p->names[t];
    const double t0 = p->x.col(t).minCoeff(), dur = p->x.col(t).maxCoeff() - t0;
    const std::string tu = static_cast<size_t>(t) < p->units.size() && !p->units[t].empty() ? p->units[t] : "s";
    Hypothesis d;
    d.family = Family::kDrift;
    d.id = "drift:" + tn;
    d.vars = {t};
    d.terms = {{odd_wrap({{t, 1}}), 1.0}};
    d.form = FormatFactors(*p, d.terms[0].factors);
    d.cause = "a linear drift of " + p->component + " over time (sensor zero or rig drift)";
    d.needs_control = true;
    hs.push_back(d);
    for (double frac : opt.warmup_fractions) {
      const double tau = std::max(frac * dur, 1e-9);
      Eigen::VectorXd w(n);
      for (int r = 0; r < n; ++r) w[r] = 1.0 - std::exp(-(p->x(r, t) - t0) / tau);
      const std::string name = "warmup_" + tn + "_" + FmtG(std::round(tau)) + (tu == "s" ? "s" : "");
      const int c = add_column(name, "1", "1 - exp(-(" + tn + " - " + FmtG(t0) + ")/" + FmtG(tau) + ")", t, w);
      Hypothesis h;
      h.family = Family::kDrift;
      h.id = "warmup:" + name;
      h.vars = {t};
      h.terms = {{odd_wrap({{c, 1}}), 1.0}};
      h.form = FormatFactors(*p, h.terms[0].factors) + " (" + name + " = 1 - exp(-(" + tn + " - t0)/" + FmtG(tau) + " s))";
      h.cause = "a warm-up of " + p->component + " with time constant " + FmtG(tau) + " " + tu;
      h.needs_control = true;
      hs.push_back(h);
    }
    if (!p->model.empty()) {
      Hypothesis h;
      h.family = Family::kDrift;
      h.id = "gain_drift:" + tn;
      h.vars = {t};
      for (const auto& tt : p->model) h.terms.push_back({Mul(tt.factors, t), tt.coef});
      h.form = tn + " * prediction";
      h.cause = "the gain of " + p->component + " drifts over time (" + tn + " times the predicted force)";
      h.needs_control = true;
      hs.push_back(h);
    }
  }

  // Command history: direction of approach and the previous setpoint of each input.
  if (opt.order && n > 2) {
    for (int v : varying) {
      const std::string vn = p->names[v];
      // The direction of the last change, held while x stays (a servo with backlash rests on
      // the side it was driven from), and the previous row's setpoint.
      Eigen::VectorXd dir = Eigen::VectorXd::Zero(n), prev(n);
      prev[0] = p->x(0, v);
      for (int r = 1; r < n; ++r) {
        if (SegmentStart(*p, r)) {  // another log: no previous setpoint, never across the seam
          dir[r] = 0.0;
          prev[r] = p->x(r, v);
          continue;
        }
        const double dv = p->x(r, v) - p->x(r - 1, v);
        dir[r] = dv > 0 ? 1.0 : (dv < 0 ? -1.0 : dir[r - 1]);
        prev[r] = p->x(r - 1, v);
      }
      if (Varies(dir)) {
        const int c = add_column("dir_" + vn, "1", "sign of the last change of " + vn + " (held while it stays)", v, dir);
        Hypothesis h;
        h.family = Family::kOrder;
        h.id = "order:dir_" + vn;
        h.vars = {v};
        h.terms = {{odd_wrap({{c, 1}}), 1.0}};
        h.form = FormatFactors(*p, h.terms[0].factors) + " (dir_" + vn + " = sign of the last change of " + vn + ")";
        h.cause = "hysteresis or backlash in " + Words(*p, v) + ": the response depends on the direction from which the setpoint was approached";
        h.needs_control = true;
        hs.push_back(h);
      }
      const int c = add_column("prev_" + vn, p->units.empty() ? "" : p->units[v], "previous setpoint of " + vn, v, prev);
      Hypothesis h;
      h.family = Family::kOrder;
      h.id = "order:prev_" + vn;
      h.vars = {v};
      h.terms = {{odd_wrap({{c, 1}}), 1.0}};
      h.form = FormatFactors(*p, h.terms[0].factors) + " (prev_" + vn + " = the previous setpoint)";
      h.cause = "memory of the previous setpoint of " + Words(*p, v) + " (the response depends on the command before)";
      h.needs_control = true;
      hs.push_back(h);
    }
  }
  for (const auto& ext : opt.extensions) ext(p, &hs, derived);
  return hs;
}

}  // namespace flt::diagnose
