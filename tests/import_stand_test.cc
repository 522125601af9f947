// Thrust-stand import: the export quirks, unit conversion, a lossless round trip of every real
// export in ../shared/realdata, and the single-rotor thrust model fitted to each.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "ident/diagnose/roles.h"
#include "ident/import/stand_import.h"
#include "ident/io/bench_log.h"
#include "runtime/model/model_file.h"
#include "tests/test_util.h"

namespace flt {
namespace {

const char* kBom = "\xEF\xBB\xBF";

TEST(ImportStand, ReadsTheRcbenchmarkQuirks) {
  const std::string text = std::string(kBom) +
                           "Time (s),ESC signal (\xC2\xB5s),Servo 1 (\xC2\xB5s),Thrust (gf),Voltage (V),App message,\r\n"
                           "0,1000,,10,12.5,,\r\n"
                           "1.5,1500,,200,12.1,\"hold, then ramp\",\r\n"
                           "3,2000,,500,11.8,,\r\n";
  StandTable t;
  std::string err;
  ASSERT_TRUE(ParseStandTable(text, "e.csv", &t, &err)) << err;
  EXPECT_TRUE(t.had_bom);
  EXPECT_TRUE(t.had_crlf);
  EXPECT_TRUE(t.trailing_separator);
  ASSERT_EQ(t.columns.size(), 6u);
  EXPECT_EQ(t.columns[1].name, "ESC signal");
  EXPECT_EQ(t.columns[1].unit, "us");
  EXPECT_EQ(t.columns[2].kind, StandColumn::kEmpty);
  EXPECT_EQ(t.columns[5].kind, StandColumn::kText);
  EXPECT_EQ(t.columns[5].first_text_line, 3);

  ImportResult r;
  ASSERT_TRUE(ImportStandExport(text, "e.csv", {}, &r, &err)) << err;
  EXPECT_EQ(r.format, "rcbenchmark");
  EXPECT_EQ(r.log.names, (std::vector<std::string>{"t", "eta1", "Fz", "voltage_v"}));
  EXPECT_EQ(r.log.col("eta1"), (std::vector<double>{0.0, 0.5, 1.0}));
  // 1 gf = 9.80665e-3 N exactly (standard gravity).
  EXPECT_DOUBLE_EQ(r.log.col("Fz")[1], 200 * 9.80665e-3);
  std::string all;
  for (const auto& c : r.comments) all += c + "\n";
  EXPECT_NE(all.find("voltage_v V"), std::string::npos) << all;
  EXPECT_NE(all.find("'Servo 1 (\xC2\xB5s)' (empty)"), std::string::npos) << all;
  EXPECT_NE(all.find("'App message' (text)"), std::string::npos) << all;
  // Roles travel with the log (DESIGN.md "Channel roles"): time and voltage are conditions,
  // and the voltage is the runtime's vbat.
  EXPECT_NE(all.find("roles: t=condition, voltage_v=condition"), std::string::npos) << all;
  EXPECT_NE(all.find("runtime: voltage_v=vbat"), std::string::npos) << all;
  // The canonical reader accepts the result.
  CsvTable back;
  ASSERT_TRUE(ParseBenchLog(FormatCsv(r.log, r.comments), "out.csv", &back, &err)) << err;
}

TEST(ImportStand, WritesTheRolesOfTheColumnsItConverts) {
  const std::string text =
      "Time (s),ESC signal (\xC2\xB5s),Thrust (gf),Voltage (V),Current (A),Motor Electrical Speed (RPM),"
      "Electrical Power (W),Overall Efficiency (gf/W),Mystery (u)\n"
      "0,1100,50,11.1,1.0,5000,11.1,4.5,3\n1,1500,200,11.0,5.0,12000,55,3.6,4\n";
  ImportResult r;
  std::string err;
  ASSERT_TRUE(ImportStandExport(text, "r.csv", {}, &r, &err)) << err;
  // Read from the written text, as `float-ident diagnose` does.
  const std::string csv = FormatCsv(r.log, r.comments);
  CsvTable back;
  ASSERT_TRUE(ParseBenchLog(csv, "out.csv", &back, &err)) << err;
  diagnose::ChannelRoles roles;
  ASSERT_TRUE(diagnose::ParseRoleComments(csv, "out.csv", &roles, &err)) << err;
  EXPECT_EQ(roles.of("t"), diagnose::Role::kCondition);
  EXPECT_EQ(roles.of("voltage_v"), diagnose::Role::kCondition);
  for (const char* c : {"current_a", "motor_electrical_speed_rpm", "electrical_power_w", "overall_efficiency_gf_w"})
    EXPECT_EQ(roles.of(c), diagnose::Role::kResponse) << c;
  EXPECT_EQ(roles.of("mystery_u"), diagnose::Role::kUndeclared);  // diagnose tests it from the data
  EXPECT_EQ(roles.runtime_name.at("voltage_v"), "vbat");
}

TEST(ImportStand, ConvertsUnitsAndMapsSumsAndPwmRanges) {
  const std::string text = "RPM;T(kgf);Q(N\xC2\xB7mm);T2 (lbf);x\n1000;1,5;200;1;7\n2000;3;400;2;8\n";
  ImportOptions o;
  o.maps = {"RPM=eta1", "T+T2=Fz", "Q=Tz"};
  o.rpm_full = 4000;
  ImportResult r;
  std::string err;
  ASSERT_TRUE(ImportStandExport(text, "s.csv", o, &r, &err)) << err;
  EXPECT_EQ(r.format, "generic");
  EXPECT_DOUBLE_EQ(r.log.col("eta1")[0], 0.25);
  EXPECT_DOUBLE_EQ(r.log.col("Fz")[0], 1.5 * 9.80665 + 4.4482216152605);  // decimal comma in a ';' file
  EXPECT_DOUBLE_EQ(r.log.col("Tz")[1], 0.4);
  EXPECT_TRUE(r.log.has("x"));
  // Configurable PWM range: 1100..1900 us -> 0..1.
  const std::string pwm = "ESC signal (us),Thrust (N)\n1100,1\n1500,2\n1900,3\n";
  ImportOptions p;
  p.pwm_min_us = 1100;
  p.pwm_max_us = 1900;
  ASSERT_TRUE(ImportStandExport(pwm, "p.csv", p, &r, &err)) << err;
  EXPECT_EQ(r.log.col("eta1"), (std::vector<double>{0.0, 0.5, 1.0}));
  // Errors a user can act on.
  ImportOptions bad;
  bad.maps = {"RPM=eta1", "T=Fz"};
  EXPECT_FALSE(ImportStandExport(text, "s.csv", bad, &r, &err));
  EXPECT_NE(err.find("--rpm-full"), std::string::npos) << err;
  bad.maps = {"nosuch=eta1"};
  EXPECT_FALSE(ImportStandExport(text, "s.csv", bad, &r, &err));
  EXPECT_NE(err.find("no column matches 'nosuch'"), std::string::npos) << err;
  bad.maps = {"x=eta1"};
  EXPECT_FALSE(ImportStandExport(text, "s.csv", bad, &r, &err));
  EXPECT_NE(err.find("measured force or torque"), std::string::npos) << err;
  EXPECT_FALSE(ImportStandExport("a,b\n1,2\n3\n", "short.csv", {}, &r, &err));
  EXPECT_NE(err.find("short.csv:3"), std::string::npos) << err;
  double f;
  EXPECT_FALSE(UnitFactor("Fz", "furlong", &f));
  // A throttle outside 0..1 names the source line and the option to fix.
  ImportOptions slow;
  slow.maps = {"RPM=eta1", "T=Fz"};
  slow.rpm_full = 1500;
  EXPECT_FALSE(ImportStandExport(text, "s.csv", slow, &r, &err));
  EXPECT_NE(err.find("s.csv:3: eta1 = 1.33333 is outside [0, 1]"), std::string::npos) << err;
  EXPECT_NE(err.find("--rpm-full"), std::string::npos) << err;
}

// Every real export, each value checked against the source cell after the stated conversion.
struct RealFile {
  std::string path;
  std::vector<std::string> maps;
  double rpm_full = 0;
};

std::vector<RealFile> RealFiles(const std::string& shared) {
  std::vector<RealFile> v;
  const std::string rc = shared + "/realdata/rcbenchmark-1520";
  if (std::filesystem::exists(rc))
    for (const auto& e : std::filesystem::directory_iterator(rc))
      if (e.path().extension() == ".csv") v.push_back({e.path().string(), {}, 0});
  std::sort(v.begin(), v.end(), [](const RealFile& a, const RealFile& b) { return a.path < b.path; });
  const std::string co = shared + "/realdata/coaxial-tmotor28";
  // Rotor speed as the throttle variable, 3500 RPM = 1 (above the fastest row, 3125 RPM).
  v.push_back({co + "/tmotor28_data.csv", {"RPM=eta1", "T(N)=Fz", "Q(Nm)=Tz"}, 3500});
  // B is the upper rotor (eta1), A the lower (eta2); the bench measures the pair's sum, and the
  // counter-rotating torques cancel: Tz = Q_B - Q_A.
  v.push_back({co + "/tmotor28_coaxial_data.csv", {"RPM_B=eta1", "RPM=eta2", "T_A+T_B=Fz", "Q_B-Q_A=Tz"}, 3500});
  return v;
}

TEST(ImportStand, RoundTripsEveryRealExportLosslessly) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no real thrust-stand exports to import";
  const auto files = RealFiles(shared);
  ASSERT_GE(files.size(), 34u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.path);
    const std::string text = test::ReadFile(f.path);
    ImportOptions o;
    o.maps = f.maps;
    o.rpm_full = f.rpm_full;
    ImportResult r;
    std::string err;
    ASSERT_TRUE(ImportStandExport(text, f.path, o, &r, &err)) << err;
    CsvTable back;
    ASSERT_TRUE(ParseBenchLog(FormatCsv(r.log, r.comments), "out.csv", &back, &err)) << err;
    StandTable src;
    ASSERT_TRUE(ParseStandTable(text, f.path, &src, &err)) << err;
    ASSERT_EQ(back.rows(), src.rows());
    auto col = [&](const std::string& name) -> const std::vector<double>& {
      for (const auto& c : src.columns)
        if (c.name == name || c.header == name) return c.values;
      ADD_FAILURE() << "no source column " << name;
      static std::vector<double> none;
      return none;
    };
    size_t kept = 0, numeric = 0;
    for (const auto& c : src.columns) {
      if (c.kind != StandColumn::kNumeric) continue;
      ++numeric;
      const std::string aux = SanitizeName(c.name) + (c.unit.empty() ? "" : "_" + SanitizeName(c.unit));
      if (!back.has(aux)) continue;
      ++kept;  // auxiliary channels travel unchanged (shortest round-trip formatting)
      for (size_t i = 0; i < src.rows(); ++i) EXPECT_EQ(back.col(aux)[i], c.values[i]) << aux << " row " << i;
    }
    for (size_t i = 0; i < src.rows(); ++i) {
      const double tol = 1e-12;  // the conversions are a multiply and an add
      if (r.format == "rcbenchmark") {
        EXPECT_NEAR(back.col("eta1")[i], (col("ESC signal")[i] - 1000) / 1000, tol);
        EXPECT_NEAR(back.col("Fz")[i], col("Thrust")[i] * 9.80665e-3, tol);
        EXPECT_EQ(back.col("t")[i], col("Time")[i]);
      } else if (f.maps.size() == 3) {
        EXPECT_NEAR(back.col("eta1")[i], col("RPM")[i] / 3500, tol);
        EXPECT_EQ(back.col("Fz")[i], col("T(N)")[i]);  // not "T(gf)"
      } else {
        EXPECT_NEAR(back.col("Fz")[i], col("T_A")[i] + col("T_B")[i], tol);
        EXPECT_NEAR(back.col("Tz")[i], col("Q_B")[i] - col("Q_A")[i], tol);
      }
    }
    // Every numeric column is either mapped or kept.
    size_t mapped_cols = 0;
    for (const auto& m : f.maps) mapped_cols += 1 + std::count(m.begin(), m.end(), '+') + std::count(m.begin(), m.end(), '-');
    if (r.format == "rcbenchmark") mapped_cols = 3;
    EXPECT_EQ(kept + mapped_cols, numeric);
  }
}

TEST(ImportStand, FitsTheSingleRotorThrustModelOfEveryRealExport) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no real thrust-stand exports to fit";
  test::TempDir d;
  for (const auto& f : RealFiles(shared)) {
    SCOPED_TRACE(f.path);
    std::string args = std::string(f.maps.empty() ? "rcbenchmark " : "generic ") + "'" + f.path + "' -o " + d.file("b.csv");
    for (const auto& m : f.maps) args += " --map '" + m + "'";
    if (f.rpm_full > 0) args += " --rpm-full " + std::to_string(f.rpm_full);
    auto r = test::RunTool("float-ident", "import " + args);
    ASSERT_EQ(r.status, 0) << r.out;
    r = test::RunTool("float-ident", "fit " + d.file("b.csv") + " -o " + d.file("m.json"));
    ASSERT_EQ(r.status, 0) << r.out;
    ModelFile m;
    std::string err;
    ASSERT_TRUE(LoadModelFile(d.file("m.json"), &m, &err)) << err;
    ASSERT_TRUE(m.components.count("Fz"));
    const auto& fz = m.components.at("Fz");
    std::string terms;
    for (const auto& t : fz.terms) terms += " " + FormatMonomial(t.monomial, m.variable_names());
    std::printf("%-28s Fz: R^2 %.4f, RMSE %.3g N, n %d, terms:%s\n",
                std::filesystem::path(f.path).filename().c_str(), fz.r2, fz.rmse, fz.n, terms.c_str());
    // Bound: thrust ~ rotor speed^2 and speed ~ throttle, so a quadratic in throttle explains the
    // thrust to within the ESC/motor nonlinearity: R^2 >= 0.99 (a 3 % RMS deviation of the
    // thrust span, against a span-to-sd ratio of ~3.3 for these ramps: 1 - (0.03*3.3)^2).
    // Except where the supply limits the current: the 3S (*_11) exports reach the stand's ~11 A
    // limit over the last two of 11 steps, where the thrust stops rising or falls while the
    // command rises. A quadratic cannot follow that knee; those two rows, 10-20 % of the span
    // off the quadratic, cost up to 2 x 0.2^2 / (11 x 0.1) ~ 7 % of the variance: R^2 >= 0.90.
    // Current-limited: the export reaches 95 % of that limit (every 3S run tops out at
    // 10.9-11.0 A, the 2S runs at <= 9 A).
    const auto& raw = test::ReadFile(d.file("b.csv"));
    CsvTable b;
    ASSERT_TRUE(ParseBenchLog(raw, "b.csv", &b, &err)) << err;
    bool limited = false;
    if (b.has("current_a")) {
      const auto& i = b.col("current_a");
      limited = *std::max_element(i.begin(), i.end()) > 0.95 * 11.0;
    }
    std::printf("%-28s %s\n", "", limited ? "(current-limited over the last steps: bound 0.90)" : "(bound 0.99)");
    EXPECT_GE(fz.r2, limited ? 0.90 : 0.99);
  }
}

}  // namespace
}  // namespace flt
