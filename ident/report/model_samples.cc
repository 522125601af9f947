#include "ident/report/model_samples.h"

#include <cmath>

#include "ident/io/bench_log.h"
#include "ident/split.h"
#include "runtime/model/wrench_model.h"

namespace flt::report {

std::vector<double> ComponentSamples::residuals() const {
  std::vector<double> r(n());
  for (size_t i = 0; i < n(); ++i) r[i] = residual(i);
  return r;
}

const std::vector<double>* ComponentSamples::var(const std::string& name) const {
  for (size_t i = 0; i < var_names.size(); ++i)
    if (var_names[i] == name) return &vars[i];
  return nullptr;
}

double ComponentSamples::r2() const {
  if (n() == 0) return NAN;
  double mean = 0;
  for (double m : measured) mean += m;
  mean /= double(n());
  double rss = 0, tss = 0;
  for (size_t i = 0; i < n(); ++i) {
    rss += residual(i) * residual(i);
    tss += (measured[i] - mean) * (measured[i] - mean);
  }
  return tss > 0 ? 1.0 - rss / tss : NAN;
}

double ComponentSamples::rmse() const {
  if (n() == 0) return NAN;
  double rss = 0;
  for (size_t i = 0; i < n(); ++i) rss += residual(i) * residual(i);
  return std::sqrt(rss / double(n()));
}

namespace {

// The model's variable vector for one log row: inputs by kInputNames, auxiliaries by name.
struct RowReader {
  std::vector<int> input_col;  // per input index: log column or -1
  std::vector<int> aux_col;    // per model auxiliary: log column

  bool Init(const ModelFile& model, const CsvTable& log, std::string* error) {
    for (int i = 0; i < kNumInputs; ++i) input_col.push_back(log.find(kInputNames[i]));
    for (const auto& a : model.auxiliary) {
      const int c = log.find(a.name);
      if (c < 0) {
        *error = log.source + ": the model uses the auxiliary channel '" + a.name +
                 "' but the log has no column of that name";
        return false;
      }
      aux_col.push_back(c);
    }
    return true;
  }
  void Fill(const CsvTable& log, size_t r, double* x) const {
    for (int i = 0; i < kMaxVars; ++i) x[i] = 0;
    for (int i = 0; i < kNumInputs; ++i)
      if (input_col[i] >= 0) x[i] = log.cols[input_col[i]][r];
    for (size_t k = 0; k < aux_col.size(); ++k) x[kNumInputs + k] = log.cols[aux_col[k]][r];
  }
};

}  // namespace

bool ComputeSamples(const ModelFile& model, const CsvTable& log, SampleSet* out, std::string* error) {
  *out = SampleSet{};
  RowReader reader;
  if (!reader.Init(model, log, error)) return false;
  std::vector<std::string> var_names;
  std::vector<int> var_cols;
  for (int i = 0; i < kNumInputs; ++i)
    if (log.has(kInputNames[i])) {
      var_names.push_back(kInputNames[i]);
      var_cols.push_back(log.find(kInputNames[i]));
    }
  const std::vector<std::string> aux_names = AuxiliaryNames(log);
  for (const auto& a : aux_names) {
    var_names.push_back(a);
    var_cols.push_back(log.find(a));
  }
  auto start = [&](const std::string& name, const std::string& unit, const std::string& source) {
    ComponentSamples s;
    s.name = name;
    s.unit = unit;
    s.source = source;
    s.var_names = var_names;
    s.vars.resize(var_names.size());
    return s;
  };
  auto add_row_vars = [&](ComponentSamples* s, size_t r) {
    for (size_t v = 0; v < var_cols.size(); ++v) s->vars[v].push_back(log.cols[var_cols[v]][r]);
  };
  double x[kMaxVars];

  // Direct components, in a stable reading order: Fz, Tz first.
  std::vector<std::string> direct;
  for (const char* n : {"Fz", "Tz", "Fx", "Fy", "Tx", "Ty"})
    if (model.components.count(n)) direct.push_back(n);
  for (const auto& [name, c] : model.components)
    if (std::find(direct.begin(), direct.end(), name) == direct.end() && name != "Fx_upper" && name != "Fx_lower")
      direct.push_back(name);
  auto emit_direct = [&](const std::string& name) -> bool {
    const ComponentInfo& c = model.components.at(name);
    const int col = log.find(name);
    if (col < 0) {
      out->notes.push_back(name + ": not measured in this log (no column '" + name + "'); not checked");
      return true;
    }
    Polynomial poly;
    if (!BuildPolynomial(c, model, &poly, error)) {
      *error = name + ": " + *error;
      return false;
    }
    ComponentSamples s = start(name, c.unit, "rows with " + name + " measured");
    s.odd_in = c.odd_in;
    for (size_t r = 0; r < log.rows(); ++r) {
      const double y = log.cols[col][r];
      if (std::isnan(y)) continue;
      reader.Fill(log, r, x);
      s.measured.push_back(y);
      s.predicted.push_back(poly.Eval(x));
      s.order.push_back(double(r));
      add_row_vars(&s, r);
    }
    if (s.n() == 0)
      out->notes.push_back(name + ": the log's column has no measured row; not checked");
    else
      out->components.push_back(std::move(s));
    return true;
  };
  for (size_t i = 0; i < direct.size() && i < 2; ++i)
    if ((direct[i] == "Fz" || direct[i] == "Tz") && !emit_direct(direct[i])) return false;

  // The split components.
  const bool has_split = model.components.count("Fx_upper") || model.components.count("Fx_lower");
  if (has_split) {
    SplitResult sp;
    if (!log.has("Fx") || !log.has("theta1")) {
      out->notes.push_back("Fx_upper/Fx_lower: the log has no Fx and theta1 columns to split; not checked");
    } else if (!SplitLateral(log, "Fx", 1e-6, &sp, error)) {
      return false;
    } else if (sp.pairs.empty()) {
      out->notes.push_back("Fx_upper/Fx_lower: no reversed theta1 pairs among the Fx rows; not checked");
    } else {
      out->split = true;
      out->lower_symmetry = sp.symmetry;
      out->sym_rms = sp.sym_rms;
      out->sym_max = sp.sym_max;
      out->estimate_sd = sp.odd_rms;
      out->notes.push_back("lateral split: " + std::to_string(sp.pairs.size()) + " reversed theta1 pairs, " +
                           std::to_string(sp.unpaired_rows.size()) + " unpaired rows, " +
                           std::to_string(sp.zero_rows.size()) + " rows at theta1 = 0");
      std::vector<int> split_aux;  // model auxiliary k -> index into pair.aux
      for (const auto& a : model.auxiliary)
        split_aux.push_back(int(std::find(sp.aux_names.begin(), sp.aux_names.end(), a.name) - sp.aux_names.begin()));
      for (const char* name : {"Fx_upper", "Fx_lower"}) {
        if (!model.components.count(name)) continue;
        const ComponentInfo& c = model.components.at(name);
        Polynomial poly;
        if (!BuildPolynomial(c, model, &poly, error)) {
          *error = std::string(name) + ": " + *error;
          return false;
        }
        const bool upper = std::string(name) == "Fx_upper";
        ComponentSamples s = start(name, c.unit,
                                   std::string("differential split of reversed theta1 pairs: ") +
                                       (upper ? "(F+ - F-)/2" : "(F+ + F-)/2") + ", theta1 = |d|");
        s.odd_in = c.odd_in;
        for (const auto& p : sp.pairs) {
          reader.Fill(log, size_t(p.row_plus), x);
          x[kEta1] = p.eta1;
          x[kEta2] = p.eta2;
          x[kTheta1] = p.theta1;
          x[kTheta2] = p.theta2;
          for (size_t k = 0; k < split_aux.size(); ++k) x[kNumInputs + k] = p.aux[size_t(split_aux[k])];
          s.measured.push_back(upper ? p.upper : p.lower);
          s.predicted.push_back(poly.Eval(x));
          s.order.push_back(double(p.row_plus));
          add_row_vars(&s, size_t(p.row_plus));
          for (size_t v = 0; v < var_names.size(); ++v) {
            if (var_names[v] == "theta1") s.vars[v].back() = p.theta1;
            for (size_t a = 0; a < sp.aux_names.size(); ++a)
              if (var_names[v] == sp.aux_names[a]) s.vars[v].back() = p.aux[a];
          }
        }
        out->components.push_back(std::move(s));
      }
    }
  }
  for (const auto& name : direct)
    if (name != "Fz" && name != "Tz" && !emit_direct(name)) return false;

  // The composition the runtime uses, against every measured Fx row.
  if (has_split && log.has("Fx")) {
    WrenchModel wm;
    std::string werr;
    if (!wm.Configure(model, &werr)) {
      out->notes.push_back("Fx (composed): the model does not compose into a 6-DoF wrench model: " + werr);
    } else {
      ComponentSamples s = start("Fx (composed)", "N",
                                 "every row with Fx measured; Fx = Fx_upper(eta, theta1) + Fx_lower(eta, theta2), as "
                                 "the allocator evaluates it");
      const int col = log.find("Fx");
      double u[kNumInputs], w[6];
      std::vector<double> aux(model.auxiliary.size());
      for (size_t r = 0; r < log.rows(); ++r) {
        if (std::isnan(log.cols[col][r])) continue;
        reader.Fill(log, r, x);
        for (int i = 0; i < kNumInputs; ++i) u[i] = x[i];
        for (size_t k = 0; k < aux.size(); ++k) aux[k] = x[kNumInputs + k];
        if (wm.Wrench(u, aux.empty() ? nullptr : aux.data(), w) != EvalStatus::kOk) continue;
        s.measured.push_back(log.cols[col][r]);
        s.predicted.push_back(w[0]);
        s.order.push_back(double(r));
        add_row_vars(&s, r);
      }
      if (s.n() > 0) out->components.push_back(std::move(s));
    }
  }
  return true;
}

bool MonomialColumn(const std::string& monomial, const ComponentSamples& s, std::vector<double>* values,
                    std::string* error) {
  auto index_of = [&](std::string_view n) -> int {
    for (size_t i = 0; i < s.var_names.size(); ++i)
      if (s.var_names[i] == n) return int(i);
    return -1;
  };
  Monomial m;
  if (!ParseMonomial(monomial, index_of, &m, error)) return false;
  const int odd = s.odd_in.empty() ? -1 : index_of(s.odd_in);
  values->assign(s.n(), 1.0);
  std::vector<double> x(s.var_names.size());  // TermValue reads only the term's variables
  for (size_t r = 0; r < s.n(); ++r) {
    for (size_t v = 0; v < x.size(); ++v) x[v] = s.vars[v][r];
    (*values)[r] = TermValue(m, x.data(), odd);
  }
  return true;
}

}  // namespace flt::report
