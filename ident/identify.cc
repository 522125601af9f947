#include "ident/identify.h"

#include <chrono>
#include <cmath>
#include <ctime>

#include "ident/fit/linear_baseline.h"
#include "ident/io/bench_log.h"

namespace flt {

namespace {

std::string Fmt(double v, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string UtcNow() {
  std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return b;
}

// Warn when the log covers more of an input than the component's own data (mirrored by odd
// symmetry where declared): the model would be used there by extrapolation.
void ExtrapolationWarnings(const ComponentData& d, const ModelFile& model, ComponentInfo* info) {
  for (int v : d.inputs) {
    double lo = d.x.col(v).minCoeff(), hi = d.x.col(v).maxCoeff();
    if (v == d.odd_var) {
      const double m = std::max(std::abs(lo), std::abs(hi));
      lo = -m;
      hi = m;
    }
    const VariableInfo* vi = nullptr;
    for (const auto& in : model.inputs)
      if (in.name == kInputNames[v]) vi = &in;
    if (!vi) continue;
    const double width = std::max(vi->seen_max - vi->seen_min, 1e-9);
    if (vi->seen_min < lo - 0.05 * width || vi->seen_max > hi + 0.05 * width) {
      info->warnings.push_back(std::string("extrapolated in ") + kInputNames[v] + ": fitted on [" + Fmt(lo) + ", " +
                               Fmt(hi) + "], the log covers [" + Fmt(vi->seen_min) + ", " + Fmt(vi->seen_max) + "]");
    }
    info->extra["fitted_range"][kInputNames[v]] = {lo, hi};
  }
}

}  // namespace

bool Identify(const CsvTable& log, const std::string& data_sha256, const IdentifyOptions& opt, IdentifyResult* out,
              std::string* error) {
  *out = IdentifyResult{};
  ModelFile& model = out->model;
  model.z_upper_m = opt.z_upper_m;
  model.z_lower_m = opt.z_lower_m;
  std::vector<int> present;
  for (int i = 0; i < kNumInputs; ++i) {
    const int c = log.find(kInputNames[i]);
    if (c < 0) continue;
    present.push_back(i);
    VariableInfo v;
    v.name = kInputNames[i];
    v.unit = UnitOf(v.name);
    const ColumnSpec spec = BenchColumnSpec(v.name);
    v.min = spec.min;
    v.max = spec.max;
    v.seen_min = *std::min_element(log.cols[c].begin(), log.cols[c].end());
    v.seen_max = *std::max_element(log.cols[c].begin(), log.cols[c].end());
    model.inputs.push_back(v);
  }
  const std::vector<std::string> names = model.variable_names();

  auto rows_with = [&](const std::string& col) {
    std::vector<int> rows;
    const int c = log.find(col);
    if (c >= 0)
      for (size_t r = 0; r < log.rows(); ++r)
        if (!std::isnan(log.cols[c][r])) rows.push_back(static_cast<int>(r));
    return rows;
  };
  auto direct = [&](const std::string& col, std::vector<int> inputs) {
    ComponentData d;
    d.name = col;
    d.unit = UnitOf(col);
    const std::vector<int> rows = rows_with(col);
    d.x = Eigen::MatrixXd::Zero(rows.size(), kNumInputs);
    d.y.resize(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      for (int v : present) d.x(i, v) = log.cols[log.find(kInputNames[v])][rows[i]];
      d.y[i] = log.cols[log.find(col)][rows[i]];
    }
    for (int v : inputs)
      if (std::find(present.begin(), present.end(), v) != present.end()) d.inputs.push_back(v);
    return d;
  };

  std::vector<ComponentData> todo;
  const std::vector<int> all6 = {kEta1, kEta2, kTheta1, kTheta2, kDelta1, kDelta2};
  for (const char* col : {"Fz", "Tz", "Fy", "Tx", "Ty"})
    if (!rows_with(col).empty()) todo.push_back(direct(col, all6));
  if (!rows_with("Fx").empty()) {
    SplitResult sp;
    if (log.has("theta1") && !SplitLateral(log, "Fx", opt.split_tol, &sp, error)) return false;
    if (!sp.pairs.empty()) {
      out->split_used = true;
      for (int which = 0; which < 2; ++which) {
        ComponentData d;
        d.name = which == 0 ? "Fx_upper" : "Fx_lower";
        d.unit = "N";
        d.inputs = which == 0 ? std::vector<int>{kEta1, kEta2, kTheta1} : std::vector<int>{kEta1, kEta2, kTheta2};
        d.odd_var = which == 0 ? kTheta1 : kTheta2;
        d.x = Eigen::MatrixXd::Zero(sp.pairs.size(), kNumInputs);
        d.y.resize(sp.pairs.size());
        for (size_t i = 0; i < sp.pairs.size(); ++i) {
          const auto& p = sp.pairs[i];
          d.x(i, kEta1) = p.eta1;
          d.x(i, kEta2) = p.eta2;
          d.x(i, kTheta1) = p.theta1;
          d.x(i, kTheta2) = p.theta2;
          d.y[i] = which == 0 ? p.upper : p.lower;
        }
        std::vector<int> in;
        for (int v : d.inputs)
          if (std::find(present.begin(), present.end(), v) != present.end()) in.push_back(v);
        d.inputs = in;
        todo.push_back(d);
      }
      out->notes.push_back("lateral split: " + std::to_string(sp.pairs.size()) + " reversed pairs, " +
                           std::to_string(sp.unpaired_rows.size()) + " unpaired rows, " +
                           std::to_string(sp.zero_rows.size()) + " rows at theta1 = 0");
      if (sp.n_checks > 0)
        out->notes.push_back("oddness check of the split: lower-force estimates of one lower setting differ by " +
                             Fmt(sp.odd_rms) + " N rms (max " + Fmt(sp.odd_max) + " N) over " +
                             std::to_string(sp.n_checks) +
                             " estimates (if the upper force is odd in theta1 this is sensor noise only; a larger spread"
                             " means the split assigns an even part of the upper force to the lower surface)");
      if (!sp.symmetry.empty())
        out->notes.push_back("lower symmetry check: F_lower(-theta2) + F_lower(theta2) is " + Fmt(sp.sym_rms) +
                             " N rms (max " + Fmt(sp.sym_max) + " N) over " + std::to_string(sp.symmetry.size()) +
                             " lower settings measured with both signs (0 for the odd force the fit assumes; the "
                             "spread of the estimates alone gives " + Fmt(sp.sym_noise) + " N rms)");
      else
        out->notes.push_back("no lower setting is measured with both signs of theta2: the odd symmetry of Fx_lower is "
                             "assumed, not checked (float-ident plan --rig lateral measures both)");
      for (size_t i = 0; i < sp.unpaired_rows.size() && i < 10; ++i)
        out->notes.push_back("unpaired lateral row at line " + std::to_string(log.line_of_row[sp.unpaired_rows[i]]));
      out->split = sp;
    } else {
      out->notes.push_back("no reversed theta1 pairs among the Fx rows: Fx fitted directly, no upper/lower split");
      todo.push_back(direct("Fx", all6));
    }
  }
  if (todo.empty()) {
    *error = log.source + ": no component to fit";
    return false;
  }
  for (const auto& d : todo) {
    if (d.inputs.empty()) {
      out->notes.push_back(d.name + ": none of its inputs is in the log; skipped");
      continue;
    }
    ComponentFit fit;
    if (!FitComponent(d, names, opt.fit, &fit, error)) {
      *error = log.source + ": " + d.name + ": " + *error;
      return false;
    }
    ExtrapolationWarnings(d, model, &fit.info);
    for (const auto& e : fit.excluded) out->notes.push_back(d.name + ": excluded " + e);
    model.components[d.name] = fit.info;
    out->fits[d.name] = std::move(fit);
  }
  {  // Coefficients of the lca baseline allocator, from the same data (ident/fit/linear_baseline.h).
    std::string why;
    nlohmann::json linear;
    if (FitLinearBaseline(todo, &linear, &why))
      model.extra[kLinearBaselineKey] = linear;
    else
      out->notes.push_back("linear baseline (lca allocator) not fitted: " + why);
  }
  model.provenance = {{"data_file", log.source},
                      {"data_sha256", data_sha256},
                      {"rows", log.rows()},
                      {"tool", "float-ident"},
                      {"tool_version", FLOAT_VERSION},
                      {"date", UtcNow()},
                      {"settings",
                       {{"max_degree", opt.fit.max_degree},
                        {"prune", opt.fit.prune ? "backward elimination by |t|, stopped by BIC" : "off"},
                        {"robust", opt.fit.robust ? "huber" : "off"},
                        {"cv_folds", opt.fit.cv_folds}}}};
  return true;
}

std::string FormatFitTable(const ModelFile& model) {
  std::string s;
  char b[256];
  std::snprintf(b, sizeof b, "%-10s %9s %8s %8s %8s %11s %6s\n", "component", "terms", "R2", "adj R2", "CV R2", "RMSE",
                "n");
  s += b;
  for (const auto& [name, c] : model.components) {
    std::string terms = std::to_string(c.terms.size()) + "/" + std::to_string(c.basis_size);
    std::snprintf(b, sizeof b, "%-10s %9s %8.4f %8.4f %8.4f %7.4g %-3s %6d\n", name.c_str(), terms.c_str(), c.r2,
                  c.r2_adj, c.r2_cv, c.rmse, c.unit.c_str(), c.n);
    s += b;
  }
  for (const auto& [name, c] : model.components)
    for (const auto& w : c.warnings) s += "warning: " + name + ": " + w + "\n";
  return s;
}

}  // namespace flt
