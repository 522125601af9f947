#include "ident/report/flight_report.h"

#include <chrono>
#include <cmath>
#include <ctime>

#include "ident/report/html.h"
#include "ident/report/plots.h"

namespace flt::report {

namespace {

// A panel over the flight's time span.
Plot TimePlot(const std::vector<double>& t, const std::string& ylabel) {
  Plot p;
  p.xlabel = "t [s]";
  p.xmin = t.front();
  p.xmax = t.back();
  p.ylabel = ylabel;
  return p;
}

const char* kW[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
const char* kU[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};

std::string UtcNow() {
  std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return b;
}

struct Log {
  const CsvTable& t;
  const std::vector<double>* col(const std::string& n) const { return t.has(n) ? &t.col(n) : nullptr; }
  bool has_all(std::initializer_list<std::string> names) const {
    for (const auto& n : names)
      if (!t.has(n)) return false;
    return true;
  }
};

Series Line(const std::string& title, const std::vector<double>& x, const std::vector<double>& y, const char* color,
            int dash = 0, double width = 1.6) {
  Series s;
  s.kind = Series::kLines;
  s.title = title;
  s.x = x;
  s.y = y;
  s.color = color;
  s.dash = dash;
  s.width = width;
  return s;
}

std::vector<double> Scaled(const std::vector<double>& v, double k) {
  std::vector<double> r(v);
  for (double& x : r) x *= k;
  return r;
}

// Roll, pitch, yaw (ZYX Euler, deg) of unit quaternions.
void Euler(const std::vector<double>& w, const std::vector<double>& x, const std::vector<double>& y,
           const std::vector<double>& z, std::array<std::vector<double>, 3>* rpy) {
  for (auto& v : *rpy) v.resize(w.size());
  const double d = 180.0 / M_PI;
  for (size_t i = 0; i < w.size(); ++i) {
    (*rpy)[0][i] = d * std::atan2(2 * (w[i] * x[i] + y[i] * z[i]), 1 - 2 * (x[i] * x[i] + y[i] * y[i]));
    (*rpy)[1][i] = d * std::asin(std::clamp(2 * (w[i] * y[i] - z[i] * x[i]), -1.0, 1.0));
    (*rpy)[2][i] = d * std::atan2(2 * (w[i] * z[i] + x[i] * y[i]), 1 - 2 * (y[i] * y[i] + z[i] * z[i]));
  }
}

double Rms(const std::vector<double>& v) {
  double s = 0;
  size_t n = 0;
  for (double x : v)
    if (std::isfinite(x)) {
      s += x * x;
      ++n;
    }
  return n ? std::sqrt(s / double(n)) : NAN;
}

double MaxAbs(const std::vector<double>& v) {
  double m = NAN;
  for (double x : v)
    if (std::isfinite(x)) m = std::isnan(m) ? std::abs(x) : std::max(m, std::abs(x));
  return m;
}

}  // namespace

ColumnSpec FlightColumnSpec(std::string_view) {
  ColumnSpec s;
  s.kind = ColumnSpec::kAuxiliary;
  return s;
}

bool BuildFlightReport(const CsvTable& table, const FlightReportOptions& opt, std::string* html,
                       FlightReportSummary* summary, std::string* error) {
  FlightReportSummary local;
  FlightReportSummary& sum = summary ? *summary : local;
  sum = FlightReportSummary{};
  const Log log{table};
  for (const char* c : {"t", "x", "y", "z"})
    if (!table.has(c)) {
      *error = table.source + ": missing required column '" + c +
               "' (a float-sim flight log has t, x, y, z and more; see float-sim run --log)";
      return false;
    }
  if (table.rows() < 2) {
    *error = table.source + ": a flight log needs at least two rows";
    return false;
  }
  const auto& t = table.col("t");
  const auto& x = table.col("x");
  const auto& y = table.col("y");
  const auto& z = table.col("z");
  const size_t n = table.rows();
  const bool has_ref = log.has_all({"x_ref", "y_ref", "z_ref"});
  const bool has_q = log.has_all({"qw", "qx", "qy", "qz"});
  const bool has_qref = log.has_all({"qw_ref", "qx_ref", "qy_ref", "qz_ref"});

  // Metrics.
  std::array<std::vector<double>, 3> e;  // position error, mm
  if (has_ref) {
    const std::vector<double>* ref[3] = {log.col("x_ref"), log.col("y_ref"), log.col("z_ref")};
    const std::vector<double>* pos[3] = {&x, &y, &z};
    for (int k = 0; k < 3; ++k) {
      e[k].resize(n);
      for (size_t i = 0; i < n; ++i) e[k][i] = 1000.0 * ((*pos[k])[i] - (*ref[k])[i]);
    }
    std::vector<double> norm(n);
    for (size_t i = 0; i < n; ++i) norm[i] = std::sqrt(e[0][i] * e[0][i] + e[1][i] * e[1][i] + e[2][i] * e[2][i]);
    sum.metrics["pos_rmse_mm"] = Rms(norm);
    sum.metrics["z_rmse_mm"] = Rms(e[2]);
    sum.metrics["max_abs_ez_mm"] = MaxAbs(e[2]);
  } else {
    sum.notes.push_back("no reference columns (x_ref, y_ref, z_ref): tracking errors are not shown");
  }
  std::array<std::vector<double>, 3> rpy, rpy_ref;
  std::vector<double> att_err, tilt;
  if (has_q) {
    Euler(table.col("qw"), table.col("qx"), table.col("qy"), table.col("qz"), &rpy);
    tilt.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const double qx = table.col("qx")[i], qy = table.col("qy")[i];
      tilt[i] = 180.0 / M_PI * std::acos(std::clamp(1 - 2 * (qx * qx + qy * qy), -1.0, 1.0));
    }
    sum.metrics["max_tilt_deg"] = MaxAbs(tilt);
    if (has_qref) {
      Euler(table.col("qw_ref"), table.col("qx_ref"), table.col("qy_ref"), table.col("qz_ref"), &rpy_ref);
      att_err.resize(n);
      for (size_t i = 0; i < n; ++i) {
        // Rotation angle of q_ref^-1 * q: 2 acos(|<q_ref, q>|).
        double dot = 0;
        for (const char* c : {"w", "x", "y", "z"})
          dot += table.col(std::string("q") + c)[i] * table.col(std::string("q") + c + "_ref")[i];
        att_err[i] = 2 * 180.0 / M_PI * std::acos(std::min(1.0, std::abs(dot)));
      }
      sum.metrics["att_rmse_deg"] = Rms(att_err);
    }
  } else {
    sum.notes.push_back("no attitude quaternion (qw, qx, qy, qz): attitude is not shown");
  }
  const std::vector<double>* solve = log.col("solve_us");
  if (solve) {
    // Cycles without a solve (the runtime's log leaves the cell empty before arming and after
    // disarming) are not part of the mean.
    double s = 0, mx = 0;
    size_t solved = 0;
    for (double v : *solve) {
      if (!std::isfinite(v)) continue;
      s += v;
      mx = std::max(mx, v);
      ++solved;
    }
    sum.metrics["solve_mean_ms"] = solved ? s / double(solved) / 1000.0 : std::nan("");
    sum.metrics["solve_max_ms"] = mx / 1000.0;
  }
  const std::vector<double>* status = log.col("alloc_status");
  if (status) {
    size_t bad = 0;
    for (double v : *status) bad += v != 0;
    sum.metrics["alloc_not_ok_share"] = double(bad) / double(n);
  }
  sum.metrics["duration_s"] = t.back() - t.front();

  HtmlPage page("Flight report: " + (opt.log_path.empty() ? table.source : opt.log_path),
                std::to_string(n) + " control steps over " + Fixed(t.back() - t.front(), 2) + " s · generated " +
                    UtcNow() + " by float-sim " FLOAT_VERSION);
  page.Section("Summary", "summary");
  std::vector<std::vector<std::string>> rows;
  auto metric = [&](const char* key, const std::string& label, int decimals) {
    if (sum.metrics.count(key)) rows.push_back({label, Fixed(sum.metrics[key], decimals)});
  };
  metric("duration_s", "duration [s]", 2);
  metric("pos_rmse_mm", "position RMSE [mm]", 1);
  metric("z_rmse_mm", "z RMSE [mm]", 1);
  metric("max_abs_ez_mm", "max |e_z| [mm]", 1);
  metric("att_rmse_deg", "attitude RMSE [deg]", 2);
  metric("max_tilt_deg", "max tilt (roll/pitch) [deg]", 2);
  metric("solve_mean_ms", "allocator solve time, mean [ms]", 3);
  metric("solve_max_ms", "allocator solve time, max [ms]", 3);
  if (sum.metrics.count("alloc_not_ok_share"))
    rows.push_back(
        {"steps where the allocator reported other than ok", Fixed(100 * sum.metrics["alloc_not_ok_share"], 1) + " %"});
  page.Table({"metric", "value"}, rows, {1});
  page.Paragraph(
      "Over the whole log (float-sim's own metrics may use an evaluation window of the scenario). Errors are "
      "the logged (true) state against the reference; attitude error is the rotation angle between the "
      "attitude and its reference. One row is one control step.");

  page.Section("Trajectory", "trajectory");
  page.BeginGrid(460);
  {
    Plot p;
    p.title = "Top view";
    p.xlabel = "x [m]";
    p.ylabel = "y [m]";
    p.square = true;
    p.key = "top right";
    if (has_ref) p.series.push_back(Line("reference", table.col("x_ref"), table.col("y_ref"), kGrey, 2, 1.4));
    p.series.push_back(Line("flown", x, y, kBlue, 0, 1.8));
    page.Figure(SinglePlot(p, 520, 480), "Top view of the flown trajectory against the reference.");
  }
  {
    Plot p = TimePlot(t, "z [m]");
    p.title = "Altitude";
    p.key = "bottom right";
    if (has_ref) p.series.push_back(Line("reference", t, table.col("z_ref"), kGrey, 2, 1.4));
    p.series.push_back(Line("flown", t, z, kBlue, 0, 1.8));
    page.Figure(SinglePlot(p, 620, 480), "Altitude against its reference.");
  }
  page.EndGrid();
  if (has_ref) {
    Plot p = TimePlot(t, "error [mm]");
    p.title = "Position error";
    p.min_yspan = 1;
    p.key = "top right";
    p.zero_line = true;
    const char* names[3] = {"e_x", "e_y", "e_z"};
    for (int k = 0; k < 3; ++k) p.series.push_back(Line(names[k], t, e[k], kPalette[k], 0, k == 2 ? 2.2 : 1.4));
    page.Figure(SinglePlot(p, 1100, 380),
                "Position error (flown minus reference) per axis; e_z is the altitude error.");
  }

  if (has_q) {
    page.Section("Attitude", "attitude");
    std::vector<Plot> panels;
    const char* names[3] = {"roll", "pitch", "yaw"};
    for (int k = 0; k < 3; ++k) {
      Plot p = TimePlot(t, std::string(names[k]) + " [deg]");
      p.min_yspan = 1;
      p.key = "top right";
      if (has_qref) p.series.push_back(Line("reference", t, rpy_ref[k], kGrey, 2, 1.4));
      p.series.push_back(Line("flown", t, rpy[k], kPalette[k], 0, 1.6));
      panels.push_back(p);
    }
    if (!att_err.empty()) {
      Plot p = TimePlot(t, "attitude error [deg]");
      p.min_yspan = 0.5;
      p.key = "";
      p.series.push_back(Line("", t, att_err, kInk, 0, 1.4));
      panels.push_back(p);
    }
    page.Figure(PanelGrid(panels, 2, 1100, 300, "Attitude (ZYX Euler angles)"),
                "Roll, pitch and yaw against the reference attitude, and the attitude error angle.");
  }

  // Actuators.
  bool any_u = false;
  for (const char* u : kU) any_u |= table.has(std::string("u_") + u);
  if (any_u) {
    page.Section("Actuators", "actuators");
    std::vector<Plot> panels;
    for (int k = 0; k < 6; ++k) {
      const std::string c = std::string("u_") + kU[k];
      if (!table.has(c)) continue;
      Plot p = TimePlot(t, std::string(kU[k]) + (k < 2 ? " [fraction]" : " [deg]"));
      p.key = "top right";
      p.series.push_back(Line("command", t, table.col(c), kPalette[k % 6], 0, 1.4));
      const std::string a = std::string("act_") + kU[k];
      if (table.has(a)) p.series.push_back(Line("actuator", t, table.col(a), kInk, 2, 1.0));
      for (const double lim : {opt.u_min[k], opt.u_max[k]})
        if (std::isfinite(lim))
          p.series.push_back(
              Line(lim == opt.u_min[k] ? "limits" : "", {t.front(), t.back()}, {lim, lim}, "#cf222e", 3, 1.6));
      panels.push_back(p);
    }
    page.Figure(PanelGrid(panels, 2, 1100, 280, "Actuator commands against their limits"),
                "Commands (solid), actuator positions (dashed) and the allocator's limits (red" +
                    (opt.limits_source.empty() ? std::string(")") : ": " + opt.limits_source + ")") + ".");
    if (opt.limits_source.empty() && !std::isfinite(opt.u_min[0]))
      sum.notes.push_back("actuator limits unknown (no model given): not drawn");
  } else {
    sum.notes.push_back("no actuator command columns (u_eta1 ... u_delta2): actuators are not shown");
  }

  // Allocator.
  if (solve || status) {
    page.Section("Allocator", "allocator");
    std::vector<Plot> panels;
    if (solve) {
      Plot p = TimePlot(t, "solve time [ms]");
      p.key = "top right";
      p.ymin = 0;
      Series pts = Line("solve time", t, Scaled(*solve, 1e-3), kBlue, 0, 0.3);
      pts.kind = Series::kPoints;  // one point per step: noisy data reads better than a line
      p.series.push_back(pts);
      p.labels.push_back("mean " + Fixed(sum.metrics["solve_mean_ms"], 3) + " ms, max " +
                         Fixed(sum.metrics["solve_max_ms"], 3) + " ms");
      p.key = "";
      panels.push_back(p);
    }
    if (status) {
      Plot p = TimePlot(t, "status code");
      p.key = "";
      p.ymin = -0.5;
      p.ymax = 5.5;
      p.max_ytics = 5;
      Series s = Line("", t, *status, kRed, 0, 1.4);
      s.kind = Series::kSteps;
      p.series.push_back(s);
      p.labels.push_back("0 ok, 1 saturated, 2 invalid command, 3 missing aux, 4 deadline");
      panels.push_back(p);
    }
    page.Figure(PanelGrid(panels, 2, 1100, 300, ""),
                "Allocator solve time (wall clock) per control step, and its status code.");
  } else {
    sum.notes.push_back("no allocator columns (solve_us, alloc_status): allocator is not shown");
  }

  // L1 estimate and wrench.
  if (log.has_all({"sigma_Fx", "sigma_Fy", "sigma_Fz", "sigma_Tx", "sigma_Ty", "sigma_Tz"})) {
    page.Section("L1 disturbance estimate", "sigma");
    Plot f = TimePlot(t, "sigma_hat force [N]"), q = TimePlot(t, "sigma_hat torque [N*m]");
    f.key = q.key = "top right";
    f.zero_line = q.zero_line = true;
    for (int k = 0; k < 6; ++k)
      (k < 3 ? f : q)
          .series.push_back(Line(kW[k], t, table.col(std::string("sigma_") + kW[k]), kPalette[k % 3], 0, 1.5));
    page.Figure(PanelGrid({f, q}, 2, 1100, 320, "sigma_hat, the L1 estimate of the lumped disturbance"),
                "The L1 adaptive law's disturbance estimate sigma_hat, body frame (force and torque).");
  } else {
    sum.notes.push_back("no sigma_* columns: the L1 estimate is not shown");
  }
  {
    const char* req = table.has("wc_Fx") ? "wc_" : (table.has("wd_Fx") ? "wd_" : nullptr);
    if (req && table.has("wa_Fx")) {
      page.Section("Requested against achieved wrench", "wrench");
      std::vector<Plot> panels;
      for (int k = 0; k < 6; ++k) {
        const std::string rc = std::string(req) + kW[k], ac = std::string("wa_") + kW[k];
        if (!table.has(rc) || !table.has(ac)) continue;
        Plot p = TimePlot(t, std::string(kW[k]) + (k < 3 ? " [N]" : " [N*m]"));
        p.key = "top right";
        p.series.push_back(
            Line(std::string(req) == "wc_" ? "requested w_c" : "requested w_d", t, table.col(rc), kGrey, 0, 2.2));
        p.series.push_back(Line("achieved", t, table.col(ac), kPalette[k % 6], 0, 1.2));
        panels.push_back(p);
      }
      page.Figure(PanelGrid(panels, 3, 1100, 260, ""),
                  "The wrench the controller requested (after L1 compensation) against the one the allocator achieved; "
                  "a gap is saturation.");
    }
  }
  {
    std::vector<Plot> panels;
    for (const char* c : {"vbat", "h_upper", "h_lower", "payload_kg", "tether_N", "drawer_m", "hook_N"}) {
      if (!table.has(c)) continue;
      Plot p = TimePlot(t, c);
      p.key = "";
      p.series.push_back(Line("", t, table.col(c), kPurple, 0, 1.5));
      panels.push_back(p);
    }
    if (!panels.empty()) {
      page.Section("Auxiliary channels", "aux");
      page.Figure(PanelGrid(panels, 3, 1100, 250, ""),
                  "Auxiliary channels of the log (battery voltage, rotor heights above the surface below, payload, "
                  "attachments).");
    }
  }
  if (!sum.notes.empty()) {
    page.Section("Not shown", "notes");
    for (const auto& nt : sum.notes) page.Paragraph(nt);
  }
  page.Section("Provenance", "provenance");
  page.Table({"item", "value"}, {{"flight log", (opt.log_path.empty() ? table.source : opt.log_path) +
                                                    (opt.log_sha256.empty() ? "" : "  sha256 " + opt.log_sha256)},
                                 {"columns", std::to_string(table.names.size())},
                                 {"generated", UtcNow() + " by float-sim " FLOAT_VERSION},
                                 {"plotting engine", GnuplotVersion(opt.gnuplot)}});
  sum.figures = page.num_figures();
  return page.Render(opt.gnuplot, html, error);
}

}  // namespace flt::report
