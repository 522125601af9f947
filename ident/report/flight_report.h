#pragma once
// The flight report (`float-sim report flight.csv -o flight.html`): one self-contained HTML
// page from a float-sim flight log (sim/flight/flight_sim.h lists the columns):
//   summary      duration, position RMSE, max |e_z|, z RMSE, attitude RMSE, max tilt,
//                allocator solve time mean/max, share of saturated steps
//   figures      top view of trajectory against reference; position and altitude error over
//                time; attitude (roll, pitch, yaw) against reference; actuator commands
//                against their limits; allocator solve time and status; sigma_hat (L1
//                estimate); requested (w_c) against achieved wrench; auxiliary channels
// Required columns: t, x, y, z. Every other group is optional: a figure whose columns the log
// lacks is left out and the report says so. Column names (any missing group is skipped):
//   t; x y z; x_ref y_ref z_ref; qw qx qy qz; qw_ref qx_ref qy_ref qz_ref; wx wy wz;
//   sigma_Fx..sigma_Tz; wd_*, wc_*, wa_* (achieved) over Fx Fy Fz Tx Ty Tz;
//   u_eta1..u_delta2 (commands), act_eta1..act_delta2 (positions); alloc_status, solve_us;
//   auxiliary: vbat, h_upper, h_lower, payload_kg, tether_N, drawer_m, hook_N.
#include <array>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "ident/report/gnuplot.h"
#include "runtime/io/csv_table.h"

namespace flt::report {

struct FlightReportOptions {
  GnuplotOptions gnuplot;
  std::string log_path;  // as given, for the title and provenance
  std::string log_sha256;
  // Actuator limits drawn with the commands (fraction / deg); NaN = not drawn.
  std::array<double, 6> u_min{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(),
                              std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  std::array<double, 6> u_max = u_min;
  std::string limits_source;  // e.g. "seen ranges of data/model.json"
};

struct FlightReportSummary {
  int figures = 0;
  std::map<std::string, double> metrics;  // pos_rmse_mm, max_abs_ez_mm, z_rmse_mm, att_rmse_deg, ...
  std::vector<std::string> notes;         // figures left out and why
};

// Column classifier for reading a flight log (every column numeric and optional).
ColumnSpec FlightColumnSpec(std::string_view name);

bool BuildFlightReport(const CsvTable& log, const FlightReportOptions& opt, std::string* html,
                       FlightReportSummary* summary, std::string* error);

}  // namespace flt::report
