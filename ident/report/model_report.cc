#include "ident/report/model_report.h"

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <ctime>

#include "ident/report/html.h"
#include "ident/report/model_report_internal.h"
#include "ident/report/plots.h"

namespace flt::report {

using internal::ModelTerms;
using internal::VarUnit;
using internal::WithUnit;

namespace {

const char* kMeasuredColor = kBlue;
const char* kAfterColor = kRed;
const char* kTrendColor = kOrange;

std::string UtcNow() {
  std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return b;
}

const ComponentInfo* Fitted(const ModelFile& model, const std::string& name) {
  auto it = model.components.find(name);
  return it == model.components.end() ? nullptr : &it->second;
}

Plot ScatterPlot(const ComponentSamples& s) {
  Plot p;
  p.title = s.name;
  p.xlabel = WithUnit("measured " + s.name, s.unit);
  p.ylabel = WithUnit("predicted", s.unit);
  p.square = true;
  double lo = INFINITY, hi = -INFINITY;
  for (size_t i = 0; i < s.n(); ++i) {
    lo = std::min({lo, s.measured[i], s.predicted[i]});
    hi = std::max({hi, s.measured[i], s.predicted[i]});
  }
  const double pad = 0.04 * std::max(hi - lo, 1e-9);
  p.xmin = p.ymin = lo - pad;
  p.xmax = p.ymax = hi + pad;
  Series pts;
  pts.x = s.measured;
  pts.y = s.predicted;
  pts.color = kMeasuredColor;
  pts.width = 0.45;
  Series id;
  id.kind = Series::kLines;
  id.title = "identity";
  id.x = {lo - pad, hi + pad};
  id.y = id.x;
  id.color = "#57606a";
  id.width = 1.2;
  id.dash = 2;
  p.series = {pts, id};
  p.key = "bottom right";
  char b[96];
  std::snprintf(b, sizeof b, "R² = %.4f", s.r2());
  p.labels.push_back(b);
  std::snprintf(b, sizeof b, "RMSE = %.3g %s, n = %zu", s.rmse(), s.unit.c_str(), s.n());
  p.labels.push_back(b);
  p.labels_left = true;  // a rising scatter leaves the top left free
  return p;
}

Plot HistogramPlot(const ComponentSamples& s) {
  Plot p;
  p.title = s.name + " residuals";
  p.xlabel = WithUnit("measured - predicted", s.unit);
  p.ylabel = "rows";
  const std::vector<double> r = s.residuals();
  const double rmse = s.rmse();
  double lo = INFINITY, hi = -INFINITY;
  for (double v : r) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  const int bins = std::clamp(int(std::sqrt(double(r.size())) * 1.2), 8, 40);
  const double w = std::max(hi - lo, 1e-12) / bins;
  Series h;
  h.kind = Series::kBoxes;
  h.title = "residuals";
  h.color = kMeasuredColor;
  std::vector<double> counts(bins, 0.0);
  for (double v : r) counts[std::clamp(int((v - lo) / w), 0, bins - 1)] += 1;
  for (int b = 0; b < bins; ++b) {
    h.x.push_back(lo + (b + 0.5) * w);
    h.y.push_back(counts[b]);
  }
  Series g;
  g.kind = Series::kLines;
  g.title = "normal, same RMSE";
  g.color = kAfterColor;
  g.width = 1.6;
  if (rmse > 0)
    for (int k = 0; k <= 80; ++k) {
      const double x = lo + (hi - lo) * k / 80.0;
      g.x.push_back(x);
      g.y.push_back(double(r.size()) * w * std::exp(-0.5 * x * x / (rmse * rmse)) / (rmse * std::sqrt(2 * M_PI)));
    }
  p.series = {h, g};
  p.key = "top right";
  p.ymin = 0;
  double top = 1;  // headroom for the key
  for (double c : h.y) top = std::max(top, c);
  for (double c : g.y) top = std::max(top, c);
  p.ymax = 1.35 * top;
  return p;
}

Plot ResidualPanel(const std::string& xname, const std::string& xunit, const std::vector<double>& x,
                   const std::vector<double>& r, const std::string& unit) {
  Plot p;
  p.max_xtics = 4;
  p.max_ytics = 5;
  p.xlabel = WithUnit(xname, xunit);
  p.ylabel = WithUnit("residual", unit);
  p.key = "";
  p.zero_line = true;
  Series pts;
  pts.x = x;
  pts.y = r;
  pts.color = "#7a9cc6";
  pts.width = 0.3;
  Series trend;
  trend.kind = Series::kLinesPoints;
  trend.color = kTrendColor;
  trend.width = 2;
  BinnedMeans(x, r, 12, &trend.x, &trend.y);
  p.series = {pts, trend};
  return p;
}

// Largest finite value of sign * v (NaN when there is none).
double FiniteMax(const std::vector<double>& v, double sign = 1) {
  double m = -INFINITY;
  for (double x : v)
    if (std::isfinite(x)) m = std::max(m, sign * x);
  return std::isfinite(m) ? m : NAN;
}

void AddSummary(const ModelFile& model, const SampleSet& set, const ModelReportOptions& opt, HtmlPage* page) {
  page->Section("Summary", "summary");
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> below;
  std::vector<std::string> order;
  for (const auto& s : set.components) order.push_back(s.name);
  for (const auto& [name, c] : model.components)
    if (std::find(order.begin(), order.end(), name) == order.end()) order.push_back(name);
  for (const auto& name : order) {
    const ComponentInfo* c = Fitted(model, name);
    const ComponentSamples* s = nullptr;
    for (const auto& x : set.components)
      if (x.name == name) s = &x;
    std::string warn;
    if (c)
      for (const auto& w : c->warnings) warn += (warn.empty() ? "" : "; ") + w;
    const double r2_here = s ? s->r2() : NAN;
    if ((c && c->r2 < opt.r2_accept) || (s && r2_here < opt.r2_accept)) below.push_back(name);
    rows.push_back({name, c ? c->unit : (s ? s->unit : ""),
                    c ? std::to_string(c->terms.size()) + "/" + std::to_string(c->basis_size) : "composed",
                    c ? Fixed(c->r2, 4) : "", c ? Fixed(c->r2_cv, 4) : "", c ? Num(c->rmse, 3) : "",
                    c ? std::to_string(c->n) : "", s ? Fixed(r2_here, 4) : "not in log", s ? Num(s->rmse(), 3) : "",
                    s ? std::to_string(s->n()) : "", warn});
  }
  page->Table({"component", "unit", "terms kept/total", "R² (fit)", "CV R² (fit)", "RMSE (fit)", "n (fit)",
               "R² (this log)", "RMSE (this log)", "n (this log)", "warnings"},
              rows, {2, 3, 4, 5, 6, 7, 8, 9});
  if (below.empty()) {
    page->Paragraph("Every component reaches R² ≥ " + Fixed(opt.r2_accept, 2) +
                    " (the paper's acceptance figure) on the fit and on this log.");
  } else {
    std::string s;
    for (const auto& b : below) s += (s.empty() ? "" : ", ") + b;
    page->Note("Below R² " + Fixed(opt.r2_accept, 2) + " (the paper's acceptance figure): " + s + ".");
  }
  for (const auto& n : set.notes) page->Paragraph(n);
}

// The odd symmetry the lower-force fit assumes, checked where the log measures one lower
// setting with both signs of theta2 (ident/split.h, LowerSymmetry).
void AddSymmetry(const ModelFile& model, const SampleSet& set, HtmlPage* page) {
  if (!set.split || !model.components.count("Fx_lower")) return;
  page->Section("Lower-surface symmetry", "symmetry");
  const ComponentInfo& c = model.components.at("Fx_lower");
  if (set.lower_symmetry.empty()) {
    page->Note(
        "No lower setting of this log is measured with both signs of theta2, so the odd symmetry "
        "F_lower(-theta2) = -F_lower(theta2) that the fit assumes (Fx_lower is evaluated as sign(theta2) · "
        "P(|theta2|)) is not checked. `float-ident plan --rig lateral` measures every |theta2| with both signs.");
    return;
  }
  // Each mean is of estimates whose spread the split measures (the oddness check); without
  // repeated settings, the fit's RMSE (which also holds the model's own error) stands in.
  const double sd = set.estimate_sd > 0 ? set.estimate_sd : c.rmse;
  std::vector<std::vector<std::string>> rows;
  double z_ss = 0;
  for (const auto& k : set.lower_symmetry) {
    const double exp_sd = sd * std::sqrt(1.0 / k.n_plus + 1.0 / k.n_minus);
    const double z = k.deviation() / exp_sd;
    z_ss += z * z;
    rows.push_back({Fixed(k.eta1, 3), Fixed(k.eta2, 3), Num(k.theta2, 4), Num(k.lower_plus, 4), Num(k.lower_minus, 4),
                    std::to_string(k.n_plus) + "/" + std::to_string(k.n_minus), Num(k.deviation(), 3), Num(exp_sd, 3),
                    Fixed(z, 2)});
  }
  const double n = double(set.lower_symmetry.size());
  const double z_rms = std::sqrt(z_ss / n);
  page->Paragraph(
      "Lower settings measured at +theta2 and at -theta2 with the same throttles: the mean lower-force estimate "
      "F_lower(theta2) of each, and the deviation F_lower(-theta2) + F_lower(theta2), which is 0 for an odd force. "
      "The noise alone gives a deviation of about sd · sqrt(1/n+ + 1/n-), sd = " + Num(sd, 3) + " " + c.unit +
      " the spread of one estimate about its setting's mean. Over " + std::to_string(set.lower_symmetry.size()) + " settings: rms deviation " +
      Num(set.sym_rms, 3) + " " + c.unit + ", max " + Num(set.sym_max, 3) + " " + c.unit + ", rms of deviation/noise " +
      Fixed(z_rms, 2) + ".");
  // Under the hypothesis of symmetry, sum z^2 ~ chi^2(n): rms z above 1 + 3 sqrt(2/n)/2 is a 3-sigma excess.
  if (z_rms > 1.0 + 1.5 * std::sqrt(2.0 / n))
    page->Note("The deviations exceed the noise: the lower force is not odd in theta2 here (camber, a zero offset of "
               "the servo, or an asymmetric wake). An odd fit then misrepresents it; fit the sides separately or "
               "find the offset.");
  else
    page->Paragraph("The deviations are within the noise: the odd symmetry holds at this noise level.");
  page->Table({"eta1", "eta2", "|theta2| [deg]", "F_lower(+theta2) [" + c.unit + "]",
               "F_lower(-theta2) [" + c.unit + "]", "n+/n-", "deviation [" + c.unit + "]",
               "noise sd [" + c.unit + "]", "deviation / sd"},
              rows, {0, 1, 2, 3, 4, 5, 6, 7, 8});
}

void AddTerms(const ModelFile& model, HtmlPage* page) {
  page->Section("Kept and pruned terms", "terms");
  page->Paragraph(
      "Coefficients in physical units (throttle as a fraction, deflections in deg). t = coef / se; pruning "
      "removed the term of smallest |t| while that lowered BIC.");
  const auto names = model.variable_names();
  std::vector<std::string> order;
  for (const char* n : {"Fz", "Tz", "Fx_upper", "Fx_lower"})
    if (model.components.count(n)) order.push_back(n);
  for (const auto& [name, c] : model.components)
    if (std::find(order.begin(), order.end(), name) == order.end()) order.push_back(name);
  for (const auto& name : order) {
    const ComponentInfo& c = model.components.at(name);
    page->Subsection(name +
                     (c.odd_in.empty() ? "" : " (odd in " + c.odd_in + ": evaluated as sign · P(|" + c.odd_in + "|))"));
    std::vector<std::vector<std::string>> rows;
    for (const auto& t : c.terms)
      rows.push_back({FormatMonomial(t.monomial, names), Num(t.coef, 6), Num(t.se, 3),
                      std::isfinite(t.se) && t.se > 0 ? Num(std::abs(t.coef) / t.se, 3) : "n/a"});
    page->Raw("<div class=\"side\">\n");
    page->Table({"kept term", "coef [" + c.unit + "]", "standard error", "|t|"}, rows, {1, 2, 3});
    if (c.pruned.empty()) {
      page->Paragraph("Pruned: none.");
      page->Raw("</div>\n");
      continue;
    }
    std::vector<std::vector<std::string>> prow;
    const nlohmann::json* steps = nullptr;
    if (c.extra.contains("pruning") && c.extra["pruning"].contains("steps")) steps = &c.extra["pruning"]["steps"];
    for (const auto& m : c.pruned) {
      std::string t = "", r2 = "";
      if (steps)
        for (const auto& st : *steps)
          if (st.value("monomial", "") == m) {
            t = Num(st.value("t", NAN), 3);
            r2 = Fixed(st.value("r2_after", NAN), 5);
          }
      prow.push_back({m, t, r2});
    }
    page->Table({"pruned term", "|t| when removed", "R² after removal"}, prow, {1, 2});
    page->Raw("</div>\n");
  }
}

void AddEnvelope(const ModelFile& model, const ModelReportOptions& opt, WrenchEnvelope* env, HtmlPage* page,
                 std::vector<std::string>* notes) {
  page->Section("Attainable wrench", "envelope");
  std::string err;
  if (!ComputeEnvelope(model, opt.envelope, env, &err)) {
    page->Note("The attainable wrench is not shown: " + err);
    notes->push_back("envelope: " + err);
    return;
  }
  std::string box;
  for (size_t i = 0; i < env->box_names.size(); ++i)
    box += (i ? ", " : "") + env->box_names[i] + " " + Num(env->box[i][0], 3) + ".." + Num(env->box[i][1], 3) + " " +
           VarUnit(model, env->box_names[i]);
  std::string held;
  for (const auto& h : env->held) held += "; " + h;
  page->Paragraph("The model evaluated on a grid of " + std::to_string(opt.envelope.levels) + " levels per input (" +
                  std::to_string(env->evaluations) + " points) over the input box of the data: " + box + held +
                  ". Outside that box the model extrapolates; extremes are those of the grid.");
  page->BeginGrid(420);
  Plot lat;
  lat.title = "Largest lateral force against thrust";
  lat.xlabel = "Fz [N]";
  lat.ylabel = "lateral force [N]";
  auto line = [&](const std::string& t, const std::vector<double>& y, const char* color, int dash, double sign) {
    Series s;
    s.kind = Series::kLines;
    s.title = t;
    s.x = env->fz;
    for (double v : y) s.y.push_back(sign * v);
    s.color = color;
    s.width = 2;
    s.dash = dash;
    return s;
  };
  lat.series = {line("|(Fx, Fy)| max", env->lat_max, kInk, 0, 1), line("+Fx max", env->fx_max, kBlue, 0, 1),
                line("-Fx max", env->fx_min, kBlue, 2, -1), line("+Fy max", env->fy_max, kRed, 0, 1),
                line("-Fy max", env->fy_min, kRed, 2, -1)};
  lat.series.push_back(line("+Fx, Tx = Ty = 0", env->bal_fx_max, "#2e8540", 0, 1));
  lat.series.back().width = 3;
  lat.series.push_back(line("-Fx, Tx = Ty = 0", env->bal_fx_min, "#2e8540", 2, -1));
  lat.series.back().width = 3;
  lat.ymin = 0;
  lat.key = "top left";
  page->Figure(
      SinglePlot(lat, 620, 420),
      "Largest lateral force the model reaches at each thrust (grid maximum per Fz bin), per direction; green: "
      "pure Fx with the roll and pitch torques balanced (delta = 0, theta2 solved for Ty = 0), the force the "
      "vehicle can push without tilting.");
  Plot tq;
  tq.title = "Torque range against thrust";
  tq.xlabel = "Fz [N]";
  tq.ylabel = "torque [N*m]";
  const char* names[3] = {"Tx", "Ty", "Tz"};
  const char* colors[3] = {kBlue, kRed, kGreen};
  for (int j = 0; j < 3; ++j) {
    tq.series.push_back(line(std::string(names[j]) + " max", env->t_max[j], colors[j], j == 1 ? 2 : 0, 1));
    tq.series.push_back(line(std::string(names[j]) + " min", env->t_min[j], colors[j], j == 1 ? 2 : 0, 1));
    tq.series.back().title = "";
  }
  tq.zero_line = true;
  tq.key = "top left";
  page->Figure(SinglePlot(tq, 620, 420),
               "Range of each torque the model reaches at each thrust (grid min and max per Fz bin; Ty dashed).");
  Plot hov;
  hov.title = "(Fx, Fy) reachable at Fz = " + Num(opt.envelope.hover_fz_n, 3) + " ± " +
              Num(opt.envelope.hover_band_n, 2) + " N";
  hov.xlabel = "Fx [N]";
  hov.ylabel = "Fy [N]";
  hov.square = true;
  hov.key = "";
  Series ring;
  ring.kind = Series::kLines;
  ring.color = "#1f5fa8";
  ring.width = 2;
  for (size_t d = 0; d <= env->dir_deg.size() && env->hover_count > 0; ++d) {
    const size_t k = d % env->dir_deg.size();
    const double a = env->dir_deg[k] * M_PI / 180.0;
    ring.x.push_back(env->dir_radius[k] * std::cos(a));
    ring.y.push_back(env->dir_radius[k] * std::sin(a));
  }
  hov.series = {ring};
  const double r = std::isfinite(env->hover_lat_max) ? env->hover_lat_max * 1.1 : 1;
  hov.xmin = hov.ymin = -r;
  hov.xmax = hov.ymax = r;
  page->Figure(SinglePlot(hov, 460, 460),
               "Largest lateral force per direction (5 deg sectors) at the hover thrust, grid points within the band.");
  page->EndGrid();
  const char* wn[6] = {"Fx [N]", "Fy [N]", "Fz [N]", "Tx [N*m]", "Ty [N*m]", "Tz [N*m]"};
  std::vector<std::vector<std::string>> rows;
  for (int j = 0; j < 6; ++j)
    rows.push_back(
        {wn[j], Num(env->min[j], 4), Num(env->max[j], 4), Num(env->hover_min[j], 4), Num(env->hover_max[j], 4)});
  rows.push_back({"|(Fx, Fy)| [N]", "0", Num(FiniteMax(env->lat_max), 4), "0", Num(env->hover_lat_max, 4)});
  rows.push_back({"Fx with Tx = Ty = 0 [N]", Num(-FiniteMax(env->bal_fx_min, -1), 4),
                  Num(FiniteMax(env->bal_fx_max), 4), Num(env->hover_bal_fx_min, 4), Num(env->hover_bal_fx_max, 4)});
  page->Table(
      {"wrench component", "min (whole box)", "max (whole box)", "min at Fz " + Num(opt.envelope.hover_fz_n, 3) + " N",
       "max at Fz " + Num(opt.envelope.hover_fz_n, 3) + " N"},
      rows, {1, 2, 3, 4});
  if (env->hover_count == 0)
    page->Note("No grid point reaches Fz = " + Num(opt.envelope.hover_fz_n, 3) + " N within the input box.");
}

void FlattenJson(const std::string& prefix, const nlohmann::json& j, std::vector<std::vector<std::string>>* rows) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) FlattenJson(prefix.empty() ? k : prefix + "." + k, v, rows);
  } else {
    rows->push_back({prefix, j.is_string() ? j.get<std::string>() : j.dump()});
  }
}

}  // namespace

namespace internal {

std::string WithUnit(const std::string& what, const std::string& unit) {
  if (unit.empty() || unit == "1") return what;
  return what + " [" + unit + "]";
}

std::string VarUnit(const ModelFile& model, const std::string& name) {
  for (const auto& v : model.inputs)
    if (v.name == name) return v.unit;
  for (const auto& v : model.auxiliary)
    if (v.name == name) return v.unit;
  if (name == "eta1" || name == "eta2") return "1";
  if (name.rfind("theta", 0) == 0 || name.rfind("delta", 0) == 0) return "deg";
  if (name == "t") return "s";
  if (name == "vbat") return "V";
  if (name == "temp") return "degC";
  return "";
}

std::vector<std::string> ModelTerms(const ModelFile& model, const ComponentInfo& c) {
  std::vector<std::string> t;
  const auto names = model.variable_names();
  for (const auto& term : c.terms) t.push_back(FormatMonomial(term.monomial, names));
  return t;
}

}  // namespace internal

bool RefitResiduals(const ComponentSamples& s, const std::vector<std::string>& model_terms,
                    const std::vector<std::string>& extra_terms, std::vector<double>* residuals, std::string* error) {
  std::vector<std::string> all = model_terms;
  for (const auto& t : extra_terms)
    if (std::find(all.begin(), all.end(), t) == all.end()) all.push_back(t);
  Eigen::MatrixXd X(s.n(), all.size());
  std::vector<double> col;
  for (size_t k = 0; k < all.size(); ++k) {
    if (!MonomialColumn(all[k], s, &col, error)) {
      *error = "term '" + all[k] + "': " + *error;
      return false;
    }
    for (size_t r = 0; r < s.n(); ++r) X(r, k) = col[r];
  }
  Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(s.measured.data(), s.n());
  // Column scaling for conditioning (the solution is scale-invariant).
  for (Eigen::Index k = 0; k < X.cols(); ++k) {
    const double m = X.col(k).cwiseAbs().maxCoeff();
    if (m > 0) X.col(k) /= m;
  }
  const Eigen::VectorXd c = X.colPivHouseholderQr().solve(y);
  const Eigen::VectorXd r = y - X * c;
  residuals->assign(r.data(), r.data() + r.size());
  return true;
}

bool BuildModelReport(const ModelFile& model, const CsvTable& log, const std::vector<Finding>* findings,
                      const ModelReportOptions& opt, std::string* html, ModelReportSummary* summary,
                      std::string* error, const FindingsExtras* extras) {
  ModelReportSummary local;
  ModelReportSummary& sum = summary ? *summary : local;
  sum = ModelReportSummary{};
  if (!ComputeSamples(model, log, &sum.samples, error)) return false;
  const SampleSet& set = sum.samples;
  HtmlPage page("Wrench model report: " + (opt.model_path.empty() ? std::string("model") : opt.model_path),
                "checked against " + (opt.data_path.empty() ? log.source : opt.data_path) + " (" +
                    std::to_string(log.rows()) + " rows) · generated " + UtcNow() + " by float-ident " FLOAT_VERSION);
  AddSummary(model, set, opt, &page);
  AddSymmetry(model, set, &page);

  page.Section("Measured against predicted", "scatter");
  page.Paragraph(
      "Each point is one steady-state sample (for the upper and lower lateral forces: one reversed pair of "
      "the differential split). Points on the dashed identity line are predicted exactly.");
  page.BeginGrid(560);
  for (const auto& s : set.components)
    page.Figure(SinglePlot(ScatterPlot(s), 470, 440), s.name + ": " + s.source + ".");
  page.EndGrid();

  page.Section("Residual distributions", "histograms");
  page.BeginGrid(380);
  for (const auto& s : set.components)
    page.Figure(SinglePlot(HistogramPlot(s), 440, 300),
                s.name + ": residual histogram against the normal density of the same RMSE (" + Num(s.rmse(), 3) + " " +
                    s.unit + ").");
  page.EndGrid();

  page.Section("Residuals against inputs, auxiliary channels and row order", "residuals");
  page.Paragraph(
      "A trend in the binned means (orange) against a variable is what a missing term in that variable looks "
      "like; a trend against row order is drift during the measurement (rows are in measurement order).");
  for (const auto& s : set.components) {
    const std::vector<double> r = s.residuals();
    std::vector<Plot> panels;
    for (size_t v = 0; v < s.var_names.size(); ++v) {
      const std::string& vn = s.var_names[v];
      const auto [lo, hi] = std::minmax_element(s.vars[v].begin(), s.vars[v].end());
      if (s.vars[v].empty() || *lo == *hi) continue;  // constant in these rows (delta1 on the lateral rig)
      const std::string shown = (vn == "theta1" && s.name.rfind("Fx_", 0) == 0) ? "|theta1|" : vn;
      panels.push_back(ResidualPanel(shown, VarUnit(model, vn), s.vars[v], r, s.unit));
    }
    panels.push_back(ResidualPanel("row order", "", s.order, r, s.unit));
    page.Figure(PanelGrid(panels, 4, 1100, 230, s.name + " residual against each channel"),
                s.name +
                    ": residual (measured - predicted) against each channel of the log; orange: means of 12 bins "
                    "of equal count.");
  }

  AddTerms(model, &page);
  AddEnvelope(model, opt, &sum.envelope, &page, &sum.notes);

  if (findings) AddFindingsSection(model, set, *findings, &page);
  if (extras) AddExperimentSection(*extras, &page);

  page.Section("Provenance", "provenance");
  std::vector<std::vector<std::string>> prov;
  prov.push_back(
      {"report: model file", opt.model_path + (opt.model_sha256.empty() ? "" : "  sha256 " + opt.model_sha256)});
  prov.push_back({"report: data file", (opt.data_path.empty() ? log.source : opt.data_path) +
                                           (opt.data_sha256.empty() ? "" : "  sha256 " + opt.data_sha256)});
  const std::string fit_sha = model.provenance.value("data_sha256", "");
  if (!fit_sha.empty() && !opt.data_sha256.empty())
    prov.push_back({"report: data vs fit", fit_sha == opt.data_sha256
                                               ? "the same data the model was fitted on (in-sample check)"
                                               : "different data from the fit (an out-of-sample check)"});
  if (!opt.findings_path.empty()) prov.push_back({"report: findings file", opt.findings_path});
  prov.push_back({"report: generated", UtcNow() + " by float-ident " FLOAT_VERSION});
  const std::string gv = GnuplotVersion(opt.gnuplot);
  prov.push_back({"report: plotting engine", gv.empty() ? opt.gnuplot.executable : gv});
  FlattenJson("model", model.provenance, &prov);
  prov.push_back(
      {"model: geometry", "z_upper " + Num(model.z_upper_m, 4) + " m, z_lower " + Num(model.z_lower_m, 4) + " m"});
  page.Table({"item", "value"}, prov);

  sum.figures = page.num_figures();
  sum.notes.insert(sum.notes.end(), set.notes.begin(), set.notes.end());
  return page.Render(opt.gnuplot, html, error);
}

}  // namespace flt::report
