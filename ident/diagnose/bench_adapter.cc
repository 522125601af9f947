#include "ident/diagnose/bench_adapter.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <set>

#include "ident/diagnose/bench_experiment.h"
#include "ident/io/bench_log.h"
#include "ident/split.h"

namespace flt::diagnose {

using nlohmann::json;

namespace {

std::string Fmt(double v, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string WordsFor(const std::string& n) {
  if (n == "eta1") return "the upper rotor throttle eta1";
  if (n == "eta2") return "the lower rotor throttle eta2";
  if (n == "theta1") return "the upper x surface theta1";
  if (n == "theta2") return "the lower x surface theta2";
  if (n == "delta1") return "the upper y surface delta1";
  if (n == "delta2") return "the lower y surface delta2";
  if (n == "vbat") return "the battery voltage vbat";
  if (n == "temp") return "the temperature temp";
  if (n == "t") return "time t";
  // Columns the thrust-stand importer writes (ident/import/stand_import.h).
  if (n == "voltage_v") return "the supply voltage voltage_v";
  if (n == "current_a") return "the current current_a";
  if (n == "motor_electrical_speed_rpm") return "the motor speed motor_electrical_speed_rpm";
  if (n == "electrical_power_w") return "the electrical power electrical_power_w";
  if (n == "overall_efficiency_gf_w") return "the efficiency overall_efficiency_gf_w";
  return n;
}

bool EffectiveRoles(const CsvTable& log, const BenchOptions& opt, ChannelRoles* roles, std::string* error) {
  *roles = ChannelRoles{};
  if (!ParseRoleCommentList(log.comments, log.source, roles, error)) return false;
  MergeRoles(opt.roles, roles);
  return true;
}

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string UtcNow() {
  std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return b;
}

}  // namespace

std::string RuntimeNameOf(const ChannelRoles& roles, const std::string& column) {
  const auto it = roles.runtime_name.find(column);
  const std::string name = it == roles.runtime_name.end() ? column : it->second;
  return RuntimeReadable(name) ? name : "";
}

namespace {

// What the runtime would need to evaluate a finding in flight: "" when it can, else why not.
std::string FlightGap(const Diagnosis& c, const Finding& f, const ChannelRoles& roles) {
  const Problem& p = c.problem;
  std::string missing;
  for (const auto& v : f.variables) {
    const int i = p.index_of_name(v);
    if (i < 0 || std::find(p.inputs.begin(), p.inputs.end(), i) != p.inputs.end()) continue;
    (void)c;
    if (RuntimeNameOf(roles, v).empty()) missing += (missing.empty() ? "" : ", ") + v;
  }
  if (missing.empty()) return "";
  std::string readable;
  for (const auto& r : RuntimeReadableChannels()) readable += (readable.empty() ? "" : ", ") + r;
  return "the runtime cannot read " + missing + " (it reads " + readable +
         "): no extension usable in flight can be offered for this finding; if the column is one of those channels, say "
         "so with '# runtime: " + missing.substr(0, missing.find(',')) + "=vbat' in the log or --runtime-name";
}

}  // namespace

bool CheckModelMatchesLog(const ModelFile& model, const CsvTable& log, std::string* error) {
  for (const auto& v : model.inputs) {
    const int c = log.find(v.name);
    if (c < 0) {
      *error = log.source + ": the model's input '" + v.name + "' is not a column of the log (the model was fitted on " +
               "a log with it; this log has a different set of inputs)";
      return false;
    }
    if (!std::isfinite(v.seen_min) || !std::isfinite(v.seen_max)) continue;
    const auto& col = log.cols[c];
    const double lo = *std::min_element(col.begin(), col.end()), hi = *std::max_element(col.begin(), col.end());
    const double wm = v.seen_max - v.seen_min, wl = hi - lo;
    const std::string ranges = "the log's " + v.name + " spans [" + Fmt(lo) + ", " + Fmt(hi) + "], the model was fitted on [" +
                               Fmt(v.seen_min) + ", " + Fmt(v.seen_max) + "]" + (v.unit.empty() ? "" : " " + v.unit);
    if (wm > 0 && wl > 0 && (wl > 5 * wm || wl < wm / 5)) {
      *error = log.source + ": " + ranges + ": a range this different suggests other units (radians vs degrees, "
               "percent vs fraction) or another rig";
      return false;
    }
    const double overlap = std::min(hi, v.seen_max) - std::max(lo, v.seen_min);
    if (wl > 0 && overlap < 0.5 * wl) {
      *error = log.source + ": " + ranges + ": most of the log lies outside the model's range, where the model is an "
               "extrapolation; diagnose a log from the model's envelope";
      return false;
    }
  }
  for (const auto& a : model.auxiliary)
    if (!log.has(a.name)) {
      *error = log.source + ": the model uses auxiliary variable '" + a.name + "', which is not a column of the log";
      return false;
    }
  bool any = false;
  for (const auto& [name, c] : model.components) {
    (void)c;
    const bool split = (name == "Fx_upper" || name == "Fx_lower") && log.has("Fx");
    any |= log.has(name) || split;
  }
  if (!any) {
    std::string comps;
    for (const auto& [name, c] : model.components) comps += " " + name;
    *error = log.source + ": the log measures none of the model's components (" + comps.substr(1) + ")";
    return false;
  }
  return true;
}

bool BuildBenchProblems(const ModelFile& model, const CsvTable& log, const BenchOptions& opt,
                        std::vector<Problem>* problems, std::vector<std::string>* notes, std::string* error) {
  problems->clear();
  if (opt.ranges_checked) {
    for (const auto& v : model.inputs)
      if (!log.has(v.name)) {
        *error = log.source + ": the model's input '" + v.name + "' is not a column of the log";
        return false;
      }
  } else if (!CheckModelMatchesLog(model, log, error)) {
    return false;
  }
  const std::vector<std::string> aux = AuxiliaryNames(log);
  const std::vector<std::string> model_vars = model.variable_names();
  ChannelRoles roles;
  if (!EffectiveRoles(log, opt, &roles, error)) return false;
  for (const auto& [k, r] : roles.role)
    if (std::find(aux.begin(), aux.end(), k) == aux.end())
      notes->push_back("role declared for '" + k + "', which is not an auxiliary channel of the log: ignored");
  SplitResult split;
  bool split_done = false;
  // Targets: the model's components, then the composed Fx on the raw rows.
  std::vector<std::string> targets;
  for (const auto& [name, comp] : model.components) targets.push_back(name);
  const bool composed_fx = opt.composed_fx && model.components.count("Fx_upper") && model.components.count("Fx_lower") &&
                           !model.components.count("Fx") && log.has("Fx");
  if (composed_fx) targets.push_back("Fx");
  for (const auto& name : targets) {
    if (!opt.only.empty() && std::find(opt.only.begin(), opt.only.end(), name) == opt.only.end()) continue;
    const bool composed = composed_fx && name == "Fx";
    const ComponentInfo& comp = model.components.at(composed ? "Fx_upper" : name);
    const bool via_split = name == "Fx_upper" || name == "Fx_lower";
    if (!via_split && !log.has(name)) {
      notes->push_back(name + ": not measured in this log; not diagnosed");
      continue;
    }
    if (via_split && !log.has("Fx")) {
      notes->push_back(name + ": the log has no Fx column; not diagnosed");
      continue;
    }
    if (via_split && !split_done) {
      if (!SplitLateral(log, "Fx", opt.split_tol, &split, error)) return false;
      split_done = true;
      if (split.pairs.empty()) {
        *error = log.source + ": the model has " + name + ", observed through reversed theta1 pairs, but the log's Fx rows " +
                 "contain no pair";
        return false;
      }
    }
    Problem p;
    p.component = name;
    p.unit = comp.unit;
    // Columns: the model's inputs, then every auxiliary channel of the log.
    for (const auto& in : model.inputs) p.names.push_back(in.name);
    const int n_inputs = static_cast<int>(p.names.size());
    for (const auto& a : aux) p.names.push_back(a);
    for (const auto& nm : p.names) {
      p.units.push_back(UnitOf(nm));
      p.words.push_back(WordsFor(nm));
    }
    std::vector<std::vector<double>> rows;
    std::vector<double> y;
    if (via_split) {
      for (const auto& pr : split.pairs) {
        std::vector<double> r;
        for (int i = 0; i < n_inputs; ++i) {
          const std::string& in = p.names[i];
          r.push_back(in == "eta1" ? pr.eta1 : in == "eta2" ? pr.eta2 : in == "theta1" ? pr.theta1 : in == "theta2" ? pr.theta2 : 0.0);
        }
        for (const auto& a : aux) {
          const auto it = std::find(split.aux_names.begin(), split.aux_names.end(), a);
          r.push_back(it == split.aux_names.end() ? std::nan("") : pr.aux[it - split.aux_names.begin()]);
        }
        rows.push_back(r);
        y.push_back(name == "Fx_upper" ? pr.upper : pr.lower);
        p.line.push_back(log.line_of_row[std::max(pr.row_plus, pr.row_minus)]);
      }
    } else {
      const auto& yc = log.col(name);
      for (size_t r = 0; r < log.rows(); ++r) {
        if (std::isnan(yc[r])) continue;
        std::vector<double> row;
        for (const auto& nm : p.names) row.push_back(log.col(nm)[r]);
        rows.push_back(row);
        y.push_back(yc[r]);
        p.line.push_back(log.line_of_row[r]);
      }
    }
    // Channels with an empty cell in these rows cannot be used here.
    std::vector<int> keep;
    for (size_t c = 0; c < p.names.size(); ++c) {
      bool ok = true;
      for (const auto& r : rows) ok &= std::isfinite(r[c]);
      if (ok) keep.push_back(static_cast<int>(c));
      else if (static_cast<int>(c) >= n_inputs)
        notes->push_back(name + ": channel '" + p.names[c] + "' has empty cells in its rows; not used as a cause");
    }
    for (const auto& a : model.auxiliary)
      if (std::find(keep.begin(), keep.end(), p.index_of_name(a.name)) == keep.end()) {
        *error = log.source + ": " + name + ": the model's auxiliary variable '" + a.name + "' is empty in rows of this component";
        return false;
      }
    Problem q;
    q.component = p.component;
    q.unit = p.unit;
    q.line = p.line;
    for (int c : keep) {
      q.names.push_back(p.names[c]);
      q.units.push_back(p.units[c]);
      q.words.push_back(p.words[c]);
    }
    const int n = static_cast<int>(rows.size());
    q.x.resize(n, keep.size());
    q.y.resize(n);
    for (int r = 0; r < n; ++r) {
      for (size_t k = 0; k < keep.size(); ++k) q.x(r, k) = rows[r][keep[k]];
      q.y[r] = y[r];
    }
    // The component's inputs (its basis variables), other columns are channels.
    std::vector<const ComponentInfo*> parts = {&comp};
    if (composed) parts.push_back(&model.components.at("Fx_lower"));
    std::vector<std::string> comp_inputs;
    for (const ComponentInfo* part : parts) {
      std::vector<std::string> ins = part->inputs;
      if (ins.empty())
        for (const auto& t : part->terms)
          for (int i = 0; i < t.monomial.num_factors; ++i)
            if (t.monomial.var[i] < kNumInputs) ins.push_back(model_vars[t.monomial.var[i]]);
      comp_inputs.insert(comp_inputs.end(), ins.begin(), ins.end());
    }
    for (size_t c = 0; c < q.names.size(); ++c) {
      const bool is_input = static_cast<int>(c) < n_inputs && static_cast<int>(keep[c]) < n_inputs;
      if (is_input) {
        if (std::find(comp_inputs.begin(), comp_inputs.end(), q.names[c]) != comp_inputs.end()) q.inputs.push_back(static_cast<int>(c));
      } else if (roles.of(q.names[c]) == Role::kResponse && q.names[c] != opt.time_column) {
        q.responses.push_back(static_cast<int>(c));
      } else {
        q.channels.push_back(static_cast<int>(c));
        if (roles.of(q.names[c]) == Role::kUndeclared && q.names[c] != opt.time_column) q.undeclared.push_back(static_cast<int>(c));
      }
    }
    for (const auto& sname : opt.scalable) {
      const int c = q.index_of_name(sname);
      if (c >= 0 && std::find(q.inputs.begin(), q.inputs.end(), c) != q.inputs.end()) q.scalable.push_back(c);
    }
    q.time = q.index_of_name(opt.time_column);
    if (q.time < 0 && n > 2) {
      // No time column: the rows are in measurement order, and that order stands in for time in
      // the drift hypotheses (a battery sagging, a motor warming along the log). Without it a
      // sweep up and then down confounds the direction of approach with the drift unseen.
      const int c = static_cast<int>(q.x.cols());
      q.names.push_back("row");
      q.units.push_back("rows");
      q.words.push_back("the row's place in the log (it has no '" + opt.time_column + "' column)");
      q.x.conservativeResize(n, c + 1);
      for (int r = 0; r < n; ++r) q.x(r, c) = r;
      q.time = c;
    }
    if (composed) {
      // sign(d) and |d| of each odd deflection as columns, so that both parts' odd terms are
      // ordinary products: sign(d) * P(|d|) = sgn_d * P(abs_d). No input of their own.
      q.input_shape = false;
      for (const ComponentInfo* part : parts) {
        if (part->odd_in.empty()) continue;
        const int d = q.index_of_name(part->odd_in);
        if (d < 0) continue;
        Eigen::MatrixXd x(q.x.rows(), q.x.cols() + 2);
        x << q.x, q.x.col(d).unaryExpr([](double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }), q.x.col(d).cwiseAbs();
        q.x = x;
        for (const char* pre : {"sgn_", "abs_"}) {
          q.names.push_back(pre + part->odd_in);
          q.units.push_back(pre[0] == 's' ? "1" : UnitOf(part->odd_in));
          q.words.push_back(std::string(pre[0] == 's' ? "the sign of " : "the magnitude of ") + part->odd_in);
        }
        // Control: each part's odd family, sign(d) * (monomials in its throttles and |d| up to
        // degree 3 that contain |d|), so the parts' own misfit gets no channel credit.
        const int sg = static_cast<int>(q.names.size()) - 2, ab = sg + 1;
        std::vector<int> vars = {ab};
        for (const char* e : {"eta1", "eta2"}) {
          const int c = q.index_of_name(e);
          if (c >= 0 && std::find(q.inputs.begin(), q.inputs.end(), c) != q.inputs.end()) vars.push_back(c);
        }
        for (auto f : InputMonomials(vars, 3, ab)) {
          f.push_back({sg, 1});
          std::sort(f.begin(), f.end(), [](const Factor& a, const Factor& b) { return a.var < b.var; });
          q.control_extra.push_back(f);
        }
      }
    }
    if (!comp.odd_in.empty() && !composed) q.odd = q.index_of_name(comp.odd_in);
    for (const ComponentInfo* part : parts)
    for (const auto& t : part->terms) {
      Term term;
      term.coef = t.coef;
      for (int i = 0; i < t.monomial.num_factors; ++i) {
        const int c = q.index_of_name(model_vars[t.monomial.var[i]]);
        if (c < 0) {
          *error = log.source + ": " + name + ": the model's variable '" + model_vars[t.monomial.var[i]] + "' is not in the log";
          return false;
        }
        const std::string& vn = model_vars[t.monomial.var[i]];
        if (composed && vn == part->odd_in) term.factors.push_back({q.index_of_name("abs_" + vn), t.monomial.pow[i]});
        else term.factors.push_back({c, t.monomial.pow[i]});
      }
      if (composed && !part->odd_in.empty() && q.index_of_name("sgn_" + part->odd_in) >= 0)
        term.factors.push_back({q.index_of_name("sgn_" + part->odd_in), 1});
      std::sort(term.factors.begin(), term.factors.end(), [](const Factor& a, const Factor& b) { return a.var < b.var; });
      q.model.push_back(term);
    }
    auto index_of = [&](std::string_view nm) { return model.index_of(nm); };
    if (!composed)
    for (const auto& text : comp.pruned) {
      Monomial mono;
      std::string why;
      if (!ParseMonomial(text, index_of, &mono, &why)) continue;
      std::vector<Factor> f;
      bool ok = true;
      for (int i = 0; i < mono.num_factors; ++i) {
        const int c = q.index_of_name(model_vars[mono.var[i]]);
        ok &= c >= 0;
        f.push_back({c, mono.pow[i]});
      }
      std::sort(f.begin(), f.end(), [](const Factor& a, const Factor& b) { return a.var < b.var; });
      if (ok && !f.empty()) q.pruned.push_back(f);
    }
    // A model that predicts this log worse than its mean does not belong to it.
    const Eigen::VectorXd res = q.y - Prediction(q);
    const double tss = (q.y.array() - q.y.mean()).square().sum();
    const double r2 = tss > 0 ? 1.0 - res.squaredNorm() / tss : 0.0;
    if (n >= 3 && r2 < 0) {
      *error = log.source + ": " + name + ": the model predicts this log worse than a constant (R^2 = " + Fmt(r2, "%.3g") +
               ", RMSE " + Fmt(std::sqrt(res.squaredNorm() / n)) + " " + q.unit + " against the model's own " +
               Fmt(comp.rmse) + "): another rig, other units or another sign convention?";
      return false;
    }
    problems->push_back(std::move(q));
  }
  if (problems->empty()) {
    *error = log.source + ": nothing to diagnose (no component of the model is measured in the log)";
    return false;
  }
  return true;
}

namespace {

// Several logs of one rig as one set of problems: each log's problems are built alone (its own
// split, its own checks), restricted to the columns every log has, then stacked per component
// with the seams recorded (Problem::segment_starts: the command history starts again at each).
bool BuildJointProblems(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchOptions& opt,
                        std::vector<Problem>* problems, std::vector<std::string>* notes, std::string* error) {
  // Measured columns stay with the logs that measure them (a lateral plan's log has no Fz); the
  // other columns (inputs, channels) must be in every log to be used.
  auto measured = [](const std::string& c) { return c == "Fx" || c == "Fy" || c == "Fz" || c == "Tx" || c == "Ty" || c == "Tz"; };
  std::vector<std::string> common;
  for (const auto& l : logs)
    for (const auto& c : l.names)
      if (measured(c) && std::find(common.begin(), common.end(), c) == common.end()) common.push_back(c);
  for (const auto& c : logs[0].names) {
    bool all = !measured(c);
    for (size_t i = 1; i < logs.size() && all; ++i) all = logs[i].has(c);
    if (all) common.push_back(c);
  }
  std::vector<std::string> comments;  // every log's "# roles:" / "# runtime:" comments apply to all
  for (const auto& l : logs) comments.insert(comments.end(), l.comments.begin(), l.comments.end());
  {
    // The input ranges (units, the model's envelope) over all logs together.
    CsvTable all;
    all.source = logs[0].source;
    for (const auto& v : model.inputs) {
      std::vector<double> col;
      for (const auto& l : logs)
        if (l.has(v.name)) col.insert(col.end(), l.col(v.name).begin(), l.col(v.name).end());
      all.add_column(v.name, col);
    }
    for (const auto& l : logs) {
      for (const auto& a : model.auxiliary)
        if (!l.has(a.name)) {
          *error = l.source + ": the model uses auxiliary variable '" + a.name + "', which is not a column of the log";
          return false;
        }
      for (const auto& v : model.inputs)
        if (!l.has(v.name)) {
          *error = l.source + ": the model's input '" + v.name + "' is not a column of the log";
          return false;
        }
      for (size_t r = 0; r < l.rows(); ++r) all.line_of_row.push_back(l.line_of_row[r]);
    }
    // Component presence is checked per log below; here only the inputs' ranges.
    for (const auto& v : model.inputs) {
      CsvTable one;
      one.source = "the logs together";
      one.add_column(v.name, all.col(v.name));
      ModelFile m1;
      m1.inputs = {v};
      m1.components = model.components;
      for (const auto& [name, c] : model.components) {
        (void)c;
        one.add_column(name, {0.0});
      }
      std::string e;
      if (!CheckModelMatchesLog(m1, one, &e) && e.find("spans") != std::string::npos) {
        *error = e;
        return false;
      }
    }
  }
  BenchOptions each = opt;
  each.ranges_checked = true;
  std::vector<std::vector<Problem>> per_log(logs.size());
  for (size_t i = 0; i < logs.size(); ++i) {
    CsvTable t;
    t.source = logs[i].source;
    t.line_of_row = logs[i].line_of_row;
    t.comments = comments;
    for (size_t c = 0; c < logs[i].names.size(); ++c) {
      if (std::find(common.begin(), common.end(), logs[i].names[c]) != common.end()) t.add_column(logs[i].names[c], logs[i].cols[c]);
      else notes->push_back(logs[i].source + ": column '" + logs[i].names[c] + "' is not in every log: not used in the joint diagnosis");
    }
    std::vector<std::string> ln;
    if (!BuildBenchProblems(model, t, each, &per_log[i], &ln, error)) return false;
    for (const auto& n : ln) notes->push_back(logs[i].source + ": " + n);
  }
  problems->clear();
  std::vector<std::string> order;
  for (const auto& pl : per_log)
    for (const auto& p : pl)
      if (std::find(order.begin(), order.end(), p.component) == order.end()) order.push_back(p.component);
  for (const auto& name : order) {
    Problem joint;
    bool first = true;
    std::string from;
    for (size_t i = 0; i < logs.size(); ++i) {
      const Problem* p = nullptr;
      for (const auto& q : per_log[i])
        if (q.component == name) p = &q;
      if (!p) continue;
      from += (from.empty() ? "" : ", ") + logs[i].source;
      if (first) {
        joint = *p;
        first = false;
        continue;
      }
      if (p->names != joint.names) {
        std::string a, b;
        for (const auto& v : joint.names) a += " " + v;
        for (const auto& v : p->names) b += " " + v;
        *error = logs[i].source + ": " + name + ": its columns (" + b.substr(1) + ") differ from the other logs' (" +
                 a.substr(1) + "): a column empty in one log's rows cannot be diagnosed jointly; diagnose the logs apart";
        return false;
      }
      const int n0 = static_cast<int>(joint.x.rows()), n1 = static_cast<int>(p->x.rows());
      Eigen::MatrixXd x(n0 + n1, joint.x.cols());
      x << joint.x, p->x;
      Eigen::VectorXd y(n0 + n1);
      y << joint.y, p->y;
      joint.x = x;
      joint.y = y;
      joint.line.insert(joint.line.end(), p->line.begin(), p->line.end());
      joint.segment_starts.push_back(n0);
    }
    notes->push_back(name + ": rows of " + from + " diagnosed jointly (one cause must explain all; the command history "
                     "starts again at each log's first row; every log gives rows to every held-out fold)");
    problems->push_back(std::move(joint));
  }
  return true;
}

}  // namespace

bool DiagnoseBench(const ModelFile& model, const CsvTable& log, const BenchOptions& opt, BenchDiagnosis* out,
                   std::string* error) {
  return DiagnoseBench(model, std::vector<CsvTable>{log}, opt, out, error);
}

bool DiagnoseBench(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchOptions& opt, BenchDiagnosis* out,
                   std::string* error) {
  *out = BenchDiagnosis{};
  if (logs.empty()) {
    *error = "diagnose: no log";
    return false;
  }
  std::vector<Problem> problems;
  CsvTable log;  // the one log, or what stands for all of them in messages and roles
  if (logs.size() == 1) {
    log = logs[0];
    if (!BuildBenchProblems(model, log, opt, &problems, &out->notes, error)) return false;
  } else {
    for (const auto& l : logs) {
      log.source += (log.source.empty() ? "" : " + ") + l.source;
      log.comments.insert(log.comments.end(), l.comments.begin(), l.comments.end());
    }
    if (!BuildJointProblems(model, logs, opt, &problems, &out->notes, error)) return false;
  }
  if (!EffectiveRoles(log, opt, &out->roles, error)) return false;
  // alpha bounds the chance of any false finding in the whole log: Bonferroni over components.
  Options eo = opt.engine;
  if (opt.engine.bonferroni) eo.alpha = opt.engine.alpha / problems.size();
  for (const auto& p : problems) {
    Diagnosis d;
    if (!Diagnose(p, eo, &d, error)) {
      *error = log.source + ": " + *error;
      return false;
    }
    out->components.push_back(std::move(d));
  }
  // A role belongs to the channel, not to the component: an undeclared channel that the data show
  // to be a response of one component is a response of every component. (Per component, a rotor's
  // power was a response of Fz but a condition of Tz in a monotonic sweep, where time order
  // explains it as well, and Tz blamed it: the coaxial T-Motor data of ../shared/realdata.)
  std::map<std::string, std::string> response_of;  // channel -> the component that showed it
  for (const Diagnosis& d : out->components)
    for (const RoleCheck& rc : d.role_checks)
      if (rc.declared == "undeclared" && rc.role == "response" && !response_of.count(rc.name))
        response_of[rc.name] = d.component;
  for (size_t i = 0; i < problems.size(); ++i) {
    Problem& q = problems[i];
    std::vector<std::string> moved;
    for (auto it = q.channels.begin(); it != q.channels.end();) {
      const auto r = response_of.find(q.names[*it]);
      if (r != response_of.end() && r->second != out->components[i].component) {
        moved.push_back(q.names[*it]);
        q.responses.push_back(*it);
        q.undeclared.erase(std::remove(q.undeclared.begin(), q.undeclared.end(), *it), q.undeclared.end());
        it = q.channels.erase(it);
      } else {
        ++it;
      }
    }
    if (moved.empty()) continue;
    Diagnosis d;
    if (!Diagnose(q, eo, &d, error)) {
      *error = log.source + ": " + *error;
      return false;
    }
    for (const std::string& name : moved)
      d.notes.push_back("channel '" + name + "' has no declared role and is a response of " + response_of[name] +
                        " (its role test there): a response here too");
    out->components[i] = std::move(d);
  }
  // A history effect on the raw rows and a shape term in the same input through the split are
  // likely one effect seen twice (the pairing turns backlash into a change of shape): say so,
  // with the experiment that separates them.
  for (const auto& raw : out->components) {
    if (raw.component != "Fx" || model.components.count("Fx")) continue;
    for (const auto& f : raw.findings) {
      if (f.hypothesis.family != Family::kOrder) continue;
      for (const auto& c : out->components)
        for (const auto& g : c.findings) {
          if (c.component == "Fx" || (g.hypothesis.family != Family::kHigherOrder && g.hypothesis.family != Family::kCoupling))
            continue;
          for (const auto& v : f.variables) {
            const std::string in = v.rfind("dir_", 0) == 0 || v.rfind("prev_", 0) == 0 ? v.substr(v.find('_') + 1) : v;
            if (std::find(g.variables.begin(), g.variables.end(), in) == g.variables.end()) continue;
            out->notes.push_back(c.component + ": " + g.hypothesis.id + " and the history effect " + f.hypothesis.id +
                                 " on the raw Fx rows may be one effect (the split turns backlash into a change of "
                                 "shape): reach every setpoint of " + in + " from both sides (from a larger and from a "
                                 "smaller value, in random order) and diagnose again; a history effect changes with the "
                                 "side, a stall term does not");
            break;
          }
        }
    }
  }
  // Several logs: where the rows now reach the surface from both sides, say which of backlash and
  // a change of shape the logs together name (bench_experiment.h).
  if (logs.size() > 1 && !ResolveBenchAmbiguities(model, logs, opt.engine.alpha, opt.engine.min_effect, out, error)) return false;
  return true;
}

// How the held-out folds were cut, in words (engine.h, Options::heldout_blocks_by_correlation).
static std::string HeldoutScheme(const Diagnosis& c) {
  if (c.heldout_block_rows <= 0) return "time-blocked: contiguous in row order";
  return "runs of " + std::to_string(c.heldout_block_rows) + " row" + (c.heldout_block_rows == 1 ? "" : "s") +
         " (the residual's correlation length) dealt to the folds in turn";
}

json FindingsJson(const BenchDiagnosis& d, const BenchOptions& opt) {
  json doc;
  doc["format"] = "float-diagnose";
  doc["version"] = 1;
  json findings = json::array();
  json comps = json::object();
  for (const auto& c : d.components) {
    for (const auto& f : c.findings) {
      json fj;
      fj["component"] = c.component;
      fj["cause"] = f.ambiguous ? "ambiguous: " + f.hypothesis.cause + "; or " + f.alternatives[0].cause : f.hypothesis.cause;
      fj["family"] = FamilyName(f.hypothesis.family);
      fj["hypothesis"] = f.hypothesis.id;
      fj["variables"] = f.variables;
      json terms = json::array();
      for (const auto& t : f.hypothesis.terms) terms.push_back(FormatFactors(c.problem, t.factors));
      fj["terms"] = terms;
      fj["form"] = f.hypothesis.form;
      fj["coef"] = f.coef;
      fj["ambiguous"] = f.ambiguous;
      json alts = json::array();
      for (const auto& a : f.alternatives)
        alts.push_back({{"hypothesis", a.id}, {"cause", a.cause}, {"family", FamilyName(a.family)}, {"variables", a.variables},
                        {"form", a.form}, {"p_value", a.p_value}, {"delta_loglik", a.delta_loglik},
                        {"correlation", a.correlation}});
      fj["alternatives"] = alts;
      if (f.ambiguous) fj["experiment"] = f.experiment;
      fj["evidence"] = {{"test", "nested F-test against the re-fitted model and earlier findings" +
                                     std::string(f.hypothesis.needs_control ? " plus the input control basis" : "")},
                        {"f", f.f_stat}, {"p_value", f.p_value}, {"threshold", f.threshold},
                        {"correction", "Bonferroni over the " + std::to_string(f.hypotheses_tested) +
                                           " hypotheses of the component and the " + std::to_string(d.components.size()) +
                                           " components diagnosed, alpha " + Fmt(opt.engine.alpha) + " for the log"},
                        {"effect_rms", f.effect_rms}, {"noise", f.noise}};
      if (!f.evidence_variable.empty()) {
        // Residuals against the main variable before and after the finding (report plots).
        fj["evidence"]["variable"] = f.evidence_variable;
        fj["evidence"]["x"] = f.evidence_x;
        fj["evidence"]["before"] = f.evidence_before;
        fj["evidence"]["after"] = f.evidence_after;
      }
      fj["heldout"] = {{"rmse_before", f.rmse_before}, {"rmse_after", f.rmse_after}, {"r2_before", f.r2_before},
                       {"r2_after", f.r2_after}, {"folds", opt.engine.folds}, {"blocked", HeldoutScheme(c)}};
      fj["coefs"] = f.coefs;
      if (!f.mechanism.empty())
        fj["mechanism"] = {{"text", f.mechanism}, {"variables", f.mechanism_variables}, {"p_value", f.mechanism_p},
                           {"partial_correlation", f.mechanism_partial_r}};
      json forms = json::array();
      for (const auto& fs : f.forms)
        forms.push_back({{"hypothesis", fs.id}, {"family", FamilyName(fs.family)}, {"form", fs.form},
                         {"p_value", fs.p_value}, {"heldout_rmse", fs.heldout_rmse}});
      if (!forms.empty()) {
        fj["forms"] = forms;
        fj["form_winner"] = f.forms[0].id;
        if (f.forms.size() > 1) fj["form_margin"] = f.forms[1].heldout_rmse / std::max(f.forms[0].heldout_rmse, 1e-300);
      }
      const std::string gap = FlightGap(c, f, d.roles);
      fj["flight_usable"] = gap.empty() && c.component != "Fx";
      json rt = json::object();
      for (const auto& v : f.variables)
        if (!RuntimeNameOf(d.roles, v).empty() && RuntimeNameOf(d.roles, v) != v) rt[v] = RuntimeNameOf(d.roles, v);
      if (!rt.empty()) fj["runtime_names"] = rt;
      if (!gap.empty()) fj["flight_note"] = gap;
      else if (c.component == "Fx")
        fj["flight_note"] = "found on the raw Fx rows against Fx_upper + Fx_lower; the model file has no Fx component, "
                            "so the extension is not written: fix the rig or the plan (see the experiment)";
      findings.push_back(fj);
    }
    const auto& r = c.residuals;
    json bins = json::object();
    for (const auto& [name, bs] : r.bins) {
      json a = json::array();
      for (const auto& b : bs) a.push_back({{"lo", b.lo}, {"hi", b.hi}, {"n", b.n}, {"mean", b.mean}, {"se", b.se}});
      bins[name] = a;
    }
    std::vector<std::string> notes = r.notes;
    notes.insert(notes.end(), c.notes.begin(), c.notes.end());
    comps[c.component] = {{"n", r.n},
                          {"residuals", {{"bias", r.bias}, {"rmse", r.rmse}, {"r2", r.r2}, {"noise_floor", Num(r.noise_floor)},
                                         {"noise_source", r.noise_source}, {"lag1_autocorrelation", r.lag1},
                                         {"lag1_p", r.lag1_p}, {"durbin_watson", r.durbin_watson}, {"bins", bins}}},
                          {"heldout_rmse_model_refit", c.heldout_rmse_model},
                          {"heldout_rmse_extended", c.heldout_rmse_extended},
                          {"heldout_scheme", HeldoutScheme(c)},
                          {"findings", c.findings.size()},
                          {"notes", notes}};
    json rc = json::array();
    for (const auto& k : c.role_checks)
      rc.push_back({{"name", k.name}, {"declared", k.declared}, {"role", k.role}, {"r2_drive", Num(k.r2_drive)},
                    {"r2_time", Num(k.r2_time)}, {"verdict", k.verdict}});
    comps[c.component]["roles"] = rc;
    comps[c.component]["mediators"] = c.mediators;
  }
  doc["findings"] = findings;
  doc["components"] = comps;
  doc["notes"] = d.notes;
  if (!d.resolutions.empty()) {
    json rs = json::array();
    for (const auto& r : d.resolutions)
      rs.push_back({{"input", r.input}, {"verdict", r.verdict}, {"text", r.text}, {"backlash_deg", r.backlash_deg},
                    {"backlash_se", r.backlash_se}, {"history_se", r.history_se}, {"shape_se", r.shape_se},
                    {"p_history", r.p_history}, {"p_shape", r.p_shape}, {"threshold", r.threshold}, {"rows", r.rows},
                    {"both_sides_rows", r.both_sides_rows}});
    doc["resolutions"] = rs;
  }
  {
    json roles = json::object(), rt = json::object();
    for (const auto& [k, r] : d.roles.role) roles[k] = RoleName(r);
    for (const auto& [k, v] : d.roles.runtime_name) rt[k] = v;
    doc["roles"] = {{"declared", roles}, {"runtime_names", rt},
                    {"test", "undeclared channel c is a response when [1, inputs up to degree 2, the measured response] "
                             "predicts it with interleaved 5-fold R^2 >= " + Fmt(opt.engine.role_r2) +
                             " and leaves at most " + Fmt(opt.engine.role_ratio) +
                             " of the variance a cubic in time order leaves; else a condition"}};
  }
  doc["settings"] = {{"alpha", opt.engine.alpha}, {"folds", opt.engine.folds}, {"min_effect", opt.engine.min_effect},
                     {"min_heldout_gain", opt.engine.min_heldout_gain}, {"max_findings", opt.engine.max_findings},
                     {"control_degree", opt.engine.control_degree}, {"input_degree", opt.engine.dictionary.input_degree},
                     {"time_column", opt.time_column}};
  return doc;
}

std::string FormatDiagnosis(const BenchDiagnosis& d) {
  std::string s;
  for (const auto& c : d.components) {
    const auto& r = c.residuals;
    s += c.component + ": " + std::to_string(r.n) + " rows, residual RMSE " + Fmt(r.rmse) + " " + c.problem.unit +
         ", bias " + Fmt(r.bias) + ", lag-1 autocorrelation " + Fmt(r.lag1, "%.3f") + ", noise floor " +
         (std::isfinite(r.noise_floor) ? Fmt(r.noise_floor) : std::string("n/a")) + "\n";
    for (const auto& n : r.notes) s += "  residuals: " + n + "\n";
    if (c.findings.empty()) s += "  no significant finding\n";
    for (const auto& f : c.findings) {
      s += std::string("  FINDING") + (f.ambiguous ? " (ambiguous)" : "") + ": " + f.hypothesis.cause + "\n";
      s += "    form " + f.hypothesis.form + ", p = " + Fmt(f.p_value, "%.2g") + " (threshold " + Fmt(f.threshold, "%.2g") +
           "), effect " + Fmt(f.effect_rms) + " vs noise " + Fmt(f.noise) + "\n";
      s += "    held out (" + HeldoutScheme(c) + "): RMSE " + Fmt(f.rmse_before) + " -> " + Fmt(f.rmse_after) + ", R^2 " +
           Fmt(f.r2_before, "%.5f") + " -> " + Fmt(f.r2_after, "%.5f") + "\n";
      if (!f.mechanism.empty()) s += "    mechanism: " + f.mechanism + "\n";
      for (size_t k = 0; k < f.forms.size() && f.forms.size() > 1; ++k)
        s += std::string(k ? "          " : "    forms: ") + f.forms[k].id + " held-out RMSE " + Fmt(f.forms[k].heldout_rmse) +
             (k == 0 ? " (best)" : "") + "\n";
      const std::string gap = FlightGap(c, f, d.roles);
      if (!gap.empty()) s += "    in flight: " + gap + "\n";
      for (const auto& a : f.alternatives)
        s += "    equally plausible: " + a.cause + " (delta log-likelihood " + Fmt(a.delta_loglik, "%.2f") + ")\n";
      if (f.ambiguous) s += "    to separate them: " + f.experiment + "\n";
    }
    for (const auto& n : c.notes) s += "  note: " + n + "\n";
  }
  for (const auto& n : d.notes) s += "note: " + n + "\n";
  for (const auto& r : d.resolutions) s += "joint verdict (" + r.input + "): " + r.text + "\n";
  return s;
}

bool ExtendModel(const ModelFile& model, const BenchDiagnosis& d, const std::string& data_sha256, ModelFile* out,
                 std::vector<std::string>* notes, std::string* error) {
  *out = model;
  json derived = model.extra.contains("derived_auxiliary") ? model.extra["derived_auxiliary"] : json::array();
  json summary = json::array();
  for (const auto& c : d.components) {
    if (c.findings.empty()) continue;
    if (!model.components.count(c.component)) {
      notes->push_back(c.component + ": findings on the raw rows are not written into the model (it has no " + c.component +
                       " component)");
      continue;
    }
    std::string gap;
    for (const auto& f : c.findings) {
      const std::string g = FlightGap(c, f, d.roles);
      if (!g.empty()) gap = g;
    }
    if (!gap.empty())
      notes->push_back(c.component + ": the extension is written for the bench (reports, validation) but is NOT usable "
                       "in flight: " + gap);
    const Problem& p = c.problem;
    ModelFile trial = *out;
    ComponentInfo& comp = trial.components.at(c.component);
    std::vector<TermInfo> terms;
    bool ok = true;
    std::string why;
    for (const auto& t : c.refit_model) {
      TermInfo ti;
      ti.coef = t.coef;
      if (t.factors.size() > static_cast<size_t>(kMaxFactors)) ok = false, why = "a term has more than " + std::to_string(kMaxFactors) + " factors";
      for (const auto& f : t.factors) {
        if (!ok) break;
        const std::string rt = RuntimeNameOf(d.roles, p.names[f.var]);
        const std::string& name = rt.empty() ? p.names[f.var] : rt;
        int idx = trial.index_of(name);
        if (idx < 0) {
          if (kNumInputs + trial.auxiliary.size() >= static_cast<size_t>(kMaxVars)) {
            ok = false;
            why = "more than " + std::to_string(kMaxVars - kNumInputs) + " auxiliary variables";
            break;
          }
          VariableInfo v;
          v.name = name;
          v.unit = f.var < static_cast<int>(p.units.size()) ? p.units[f.var] : "";
          if (v.unit.empty()) v.unit = UnitOf(name);
          v.seen_min = p.x.col(f.var).minCoeff();
          v.seen_max = p.x.col(f.var).maxCoeff();
          idx = trial.add_auxiliary(v);
          for (const auto& dc : c.derived)
            if (dc.name == name) derived.push_back({{"name", dc.name}, {"unit", dc.unit}, {"definition", dc.definition}});
        }
        if (f.pow > kMaxPower) ok = false, why = "a power above " + std::to_string(kMaxPower);
        ti.monomial.var[ti.monomial.num_factors] = static_cast<uint8_t>(idx);
        ti.monomial.pow[ti.monomial.num_factors] = static_cast<uint8_t>(f.pow);
        ++ti.monomial.num_factors;
      }
      terms.push_back(ti);
    }
    if (terms.size() > static_cast<size_t>(kMaxTerms)) ok = false, why = "more than " + std::to_string(kMaxTerms) + " terms";
    if (!ok) {
      notes->push_back(c.component + ": findings not added to the model: the extension needs " + why +
                       ", beyond what the runtime evaluates");
      continue;
    }
    std::sort(terms.begin(), terms.end(), [](const TermInfo& a, const TermInfo& b) { return a.monomial < b.monomial; });
    comp.terms = terms;
    comp.r2 = c.r2_fit;
    comp.rmse = c.rmse_fit;
    comp.n = c.residuals.n;
    comp.r2_adj = std::numeric_limits<double>::quiet_NaN();
    comp.r2_cv = std::numeric_limits<double>::quiet_NaN();
    comp.rmse_cv = c.heldout_rmse_extended;
    json added = json::array();
    for (const auto& f : c.findings) added.push_back({{"hypothesis", f.hypothesis.id}, {"cause", f.hypothesis.cause}});
    comp.extra["diagnose"] = {{"findings", added},
                              {"heldout_rmse_before", c.heldout_rmse_model},
                              {"heldout_rmse_after", c.heldout_rmse_extended},
                              {"rmse_cv_note", "rmse_cv here is the held-out RMSE of the extended fit (" + HeldoutScheme(c) + ")"}};
    for (const auto& f : c.findings) summary.push_back(c.component + ": " + f.hypothesis.id);
    *out = trial;
  }
  if (!derived.empty()) out->extra["derived_auxiliary"] = derived;
  out->provenance["diagnose"] = {{"data_sha256", data_sha256}, {"date", UtcNow()}, {"tool_version", FLOAT_VERSION},
                                 {"added", summary}};
  // The result must be a model the runtime accepts: parse what we would write.
  ModelFile check;
  if (!ParseModelFile(SerializeModelFile(*out), "extended model", &check, error)) return false;
  return true;
}

}  // namespace flt::diagnose
