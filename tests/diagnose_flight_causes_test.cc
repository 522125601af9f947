// diagnose-flight names a cause only where the replay says it is one: every plant key is a
// hypothesis, candidates are sized on the nonlinear replay and compared on the held-out six-axis
// replay, a size outside the physical bounds or an axis predicted wrongly rules a cause out, and
// what nothing explains is reported as unexplained. The flights are what a vehicle logs (the
// estimator's state, float-sim run --log-state estimate).
//  - The reproductions (8-shape, full length): a steady wind [1.5, -1, 0] m/s; the theta1
//    servo alone at 0.15 s, 0.25 s (named, no other cause, no negative time constant) and 0.09 s
//    (below the smallest effect worth a finding: nothing named, the residual reported).
//  - A fixed subset of the battery (bench/float-bench-diagnose-flight): one key per flight at
//    about 5 times the size at which it first matters, short scenarios, and clean flights.
#include <gtest/gtest.h>

#include <set>

#include "ident/diagnose/flight_battery.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "sim/flight/flight_sim.h"

namespace flt::diagnose {
namespace {

const BatteryInputs& Inputs() {
  static BatteryInputs in = [] {
    BatteryInputs x;
    std::string err;
    EXPECT_TRUE(LoadBatteryInputs(FLOAT_SOURCE_DIR, &x, &err)) << err;
    return x;
  }();
  return in;
}

// The 8-shape (full length, seed 1, the proposed controller) with the plant changed, diagnosed
// as float-ident diagnose-flight does (truth-only columns dropped, the estimator's latency).
FlightDiagnosis EightShape(const std::function<void(sim::PlantParams*)>& change) {
  const BatteryInputs& in = Inputs();
  sim::Scenario sc;
  std::string err;
  EXPECT_TRUE(sim::MakeScenario("8-shape", sim::ScenarioOptions{}, &sc, &err)) << err;
  ControllerKind kind;
  EXPECT_TRUE(ParseControllerKind("proposed", &kind, &err)) << err;
  sim::FlightOptions fo;
  fo.log_timing = false;
  fo.log_state = sim::LogState::kEstimate;
  fo.plant = in.nominal;
  change(&*fo.plant);
  sim::FlightResult r;
  EXPECT_TRUE(sim::RunFlight(sc, kind, in.params, in.model, fo, &r, &err)) << err;
  CsvTable log = r.log;
  DropTruthOnlyColumns(&log);
  FlightDiagnoseOptions o;
  o.state_latency_s = sim::EstimatorParams{}.latency_s;
  FlightDiagnosis d;
  EXPECT_TRUE(DiagnoseFlight(log, in.nominal, o, &d, &err)) << err;
  return d;
}

std::set<std::string> Named(const FlightDiagnosis& d) {
  std::set<std::string> s;
  for (const auto& f : d.findings) s.insert(f.param);
  return s;
}

TEST(DiagnoseFlightCauses, ASteadyWindIsNamedAsTheWindNotAMassOrAPayload) {
  const FlightDiagnosis d = EightShape([](sim::PlantParams* p) { p->wind = Vec3(1.5, -1, 0); });
  const std::set<std::string> named = Named(d);
  EXPECT_EQ(named, (std::set<std::string>{"wind_mps[0]", "wind_mps[1]"})) << FormatFlightDiagnosis(d);
  for (const auto& f : d.findings) {
    const double truth = f.param == "wind_mps[0]" ? 1.5 : -1.0;
    EXPECT_NEAR(f.value, truth, std::max(3 * f.se, 0.15 * std::abs(truth))) << f.param;
    EXPECT_EQ(f.plant_keys, std::vector<std::string>{"wind_mps"});
  }
  EXPECT_NEAR(d.extended.wind.x(), 1.5, 0.1);
  EXPECT_NEAR(d.extended.wind.y(), -1.0, 0.1);
  // The held-out residual falls to the noise floor on Fx and Fy (it did not move before).
  for (int a : {0, 1}) EXPECT_LT(d.heldout_rmse_after[a], 1.2 * d.noise_rms[a]) << a;
}

TEST(DiagnoseFlightCauses, OneSlowServoIsThatServoAloneWithAPositiveTimeConstant) {
  for (double tau : {0.15, 0.25}) {
    const FlightDiagnosis d = EightShape([tau](sim::PlantParams* p) { p->servo_tau_s[0] = tau; });
    EXPECT_EQ(Named(d), std::set<std::string>{"servo_tau_s[0]"}) << tau << ": " << FormatFlightDiagnosis(d);
    for (const auto& f : d.findings) {
      EXPECT_FALSE(f.engine.ambiguous) << FormatFlightDiagnosis(d);
      EXPECT_NEAR(f.value, tau - 0.02, std::max(3 * f.se, 0.15 * (tau - 0.02))) << tau;
    }
    EXPECT_GT(d.extended.servo_tau_s[0], 0.1);
    for (int i = 1; i < 4; ++i) EXPECT_EQ(d.extended.servo_tau_s[i], 0.02) << i;
  }
}

TEST(DiagnoseFlightCauses, AnEffectBelowTheFloorIsReportedUnexplainedNotForcedOntoACause) {
  const FlightDiagnosis d = EightShape([](sim::PlantParams* p) { p->servo_tau_s[0] = 0.09; });
  for (const auto& f : d.findings) EXPECT_EQ(f.param, "servo_tau_s[0]") << FormatFlightDiagnosis(d);
  if (d.findings.empty()) {
    ASSERT_FALSE(d.unexplained.empty()) << FormatFlightDiagnosis(d);
    const FlightUnexplained& u = d.unexplained.front();
    EXPECT_GT(u.rms, u.noise_rms);
    EXPECT_NE(u.note.find("noise floor"), std::string::npos) << u.note;
    EXPECT_NE(u.note.find("largest at"), std::string::npos) << u.note;
    EXPECT_NE(u.note.find("correlates"), std::string::npos) << u.note;
    const nlohmann::json j = FlightFindingsJson(d);
    ASSERT_TRUE(j["unexplained"].contains(u.axis)) << j.dump(2);
    EXPECT_EQ(j["unexplained"][u.axis]["rms"].get<double>(), u.rms);
    EXPECT_EQ(j["unexplained"][u.axis]["noise_rms"].get<double>(), u.noise_rms);
    EXPECT_TRUE(j["unexplained"][u.axis]["note"].is_string());
  }
}

// The bounds: a time constant at or below zero, a rotor gain outside 0.5-1.5, a mass change
// beyond half the vehicle are outside what the cause can be.
TEST(DiagnoseFlightCauses, TheBoundsTableSaysWhatACauseCanPhysicallyBe) {
  auto bounded = [](const std::string& id, double nominal) {
    FlightHypothesis h;
    h.id = id;
    h.nominal = nominal;
    ApplyFlightBound(&h);
    EXPECT_FALSE(h.bound.empty()) << id;
    return h;
  };
  const FlightHypothesis servo = bounded("servo_tau_s[1]", 0.02);
  EXPECT_FALSE(servo.InBounds(-0.02));  // tau = 0
  EXPECT_FALSE(servo.InBounds(-0.128));
  EXPECT_TRUE(servo.InBounds(0.23));
  const FlightHypothesis rotor = bounded("rotor_gain:upper", 1.0);
  EXPECT_TRUE(rotor.InBounds(-0.45));
  EXPECT_FALSE(rotor.InBounds(-0.55));
  EXPECT_FALSE(rotor.InBounds(0.55));
  const FlightHypothesis mass = bounded("mass_kg", 1.85);
  EXPECT_TRUE(mass.InBounds(0.9));
  EXPECT_FALSE(mass.InBounds(0.95));
  EXPECT_FALSE(bounded("wind_mps[0]", 0).InBounds(16));
  EXPECT_FALSE(bounded("drag.linear[0]", 0.25).InBounds(-0.3));  // negative drag
}

// A fixed subset of the battery: each at about 5 times the size at which it first matters in
// that flight (u01 = 0.7: 10^0.7), on the short scenarios, plus clean flights. None may be
// confidently wrong; each must be right or ambiguous with the truth.
TEST(DiagnoseFlightCauses, ABatterySubsetNamesNoWrongCause) {
  BatteryInputs in = Inputs();
  in.short_run = true;
  struct Case {
    std::string key, scenario;
    uint64_t seed;
  };
  const std::vector<Case> cases = {
      {"", "8-shape", 11},
      {"", "vertical-steps", 12},
      {"wind_mps[1]", "8-shape", 3},
      {"servo_tau_s[theta]", "pitch-transition", 4},
      {"motor_tau_s[both]", "vertical-steps", 5},
      {"rotor_gain:upper", "8-shape", 6},
      {"cg_offset_m[0]", "vertical-steps", 7},
      {"surface_gain[0]", "pitch-transition", 8},
      {"mass_kg", "vertical-steps", 9},
      {"drag.flapping", "8-shape", 10},
  };
  const std::vector<BatteryKind> kinds = BatteryKinds();
  for (const Case& c : cases) {
    BatteryKind kind;
    for (const auto& k : kinds)
      if (k.key == c.key) kind = k;
    ASSERT_EQ(kind.key, c.key);
    BatteryFlight b;
    std::string err;
    ASSERT_TRUE(RunBatteryFlight(in, kind, {c.scenario}, c.seed, 0.7, 0.2, &b, &err)) << err;
    ASSERT_FALSE(b.skipped) << c.key << " in " << c.scenario << ": " << b.named;
    const std::string what = (c.key.empty() ? "clean" : c.key) + " in " + c.scenario + ": " + BatteryOutcomeName(b.outcome) + ": " +
                             b.named + "\n" + b.report;
    if (c.key.empty()) {
      EXPECT_EQ(b.outcome, BatteryOutcome::kNothing) << what;
    } else {
      EXPECT_GT(b.ratio, 3) << what;
      EXPECT_TRUE(b.outcome == BatteryOutcome::kRight || b.outcome == BatteryOutcome::kAmbiguousRight) << what;
    }
  }
}

}  // namespace
}  // namespace flt::diagnose
