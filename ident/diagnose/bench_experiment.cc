#include "ident/diagnose/bench_experiment.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "ident/diagnose/stats.h"
#include "runtime/model/polynomial.h"

namespace flt::diagnose {

namespace {

using U = std::array<double, 6>;  // eta1 eta2 theta1 theta2 delta1 delta2

std::string Fmt(double v, const char* f = "%.3g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

int InputIndex(const std::string& name) {
  static const char* kNames[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};
  for (int i = 0; i < 6; ++i)
    if (name == kNames[i]) return i;
  return -1;
}

double Sgn(double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }

// The raw lateral rows (Fx measured) of every log, in order, and where each log begins.
struct Rows {
  std::vector<U> u;
  std::vector<int> starts;  // first row of each log
};

Rows RawRows(const std::vector<CsvTable>& logs) {
  Rows r;
  for (const auto& log : logs) {
    r.starts.push_back(static_cast<int>(r.u.size()));
    const int fx = log.find("Fx");
    if (fx < 0) continue;
    for (size_t i = 0; i < log.rows(); ++i) {
      if (!std::isfinite(log.cols[fx][i])) continue;
      U u{};
      for (int k = 0; k < 6; ++k) {
        static const char* kNames[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};
        const int c = log.find(kNames[k]);
        u[k] = c >= 0 ? log.cols[c][i] : 0.0;
      }
      r.u.push_back(u);
    }
  }
  return r;
}

// The direction of the last change of input x along the rows, held while x stays; 0 at each
// log's first row (no previous setpoint) until x first changes.
Eigen::VectorXd Direction(const std::vector<U>& u, const std::vector<int>& starts, int x) {
  const int n = static_cast<int>(u.size());
  Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
  for (int r = 0; r < n; ++r) {
    if (r == 0 || std::binary_search(starts.begin(), starts.end(), r)) continue;
    const double dv = u[r][x] - u[r - 1][x];
    d[r] = dv > 0 ? 1.0 : (dv < 0 ? -1.0 : d[r - 1]);
  }
  return d;
}

double TermAt(const ModelFile& /*m*/, const TermInfo& t, const U& u, int odd) {
  double x[kMaxVars] = {};
  for (int i = 0; i < 6; ++i) x[i] = u[i];
  return TermValue(t.monomial, x, odd);
}

bool InputsOnly(const ComponentInfo& c) {
  for (const auto& t : c.terms)
    for (int i = 0; i < t.monomial.num_factors; ++i)
      if (t.monomial.var[i] >= 6) return false;
  return true;
}

// The composed model's family on the rows: every term of Fx_upper and of Fx_lower (refitted).
Eigen::MatrixXd FamilyBasis(const ModelFile& m, const std::vector<U>& u) {
  std::vector<const ComponentInfo*> parts = {&m.components.at("Fx_upper"), &m.components.at("Fx_lower")};
  int k = 0;
  for (const auto* p : parts) k += static_cast<int>(p->terms.size());
  Eigen::MatrixXd F(u.size(), k);
  int c = 0;
  for (const auto* p : parts) {
    const int odd = p->odd_in.empty() ? -1 : m.index_of(p->odd_in);
    for (const auto& t : p->terms) {
      for (size_t r = 0; r < u.size(); ++r) F(r, c) = TermAt(m, t, u[r], odd);
      ++c;
    }
  }
  return F;
}

// d Fx_upper / d x at u (the model's slope in the surface input, per degree).
double Slope(const ModelFile& m, const U& u, int x) {
  const ComponentInfo& c = m.components.at("Fx_upper");
  const int odd = c.odd_in.empty() ? -1 : m.index_of(c.odd_in);
  const double h = 0.05;
  U a = u, b = u;
  a[x] += h;
  b[x] -= h;
  double fa = 0, fb = 0;
  for (const auto& t : c.terms) {
    fa += t.coef * TermAt(m, t, a, odd);
    fb += t.coef * TermAt(m, t, b, odd);
  }
  return (fa - fb) / (2 * h);
}

// B = -dir_x * slope: the raw rows' change per degree of backlash.
Eigen::VectorXd BacklashColumn(const ModelFile& m, const std::vector<U>& u, const std::vector<int>& starts, int x) {
  const Eigen::VectorXd d = Direction(u, starts, x);
  Eigen::VectorXd b(u.size());
  for (size_t r = 0; r < u.size(); ++r) b[r] = -d[r] * Slope(m, u[r], x);
  return b;
}

// A finding's column (coefficient 1 per hypothesis term) on the rows, by the names of its problem.
bool FindingColumns(const Diagnosis& c, const Finding& f, const std::vector<U>& u, Eigen::MatrixXd* cols) {
  const Problem& p = c.problem;
  const int odd = p.odd >= 0 ? InputIndex(p.names[p.odd]) : -1;
  auto value = [&](const std::vector<Factor>& fs, const U& row, bool* ok) {
    double v = 1.0;
    for (const auto& k : fs) {
      const int i = InputIndex(p.names[k.var]);
      if (i < 0) {
        *ok = false;
        return 0.0;
      }
      v *= FactorValue(row[i], k.pow, i == odd);
    }
    return odd >= 0 ? OddSign(row[odd]) * v : v;
  };
  bool ok = true;
  if (!f.hypothesis.columns.empty()) {
    cols->resize(u.size(), f.hypothesis.columns.size());
    for (size_t j = 0; j < f.hypothesis.columns.size(); ++j)
      for (size_t r = 0; r < u.size(); ++r) (*cols)(r, j) = value(f.hypothesis.columns[j], u[r], &ok);
  } else {
    cols->setZero(u.size(), 1);
    for (const auto& t : f.hypothesis.terms)
      for (size_t r = 0; r < u.size(); ++r) (*cols)(r, 0) += t.coef * value(t.factors, u[r], &ok);
  }
  return ok;
}

// What is left of a once the family and b (at its best size) are fitted, in noise SE.
double Remains(const Eigen::MatrixXd& F, const Eigen::VectorXd& a, const Eigen::VectorXd& b, double sigma) {
  const Projector P(HCat(F, b));
  return P.Residual(a).norm() / sigma;
}
double Separation(const Eigen::MatrixXd& F, const Eigen::VectorXd& s, const Eigen::VectorXd& h, double sigma) {
  return std::min(Remains(F, s, h, sigma), Remains(F, h, s, sigma));
}

const Diagnosis* Component(const BenchDiagnosis& d, const std::string& name) {
  for (const auto& c : d.components)
    if (c.component == name) return &c;
  return nullptr;
}

bool Contains(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

// The alternatives' predictions on rows (see the header): S (shape) and the unit backlash column.
struct Alternatives {
  bool ok = false;
  std::string why;
  Eigen::VectorXd shape, backlash_unit;
};

Alternatives Predict(const ModelFile& m, const BenchDiagnosis& d, const BenchAmbiguity& a, const std::vector<U>& u,
                     const std::vector<int>& starts) {
  Alternatives out;
  const int x = InputIndex(a.input);
  out.shape = Eigen::VectorXd::Zero(u.size());
  if (const Diagnosis* c = Component(d, a.shape_component))
    for (const auto& f : c->findings) {
      if (f.hypothesis.family != Family::kHigherOrder && f.hypothesis.family != Family::kCoupling) continue;
      if (!Contains(f.variables, a.input)) continue;
      Eigen::MatrixXd cols;
      if (!FindingColumns(*c, f, u, &cols)) continue;
      for (int j = 0; j < cols.cols(); ++j)
        out.shape += (j < static_cast<int>(f.coefs.size()) ? f.coefs[j] : f.coef) * cols.col(j);
    }
  if (const Diagnosis* raw = Component(d, "Fx"))
    for (const auto& f : raw->findings)
      if (f.hypothesis.id == "order:dir_" + a.input)
        for (size_t r = 0; r < u.size(); ++r) out.shape[r] += f.coef * Sgn(u[r][x]);
  out.backlash_unit = BacklashColumn(m, u, starts, x);
  out.ok = out.shape.squaredNorm() > 0;
  if (!out.ok) out.why = "the shape alternative predicts nothing on these rows";
  return out;
}

double RawNoise(const BenchDiagnosis& d) {
  const Diagnosis* raw = Component(d, "Fx");
  if (!raw) return 0;
  if (std::isfinite(raw->residuals.noise_floor) && raw->residuals.noise_floor > 0) return raw->residuals.noise_floor;
  return raw->rmse_fit;
}

// Quantile of the standard normal (bisection on NormalTwoSided).
double NormalQuantile(double p) {
  double lo = 0, hi = 10;
  for (int i = 0; i < 100; ++i) {
    const double m = 0.5 * (lo + hi);
    (1 - 0.5 * NormalTwoSided(m) < p ? lo : hi) = m;
  }
  return 0.5 * (lo + hi);
}

// One setting's rows: x = 0 first, then every +d and -d once from below and once from above.
std::vector<double> SettingOrder(const std::vector<double>& levels, double lo, double hi, std::mt19937_64* rng) {
  std::set<std::pair<double, int>> needs;  // (value, +1: from below, -1: from above)
  for (double d : levels)
    for (double v : {d, -d}) {
      if (v > lo) needs.insert({v, +1});
      if (v < hi) needs.insert({v, -1});
    }
  std::vector<double> seq = {0.0};
  double cur = 0.0;
  auto visit = [&](double v) {
    needs.erase({v, v > cur ? +1 : -1});
    seq.push_back(v);
    cur = v;
  };
  while (!needs.empty()) {
    std::vector<std::pair<double, int>> can;
    for (const auto& nd : needs)
      if ((nd.second > 0 && nd.first > cur) || (nd.second < 0 && nd.first < cur)) can.push_back(nd);
    if (can.empty()) {  // nothing on the needed side: approach from the range's end
      bool above = false;
      for (const auto& nd : needs) above |= nd.second < 0;
      visit(above ? hi : lo);
      continue;
    }
    std::uniform_int_distribution<size_t> pick(0, can.size() - 1);
    visit(can[pick(*rng)].first);
  }
  return seq;
}

}  // namespace

std::vector<BenchAmbiguity> FindBenchAmbiguities(const ModelFile& model, const std::vector<CsvTable>& logs,
                                                 const BenchDiagnosis& d) {
  std::vector<BenchAmbiguity> out;
  if (!model.components.count("Fx_upper") || !model.components.count("Fx_lower") || model.components.count("Fx")) return out;
  const std::string x = model.components.at("Fx_upper").odd_in;
  const int xi = InputIndex(x);
  if (xi < 0) return out;
  BenchAmbiguity a;
  a.input = x;
  if (const Diagnosis* c = Component(d, "Fx_upper"))
    for (const auto& f : c->findings)
      if ((f.hypothesis.family == Family::kHigherOrder || f.hypothesis.family == Family::kCoupling) && Contains(f.variables, x)) {
        a.shape_component = "Fx_upper";
        a.shape_id = f.hypothesis.id;
        break;
      }
  if (const Diagnosis* raw = Component(d, "Fx"))
    for (const auto& f : raw->findings)
      if (f.hypothesis.family == Family::kOrder && Contains(f.variables, x)) {
        a.history_id = f.hypothesis.id;
        break;
      }
  const Rows rows = RawRows(logs);
  const Eigen::VectorXd dir = Direction(rows.u, rows.starts, xi);
  int nonzero = 0, same = 0;
  for (size_t r = 0; r < rows.u.size(); ++r) {
    if (rows.u[r][xi] == 0) continue;
    ++nonzero;
    same += dir[r] == Sgn(rows.u[r][xi]);
  }
  a.one_sided = nonzero > 0 && same == nonzero;
  // (a) history on the raw rows and shape through the split; (b) shape on a one-sided log; (c) history
  // on a one-sided log, where the direction of approach is the sign of the command: a step at zero
  // deflection, a change of shape, explains it as well.
  if ((!a.shape_id.empty() || !a.history_id.empty()) && ((!a.shape_id.empty() && !a.history_id.empty()) || a.one_sided))
    out.push_back(a);
  return out;
}

bool DesignBenchExperiment(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchDiagnosis& d,
                           const BenchExperimentOptions& opt, BenchExperiment* out, std::string* error) {
  (void)error;
  *out = BenchExperiment{};
  const double z_test = NormalQuantile(1 - opt.alpha / 4), z_power = NormalQuantile(opt.power);
  out->target_se = opt.target_se > 0 ? opt.target_se : std::max(kMinBenchSeparationSe, z_test + z_power);
  const auto amb = FindBenchAmbiguities(model, logs, d);
  if (amb.empty()) {
    out->note = "no finding is ambiguous between a history effect (backlash, hysteresis) and a change of shape: no "
                "experiment to design";
    return true;
  }
  const BenchAmbiguity& a = amb[0];
  out->input = a.input;
  out->chosen = a.shape_id.empty() ? a.history_id : a.shape_id;
  out->alternative = "backlash:" + a.input;
  out->chosen_cause = "a stall-like change of shape in " + a.input + " (" + a.shape_id + ", through the split)";
  out->alternative_cause = "servo backlash in " + a.input + " (the surface rests behind the command, against its last move)";
  if (!a.history_id.empty() && !a.shape_id.empty())
    out->note = "the raw Fx rows show " + a.history_id + " and the split " + a.shape_id + "; ";
  else if (!a.history_id.empty())
    out->note = "the raw Fx rows show " + a.history_id + " on a log that reaches every +d of " + a.input +
                " from below and every -d from above (a step at zero deflection explains it as well); ";
  else out->note = "the log reaches every +d of " + a.input + " from below and every -d from above; ";
  if (!InputsOnly(model.components.at("Fx_upper")) || !InputsOnly(model.components.at("Fx_lower"))) {
    out->note += "the lateral model uses auxiliary variables, which a sweep plan does not set: not designed";
    return true;
  }
  const int xi = InputIndex(a.input);
  out->noise = RawNoise(d);
  if (!(out->noise > 0)) {
    out->note += "no noise estimate of the raw Fx rows: not designed";
    return true;
  }
  // On the diagnosed log(s): the backlash that explains the shape best, and their separation there.
  const Rows log_rows = RawRows(logs);
  const Alternatives al = Predict(model, d, a, log_rows.u, log_rows.starts);
  if (!al.ok) {
    out->note += al.why + ": not designed";
    return true;
  }
  const Eigen::MatrixXd Flog = FamilyBasis(model, log_rows.u);
  const Projector Pf(Flog);
  const Eigen::VectorXd rb = Pf.Residual(al.backlash_unit), rs = Pf.Residual(al.shape);
  if (!(rb.squaredNorm() > 0)) {
    out->note += "backlash adds nothing the model's family cannot absorb on this log: not designed";
    return true;
  }
  out->backlash_deg = rb.dot(rs) / rb.squaredNorm();
  out->log_separation_se = Separation(Flog, al.shape, out->backlash_deg * al.backlash_unit, out->noise);

  // The plan: the log's lateral settings, with their |x| levels.
  std::map<std::array<double, 3>, std::set<double>> settings;
  std::vector<std::array<double, 3>> setting_order;
  double lo = 0, hi = 0, eta_lo = 1e300, eta_hi = -1e300, dmax = 0;
  for (const auto& u : log_rows.u) {
    const std::array<double, 3> k = {u[0], u[1], u[3]};
    if (!settings.count(k)) setting_order.push_back(k);
    if (u[xi] != 0) settings[k].insert(std::abs(u[xi]));
    else settings[k];
    lo = std::min(lo, u[xi]);
    hi = std::max(hi, u[xi]);
    eta_lo = std::min({eta_lo, u[0], u[1]});
    eta_hi = std::max({eta_hi, u[0], u[1]});
    dmax = std::max({dmax, std::abs(u[2]), std::abs(u[3])});
  }
  std::mt19937_64 rng(opt.seed);
  std::vector<U> plan_rows;
  std::vector<int> plan_setting;
  double sep = 0;
  int passes = 0, used = 0;
  std::set<std::pair<int, double>> reached_both;  // (setting, value) reached from both sides
  const std::vector<int> one_log = {0};
  for (passes = 0; passes < opt.max_passes && sep < out->target_se; ++passes) {
    std::vector<std::array<double, 3>> order = setting_order;
    std::shuffle(order.begin(), order.end(), rng);
    for (const auto& k : order) {
      const std::vector<double> levels(settings[k].begin(), settings[k].end());
      if (levels.empty()) continue;
      double best = -1;
      std::vector<U> best_rows;
      for (int c = 0; c < opt.candidates; ++c) {
        std::vector<U> rows = plan_rows;
        for (double v : SettingOrder(levels, lo, hi, &rng)) rows.push_back({k[0], k[1], v, k[2], 0.0, 0.0});
        const Alternatives p = Predict(model, d, a, rows, one_log);
        const double s = Separation(FamilyBasis(model, rows), p.shape, out->backlash_deg * p.backlash_unit, out->noise);
        if (s > best) best = s, best_rows = rows;
      }
      for (size_t r = plan_rows.size(); r < best_rows.size(); ++r) plan_setting.push_back(used);
      plan_rows = best_rows;
      sep = best;
      ++used;
      if (sep >= out->target_se) break;
    }
  }
  if (!plan_rows.empty()) {  // the alternatives' predictions on the plan, the family projected out
    const Alternatives p = Predict(model, d, a, plan_rows, one_log);
    const Projector Pp(FamilyBasis(model, plan_rows));
    const Eigen::VectorXd ps = Pp.Residual(p.shape), pb = Pp.Residual(Eigen::VectorXd(out->backlash_deg * p.backlash_unit));
    for (size_t r = 0; r < plan_rows.size(); ++r) {
      out->plan_x.push_back(plan_rows[r][xi]);
      out->predicted_shape.push_back(ps[r]);
      out->predicted_backlash.push_back(pb[r]);
    }
  }
  out->passes = passes;
  out->settings = used;
  out->rows = static_cast<int>(plan_rows.size());
  out->predicted_separation_se = sep;
  // Setpoints reached from both sides (the plan's promise, checked on its rows).
  {
    std::map<std::pair<int, double>, int> sides;
    for (size_t r = 1; r < plan_rows.size(); ++r) {
      if (plan_setting[r] != plan_setting[r - 1] || plan_rows[r][xi] == plan_rows[r - 1][xi]) continue;
      sides[{plan_setting[r], plan_rows[r][xi]}] |= plan_rows[r][xi] > plan_rows[r - 1][xi] ? 1 : 2;
    }
    for (const auto& [k, v] : sides) out->both_sides += v == 3;
  }
  // The plan file: lateral rig, pairs as the split will form them (nearest -d of the same setting).
  out->plan.rig = Rig::kLateral;
  std::vector<bool> paired(plan_rows.size(), false);
  int pair_id = 0;
  for (size_t r = 0; r < plan_rows.size(); ++r) {
    PlanPoint pt;
    for (int i = 0; i < 6; ++i) pt.u[i] = plan_rows[r][i];
    pt.setting = plan_setting[r];
    out->plan.points.push_back(pt);
  }
  for (size_t r = 0; r < plan_rows.size(); ++r) {
    if (paired[r] || plan_rows[r][xi] == 0) continue;
    size_t best = r;
    for (size_t q = r + 1; q < plan_rows.size() && plan_setting[q] == plan_setting[r]; ++q)
      if (!paired[q] && plan_rows[q][xi] == -plan_rows[r][xi]) {
        best = q;
        break;
      }
    if (best == r) continue;
    paired[r] = paired[best] = true;
    out->plan.points[r].pair = out->plan.points[best].pair = pair_id++;
  }
  out->plan_options.rig = Rig::kLateral;
  out->plan_options.eta_min = eta_lo;
  out->plan_options.eta_max = eta_hi;
  out->plan_options.deflection_max_deg = dmax;
  out->plan_options.centre_every = 0;
  out->plan_options.seed = opt.seed;
  out->designed = sep >= out->target_se;
  const std::string nums = "backlash of " + Fmt(out->backlash_deg) + " deg explains the shape on the diagnosed log(s), " +
                           "where the two are " + Fmt(out->log_separation_se) + " SE apart; ";
  out->note += nums;
  if (out->designed)
    out->note += "the plan (" + std::to_string(out->rows) + " rows, " + std::to_string(used) + " settings" +
                 (passes > 1 ? " over " + std::to_string(passes) + " passes" : "") + ") reaches " +
                 std::to_string(out->both_sides) + " setpoints of " + a.input +
                 " from both sides in random order; on it their predictions are " + Fmt(out->predicted_separation_se) +
                 " SE apart (target " + Fmt(out->target_se) + "): record it on the same rig and diagnose both logs together";
  else
    out->note += "the best plan within " + std::to_string(opt.max_passes) + " passes over the log's settings separates them by " +
                 Fmt(sep) + " SE only (target " + Fmt(out->target_se) + "): not designed; repeat the diagnosed sweep " +
                 "with more settings, or measure the surface's angle against its command directly";
  for (const std::string& n :
       {std::string("designed by float-ident diagnose --experiment: ") + out->chosen + " against " + out->alternative,
        "every setpoint of " + a.input + " reached from below and from above, in random order (seed " +
            std::to_string(opt.seed) + ")",
        "predicted separation " + Fmt(out->predicted_separation_se) + " SE (target " + Fmt(out->target_se) + ")"})
    out->plan.notes.push_back(n);
  return true;
}

bool ResolveBenchAmbiguities(const ModelFile& model, const std::vector<CsvTable>& logs, double alpha, double min_effect,
                             BenchDiagnosis* d, std::string* error) {
  (void)error;
  if (!model.components.count("Fx_upper") || !model.components.count("Fx_lower") || model.components.count("Fx")) return true;
  if (!InputsOnly(model.components.at("Fx_upper")) || !InputsOnly(model.components.at("Fx_lower"))) return true;
  const std::string x = model.components.at("Fx_upper").odd_in;
  const int xi = InputIndex(x);
  if (xi < 0) return true;
  // Only where the diagnosis names a shape term in x through the split or a history effect in x.
  bool shape = false, history = false;
  const Diagnosis* up = Component(*d, "Fx_upper");
  if (up)
    for (const auto& f : up->findings)
      shape |= (f.hypothesis.family == Family::kHigherOrder || f.hypothesis.family == Family::kCoupling) && Contains(f.variables, x);
  if (const Diagnosis* raw = Component(*d, "Fx"))
    for (const auto& f : raw->findings) history |= f.hypothesis.family == Family::kOrder && Contains(f.variables, x);
  if (!shape && !history) return true;
  const Rows rows = RawRows(logs);
  const int n = static_cast<int>(rows.u.size());
  if (n < 10) return true;
  const Eigen::VectorXd dir = Direction(rows.u, rows.starts, xi);
  BenchResolution res;
  res.input = x;
  res.rows = n;
  for (int r = 0; r < n; ++r) res.both_sides_rows += rows.u[r][xi] != 0 && dir[r] != Sgn(rows.u[r][xi]);
  if (res.both_sides_rows == 0) return true;  // one-sided: nothing new to say
  const Eigen::MatrixXd F = FamilyBasis(model, rows.u);
  Eigen::VectorXd B = BacklashColumn(model, rows.u, rows.starts, xi);
  Eigen::MatrixXd S(n, 2);
  for (int r = 0; r < n; ++r) {
    S(r, 0) = Sgn(rows.u[r][xi]);
    S(r, 1) = Sgn(rows.u[r][xi]) * std::pow(std::abs(rows.u[r][xi]), 3);
  }
  if (up)
    for (const auto& f : up->findings) {
      if (f.hypothesis.family != Family::kHigherOrder && f.hypothesis.family != Family::kCoupling) continue;
      Eigen::MatrixXd c;
      if (FindingColumns(*up, f, rows.u, &c)) S = HCat(S, c);
    }
  Eigen::VectorXd y(n);
  {
    int k = 0;
    for (const auto& log : logs) {
      const int fx = log.find("Fx");
      if (fx < 0) continue;
      for (size_t i = 0; i < log.rows(); ++i)
        if (std::isfinite(log.cols[fx][i])) y[k++] = log.cols[fx][i];
    }
  }
  // The backlash column at the backlash it fits (not linearised: (F(x - b dir) - F(x)) / b, refitted
  // a few times from the slope's estimate), so the curvature of the surface's force is not left
  // for the shape terms.
  {
    const Eigen::VectorXd dr = Direction(rows.u, rows.starts, xi);
    const ComponentInfo& cu = model.components.at("Fx_upper");
    const int odd = cu.odd_in.empty() ? -1 : model.index_of(cu.odd_in);
    auto fup = [&](const U& u) {
      double v = 0;
      for (const auto& t : cu.terms) v += t.coef * TermAt(model, t, u, odd);
      return v;
    };
    for (int it = 0; it < 3; ++it) {
      const Eigen::MatrixXd D = HCat(HCat(F, S), B);
      const double b = SolveLeastSquares(D, y)[D.cols() - 1];
      if (!(std::abs(b) > 1e-3)) break;
      for (int r = 0; r < n; ++r) {
        U v = rows.u[r];
        v[xi] -= b * dr[r];
        B[r] = (fup(v) - fup(rows.u[r])) / b;
      }
    }
  }
  res.threshold = alpha / 2;
  // Each given the other and the family: the nested F-test, and what it adds in noise SE.
  auto test = [&](const Eigen::MatrixXd& add, const Eigen::MatrixXd& given, double* p, double* se, double* effect) {
    const Projector P0(HCat(F, given)), P1(HCat(HCat(F, given), add));
    const double rss0 = P0.Residual(y).squaredNorm(), rss1 = std::max(P1.Residual(y).squaredNorm(), 1e-300);
    const int q = P1.rank() - P0.rank(), dof = n - P1.rank();
    if (q <= 0 || dof < 1) {
      *p = 1;
      *se = 0;
      *effect = 0;
      return;
    }
    *effect = std::sqrt(std::max(rss0 - rss1, 0.0) / n / (rss1 / dof));  // RMS of what it adds / noise
    const double f = ((rss0 - rss1) / q) / (rss1 / dof);
    *p = FSurvival(std::max(f, 0.0), q, dof);
    *se = std::sqrt(std::max(rss0 - rss1, 0.0) / (rss1 / dof));
  };
  double effect_h = 0, effect_s = 0;
  test(B, S, &res.p_history, &res.history_se, &effect_h);
  test(S, B, &res.p_shape, &res.shape_se, &effect_s);
  {
    const Eigen::MatrixXd D = HCat(HCat(F, S), B);
    const Eigen::VectorXd c = SolveLeastSquares(D, y);
    const Eigen::VectorXd e = y - D * c;
    const Projector Pd(D);
    const double s2 = e.squaredNorm() / std::max(n - Pd.rank(), 1);
    const Projector Po(HCat(F, S));
    const double bb = Po.Residual(B).squaredNorm();
    res.backlash_deg = c[D.cols() - 1];
    res.backlash_se = bb > 0 ? std::sqrt(s2 / bb) : 0;
  }
  const bool h = res.p_history < res.threshold && effect_h >= min_effect,
             s = res.p_shape < res.threshold && effect_s >= min_effect;
  const std::string side = std::to_string(res.both_sides_rows) + " of " + std::to_string(n) +
                           " raw rows reached from the side opposite their sign";
  const std::string nums = "backlash given the shape terms: " + Fmt(res.history_se) + " SE (p = " + Fmt(res.p_history, "%.2g") +
                           "); the shape terms given backlash: " + Fmt(res.shape_se) + " SE (p = " + Fmt(res.p_shape, "%.2g") +
                           "), threshold " + Fmt(res.threshold, "%.2g") +
                           "; effects " + Fmt(effect_h) + " and " + Fmt(effect_s) + " of the noise (worth a finding: " + Fmt(min_effect) + ")";
  if (h && !s) {
    res.verdict = "backlash";
    res.text = "servo backlash in " + x + " of " + Fmt(res.backlash_deg) + " +- " + Fmt(res.backlash_se) +
               " deg (the surface rests behind the command, against its last move), not a change of shape: " + nums + "; " +
               side + (shape ? "; the shape term through the split is the backlash seen through pairs reached from one side" : "");
  } else if (s && !h) {
    res.verdict = "shape";
    res.text = "a change of shape in " + x + " (stall-like), not backlash: reached from both sides the force does not "
               "depend on the side (" + nums + "); " + side;
  } else if (s && h) {
    res.verdict = "both";
    res.text = "both: backlash in " + x + " of " + Fmt(res.backlash_deg) + " +- " + Fmt(res.backlash_se) +
               " deg and a change of shape, each significant given the other (" + nums + "); " + side;
  } else {
    res.verdict = "unresolved";
    res.text = "the logs do not tell backlash from a change of shape in " + x + " (" + nums + "); " + side +
               ": reach more setpoints from both sides (diagnose --experiment)";
  }
  if (res.verdict == "backlash" || res.verdict == "shape") {
    // The adapter's "may be one effect" note is answered now.
    d->notes.erase(std::remove_if(d->notes.begin(), d->notes.end(),
                                  [&](const std::string& t) {
                                    return t.find("may be one effect") != std::string::npos &&
                                           t.find("setpoint of " + x + " ") != std::string::npos;
                                  }),
                   d->notes.end());
  }
  d->resolutions.push_back(res);
  return true;
}

std::string BenchExperimentCsv(const BenchExperiment& e) { return FormatPlanCsv(e.plan, e.plan_options); }

nlohmann::json BenchExperimentJson(const BenchExperiment& e, const std::string& file) {
  nlohmann::json j = {{"chosen", e.chosen},
                      {"alternative", e.alternative},
                      {"chosen_cause", e.chosen_cause},
                      {"alternative_cause", e.alternative_cause},
                      {"input", e.input},
                      {"designed", e.designed},
                      {"this_log_separation_se", e.log_separation_se},
                      {"predicted_separation_se", e.predicted_separation_se},
                      {"target_se", e.target_se},
                      {"backlash_deg", e.backlash_deg},
                      {"noise", e.noise},
                      {"note", e.note}};
  if (e.designed) {
    j["rows"] = e.rows;
    j["settings"] = e.settings;
    j["passes"] = e.passes;
    j["setpoints_from_both_sides"] = e.both_sides;
    if (!file.empty()) j["file"] = file;
    j["predictions"] = {{"input", e.input}, {"x", e.plan_x}, {"shape", e.predicted_shape}, {"backlash", e.predicted_backlash},
                        {"unit", "N"}};
  }
  return j;
}

std::string FormatBenchExperiment(const BenchExperiment& e) {
  std::string s = "experiment";
  if (!e.input.empty()) s += " (" + e.chosen + " against " + e.alternative + ")";
  s += ": " + e.note + "\n";
  if (e.designed)
    s += "  predicted separation " + Fmt(e.predicted_separation_se) + " SE (target " + Fmt(e.target_se) + ", on the log " +
         Fmt(e.log_separation_se) + ")\n";
  return s;
}

}  // namespace flt::diagnose
