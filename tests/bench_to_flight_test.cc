// float-ident bench-to-flight: the ratio of the thrust flights need to the stand map's
// prediction, its Newey-West uncertainty, and the battery's place in the command, on flights
// with a known answer and on the shared NanoBench flights.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "ident/flightlog/bench_to_flight.h"
#include "ident/flightlog/flight_import.h"
#include "tests/test_util.h"

namespace flt {
namespace {

// One rotor: Fz = 0.12 eta^2 N (a quadratic map, no vbat).
ModelFile QuadraticMap() {
  const std::string text = R"({"format": "float-wrench-model", "version": 1,
    "inputs": [{"name": "eta1", "unit": "1", "min": 0, "max": 1}],
    "components": {"Fz": {"unit": "N", "r2": 1, "rmse": 0, "n": 10, "terms": [{"monomial": "eta1^2", "coef": 0.12}]}}})";
  ModelFile m;
  std::string err;
  EXPECT_TRUE(ParseModelFile(text, "m.json", &m, &err)) << err;
  return m;
}

// A quadrotor of mass m whose rotors give `gain` times the map's thrust, hovering and bobbing
// while its battery runs down from 4.1 to 3.3 V. duty: the logged command is the motors' duty
// (the voltage across the motor, duty * vbat, sets the thrust); otherwise the firmware scales its
// output with the battery after the logged command (the command sets the thrust). The IMU's
// specific force carries white noise and a slow, correlated ripple.
CsvTable Flight(double mass, double gain, bool duty, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.5);
  const int n = 3000;
  CsvTable t;
  std::vector<double> tt(n), z(n), zero(n, 0), u(n), vbat(n), az(n);
  double ripple = 0;
  for (int i = 0; i < n; ++i) {
    tt[i] = 0.01 * i;
    z[i] = i < 100 ? 0 : 1;
    vbat[i] = 4.1 - 0.8 * i / n;
    // Thrust needed for a slow bob: m (g + a), a = 0.5 sin(0.5 t) m/s^2 (the hover rows are
    // those where the IMU reads 1 g to within 3 %).
    const double a = 0.5 * std::sin(0.5 * tt[i]);
    const double thrust = mass * (9.80665 + a);
    // Each rotor: gain * 0.12 * eta^2 = thrust / 4, with eta = duty at 3.7 V (the map's battery).
    const double eta = std::sqrt(thrust / 4 / (gain * 0.12));
    u[i] = i < 50 ? 0 : duty ? eta * 3.7 / vbat[i] : eta;
    ripple = 0.99 * ripple + 0.1 * noise(rng);
    az[i] = i < 50 ? 9.80665 : 9.80665 + a + noise(rng) + ripple;
  }
  t.add_column("t", tt);
  t.add_column("z", z);
  t.add_column("vx", zero), t.add_column("vy", zero), t.add_column("vz", zero);
  t.add_column("wx", zero), t.add_column("wy", zero), t.add_column("wz", zero);
  for (const char* m : {"u_m1", "u_m2", "u_m3", "u_m4"}) t.add_column(m, u);
  t.add_column("vbat", vbat);
  t.add_column("imu_ax", zero), t.add_column("imu_ay", zero), t.add_column("imu_az", az);
  t.line_of_row.assign(n, 0);
  t.source = "flight" + std::to_string(seed);
  return t;
}

TEST(BenchToFlight, RecoversAKnownGainAndSaysWhereTheBatteryActs) {
  const ModelFile m = QuadraticMap();
  flightlog::BenchToFlightOptions o;
  o.mass_kg = 0.03;
  for (bool duty : {true, false}) {
    SCOPED_TRACE(duty ? "duty" : "battery-scaled");
    // The rotors give 0.8 of the map's thrust at the command that would be the duty at the map's
    // battery (3.7 V); where the logged command is the duty at another battery, the map is off by
    // (vbat/3.7)^2 on top, which the ratio then carries.
    std::vector<CsvTable> logs = {Flight(0.03, 0.8, duty, 1), Flight(0.03, 0.8, duty, 2)};
    flightlog::BenchToFlight r;
    std::string err;
    ASSERT_TRUE(flightlog::CheckBenchToFlight(m, logs, o, &r, &err)) << err;
    std::printf("%s", flightlog::BenchToFlightTable(r).c_str());
    // Per row T = k P with k = 0.8 (vbat/3.7)^2 and P ~ vbat^-2: the slope through the origin is
    // sum k P^2 / sum P^2.
    double expect = 0.8;
    if (duty) {
      double s = 0, w = 0;
      for (int i = 100; i < 3000; ++i) {
        const double v = 4.1 - 0.8 * i / 3000.0, p2 = std::pow(v, -4);
        s += 0.8 * (v / 3.7) * (v / 3.7) * p2;
        w += p2;
      }
      expect = s / w;
    }
    // The ratio within 3 standard errors (the se is honest only if it spans the correlated ripple).
    EXPECT_NEAR(r.ratio, expect, 3 * r.ratio_se + 0.02);
    EXPECT_GT(r.ratio_se, 0);
    // The battery: a duty cycle gives d ln u / d ln vbat = -1, a battery-scaled command 0.
    EXPECT_NEAR(r.vbat_slope, duty ? -1.0 : 0.0, 3 * r.vbat_slope_se + 0.05);
    EXPECT_NE(r.battery_reading.find(duty ? "is the motors' duty" : "scales its output with the battery"), std::string::npos)
        << r.battery_reading;
  }
}

TEST(BenchToFlight, TheCommandLineWritesItsJson) {
  test::TempDir d;
  const std::string model = R"({"format": "float-wrench-model", "version": 1,
    "inputs": [{"name": "eta1", "unit": "1", "min": 0, "max": 1}],
    "components": {"Fz": {"unit": "N", "r2": 1, "rmse": 0, "n": 10, "terms": [{"monomial": "eta1^2", "coef": 0.12}]}}})";
  test::WriteFile(d.file("m.json"), model);
  test::WriteFile(d.file("f.csv"), FormatCsv(Flight(0.03, 0.8, true, 3)));
  auto r = test::RunTool("float-ident", "bench-to-flight --model " + d.file("m.json") + " --mass-kg 0.03 " + d.file("f.csv") +
                                            " --json " + d.file("b.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("all flights: ratio"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::ReadFile(d.file("b.json")));
  EXPECT_GT(j["ratio"]["value"].get<double>(), 0.5);
  EXPECT_GT(j["ratio"]["se"].get<double>(), 0);
  EXPECT_EQ(j["flights"].size(), 1u);
  EXPECT_NE(j["battery"]["reading"].get<std::string>().find("duty"), std::string::npos);
  // A model without one rotor's Fz: a message, no file.
  test::WriteFile(d.file("bad.json"), R"({"format": "float-wrench-model", "version": 1, "inputs": [{"name": "eta1", "unit": "1"}],
    "components": {"Tz": {"unit": "N*m", "r2": 1, "rmse": 0, "n": 10, "terms": [{"monomial": "eta1", "coef": 0.01}]}}})");
  r = test::RunTool("float-ident", "bench-to-flight --model " + d.file("bad.json") + " --mass-kg 0.03 " + d.file("f.csv") +
                                       " --json " + d.file("c.json"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("no Fz component"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(d.file("c.json")));
}

TEST(BenchToFlight, NeweyWestSpansTheResidualsAutocorrelation) {
  // The same flight with the IMU ripple strongly correlated: the standard error must grow with it
  // (white-noise least squares would not), so the ratio's interval covers the truth.
  const ModelFile m = QuadraticMap();
  flightlog::BenchToFlightOptions o;
  o.mass_kg = 0.03;
  int covered = 0;
  for (unsigned seed = 10; seed < 30; ++seed) {
    flightlog::BenchToFlight r;
    std::string err;
    ASSERT_TRUE(flightlog::CheckBenchToFlight(m, {Flight(0.03, 0.8, false, seed)}, o, &r, &err)) << err;
    covered += std::abs(r.ratio - 0.8) < 2 * r.ratio_se;
  }
  // A 2-sigma interval covers the truth in ~95 % of flights: at least 16 of 20 (binomial, p < 1 %).
  EXPECT_GE(covered, 16);
}

TEST(BenchToFlight, RealNanobenchFlightsAgainstTheCrazyflieStandMap) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no NanoBench flights";
  ModelFile m;
  std::string err;
  ASSERT_TRUE(LoadModelFile(std::string(FLOAT_SOURCE_DIR) + "/data/crazyflie/model.json", &m, &err)) << err;
  std::vector<CsvTable> logs;
  for (const auto& e : std::filesystem::directory_iterator(shared + "/realdata/nanobench-cf21"))
    if (e.path().extension() == ".csv") {
      flightlog::FlightImport r;
      ASSERT_TRUE(flightlog::ImportFlight("nanobench", test::ReadFile(e.path().string()), e.path().string(), {}, &r, &err))
          << err;
      logs.push_back(std::move(r.log));
    }
  std::sort(logs.begin(), logs.end(), [](const CsvTable& a, const CsvTable& b) { return a.source < b.source; });
  flightlog::BenchToFlightOptions o;
  o.mass_kg = 0.027;  // the dataset's take-off weight
  flightlog::BenchToFlight r;
  ASSERT_TRUE(flightlog::CheckBenchToFlight(m, logs, o, &r, &err)) << err;
  std::printf("%s", flightlog::BenchToFlightTable(r).c_str());
  ASSERT_EQ(r.flights.size(), 15u);
  for (size_t k = 0; k < r.flights.size(); ++k) {
    const auto& f = r.flights[k];
    const CsvTable& l = logs[k];
    SCOPED_TRACE(f.log);
    // Physics, not these files: the rotors carry the weight and the vertical acceleration, so the
    // thrust needed averages m (g + dvz/dt) over the rows in the air (dvz/dt: the change of the
    // Vicon's vertical velocity over their span), to within the accelerometer's offset (the
    // Crazyflie 2.1's BMI088: +-20 mg typical, 30 mg allowed here: 3 %).
    const std::vector<bool> air = flightlog::InAir(l, {"u_m1", "u_m2", "u_m3", "u_m4"}, 0.05);
    size_t first = 0, last = 0;
    for (size_t i = 0; i < air.size(); ++i)
      if (air[i]) last = i, first = first ? first : i;
    const double a = (l.col("vz")[last] - l.col("vz")[first]) / (l.col("t")[last] - l.col("t")[first]);
    EXPECT_NEAR(f.needed_n, 0.027 * (9.80665 + a), 0.03 * 0.027 * 9.80665);
    EXPECT_GT(f.ratio_se, 0);
  }
  // The per-flight ratios scatter by more than their standard errors (flights at different
  // speeds and battery states): the pooled figure says so.
  EXPECT_GT(r.spread, 0);
  EXPECT_GT(r.hover_rows, 100u);
}

}  // namespace
}  // namespace flt
