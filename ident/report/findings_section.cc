// Section 7 of the model report: the findings of `float-ident diagnose --json`.
// Findings come in the order diagnose accepted them; within a component each one was tested
// on top of the earlier ones, so the evidence plot of finding k shows the residual of the
// model plus findings 1..k-1 ("before") and plus finding k ("after"), both refitted on this
// log by least squares (RefitResiduals); a file that carries "evidence" arrays is shown as is.
#include <cmath>
#include <map>

#include "ident/report/model_report.h"
#include "ident/report/model_report_internal.h"
#include "ident/report/plots.h"

namespace flt::report {

using internal::ModelTerms;
using internal::VarUnit;
using internal::WithUnit;

namespace {

const char* kBefore = kBlue;
const char* kAfter = kRed;

// What else diagnose says about a finding (hypothesis, test statistics, alternatives), shown as
// it is in the file so that no field is lost on the way to the reader.
void AddFindingDetails(const Finding& f, HtmlPage* page) {
  std::vector<std::vector<std::string>> rows;
  auto scalar = [](const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); };
  for (const char* k : {"family", "hypothesis", "form", "coef", "ambiguous", "experiment", "flight_usable", "flight_note"})
    if (f.raw.contains(k)) rows.push_back({k, scalar(f.raw[k])});
  // The response through which the condition acts, and every form of the cause held out.
  if (f.raw.contains("mechanism") && f.raw["mechanism"].is_object())
    rows.push_back({"mechanism", f.raw["mechanism"].value("text", f.raw["mechanism"].dump())});
  if (f.raw.contains("forms") && f.raw["forms"].is_array())
    for (const auto& fm : f.raw["forms"])
      if (fm.is_object())
        rows.push_back({"form (held out)", fm.value("hypothesis", "?") + ": RMSE " +
                                              (fm.contains("heldout_rmse") ? scalar(fm["heldout_rmse"]) : std::string("?"))});
  if (f.raw.contains("evidence") && f.raw["evidence"].is_object())
    for (const auto& [k, v] : f.raw["evidence"].items())
      if (!v.is_array() && !v.is_object()) rows.push_back({"evidence: " + k, scalar(v)});
  if (f.raw.contains("heldout") && f.raw["heldout"].is_object())
    for (const auto& [k, v] : f.raw["heldout"].items())
      if (k.rfind("rmse_", 0) != 0 && k.rfind("r2_", 0) != 0) rows.push_back({"held-out: " + k, scalar(v)});
  if (f.raw.contains("alternatives") && f.raw["alternatives"].is_array())
    for (const auto& a : f.raw["alternatives"])
      rows.push_back({"alternative",
                      a.is_object() ? a.value("cause", a.dump()) + " (" + a.value("hypothesis", "") + ")" : scalar(a)});
  if (!rows.empty()) page->Table({"detail", "value"}, rows);
}

Series Scatter(const std::string& title, const std::vector<double>& x, const std::vector<double>& y,
               const char* color) {
  Series s;
  s.title = title;
  s.x = x;
  s.y = y;
  s.color = color;
  s.width = 0.3;
  return s;
}

Series Trend(const std::string& title, const std::vector<double>& x, const std::vector<double>& y, const char* color) {
  Series s;
  s.kind = Series::kLinesPoints;
  s.title = title;
  s.color = color;
  s.width = 2.2;
  BinnedMeans(x, y, 12, &s.x, &s.y);
  return s;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

double Gain(const Finding& f) {
  return std::isfinite(f.rmse_before) && f.rmse_before > 0 ? 100.0 * (1 - f.rmse_after / f.rmse_before) : NAN;
}

}  // namespace

void AddFindingsSection(const ModelFile& model, const SampleSet& set, const std::vector<Finding>& findings,
                        HtmlPage* page) {
  page->Section("Diagnose findings", "findings");
  if (findings.empty()) {
    page->Paragraph("The findings file lists no finding: diagnose found nothing significant.");
    return;
  }
  page->Paragraph(
      "In the order diagnose accepted them; within a component each finding was tested on top of the "
      "earlier ones, so its held-out \"before\" includes them. Held-out figures are diagnose's (time-blocked "
      "folds); the evidence plots are computed on this log.");
  std::vector<std::vector<std::string>> rows;
  for (size_t k = 0; k < findings.size(); ++k) {
    const Finding& f = findings[k];
    const double g = Gain(f);
    rows.push_back({std::to_string(k + 1), f.component, Join(f.terms),
                    Num(f.rmse_before, 4) + " → " + Num(f.rmse_after, 4), std::isfinite(g) ? Fixed(g, 1) + " %" : "n/a",
                    Fixed(f.r2_before, 4) + " → " + Fixed(f.r2_after, 4), f.cause});
  }
  page->Table({"#", "component", "terms added", "held-out RMSE", "RMSE reduction", "held-out R²", "cause"}, rows,
              {0, 3, 4, 5});

  std::map<std::string, std::vector<std::string>> accepted;  // component -> terms of earlier findings
  for (size_t k = 0; k < findings.size(); ++k) {
    const Finding& f = findings[k];
    std::vector<std::string>& prior = accepted[f.component];
    page->Subsection("Finding " + std::to_string(k + 1) + ": " + (f.component.empty() ? "?" : f.component) + " — " +
                     (f.cause.empty() ? "(no cause given)" : f.cause));
    const double g = Gain(f);
    page->Table({"component", "variables", "terms added", "held-out RMSE before", "after", "RMSE reduction",
                 "held-out R² before", "after"},
                {{f.component, Join(f.variables), Join(f.terms), Num(f.rmse_before, 4), Num(f.rmse_after, 4),
                  std::isfinite(g) ? Fixed(g, 1) + " %" : "n/a", Fixed(f.r2_before, 4), Fixed(f.r2_after, 4)}},
                {3, 4, 5, 6, 7});
    AddFindingDetails(f, page);
    if (!f.evidence_x.empty()) {
      Plot p;
      p.title = f.component + ": residual against " + f.evidence_variable;
      p.xlabel = WithUnit(f.evidence_variable, VarUnit(model, f.evidence_variable));
      p.ylabel = "residual";
      p.zero_line = true;
      p.key = "top right";
      p.series.push_back(Scatter("before", f.evidence_x, f.evidence_before, kBefore));
      if (!f.evidence_after.empty()) p.series.push_back(Scatter("after", f.evidence_x, f.evidence_after, kAfter));
      page->Figure(SinglePlot(p, 760, 380), "Evidence from the findings file: residual against " + f.evidence_variable +
                                                " before and after the extension.");
      prior.insert(prior.end(), f.terms.begin(), f.terms.end());
      continue;
    }
    const ComponentSamples* s = nullptr;
    for (const auto& c : set.components)
      if (c.name == f.component) s = &c;
    std::vector<std::string> vars;
    for (const auto& v : f.variables)
      if (s && s->var(v) && vars.size() < 3) vars.push_back(v);
    const auto cit = model.components.find(f.component);
    if (!s || vars.empty() || cit == model.components.end()) {
      page->Note("No evidence plot: " +
                 std::string(!s ? "the component is not checked on this log"
                                : (vars.empty() ? "none of the finding's variables is a column of this log"
                                                : "the component is not in the model")) +
                 ", and the findings file carries no \"evidence\" arrays.");
      prior.insert(prior.end(), f.terms.begin(), f.terms.end());
      continue;
    }
    const std::vector<std::string> kept = ModelTerms(model, cit->second);
    const bool first = prior.empty();
    std::vector<double> before, after;
    std::string err;
    const bool ok_before = first ? (before = s->residuals(), true) : RefitResiduals(*s, kept, prior, &before, &err);
    std::vector<std::string> with = prior;
    with.insert(with.end(), f.terms.begin(), f.terms.end());
    const bool ok_after = ok_before && RefitResiduals(*s, kept, with, &after, &err);
    prior = with;
    if (!ok_before) {
      page->Note("No evidence plot: an earlier finding's terms cannot be evaluated on this log (" + err + ").");
      continue;
    }
    std::vector<Plot> panels;
    for (const auto& v : vars) {
      Plot p;
      const std::string shown = (v == "theta1" && f.component.rfind("Fx_", 0) == 0) ? "|theta1|" : v;
      p.xlabel = WithUnit(shown, VarUnit(model, v));
      p.ylabel = WithUnit("residual", s->unit);
      p.zero_line = true;
      p.key = "top right";
      p.max_xtics = 5;
      p.series.push_back(Scatter("", *s->var(v), before, "#9bb7db"));
      if (ok_after) p.series.push_back(Scatter("", *s->var(v), after, "#eba9b2"));
      p.series.push_back(Trend("before", *s->var(v), before, kBefore));
      if (ok_after) p.series.push_back(Trend("after", *s->var(v), after, kAfter));
      panels.push_back(p);
    }
    const std::string before_words = first ? "the model" : "the model plus the earlier findings";
    page->Figure(
        PanelGrid(panels, int(panels.size()), panels.size() == 1 ? 760 : 1100, 360,
                  f.component + " residual, before and after"),
        "Residual against " + Join(vars) + ": before (" + before_words + ") and " +
            (ok_after ? "after (plus " + Join(f.terms) + "), the kept terms refitted with them on this log (in-sample)"
                      : "after: not computed (" + err + ")") +
            "; lines: means of 12 bins of equal count.");
  }
}

void AddExperimentSection(const FindingsExtras& x, HtmlPage* page) {
  auto text = [](const nlohmann::json& j, const char* k) {
    if (!j.contains(k)) return std::string();
    if (j[k].is_number_float()) return Num(j[k].get<double>());
    return j[k].is_string() ? j[k].get<std::string>() : j[k].dump();
  };
  if (x.experiment_design.is_object()) {
    const nlohmann::json& e = x.experiment_design;
    page->Section("The experiment that separates the alternatives", "experiment");
    page->Paragraph(text(e, "note"));
    std::vector<std::vector<std::string>> rows;
    for (const char* k : {"chosen", "alternative", "designed", "predicted_separation_se", "this_log_separation_se", "target_se",
                          "backlash_deg", "rows", "setpoints_from_both_sides", "file"})
      if (e.contains(k)) rows.push_back({k, text(e, k)});
    page->Table({"field", "value"}, rows);
    const nlohmann::json& p = e.contains("predictions") ? e["predictions"] : nlohmann::json();
    if (p.is_object() && p.contains("x") && p["x"].is_array() && p.contains("shape") && p.contains("backlash") &&
        p["x"].size() == p["shape"].size() && p["x"].size() == p["backlash"].size() && !p["x"].empty()) {
      std::vector<double> row, shape, backlash, input;
      for (size_t r = 0; r < p["x"].size(); ++r) {
        row.push_back(static_cast<double>(r + 1));
        input.push_back(p["x"][r].get<double>());
        shape.push_back(p["shape"][r].get<double>());
        backlash.push_back(p["backlash"][r].get<double>());
      }
      Plot pl;
      pl.title = "The alternatives' predictions on the plan";
      pl.xlabel = WithUnit(text(p, "input"), "deg");
      pl.ylabel = "Fx beyond the model's family [N]";
      pl.zero_line = true;
      pl.key = "top right";
      Series a = Scatter(text(e, "chosen"), input, shape, kAfter), b = Scatter("backlash in " + text(p, "input"), input, backlash, kBefore);
      a.width = b.width = 0.8;
      pl.series = {a, b};
      page->Figure(SinglePlot(pl, 1100, 380),
                   "What each alternative predicts of the raw lateral force on every row of the designed plan (" +
                       std::to_string(row.size()) + " rows), against " + text(p, "input") +
                       ", at its size on the diagnosed log, beyond what the model's own terms can absorb: backlash "
                       "splits each setpoint by the side it was reached from, a change of shape does not.");
    }
  }
  if (x.resolutions.is_array() && !x.resolutions.empty()) {
    page->Section("Joint verdict", "verdict");
    std::vector<std::vector<std::string>> rows;
    for (const auto& r : x.resolutions)
      if (r.is_object()) rows.push_back({text(r, "input"), text(r, "verdict"), text(r, "text")});
    page->Table({"input", "verdict", "why"}, rows);
  }
}

}  // namespace flt::report
