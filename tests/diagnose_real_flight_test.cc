// DiagnoseRealFlight: the Crazyflie chain end to end on real data (../shared/realdata): the
// Bitcraze stand imported and fitted (float-ident import bitcraze, fit), the plant
// data/crazyflie/plant.json on that fit, NanoBench flights imported (float-ident import-flight
// nanobench) and diagnosed (DiagnoseFlight). What it asserts is what physics says a real
// quadrotor must show, not numbers read off these files:
//  - every finding is named on an axis its cause acts on (a rotor's thrust: Fz and the torques;
//    drag along body j: F_j; the H-force along j: F_j and the torques; a centre-of-mass offset
//    or an inertia: the torques; the mass: the forces), with a held-out gain;
//  - an effect found on flights of different speeds has one size (a constant of the vehicle);
//    its spread is printed and bounded by 4 standard errors or 25 % of its size, whichever is
//    larger (a battery's charge and the motors' temperature differ between flights);
//  - the slow flights name no speed-dependent effect (drag, H-force, wind);
//  - no response channel (the IMU, the gyro, sigma_*, the commands' responses) is ever a cause;
//  - the extended plant predicts the flight better: the short-horizon position error (0.5 s
//    from every logged state with the logged commands) falls.
// Three flights of one trajectory at three speeds in the test (CI budget); all 15 with
// FLOAT_REAL_FLIGHTS=all (the report's table: build/bin/diagnose_real_flight_test with it set).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_replay.h"
#include "ident/flightlog/flight_import.h"
#include "ident/report/flight_report.h"
#include "runtime/io/atomic_file.h"
#include "runtime/io/csv_table.h"
#include "sim/plant/plant_file.h"
#include "tests/test_util.h"

namespace flt::diagnose {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kTestFlights = {"B2_circle_slow_rep1", "B2_circle_medium_rep1", "B2_circle_fast_rep1"};

std::vector<std::string> AllFlights(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".csv") out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

double SpeedOf(const std::string& metadata) {
  std::ifstream in(metadata);
  std::string line;
  while (std::getline(in, line)) {
    const size_t at = line.find("speed_mps:");
    if (at != std::string::npos) return std::atof(line.c_str() + at + 10);
  }
  return std::nan("");
}

// The axes a hypothesis's cause can act on (by its id).
std::set<std::string> AxesOf(const std::string& id) {
  auto starts = [&](const char* p) { return id.rfind(p, 0) == 0; };
  if (starts("rotor_gain") || starts("ground_effect") || starts("motor_tau_s") || starts("battery"))
    return {"Fz", "Tx", "Ty", "Tz"};
  const char* ax[3] = {"Fx", "Fy", "Fz"};
  const char* tq[3] = {"Tx", "Ty", "Tz"};
  for (int j = 0; j < 3; ++j) {
    const std::string k = "[" + std::to_string(j) + "]";
    if (id == "drag.linear" + k || id == "drag.quadratic" + k) return {ax[j]};
    if (id == "drag.angular" + k || id == "inertia_kgm2" + k) return {tq[j]};
    if (id == "drag.rotor" + k) return {ax[j], "Tx", "Ty", "Tz"};
    if (id == "cg_offset_m" + k) return {"Tx", "Ty", "Tz"};
    if (id == "wind_mps" + k) return {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
  }
  if (starts("mass_kg") || starts("event:mass")) return {"Fx", "Fy", "Fz"};
  if (starts("event:cg")) return {"Tx", "Ty", "Tz"};
  if (starts("condition:")) return {id.substr(id.rfind(':') + 1)};
  return {};
}

bool SpeedDependent(const std::string& id) {
  return id.rfind("drag.linear", 0) == 0 || id.rfind("drag.quadratic", 0) == 0 || id.rfind("drag.rotor", 0) == 0 ||
         id.rfind("wind_mps", 0) == 0;
}

// The longest run of rows in the air, less 0.5 s at each end (take-off and landing).
CsvTable InAirSegment(const CsvTable& log) {
  const std::vector<bool> air = flightlog::InAir(log, {"u_m1", "u_m2", "u_m3", "u_m4"}, 0.05);
  size_t best_a = 0, best_n = 0;
  for (size_t k = 0; k < air.size();) {
    if (!air[k]) {
      ++k;
      continue;
    }
    size_t j = k;
    while (j < air.size() && air[j]) ++j;
    if (j - k > best_n) best_a = k, best_n = j - k;
    k = j;
  }
  const size_t trim = std::min<size_t>(50, best_n / 4);
  CsvTable out = log;
  const size_t a = best_a + trim, b = best_a + best_n - trim;
  for (auto& c : out.cols) c = std::vector<double>(c.begin() + a, c.begin() + b);
  out.line_of_row = std::vector<int>(out.line_of_row.begin() + a, out.line_of_row.begin() + b);
  return out;
}

struct FlightRecord {
  std::string name;
  double speed = 0;
  FlightDiagnosis d;
  std::string force_source;
  double horizon_before = 0, horizon_after = 0;
};

TEST(DiagnoseRealFlight, CrazyflieNanoBenchFlightsShowWhatAQuadrotorMust) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no NanoBench flights or Bitcraze stand data to diagnose";
  const std::string stand = shared + "/realdata/crazyflie-bitcraze-stand/cf2.1-stock-prop.csv";
  const std::string flights_dir = shared + "/realdata/nanobench-cf21";
  if (!fs::exists(stand) || !fs::exists(flights_dir)) GTEST_SKIP() << "../shared/realdata lacks the Crazyflie sets";
  test::TempDir d;
  // import -> fit -> plant
  auto r = test::RunTool("float-ident", "import bitcraze '" + stand + "' -o " + d.file("bench.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = test::RunTool("float-ident", "fit " + d.file("bench.csv") + " -o " + d.file("model.json") + " --z-upper 0 --z-lower 0");
  ASSERT_EQ(r.status, 0) << r.out;
  fs::copy_file(std::string(FLOAT_SOURCE_DIR) + "/data/crazyflie/plant.json", d.file("plant.json"));
  sim::PlantFile plant;
  std::string err;
  ASSERT_TRUE(sim::LoadPlantFile(d.file("plant.json"), &plant, &err)) << err;
  ASSERT_TRUE(plant.params.airframe);

  const char* which = std::getenv("FLOAT_REAL_FLIGHTS");
  const std::vector<std::string> names = which && std::string(which) == "all" ? AllFlights(flights_dir) : kTestFlights;
  std::vector<FlightRecord> recs;
  for (const std::string& name : names) {
    const std::string out = d.file(name + ".csv");
    r = test::RunTool("float-ident", "import-flight nanobench '" + flights_dir + "/" + name + ".csv' -o " + out);
    ASSERT_EQ(r.status, 0) << r.out;
    CsvTable log;
    std::string text;
    ASSERT_TRUE(ReadWholeFile(out, &text, &err)) << err;
    ASSERT_TRUE(ParseCsv(text, out, report::FlightColumnSpec, &log, &err)) << err;
    FlightDiagnoseOptions opt;
    for (const auto& c : log.comments) {
      const size_t at = c.find("state latency ");
      if (at != std::string::npos && c.find("unknown") == std::string::npos)
        opt.state_latency_s = std::strtod(c.c_str() + at + 14, nullptr);
    }
    ScaleFlightFloorsToVehicle(plant.params, &opt.min_force_n, &opt.min_torque_nm);
    const CsvTable air = InAirSegment(log);
    ASSERT_GT(air.rows(), 500u) << name;
    FlightRecord rec;
    rec.name = name;
    rec.speed = SpeedOf(flights_dir + "/" + name + "_metadata.yaml");
    ASSERT_TRUE(DiagnoseFlight(air, plant.params, opt, &rec.d, &err)) << name << ": " << err;
    rec.force_source = rec.d.before.force_source;
    const CsvTable aligned = AlignStateTime(air, opt.state_latency_s);
    rec.horizon_before = HorizonError(aligned, plant.params, 50, 10, {});
    rec.horizon_after = HorizonError(aligned, rec.d.extended, 50, 10, {});
    recs.push_back(std::move(rec));
  }

  // The table (the report's): every flight's findings.
  std::printf("\n| flight | speed m/s | force from | finding (axis: key change +- se) | held-out RMSE before -> after | unexplained | 0.5 s horizon mm before -> after |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& rec : recs) {
    std::string f, h, u;
    for (const auto& x : rec.d.findings) {
      char b[200];
      std::snprintf(b, sizeof b, "%s%s: %s %+.4g +- %.2g %s", f.empty() ? "" : "; ", x.axis.c_str(), x.param.c_str(), x.value,
                    x.se, x.unit.c_str());
      f += b;
      std::snprintf(b, sizeof b, "%s%s %.3g -> %.3g", h.empty() ? "" : "; ", x.axis.c_str(), x.engine.rmse_before,
                    x.engine.rmse_after);
      h += b;
    }
    for (const auto& x : rec.d.unexplained) u += (u.empty() ? "" : ", ") + x.axis;
    std::printf("| %s | %.2f | %s | %s | %s | %s | %.1f -> %.1f |\n", rec.name.c_str(), rec.speed, rec.force_source.c_str(),
                f.empty() ? "none" : f.c_str(), h.empty() ? "-" : h.c_str(), u.empty() ? "none" : u.c_str(),
                rec.horizon_before * 1000, rec.horizon_after * 1000);
  }

  std::map<std::string, std::vector<std::pair<double, double>>> sizes;  // param -> (value, se) per flight
  for (const auto& rec : recs) {
    EXPECT_EQ(rec.force_source, "imu") << rec.name << ": the NanoBench logs carry the IMU";
    std::set<std::string> params;
    for (const auto& x : rec.d.findings) {
      const std::set<std::string> axes = AxesOf(x.param);
      EXPECT_TRUE(axes.count(x.axis)) << rec.name << ": " << x.param << " named on " << x.axis << ", where it does not act";
      EXPECT_LT(x.engine.rmse_after, x.engine.rmse_before) << rec.name << ": " << x.param << " without a held-out gain";
      for (const std::string& v : x.engine.variables)
        for (const char* resp : {"imu_", "sigma_", "wd_", "wc_", "wa_", "alloc_", "ctrl_"})
          EXPECT_NE(v.rfind(resp, 0), 0u) << rec.name << ": the response " << v << " named as a cause";
      if (rec.speed <= 0.5) {
        EXPECT_FALSE(SpeedDependent(x.param)) << rec.name << " (slow): " << x.param;
      }
      if (params.insert(x.param).second) sizes[x.param].push_back({x.value, x.se});
    }
    if (!rec.d.findings.empty()) {
      EXPECT_LT(rec.horizon_after, rec.horizon_before) << rec.name << ": the extended plant does not predict the flight better";
    }
  }
  std::printf("\nsizes across flights:\n");
  for (const auto& [param, v] : sizes) {
    if (v.size() < 2) continue;
    double mean = 0, lo = 1e300, hi = -1e300, se = 0;
    for (const auto& [x, s] : v) mean += x / v.size(), lo = std::min(lo, x), hi = std::max(hi, x), se = std::max(se, s);
    std::printf("  %-28s %zu flights: mean %+.4g, spread %.3g (%.0f %% of the mean), largest se %.2g\n", param.c_str(), v.size(),
                mean, hi - lo, 100 * (hi - lo) / std::max(std::abs(mean), 1e-12), se);
    EXPECT_LE(hi - lo, std::max(4 * se, 0.25 * std::abs(mean))) << param << ": one vehicle's constant with sizes " << lo
                                                                << " to " << hi;
  }
}

}  // namespace
}  // namespace flt::diagnose
