#include "ident/report/flight_diagnosis_report.h"

#include <cstdio>

#include "ident/report/html.h"
#include "ident/report/plots.h"

namespace flt::report {
namespace {

const char* kAxis[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};

std::vector<double> ColOf(const Eigen::MatrixXd& m, int c) {
  std::vector<double> v(m.rows());
  for (int k = 0; k < m.rows(); ++k) v[k] = m(k, c);
  return v;
}

Series TraceLine(const std::string& title, const std::vector<double>& x, const std::vector<double>& y, const char* color, double w = 1.2) {
  Series s;
  s.title = title;
  s.kind = Series::kLines;
  s.x = x;
  s.y = y;
  s.color = color;
  s.width = w;
  return s;
}

}  // namespace

bool FlightDiagnosisReport(const diagnose::FlightDiagnosis& d, const diagnose::FlownAgain* again,
                           const std::string& log_path, const GnuplotOptions& opt, std::string* html, std::string* error,
                           const diagnose::FlightExperiment* experiment) {
  HtmlPage page("Flight diagnosis: " + log_path, std::to_string(d.before.n) + " control intervals; held-out: half the 1 s blocks (Thue-Morse order)");
  page.Section("Findings", "findings");
  if (d.findings.empty()) page.Paragraph("No finding: the flight shows nothing the plant lacks.");
  std::vector<std::vector<std::string>> rows;
  for (const auto& f : d.findings) {
    std::string keys;
    for (const auto& k : f.plant_keys) keys += (keys.empty() ? "" : ", ") + k;
    std::string alts;
    for (const auto& al : f.engine.alternatives) alts += (alts.empty() ? "" : ", ") + al.id;
    rows.push_back({f.axis, f.cause, f.law, Num(f.value) + " ± " + Num(f.se, 2) + " " + f.unit, keys,
                    f.engine.ambiguous ? "ambiguous with " + alts + ": " + f.experiment : "no"});
  }
  if (!rows.empty()) page.Table({"axis", "cause", "law", "size", "plant keys", "ambiguous"}, rows, {});
  if (!d.unexplained.empty()) {
    page.Section("Unexplained", "unexplained");
    page.Paragraph("A residual above the noise floor that no hypothesis explains with a held-out gain worth a finding: not forced onto a named cause.");
    rows.clear();
    for (const auto& u : d.unexplained) rows.push_back({u.axis, Num(u.rms), Num(u.noise_rms), u.note});
    page.Table({"axis", "held-out residual RMS", "noise floor", "what it is"}, rows, {1, 2});
  }
  if (d.before.segment_start.size() > 1) {
    std::string where;
    for (size_t g = 0; g < d.before.segment_start.size(); ++g)
      where += (g ? ", " : "") + std::string("flight ") + std::to_string(g + 1) + " from t = " + Num(d.before.t[d.before.segment_start[g]]) + " s";
    page.Paragraph("Diagnosed jointly: " + std::to_string(d.before.segment_start.size()) + " flights (" + log_path +
                   ") in one time line, " + where + "; one cause at one size explains all of them.");
  }
  if (experiment) {
    const diagnose::FlightExperiment& e = *experiment;
    page.Section("The experiment that separates " + e.chosen + " from " + e.alternative, "experiment");
    page.Paragraph(e.note);
    rows.clear();
    for (const auto& c : e.candidates)
      rows.push_back({c.name, c.summary, c.why_not.empty() ? Num(c.separation_se) : "", c.why_not.empty() ? "" : c.why_not});
    rows.push_back({"(the diagnosed flight)", "", Num(e.this_flight_se), ""});
    page.Table({"manoeuvre", "what it is", "predicted separation [SE]", "not a candidate because"}, rows, {2});
    if (e.designed && !e.t.empty()) {
      Plot p;
      p.title = std::string(kAxis[e.axis]) + " on " + e.name;
      p.xlabel = "t [s]";
      p.ylabel = std::string(kAxis[e.axis]) + (e.axis < 3 ? " [N]" : " [N m]");
      p.zero_line = true;
      p.key = "top right";
      p.series = {TraceLine(e.chosen, e.t, e.chosen_effect, kRed), TraceLine(e.alternative + " at its best size", e.t, e.alternative_effect, kBlue)};
      page.Figure(SinglePlot(p, 1100, 380), "What each alternative adds to the " + std::string(kAxis[e.axis]) +
                                                " residual on the designed manoeuvre, flown in the simulator: the gap between the "
                                                "lines is what the experiment measures.");
    }
  }
  page.Section("Held-out gain", "gain");
  rows.clear();
  for (int a = 0; a < 6; ++a)
    rows.push_back({kAxis[a], Num(d.heldout_rmse_before[a]), Num(d.heldout_rmse_after[a]), Num(d.sigma[a].sigma_mean),
                    Num(d.sigma[a].residual_mean), d.sigma[a].agrees ? "yes" : "NO"});
  page.Table({"axis", "replay residual RMS, nominal", "extended", "L1 sigma mean", "measured disturbance mean", "sigma agrees"}, rows,
             {1, 2, 3, 4});
  page.Paragraph("Short-horizon prediction (0.2 s) of the position on the held-out blocks, RMS: " +
                 Num(d.horizon_before_m * 1000) + " mm with the nominal plant, " + Num(d.horizon_after_m * 1000) +
                 " mm with the extended one.");
  page.Section("Residual wrench against time", "time");
  std::vector<Plot> panels;
  for (int a = 0; a < 6; ++a) {
    Plot p;
    p.title = kAxis[a];
    p.xlabel = "t [s]";
    p.ylabel = std::string(kAxis[a]) + (a < 3 ? " residual [N]" : " residual [N m]");
    p.zero_line = true;
    p.key = "";  // the caption names the colours; a key would cover the start of the traces
    p.series.push_back(TraceLine("nominal plant", d.before.t, ColOf(d.before.residual, a), kBlue));
    p.series.push_back(TraceLine("extended plant", d.after.t, ColOf(d.after.residual, a), kRed));
    p.series.push_back(TraceLine("L1 sigma", d.before.t, ColOf(d.before.sigma, a), kGreen, 1.0));
    panels.push_back(p);
  }
  char band[160];
  std::snprintf(band, sizeof band, " Both wrenches through the same zero-phase low-pass, -3 dB at %.3g Hz (0: none).", d.before.smooth_hz);
  page.Figure(PanelGrid(panels, 2, 1100, 280, ""),
              std::string("Measured minus predicted wrench per body axis: with the nominal plant (blue), with the extended "
                          "plant (red), and the logged L1 estimate (green).") + band);
  if (!d.findings.empty()) {
    // One finding per row, as wide as the page: the reader compares the before and after clouds.
    page.Section("Residual against the named variable", "evidence");
    for (const auto& f : d.findings) {
      Plot p;
      p.title = f.axis + ": " + f.param;
      p.xlabel = f.engine.evidence_variable;
      const bool force = !f.axis.empty() && f.axis[0] == 'F';
      p.ylabel = f.axis + (force ? " residual [N]" : " residual [N m]");
      p.zero_line = true;
      p.key = "top right";
      Series b, a;
      b.title = "nominal plant";
      b.x = f.engine.evidence_x;
      b.y = f.engine.evidence_before;
      b.color = kBlue;
      b.width = 0.6;
      a = b;
      a.title = "extended plant";
      a.y = f.engine.evidence_after;
      a.color = kRed;
      p.series = {b, a};
      page.Figure(SinglePlot(p, 1100, 420), f.axis + " residual against " + f.engine.evidence_variable + ", the variable of " +
                                                f.law + ", before and after the extension (fit rows).");
    }
  }
  if (again) {
    page.Section("Flown again", "again");
    rows.clear();
    for (const auto& [k, v] : again->measured)
      rows.push_back({k, Num(v), again->before.count(k) ? Num(again->before.at(k)) : "", again->after.count(k) ? Num(again->after.at(k)) : ""});
    rows.push_back({"position trace RMS vs measured [mm]", "0", Num(again->trace_rmse_before_mm), Num(again->trace_rmse_after_mm)});
    page.Paragraph("Scenario " + again->id.scenario + " with " + again->id.controller + ", seed " + std::to_string(again->id.seed) +
                   (again->id.short_run ? " (short variant)" : "") + ".");
    page.Table({"metric", "measured", "simulated, nominal plant", "simulated, extended plant"}, rows, {1, 2, 3});
    Plot z, x;
    z.title = "altitude";
    z.xlabel = x.xlabel = "t [s]";
    z.ylabel = "z [m]";
    x.title = "x";
    x.ylabel = "x [m]";
    z.series = {TraceLine("measured", again->t, again->z_measured, kInk, 1.6), TraceLine("nominal plant", again->t, again->z_before, kBlue),
                TraceLine("extended plant", again->t, again->z_after, kRed)};
    x.series = {TraceLine("measured", again->t, again->x_measured, kInk, 1.6), TraceLine("nominal plant", again->t, again->x_before, kBlue),
                TraceLine("extended plant", again->t, again->x_after, kRed)};
    page.BeginGrid(560);
    page.Figure(SinglePlot(z, 600, 400), "Measured against simulated altitude");
    page.Figure(SinglePlot(x, 600, 400), "Measured against simulated x");
    page.EndGrid();
  }
  if (!d.notes.empty()) {
    page.Section("Notes", "notes");
    for (const auto& n : d.notes) page.Note(n);
  }
  return page.Render(opt, html, error);
}

}  // namespace flt::report
