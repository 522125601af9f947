// DiagnoseRealFlight: the Crazyflie chain end to end on real data (../shared/realdata): the
// Bitcraze stand imported and fitted (float-ident import bitcraze, fit), the plant
// data/crazyflie/plant.json on that fit, NanoBench flights imported (float-ident import-flight
// nanobench) and diagnosed (DiagnoseFlight). What it asserts is what physics says a real
// quadrotor must show, not numbers read off these files:
//  - every finding is named on an axis its cause acts on (a rotor's thrust: Fz and the torques;
//    drag along body j: F_j; the H-force along j: F_j and the torques; a centre-of-mass offset
//    or an inertia: the torques; the rotors' flapping moment: roll and pitch; the mass: the
//    forces), with a held-out gain;
//  - an effect found on one trajectory flown at different speeds has one size (a constant of
//    the vehicle); its spread is printed and bounded by 4 standard errors or 25 % of its size,
//    whichever is larger (a battery's charge and the motors' temperature differ between
//    flights); the spread over all flights is printed;
//  - a low-speed flight names no speed-dependent effect (drag, H-force) whose size, as the
//    other flights measure it, would stay below the smallest effect worth a finding at its
//    airspeed;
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
#include <nlohmann/json.hpp>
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

// "B2_circle_fast_rep1" -> "B2_circle".
std::string Trajectory(const std::string& name) {
  const size_t a = name.find('_'), b = name.find('_', a + 1);
  return name.substr(0, b);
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

// The axes a hypothesis's cause can act on (by its id). A rotor's thrust pushes along body z
// and makes the torques; where the plant has the rotors' in-plane drag (h_force: the flight's
// extended plant names drag.rotor), that drag grows with the thrust, so a thrust change also
// acts on Fx and Fy.
std::set<std::string> AxesOf(const std::string& id, bool h_force) {
  auto starts = [&](const char* p) { return id.rfind(p, 0) == 0; };
  if (starts("rotor_gain") || starts("ground_effect") || starts("motor_tau_s") || starts("battery")) {
    if (h_force) return {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
    return {"Fz", "Tx", "Ty", "Tz"};
  }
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
  if (id == "drag.flapping") return {"Tx", "Ty"};
  if (starts("mass_kg") || starts("event:mass")) return {"Fx", "Fy", "Fz"};
  if (starts("event:cg")) return {"Tx", "Ty", "Tz"};
  if (starts("condition:")) return {id.substr(id.rfind(':') + 1)};
  return {};
}

bool SpeedDependent(const std::string& id) {
  return id.rfind("drag.linear", 0) == 0 || id.rfind("drag.quadratic", 0) == 0 || id.rfind("drag.rotor", 0) == 0;
}

struct FlightRecord {
  std::string name, skipped;
  double speed = 0, floor = 0;
  double v_rms[3] = {0, 0, 0};  // body airspeed RMS over the replay, m/s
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
    std::string cut;
    CsvTable air;
    FlightRecord rec;
    rec.name = name;
    rec.floor = opt.min_force_n;
    if (!InAirSegment(log, plant.params, &air, &cut) || air.rows() < 500) {  // under 5 s: nothing steady
      rec.skipped = cut.empty() ? "under 5 s in the air" : cut;
      recs.push_back(std::move(rec));
      continue;
    }
    rec.speed = SpeedOf(flights_dir + "/" + name + "_metadata.yaml");
    ASSERT_TRUE(DiagnoseFlight(air, plant.params, opt, &rec.d, &err)) << name << ": " << err;
    rec.force_source = rec.d.before.force_source;
    for (int j = 0; j < 3; ++j)
      rec.v_rms[j] = std::sqrt(rec.d.before.airspeed_body.col(j).squaredNorm() / rec.d.before.n);
    const CsvTable aligned = AlignStateTime(air, opt.state_latency_s);
    rec.horizon_before = HorizonError(aligned, plant.params, 50, 10, {});
    rec.horizon_after = HorizonError(aligned, rec.d.extended, 50, 10, {});
    recs.push_back(std::move(rec));
  }

  // The table (the report's): every flight's findings.
  std::printf("\n| flight | speed m/s | force from | finding (axis: key change +- se) | held-out RMSE before -> after | unexplained | 0.5 s horizon mm before -> after |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& rec : recs) {
    if (!rec.skipped.empty()) {
      std::printf("| %s | %.2f | - | not diagnosed: %s | - | - | - |\n", rec.name.c_str(), rec.speed, rec.skipped.c_str());
      continue;
    }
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
    std::printf("| %s | %.2f (rms %.2f) | %s | %s | %s | %s | %.1f -> %.1f |\n", rec.name.c_str(), rec.speed,
                std::hypot(rec.v_rms[0], rec.v_rms[1]), rec.force_source.c_str(),
                f.empty() ? "none" : f.c_str(), h.empty() ? "-" : h.c_str(), u.empty() ? "none" : u.c_str(),
                rec.horizon_before * 1000, rec.horizon_after * 1000);
  }

  std::map<std::string, std::vector<std::pair<double, double>>> sizes;  // param -> (value, se) per flight
  std::map<std::pair<std::string, std::string>, std::vector<std::pair<double, double>>> by_path;  // (trajectory, param)
  for (const auto& rec : recs) {
    if (!rec.skipped.empty()) continue;
    EXPECT_EQ(rec.force_source, "imu") << rec.name << ": the NanoBench logs carry the IMU";
    std::set<std::string> params;
    bool h_force = false;
    for (const auto& x : rec.d.findings) h_force = h_force || x.param.rfind("drag.rotor", 0) == 0;
    for (const auto& x : rec.d.findings) {
      const std::set<std::string> axes = AxesOf(x.param, h_force);
      EXPECT_TRUE(axes.count(x.axis)) << rec.name << ": " << x.param << " named on " << x.axis << ", where it does not act";
      EXPECT_LT(x.engine.rmse_after, x.engine.rmse_before) << rec.name << ": " << x.param << " without a held-out gain";
      for (const std::string& v : x.engine.variables)
        for (const char* resp : {"imu_", "sigma_", "wd_", "wc_", "wa_", "alloc_", "ctrl_"})
          EXPECT_NE(v.rfind(resp, 0), 0u) << rec.name << ": the response " << v << " named as a cause";
      if (params.insert(x.param).second) {
        sizes[x.param].push_back({x.value, x.se});
        by_path[{Trajectory(rec.name), x.param}].push_back({x.value, x.se});
      }
    }
    if (!rec.d.findings.empty()) {
      EXPECT_LT(rec.horizon_after, rec.horizon_before) << rec.name << ": the extended plant does not predict the flight better";
    }
  }
  // Low speed: where the speed-dependent effect the other flights size would stay below the
  // smallest effect worth a finding at this flight's airspeed, this flight must not name it.
  for (const auto& [param, v] : sizes) {
    if (!SpeedDependent(param)) continue;
    double mean = 0;
    for (const auto& [x, s] : v) mean += x / v.size();
    const int j = param[param.size() - 2] - '0';
    for (const auto& rec : recs) {
      if (!rec.skipped.empty()) continue;
      const double vj = rec.v_rms[j];
      const double effect = param.rfind("drag.rotor", 0) == 0       ? std::abs(mean) * vj * 0.027 * 9.81
                            : param.rfind("drag.quadratic", 0) == 0 ? std::abs(mean) * vj * vj
                                                                    : std::abs(mean) * vj;
      if (effect >= rec.floor) continue;
      for (const auto& x : rec.d.findings)
        EXPECT_NE(x.param, param) << rec.name << " (airspeed " << vj << " m/s): " << param << " at the other flights' size would make "
                                  << effect << " N, below the smallest effect worth a finding (" << rec.floor << " N)";
    }
  }
  // A world change at a time (event:) and a condition are no constant of the vehicle.
  auto constant = [](const std::string& param) { return param.rfind("event:", 0) != 0 && param.rfind("condition:", 0) != 0; };
  struct Spread {
    double mean = 0, lo = 1e300, hi = -1e300, se = 0;
  };
  auto spread_of = [](const std::vector<std::pair<double, double>>& v) {
    Spread sp;
    for (const auto& [x, s] : v) sp.mean += x / v.size(), sp.lo = std::min(sp.lo, x), sp.hi = std::max(sp.hi, x), sp.se = std::max(sp.se, s);
    return sp;
  };
  std::printf("\nsizes across all flights (reported):\n");
  for (const auto& [param, v] : sizes) {
    if (v.size() < 2 || !constant(param)) continue;
    const Spread sp = spread_of(v);
    std::printf("  %-28s %zu flights: mean %+.4g, spread %.3g (%.0f %% of the mean), largest se %.2g\n", param.c_str(), v.size(),
                sp.mean, sp.hi - sp.lo, 100 * (sp.hi - sp.lo) / std::max(std::abs(sp.mean), 1e-12), sp.se);
  }
  // Asserted: one trajectory flown at different speeds (the same manoeuvre, so the same
  // conditions but the speed).
  std::printf("sizes across the speeds of one trajectory (asserted):\n");
  for (const auto& [key, v] : by_path) {
    if (v.size() < 2 || !constant(key.second)) continue;
    const Spread sp = spread_of(v);
    std::printf("  %-16s %-28s %zu flights: mean %+.4g, spread %.3g (%.0f %% of the mean), largest se %.2g\n", key.first.c_str(),
                key.second.c_str(), v.size(), sp.mean, sp.hi - sp.lo, 100 * (sp.hi - sp.lo) / std::max(std::abs(sp.mean), 1e-12), sp.se);
    EXPECT_LE(sp.hi - sp.lo, std::max(4 * sp.se, 0.25 * std::abs(sp.mean)))
        << key.first << " " << key.second << ": one vehicle's constant with sizes " << sp.lo << " to " << sp.hi;
  }
}


// The test flights diagnosed jointly (diagnose-flight A B C, each aligned by its own state
// latency): one vehicle with one set of propellers, so one thrust gain of every rotor must
// explain all three, within the spread of the flights diagnosed alone (3 SE either side), and
// it must cut each flight's own held-out Fz residual.
TEST(DiagnoseRealFlight, TheTestFlightsDiagnosedJointlyShareOneThrustGain) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no NanoBench flights to diagnose";
  const std::string flights_dir = shared + "/realdata/nanobench-cf21";
  if (!fs::exists(flights_dir)) GTEST_SKIP() << "../shared/realdata lacks the NanoBench flights";
  test::TempDir d;
  const std::string plant = std::string(FLOAT_SOURCE_DIR) + "/data/crazyflie/plant.json";
  std::string logs;
  double lo = 1e300, hi = -1e300;
  auto gain_of = [](const nlohmann::json& j, double* value, double* se) {
    for (const auto& f : j["findings"])
      if (f["parameter"] == "rotor_gain:all") {
        *value = f["size"]["value"].get<double>();
        *se = f["size"]["se"].get<double>();
        return true;
      }
    return false;
  };
  for (const std::string& name : kTestFlights) {
    const std::string out = d.file(name + ".csv");
    auto r = test::RunTool("float-ident", "import-flight nanobench '" + flights_dir + "/" + name + ".csv' -o " + out);
    ASSERT_EQ(r.status, 0) << r.out;
    r = test::RunTool("float-ident", "diagnose-flight " + out + " --plant " + plant + " --json " + d.file(name + ".json"));
    ASSERT_EQ(r.status, 0) << r.out;
    double v = 0, se = 0;
    ASSERT_TRUE(gain_of(nlohmann::json::parse(test::ReadFile(d.file(name + ".json"))), &v, &se)) << r.out;
    lo = std::min(lo, v - 3 * se), hi = std::max(hi, v + 3 * se);
    logs += " " + out;
  }
  const auto r = test::RunTool("float-ident", "diagnose-flight" + logs + " --plant " + plant + " --json " + d.file("joint.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(test::ReadFile(d.file("joint.json")));
  double v = 0, se = 0;
  ASSERT_TRUE(gain_of(j, &v, &se)) << r.out;
  std::printf("joint thrust gain of every rotor %+.4f +- %.4f; the flights alone span %+.4f .. %+.4f (3 SE)\n", v, se, lo, hi);
  EXPECT_GE(v, lo) << r.out;
  EXPECT_LE(v, hi) << r.out;
  ASSERT_EQ(j["logs"].size(), kTestFlights.size());
  for (const auto& l : j["logs"])
    EXPECT_LT(l["heldout_rmse_after"]["Fz"].get<double>(), 0.5 * l["heldout_rmse_before"]["Fz"].get<double>()) << l.dump();
}

}  // namespace
}  // namespace flt::diagnose
