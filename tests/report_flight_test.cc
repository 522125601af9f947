// The flight report: its metrics are right on a synthesized flight with known errors, a log
// without the required columns is refused by name, missing optional groups are reported and
// left out, and the page made by `float-sim report` renders in a browser with every figure
// drawn and nothing fetched.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "ident/report/flight_report.h"
#include "runtime/io/atomic_file.h"
#include "runtime/io/csv_table.h"
#include "tests/report_browser.h"
#include "tests/test_util.h"

namespace flt {
namespace {

const std::string kData = std::string(FLOAT_SOURCE_DIR) + "/data/";

// A 10 s flight at 100 Hz in the float-sim log layout (sim/flight/flight_sim.h): an 8-shape
// reference at 1 m altitude with yaw, flown with a constant 3 mm error in x, a 5 mm sine error
// in z (period 2 s) and a constant 2 deg roll offset from the reference attitude.
CsvTable SynthFlight() {
  CsvTable t;
  t.source = "synth.csv";
  const int n = 1001;
  auto col = [&](const std::string& name) -> std::vector<double>& {
    if (!t.has(name)) t.add_column(name, std::vector<double>(n, 0.0));
    return t.cols[t.find(name)];
  };
  for (int i = 0; i < n; ++i) t.line_of_row.push_back(i + 2);
  const double roll = 2.0 * M_PI / 180.0;
  for (int i = 0; i < n; ++i) {
    const double s = 0.01 * i;
    col("t")[i] = s;
    const double xr = std::sin(0.5 * s), yr = 0.5 * std::sin(1.0 * s), zr = 1.0, yaw = 0.3 * std::sin(0.5 * s);
    col("x_ref")[i] = xr;
    col("y_ref")[i] = yr;
    col("z_ref")[i] = zr;
    col("x")[i] = xr + 0.003;
    col("y")[i] = yr;
    col("z")[i] = zr + 0.005 * std::sin(M_PI * s);
    // q_ref = yaw about z; q = q_ref * (roll about x).
    const double cw = std::cos(yaw / 2), sw = std::sin(yaw / 2), cr = std::cos(roll / 2), sr = std::sin(roll / 2);
    col("qw_ref")[i] = cw;
    col("qx_ref")[i] = 0;
    col("qy_ref")[i] = 0;
    col("qz_ref")[i] = sw;
    col("qw")[i] = cw * cr;
    col("qx")[i] = cw * sr;
    col("qy")[i] = sw * sr;
    col("qz")[i] = sw * cr;
    const char* w[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
    for (int k = 0; k < 6; ++k) {
      const double v = (k == 2 ? 18.1 : 0.3) * (1 + 0.05 * std::sin(s + k));
      col(std::string("wc_") + w[k])[i] = v;
      col(std::string("wa_") + w[k])[i] = k == 0 && s > 6 && s < 7 ? 0.8 * v : v;  // saturated for a second
      col(std::string("sigma_") + w[k])[i] = (k == 2 ? -1.0 : 0.05) * (1 - std::exp(-s));
    }
    const char* u[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};
    for (int k = 0; k < 6; ++k) {
      col(std::string("u_") + u[k])[i] = k < 2 ? 0.5 + 0.02 * std::sin(s) : 20 * std::sin(0.7 * s + k);
      col(std::string("act_") + u[k])[i] = k < 2 ? 0.5 + 0.02 * std::sin(s - 0.05) : 20 * std::sin(0.7 * s + k - 0.05);
    }
    col("alloc_status")[i] = s > 6 && s < 7 ? 1 : 0;
    col("solve_us")[i] = i % 2 ? 300 : 100;
    col("vbat")[i] = 16.0 - 0.05 * s;
    col("h_lower")[i] = 0.8;
  }
  return t;
}

TEST(ReportFlight, MetricsOfAFlightWithKnownErrors) {
  const CsvTable log = SynthFlight();
  report::FlightReportOptions opt;
  std::string html, err;
  report::FlightReportSummary sum;
  ASSERT_TRUE(report::BuildFlightReport(log, opt, &html, &sum, &err)) << err;
  // e = (3 mm, 0, 5 sin(pi t) mm) over whole periods (10 s = 5 periods, 1001 samples: the
  // extra endpoint sample is 0, shifting the mean square by < 0.1 %).
  EXPECT_NEAR(sum.metrics["pos_rmse_mm"], std::sqrt(9 + 12.5), 0.01);
  EXPECT_NEAR(sum.metrics["z_rmse_mm"], 5 / std::sqrt(2.0), 0.01);
  EXPECT_NEAR(sum.metrics["max_abs_ez_mm"], 5.0, 1e-9);  // t = 0.5 s is a sample
  EXPECT_NEAR(sum.metrics["att_rmse_deg"], 2.0, 1e-6);   // the constant roll offset
  EXPECT_NEAR(sum.metrics["max_tilt_deg"], 2.0, 1e-6);   // the reference has yaw only
  EXPECT_NEAR(sum.metrics["solve_mean_ms"], 0.2, 1e-3);  // 100 and 300 us alternating
  EXPECT_NEAR(sum.metrics["solve_max_ms"], 0.3, 1e-12);
  EXPECT_NEAR(sum.metrics["alloc_not_ok_share"], 0.1, 0.002);  // 6 < t < 7 of 10 s
  EXPECT_EQ(sum.figures, 9);
  EXPECT_TRUE(sum.notes.empty() || sum.notes[0].find("limits") != std::string::npos);
}

// The runtime's log has no solve before arming and after disarming (empty cells, read as NaN):
// those cycles are not in the mean (a runtime log gave a NaN mean before).
TEST(ReportFlight, SolveTimeSkipsCyclesWithoutASolve) {
  CsvTable log = SynthFlight();
  std::vector<double>& solve = log.cols[log.find("solve_us")];
  for (size_t i = 0; i < 100; ++i) solve[i] = std::nan("");
  report::FlightReportOptions opt;
  std::string html, err;
  report::FlightReportSummary sum;
  ASSERT_TRUE(report::BuildFlightReport(log, opt, &html, &sum, &err)) << err;
  EXPECT_NEAR(sum.metrics["solve_mean_ms"], 0.2, 1e-3);  // still 100 and 300 us alternating
  EXPECT_NEAR(sum.metrics["solve_max_ms"], 0.3, 1e-12);
}

TEST(ReportFlight, RequiredColumnsAndMissingGroups) {
  CsvTable log = SynthFlight();
  // Without z: refused, naming the column.
  CsvTable noz = log;
  const int zc = noz.find("z");
  noz.names.erase(noz.names.begin() + zc);
  noz.cols.erase(noz.cols.begin() + zc);
  std::string html, err;
  EXPECT_FALSE(report::BuildFlightReport(noz, {}, &html, nullptr, &err));
  EXPECT_NE(err.find("'z'"), std::string::npos) << err;
  // Without sigma_*: the report is made, says so and leaves that figure out.
  CsvTable nosig;
  nosig.source = log.source;
  nosig.line_of_row = log.line_of_row;
  for (size_t c = 0; c < log.names.size(); ++c)
    if (log.names[c].rfind("sigma_", 0) != 0) nosig.add_column(log.names[c], log.cols[c]);
  report::FlightReportSummary sum;
  ASSERT_TRUE(report::BuildFlightReport(nosig, {}, &html, &sum, &err)) << err;
  EXPECT_EQ(sum.figures, 8);
  bool said = false;
  for (const auto& n : sum.notes) said |= n.find("sigma") != std::string::npos;
  EXPECT_TRUE(said);
  EXPECT_NE(html.find("no sigma_* columns"), std::string::npos);
}

// `float-sim report` on the synthesized log (limits from the shipped model), rendered in
// headless Chromium: every figure present and drawn, no errors, nothing fetched. Screenshot:
// <build>/test-artifacts/flight-report.png.
TEST(ReportFlight, CommandLineReportRendersInABrowser) {
  if (!test::FileExists(test::kChromium))
    GTEST_SKIP() << "chromium not installed (Debian package chromium; scripts/setup.sh installs it)";
  if (!test::FileExists(std::string(FLOAT_BIN_DIR) + "/float-sim"))
    GTEST_SKIP() << "float-sim is not built in this tree (cli/float-sim/ absent)";
  test::TempDir tmp;
  std::string err;
  ASSERT_TRUE(WriteFileAtomically(tmp.file("flight.csv"), FormatCsv(SynthFlight(), {"synthesized flight"}), &err))
      << err;
  const std::string out = tmp.file("flight.html");
  const auto r = test::RunTool(
      "float-sim", "report '" + tmp.file("flight.csv") + "' -o '" + out + "' --model '" + kData + "model.json'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("(9 figures"), std::string::npos) << r.out;
  const std::string html = test::ReadFile(out);
  EXPECT_NE(html.find("allocator defaults for"), std::string::npos) << "actuator limits drawn from the model";
  const std::string png = test::ArtifactDir() + "/flight-report.png";
  test::WriteFile(test::ArtifactDir() + "/flight-report.html", html);  // kept beside the screenshot
  const auto b = test::RenderInChromium(out, png, 1300, 2400);
  ASSERT_TRUE(b.ran) << b.why;
  test::ExpectDrawnSelfContainedReadable(b, png, 9);
  // A missing log column that the report needs is an error of the command, with no output.
  test::WriteFile(tmp.file("bad.csv"), "t,x,y\n0,0,0\n0.01,0,0\n");
  const auto bad = test::RunTool("float-sim", "report '" + tmp.file("bad.csv") + "' -o '" + tmp.file("bad.html") + "'");
  EXPECT_EQ(bad.status, 1) << bad.out;
  EXPECT_NE(bad.out.find("'z'"), std::string::npos) << bad.out;
  EXPECT_FALSE(test::FileExists(tmp.file("bad.html")));
}

}  // namespace
}  // namespace flt
