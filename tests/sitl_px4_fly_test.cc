// float-runtime flies a real PX4 vehicle: PX4 v1.15.4's SIH quadrotor-X (a simulation nobody here
// wrote) in offboard with direct actuator outputs, through scripts/px4-sitl.sh (loopback-only
// namespace). The vehicle is data/px4-sih-quadx/plant.json's airframe (runtime/airframe's quad-X
// allocation from the rotors' effectiveness), the reference takes off from where it armed,
// hovers, flies two loops of an 8-shape, hovers; the runtime then lands, stops the motors and
// disarms by itself. Then float-ident diagnose-flight reads the runtime's own log with the
// plant file, which leaves out SIH's drag (SIH_KDV 1 N/(m/s), SIH_KDW): it must find the linear
// drag along body x near SIH_KDV; everything it says is printed.
// Skipped, saying why, where the PX4 build is absent.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "runtime/io/csv_table.h"
#include "tests/px4_sitl_util.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using Shell = test::RunResult;
Shell Sh(const std::string& cmd) { return test::RunShell(cmd); }

const std::string kSrc = FLOAT_SOURCE_DIR;
const std::string kData = kSrc + "/data/px4-sih-quadx";

// FLOAT_PX4_FLY=0 leaves this flight out (e.g. on a machine too loaded for real time).
std::string Px4Unavailable() {
  const char* fly = std::getenv("FLOAT_PX4_FLY");
  if (fly && std::string(fly) == "0") return "FLOAT_PX4_FLY=0: the real-PX4 flight is left out";
  return test::Px4SitlUnavailable();
}



// One flight for both tests of this file (the diagnosis reads the flight's log).
struct Flight {
  test::TempDir dir;
  Shell run;
  nlohmann::json summary;
  std::string px4_log, why_not;
  bool flown = false;
};
Flight& TheFlight() {
  static Flight f;
  static bool done = false;
  if (done) return f;
  done = true;
  f.why_not = Px4Unavailable();
  if (!f.why_not.empty()) return f;
  const int d = 3 + static_cast<int>(getpid() % 200);
  const std::string rt = std::string(FLOAT_BIN_DIR) + "/float-runtime --plant " + kData + "/plant.json --params " +
                         kData + "/vehicle.json --reference " + kData + "/hover-8-shape.csv --controller nlca " +
                         "--realtime --link dds --domain " + std::to_string(d) + " --json " + f.dir.file("fly.json") +
                         " --log " + f.dir.file("fly.csv");
  f.run = Sh("bash " + test::Px4SitlScript() + " run --domain " + std::to_string(d) + " --log " + f.dir.file("px4") +
             " --timeout 90" + test::kSihEkfParams + " -- " + rt);
  f.px4_log = test::ReadFile(f.dir.file("px4/px4.log"));
  const std::string text = test::ReadFile(f.dir.file("fly.json"));
  f.summary = text.empty() ? nlohmann::json::object() : nlohmann::json::parse(text, nullptr, false);
  f.flown = f.summary.contains("status");
  return f;
}

TEST(Px4SitlFly, SihQuadrotorHoversFliesTheEightShapeLandsAndDisarms) {
  Flight& f = TheFlight();
  if (!f.why_not.empty()) GTEST_SKIP() << f.why_not;
  ASSERT_TRUE(f.flown) << f.run.out << "\n--- PX4:\n" << f.px4_log;
  const nlohmann::json& j = f.summary;
  EXPECT_EQ(j["status"], "success") << j.dump(2);
  EXPECT_TRUE(j["failsafes"].empty()) << j.dump(2);
  EXPECT_TRUE(j["disarm_confirmed"].get<bool>()) << j.dump(2);
  EXPECT_EQ(j["origin"]["armed"], "on the ground");
  EXPECT_TRUE(f.px4_log.find("Armed by external command") != std::string::npos) << f.px4_log;
  EXPECT_TRUE(f.px4_log.find("Disarmed by external command") != std::string::npos) << f.px4_log;
  // The flight, from the runtime's own log (PX4's estimate): it climbed to the reference's 1 m,
  // followed the 8-shape, came back down.
  CsvTable log;
  std::string err;
  ASSERT_TRUE(ReadCsvFile(f.dir.file("fly.csv"), [](std::string_view) { return ColumnSpec{}; }, &log, &err)) << err;
  ASSERT_TRUE(log.has("u_m1") && log.has("u_m4")) << "the log carries the airframe's commands";
  const auto &t = log.col("t"), &x = log.col("x"), &y = log.col("y"), &z = log.col("z");
  const auto &xr = log.col("x_ref"), &yr = log.col("y_ref"), &zr = log.col("z_ref"), &ph = log.col("phase");
  double sum = 0, zmax = 0, worst = 0, xspan = 0;
  int n = 0;
  for (size_t k = 0; k < log.rows(); ++k) {
    zmax = std::max(zmax, z[k]);
    if (ph[k] != 5 || t[k] < 8.0 || t[k] > 28.0) continue;  // the 8-shape window of the reference
    const double e = std::sqrt((x[k] - xr[k]) * (x[k] - xr[k]) + (y[k] - yr[k]) * (y[k] - yr[k]) + (z[k] - zr[k]) * (z[k] - zr[k]));
    sum += e * e;
    worst = std::max(worst, e);
    xspan = std::max(xspan, std::abs(x[k]));
    ++n;
  }
  ASSERT_GT(n, 1500);
  const double rmse = std::sqrt(sum / n);
  // The hover before the 8-shape (t 3..8 s): no wind, no airspeed, so level but for the
  // estimator's noise and the loop's own corrections (1-3 deg RMS in roll, 1 deg in pitch, over
  // 7 flights with data/px4-sih-quadx's gains). A roll or pitch limit cycle (SIH's motor lag and
  // the odometry's delay against too little rate damping: 6.9 deg RMS at 1.8 Hz with rate D
  // 0.004) fails here.
  const auto &qw = log.col("qw"), &qx = log.col("qx"), &qy = log.col("qy"), &qz = log.col("qz");
  double roll2 = 0, pitch2 = 0;
  int nh = 0;
  for (size_t k = 0; k < log.rows(); ++k) {
    if (ph[k] != 5 || t[k] < 3.0 || t[k] > 8.0) continue;
    const double roll = std::atan2(2 * (qw[k] * qx[k] + qy[k] * qz[k]), 1 - 2 * (qx[k] * qx[k] + qy[k] * qy[k]));
    const double pitch = std::asin(std::clamp(2 * (qw[k] * qy[k] - qz[k] * qx[k]), -1.0, 1.0));
    roll2 += roll * roll, pitch2 += pitch * pitch, ++nh;
  }
  ASSERT_GT(nh, 300);
  const double roll_deg = std::sqrt(roll2 / nh) * 180 / M_PI, pitch_deg = std::sqrt(pitch2 / nh) * 180 / M_PI;
  std::printf("hover (t 3..8 s): roll %.1f deg RMS, pitch %.1f deg RMS\n", roll_deg, pitch_deg);
  EXPECT_LT(roll_deg, 4.0);
  EXPECT_LT(pitch_deg, 4.0);
  std::printf("PX4 SIH quadrotor, 8-shape (t 8..28 s): position RMSE %.0f mm, worst %.0f mm, |x| up to %.2f m; "
              "climbed to %.2f m; flight %.1f s; odometry %.1f Hz; latency p50/p99 %.0f/%.0f us\n",
              rmse * 1e3, worst * 1e3, xspan, zmax, j["flight_s"].get<double>(), j["odometry_rate_hz"].get<double>(),
              j["latency_us"]["p50"].get<double>(), j["latency_us"]["p99"].get<double>());
  EXPECT_GT(zmax, 0.9);
  EXPECT_GT(xspan, 0.8);  // it flew the 1 m lobes
  // The scenarios' failure criterion is 0.5 m; SIH's unmodelled drag (1 N at 1 m/s on 1 kg) is
  // what the geometric controller without L1 lags by. On failure: the error per 2 s of the
  // flight and the loop's own health there, to tell a tracking problem from PX4's estimate
  // jumping (one CI run: 0.72 m RMS with a 1.6 ms latency p99, cause not yet known).
  std::string trace;
  const auto &lat = log.col("latency_us"), &age = log.col("odom_age_ms"), &as = log.col("alloc_status");
  for (double w0 = 0; w0 < t.back(); w0 += 2) {
    double e2 = 0, zerr = 0, lmax = 0, amax = 0;
    int m = 0, alloc_bad = 0;
    for (size_t k = 0; k < log.rows(); ++k) {
      if (t[k] < w0 || t[k] >= w0 + 2) continue;
      e2 += (x[k] - xr[k]) * (x[k] - xr[k]) + (y[k] - yr[k]) * (y[k] - yr[k]) + (z[k] - zr[k]) * (z[k] - zr[k]);
      zerr = std::max(zerr, std::abs(z[k] - zr[k]));
      if (std::isfinite(lat[k])) lmax = std::max(lmax, lat[k]);
      if (std::isfinite(age[k])) amax = std::max(amax, age[k]);
      alloc_bad += as[k] != 0;
      ++m;
    }
    char b[200];
    std::snprintf(b, sizeof b, "t %4.0f-%4.0f s: rms %.3f m, max |z err| %.3f m, latency max %.0f us, odometry age max %.0f ms, alloc not ok %d\n",
                  w0, w0 + 2, m ? std::sqrt(e2 / m) : 0.0, zerr, lmax, amax, alloc_bad);
    trace += b;
  }
  EXPECT_LT(rmse, 0.5) << trace << "\n--- PX4:\n" << f.px4_log;
  // Landed: where the motors stop, the vehicle is near the ground it took off from (after that
  // PX4's estimate is no evidence: with the motors off SIH's estimator drifts by metres).
  const auto& u1 = log.col("u_m1");
  size_t off = 0;
  for (size_t k = 1; k < log.rows() && !off; ++k)
    if (u1[k] == 0 && u1[k - 1] > 0 && t[k] > 28.0) off = k;
  ASSERT_GT(off, 0u) << "the motors never stopped after the 8-shape";
  EXPECT_LT(z[off], 0.15) << "motors stopped at t = " << t[off] << " s";
}

TEST(Px4SitlFly, DiagnoseFlightOnTheRuntimesLogFindsSihsDrag) {
  Flight& f = TheFlight();
  if (!f.why_not.empty()) GTEST_SKIP() << f.why_not;
  ASSERT_TRUE(f.flown) << f.run.out;
  if (!test::FileExists(std::string(FLOAT_BIN_DIR) + "/float-ident")) GTEST_SKIP() << "float-ident is not built";
  // The flight is a CSV reference, not a scenario: diagnose only (--no-fly).
  const test::RunResult r = test::RunTool(
      "float-ident", "diagnose-flight " + f.dir.file("fly.csv") + " --plant " + kData + "/plant.json --params " + kData +
                         "/vehicle.json --no-fly --json " + f.dir.file("findings.json"));
  std::printf("float-ident diagnose-flight on the SIH flight (exit %d):\n%s\n", r.status, r.out.c_str());
  ASSERT_EQ(r.status, 0) << r.out;
  const std::string text = test::ReadFile(f.dir.file("findings.json"));
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  ASSERT_TRUE(j.contains("findings")) << text;
  // SIH pushes -SIH_KDV v (1.0 N/(m/s), inertial velocity; yaw held at 0, so body x and y): the
  // plant file has no drag, and the 8-shape flies up to 1.1 m/s along x and y.
  // At a near-constant thrust the rotors' H-force (drag.rotor[0], per N of thrust) and a linear
  // body drag are one law, reported ambiguous with each other; either names SIH's drag, the
  // H-force's coefficient times the hover thrust (SIH_MASS 1 kg times g) being the linear one.
  double cx = -1;
  for (const auto& fi : j["findings"]) {
    const std::string par = fi.value("parameter", "");
    bool alt_linear = false;
    for (const auto& a : fi.value("alternatives", nlohmann::json::array())) alt_linear |= a.value("parameter", "") == "drag.linear[0]";
    if (par == "drag.linear[0]") cx = fi["size"]["value"].get<double>();
    if (par == "drag.rotor[0]" && fi.value("ambiguous", false) && alt_linear && cx < 0)
      cx = fi["size"]["value"].get<double>() * 1.0 * 9.81;
  }
  ASSERT_GE(cx, 0) << "no drag along body x found (linear, or the H-force ambiguous with it):\n" << r.out;
  EXPECT_NEAR(cx, 1.0, 0.5) << "SIH_KDV = 1.0 N/(m/s)";
}

}  // namespace
}  // namespace flt
