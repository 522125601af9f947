#include "ident/bench/plan.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "ident/bench/doptimal.h"
#include "ident/fit/component_fit.h"
#include "ident/io/bench_log.h"

namespace flt {

namespace {

const char* DesignName(DesignKind d) {
  switch (d) {
    case DesignKind::kFull: return "full grid";
    case DesignKind::kDOptimal: return "D-optimal";
    case DesignKind::kAOptimal: return "A-optimal";
    case DesignKind::kRandom: return "random subset";
  }
  return "?";
}

double Clean(double v) { return std::round(v * 1e9) / 1e9; }

std::vector<double> Levels(double lo, double hi, int n) {
  std::vector<double> v;
  if (n == 1) return {Clean(0.5 * (lo + hi))};
  for (int i = 0; i < n; ++i) v.push_back(Clean(lo + (hi - lo) * i / (n - 1)));
  return v;
}

// Row of basis values at u, inputs scaled by their envelope bound, each term as the fit and the
// runtime evaluate it (TermValue: sign(d) * P(|d|) for a component odd in d).
Eigen::RowVectorXd BasisRow(const std::vector<Monomial>& basis, const double u[6], const double scale[6], int odd_var) {
  Eigen::RowVectorXd r(basis.size());
  double x[kMaxVars] = {};
  for (int i = 0; i < kNumInputs; ++i) x[i] = u[i] / scale[i];
  for (size_t k = 0; k < basis.size(); ++k) r(static_cast<long>(k)) = TermValue(basis[k], x, odd_var);
  return r;
}

std::vector<std::string> Names() { return {kInputNames.begin(), kInputNames.end()}; }

VarianceSummary Summarise(const std::string& label, const std::vector<Eigen::MatrixXd>& blocks,
                          const std::vector<int>& rows, int rows_per_unit) {
  VarianceSummary s;
  s.label = label;
  s.rows = static_cast<int>(rows.size()) * rows_per_unit;
  if (!DesignVariance(blocks, rows, &s.var, &s.log_det)) {
    s.mean_var = s.max_var = INFINITY;
    s.log_det = -INFINITY;
    return s;
  }
  s.mean_var = std::accumulate(s.var.begin(), s.var.end(), 0.0) / static_cast<double>(s.var.size());
  s.max_var = *std::max_element(s.var.begin(), s.var.end());
  return s;
}

bool ChooseBudget(const PlanOptions& opt, const std::vector<Eigen::MatrixXd>& blocks, int units, std::mt19937_64& rng,
                  std::vector<int>* chosen, std::string* error) {
  const int nc = static_cast<int>(blocks[0].rows());
  if (opt.design == DesignKind::kDOptimal) return OptimalSelect(blocks, units, Criterion::kD, chosen, error);
  if (opt.design == DesignKind::kAOptimal) return OptimalSelect(blocks, units, Criterion::kA, chosen, error);
  if (units > nc) {
    *error = "random design: budget exceeds the " + std::to_string(nc) + " grid candidates";
    return false;
  }
  std::vector<int> all(nc);
  std::iota(all.begin(), all.end(), 0);
  std::shuffle(all.begin(), all.end(), rng);
  chosen->assign(all.begin(), all.begin() + units);
  return true;
}

void AddVarianceReport(const PlanOptions& opt, const std::vector<Eigen::MatrixXd>& blocks, const std::vector<int>& chosen,
                       int rows_per_unit, std::mt19937_64& rng, Plan* plan) {
  std::vector<int> all(blocks[0].rows());
  std::iota(all.begin(), all.end(), 0);
  if (opt.design == DesignKind::kFull) {
    plan->variance.push_back(Summarise("full grid", blocks, all, rows_per_unit));
    return;
  }
  plan->variance.push_back(Summarise(DesignName(opt.design), blocks, chosen, rows_per_unit));
  plan->variance.push_back(Summarise("full grid", blocks, all, rows_per_unit));
  if (opt.design != DesignKind::kRandom && chosen.size() <= all.size()) {
    std::vector<int> r = all;
    std::shuffle(r.begin(), r.end(), rng);
    r.resize(chosen.size());
    plan->variance.push_back(Summarise("random subset (same size)", blocks, r, rows_per_unit));
  }
}

bool MakeVertical(const PlanOptions& opt, std::mt19937_64& rng, Plan* plan, std::string* error) {
  const auto eta = Levels(opt.eta_min, opt.eta_max, opt.eta_levels);
  const auto defl = Levels(-opt.deflection_max_deg, opt.deflection_max_deg, opt.deflection_levels);
  std::vector<std::array<double, 6>> grid;
  for (double a : eta)
    for (double b : eta)
      for (double c : defl)
        for (double d : defl)
          for (double e : defl)
            for (double f : defl) grid.push_back({a, b, c, d, e, f});
  const double scale[6] = {opt.eta_max, opt.eta_max, opt.deflection_max_deg, opt.deflection_max_deg,
                           opt.deflection_max_deg, opt.deflection_max_deg};
  const auto basis = SecondOrderBasis({0, 1, 2, 3, 4, 5}, 2, -1);
  for (const auto& m : basis) plan->basis.push_back(FormatMonomial(m, Names()));
  std::vector<Eigen::MatrixXd> blocks(1, Eigen::MatrixXd(grid.size(), basis.size()));
  for (size_t i = 0; i < grid.size(); ++i) blocks[0].row(static_cast<long>(i)) = BasisRow(basis, grid[i].data(), scale, -1);

  std::vector<int> rows;
  if (opt.design == DesignKind::kFull) {
    rows.resize(grid.size());
    std::iota(rows.begin(), rows.end(), 0);
  } else if (!ChooseBudget(opt, blocks, opt.budget, rng, &rows, error)) {
    return false;
  }
  AddVarianceReport(opt, blocks, rows, 1, rng, plan);
  std::shuffle(rows.begin(), rows.end(), rng);

  PlanPoint centre;
  centre.centre = true;
  centre.u[0] = centre.u[1] = Clean(0.5 * (opt.eta_min + opt.eta_max));
  int since = 0;
  if (opt.centre_every > 0) plan->points.push_back(centre);
  for (int r : rows) {
    PlanPoint p;
    std::copy(grid[r].begin(), grid[r].end(), p.u);
    plan->points.push_back(p);
    if (opt.centre_every > 0 && ++since == opt.centre_every) {
      plan->points.push_back(centre);
      since = 0;
    }
  }
  if (opt.centre_every > 0 && since > 0) plan->points.push_back(centre);
  return true;
}

struct PairUnit {
  double eta1, eta2, theta2, mag;
  int setting;
};

bool MakeLateral(const PlanOptions& opt, std::mt19937_64& rng, Plan* plan, std::string* error) {
  const auto eta = Levels(opt.eta_min, opt.eta_max, opt.eta_levels);
  // Lower deflections of both signs: the odd fit and the split assume F_lower(-d) = -F_lower(d),
  // and a plan that measures +d and -d at one throttle setting lets the report check it.
  const auto th2 = Levels(-opt.deflection_max_deg, opt.deflection_max_deg, opt.lateral_theta2_levels);
  std::vector<double> mag;
  for (int i = 1; i <= opt.lateral_theta1_levels; ++i)
    mag.push_back(Clean(opt.deflection_max_deg * i / opt.lateral_theta1_levels));
  std::vector<PairUnit> units;
  int setting = 0;
  for (double a : eta)
    for (double b : eta)
      for (double c : th2) {
        for (double m : mag) units.push_back({a, b, c, m, setting});
        ++setting;
      }
  const double scale[6] = {opt.eta_max, opt.eta_max, opt.deflection_max_deg, opt.deflection_max_deg, 1, 1};
  const auto bu = SecondOrderBasis({0, 1, 2}, 2, 2);
  const auto bl = SecondOrderBasis({0, 1, 3}, 2, 3);
  for (const auto& m : bu) plan->basis.push_back("upper:" + FormatMonomial(m, Names()));
  for (const auto& m : bl) plan->basis.push_back("lower:" + FormatMonomial(m, Names()));
  std::vector<Eigen::MatrixXd> blocks = {Eigen::MatrixXd(units.size(), bu.size()), Eigen::MatrixXd(units.size(), bl.size())};
  for (size_t i = 0; i < units.size(); ++i) {
    const double u[6] = {units[i].eta1, units[i].eta2, units[i].mag, units[i].theta2, 0, 0};
    blocks[0].row(static_cast<long>(i)) = BasisRow(bu, u, scale, 2);
    blocks[1].row(static_cast<long>(i)) = BasisRow(bl, u, scale, 3);
  }
  std::vector<int> chosen;
  const bool full = opt.design == DesignKind::kFull;
  if (full) {
    chosen.resize(units.size());
    std::iota(chosen.begin(), chosen.end(), 0);
  } else {
    if (opt.budget % 2) plan->notes.push_back("lateral budget is counted in rows of reversed pairs: using " +
                                              std::to_string(opt.budget - 1) + " rows");
    if (!ChooseBudget(opt, blocks, opt.budget / 2, rng, &chosen, error)) return false;
    plan->notes.push_back("budget design: no theta1 = 0 rows (the oddness check uses pairs sharing a setting)");
  }
  AddVarianceReport(opt, blocks, chosen, 2, rng, plan);

  // Group the chosen pairs by setting; settings in random order, pairs shuffled within.
  std::vector<std::vector<int>> by_setting(setting);
  for (int c : chosen) by_setting[units[c].setting].push_back(c);
  std::vector<int> order(setting);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  int pair_id = 0, since = 0;
  std::bernoulli_distribution coin(0.5);
  auto add_pair = [&](double e1, double e2, double t2, double m, int set, bool centre) {
    const double first = coin(rng) ? 1.0 : -1.0;
    for (double sgn : {first, -first}) {
      PlanPoint p;
      p.u[0] = e1;
      p.u[1] = e2;
      p.u[2] = sgn * m;
      p.u[3] = t2;
      p.pair = pair_id;
      p.setting = set;
      p.centre = centre;
      plan->points.push_back(p);
    }
    ++pair_id;
  };
  const double ce = Clean(0.5 * (opt.eta_min + opt.eta_max)), cd = Clean(0.5 * opt.deflection_max_deg);
  auto add_centre = [&]() { add_pair(ce, ce, cd, cd, -1, true); };
  if (opt.centre_every > 0) add_centre();
  for (int s : order) {
    if (by_setting[s].empty()) continue;
    std::shuffle(by_setting[s].begin(), by_setting[s].end(), rng);
    const PairUnit& u0 = units[by_setting[s][0]];
    if (full) {
      PlanPoint z;
      z.u[0] = u0.eta1;
      z.u[1] = u0.eta2;
      z.u[3] = u0.theta2;
      z.setting = s;
      plan->points.push_back(z);
      ++since;
    }
    for (int c : by_setting[s]) {
      add_pair(units[c].eta1, units[c].eta2, units[c].theta2, units[c].mag, s, false);
      since += 2;
    }
    if (opt.centre_every > 0 && since >= opt.centre_every) {
      add_centre();
      since = 0;
    }
  }
  if (opt.centre_every > 0 && since > 0) add_centre();
  return true;
}

}  // namespace

const char* RigName(Rig r) { return r == Rig::kVertical ? "vertical" : "lateral"; }

bool MakePlan(const PlanOptions& opt, Plan* plan, std::string* error) {
  *plan = Plan{};
  plan->rig = opt.rig;
  if (!(opt.eta_min >= 0 && opt.eta_max <= 1 && opt.eta_min < opt.eta_max)) {
    *error = "throttle envelope must satisfy 0 <= min < max <= 1";
    return false;
  }
  if (!(opt.deflection_max_deg > 0 && opt.deflection_max_deg <= kMaxDeflectionDeg)) {
    *error = "deflection bound must be in (0, 90] deg";
    return false;
  }
  if (opt.eta_levels < 1 || opt.deflection_levels < 1 || opt.lateral_theta1_levels < 1 || opt.lateral_theta2_levels < 1) {
    *error = "every input needs at least one level";
    return false;
  }
  if (opt.design != DesignKind::kFull && opt.budget <= 0) {
    *error = "a budget design needs --budget N > 0";
    return false;
  }
  std::mt19937_64 rng(opt.seed);
  return opt.rig == Rig::kVertical ? MakeVertical(opt, rng, plan, error) : MakeLateral(opt, rng, plan, error);
}

std::vector<std::string> FormatVarianceReport(const Plan& plan) {
  std::vector<std::string> out;
  char line[256];
  out.push_back("expected coefficient variance var(c)/sigma^2, inputs scaled to [-1,1] (" +
                std::to_string(plan.basis.size()) + " basis terms):");
  std::snprintf(line, sizeof line, "  %-26s %6s %12s %12s %12s %10s %10s", "design", "rows", "mean var", "max var",
                "n*mean var", "D-eff/row", "grid rows");
  out.push_back(line);
  const double p = static_cast<double>(plan.basis.size());
  // D-efficiency per row against the full grid: (det(M/n) / det(M_full/n_full))^(1/p).
  // "grid rows": rows a design with the full grid's proportions needs for the same mean variance.
  double full_ld = NAN, full_nvar = NAN;
  int full_n = 0;
  for (const auto& v : plan.variance)
    if (v.label == "full grid") {
      full_ld = v.log_det;
      full_n = v.rows;
      full_nvar = v.mean_var * v.rows;
    }
  for (const auto& v : plan.variance) {
    double deff = NAN;
    if (std::isfinite(full_ld) && std::isfinite(v.log_det) && v.rows > 0)
      deff = std::exp((v.log_det - full_ld) / p + std::log(static_cast<double>(full_n) / v.rows));
    std::snprintf(line, sizeof line, "  %-26s %6d %12.4g %12.4g %12.4g %10.3f %10.0f", v.label.c_str(), v.rows, v.mean_var,
                  v.max_var, v.mean_var * v.rows, deff, full_nvar / v.mean_var);
    out.push_back(line);
  }
  return out;
}

std::string FormatPlanCsv(const Plan& plan, const PlanOptions& opt) {
  std::string s;
  s += "# float-ident plan\n";
  s += std::string("# rig: ") + RigName(plan.rig) + "\n";
  char line[256];
  std::snprintf(line, sizeof line,
                "# envelope: eta %.4g..%.4g (fraction), deflection |d| <= %.4g deg; seed %llu; design %s%s\n",
                opt.eta_min, opt.eta_max, opt.deflection_max_deg, static_cast<unsigned long long>(opt.seed),
                DesignName(opt.design),
                opt.design == DesignKind::kFull ? "" : (", budget " + std::to_string(opt.budget)).c_str());
  s += line;
  s += "# units: eta fraction 0..1, deflections deg; centre 1 = repeated centre point; pair/setting -1 = none\n";
  for (const auto& l : FormatVarianceReport(plan)) s += "# " + l + "\n";
  for (const auto& n : plan.notes) s += "# note: " + n + "\n";
  s += "step,eta1,eta2,theta1,theta2,delta1,delta2,centre,pair,setting\n";
  for (size_t i = 0; i < plan.points.size(); ++i) {
    const auto& p = plan.points[i];
    s += std::to_string(i);
    for (double v : p.u) {
      s += ',';
      AppendNumber(&s, v);
    }
    s += ',' + std::to_string(p.centre ? 1 : 0) + ',' + std::to_string(p.pair) + ',' + std::to_string(p.setting) + '\n';
  }
  return s;
}

bool ParsePlanCsv(std::string_view text, const std::string& source, Plan* plan, std::string* error) {
  *plan = Plan{};
  // The rig is stated in a comment line ("# rig: lateral").
  size_t pos = text.find("# rig:");
  if (pos != std::string_view::npos) {
    const auto eol = text.find('\n', pos);
    const std::string_view v = text.substr(pos + 6, eol == std::string_view::npos ? std::string_view::npos : eol - pos - 6);
    if (v.find("lateral") != std::string_view::npos)
      plan->rig = Rig::kLateral;
    else if (v.find("vertical") == std::string_view::npos) {
      *error = source + ": unknown rig in '# rig:' line";
      return false;
    }
  }
  CsvTable t;
  auto classify = [](std::string_view name) {
    if (name == "step") return ColumnSpec{ColumnSpec::kRequired, 0, 1e9, ""};
    if (IsInputName(std::string(name))) {
      ColumnSpec c = BenchColumnSpec(name);
      c.kind = ColumnSpec::kRequired;
      return c;
    }
    return ColumnSpec{ColumnSpec::kAuxiliary, -1e9, 1e9, ""};
  };
  if (!ParseCsv(text, source, classify, &t, error)) return false;
  if (!t.has("step") || !t.has("eta1")) {
    *error = source + ": a plan needs columns 'step' and 'eta1'";
    return false;
  }
  for (size_t r = 0; r < t.rows(); ++r) {
    if (t.col("step")[r] != static_cast<double>(r)) {
      *error = source + ":" + std::to_string(t.line_of_row[r]) + ": steps must be numbered 0, 1, 2, ... in order";
      return false;
    }
    PlanPoint p;
    for (int i = 0; i < 6; ++i) p.u[i] = t.has(kInputNames[i]) ? t.col(kInputNames[i])[r] : 0.0;
    auto get = [&](const char* n, double d) {
      const int c = t.find(n);
      return c < 0 || std::isnan(t.cols[c][r]) ? d : t.cols[c][r];
    };
    p.centre = get("centre", 0) != 0;
    p.pair = static_cast<int>(get("pair", -1));
    p.setting = static_cast<int>(get("setting", -1));
    plan->points.push_back(p);
  }
  return true;
}

}  // namespace flt
