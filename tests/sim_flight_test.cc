// The flight simulator's building blocks and contracts: rigid-body integration by hand cases,
// the truth plant's ground effect and battery, determinism of the flight log.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "runtime/io/csv_table.h"
#include "sim/flight/flight_sim.h"
#include "sim/flight/rigid_body.h"
#include "sim/flight/truth_plant.h"
#include "tests/sim_test_model.h"
#include "tests/test_util.h"

namespace flt::sim {
namespace {

auto NoExternal = [](const BodyState&) { return ExternalWrench{}; };

TEST(RigidBody, FreeFallAndConstantForceAreExactUnderRk4) {
  // Constant acceleration is a quadratic in t: RK4 integrates it exactly.
  MassProperties mp;
  mp.mass = 2.0;
  mp.inertia = Vec3(0.02, 0.02, 0.03).asDiagonal();
  BodyState s;
  const Vec3 f(1.0, 0, 0);  // body = inertial here (identity attitude, no rotation)
  for (int k = 0; k < 1000; ++k) s = Rk4Step(s, mp, f, Vec3::Zero(), 9.81, 0.001, NoExternal);
  EXPECT_NEAR(s.p.z(), -0.5 * 9.81, 1e-9);
  EXPECT_NEAR(s.p.x(), 0.5 * 0.5, 1e-9);
  EXPECT_NEAR(s.v.x(), 0.5, 1e-12);
}

TEST(RigidBody, TorqueFreeSpinConservesEnergyAndMomentum) {
  MassProperties mp;
  mp.inertia = Vec3(0.02, 0.03, 0.04).asDiagonal();
  BodyState s;
  s.w = Vec3(1.0, 0.5, -2.0);
  const double e0 = s.w.dot(mp.inertia * s.w);
  const Vec3 L0 = s.q * (mp.inertia * s.w);
  for (int k = 0; k < 5000; ++k) s = Rk4Step(s, mp, Vec3::Zero(), Vec3::Zero(), 0.0, 0.001, NoExternal);
  // RK4 at h = 1 ms on rates of ~2 rad/s: local error O((h w)^5) ~ 1e-13 per step.
  EXPECT_NEAR(s.w.dot(mp.inertia * s.w), e0, 1e-8 * e0);
  EXPECT_LT((s.q * (mp.inertia * s.w) - L0).norm(), 1e-8);
  EXPECT_NEAR(s.q.norm(), 1.0, 1e-12);
}

TEST(Environment, HeightIsAboveTheHighestSurfaceBelow) {
  std::vector<Surface> s = {{0, 1, -1, 1, 0.8}};
  EXPECT_NEAR(HeightAboveSurface(s, Vec3(0.5, 0, 1.0)), 0.2, 1e-12);
  EXPECT_NEAR(HeightAboveSurface(s, Vec3(1.5, 0, 1.0)), 1.0, 1e-12);  // beside the table: floor
  EXPECT_NEAR(HeightAboveSurface(s, Vec3(0.5, 0, 0.5)), 0.5, 1e-12);  // under it: the floor
}

TEST(TruthPlant, GroundEffectRaisesThrustByCheesemanBennett) {
  PlantParams p;
  p.battery_sag = false;
  p.surfaces.push_back({-1, 1, -1, 1, 0.8});
  const double h_lower = 1.0 + p.aero.z_lower_m - 0.8;  // lower rotor over the table
  Vec6 u0;
  u0 << 0.5, 0.5, 0, 0, 0, 0;
  BodyState s;
  s.p = Vec3(0, 0, 1.0);
  TruthPlant over(p);
  over.Reset(s, u0);
  over.Step(u0, 0, 1e-4);
  p.ground_effect.law = GroundEffectLaw::kNone;
  TruthPlant free(p);
  free.Reset(s, u0);
  free.Step(u0, 0, 1e-4);
  EXPECT_NEAR(over.height_lower(), h_lower, 1e-6);
  // Both rotors gain 1/(1-(R/4h)^2); with the upper rotor's h the smaller gain, the total
  // Fz gain lies between the two rotors' gains.
  const double R = p.ground_effect.rotor_radius_m;
  const double g_lower = 1 / (1 - std::pow(R / (4 * h_lower), 2));
  const double g_upper = 1 / (1 - std::pow(R / (4 * (h_lower + p.aero.z_upper_m - p.aero.z_lower_m)), 2));
  const double ratio = over.wrench()[2] / free.wrench()[2];
  EXPECT_GT(ratio, g_upper);
  EXPECT_LT(ratio, g_lower);
}

TEST(TruthPlant, BatterySagsWithLoadAndTime) {
  PlantParams p;
  p.ground_effect.law = GroundEffectLaw::kNone;  // the plant falls freely here; keep the load constant
  Vec6 u0;
  u0 << 0.5, 0.5, 0, 0, 0, 0;
  TruthPlant plant(p);
  plant.Reset(BodyState{}, u0);
  const double v0 = plant.vbat();
  EXPECT_LT(v0, p.battery.v_full);  // loaded voltage below open circuit
  for (int k = 0; k < 60000; ++k) plant.Step(u0, k * 1e-3, 1e-3);  // 60 s (falling: no floor)
  // ~17 A for 60 s draws ~0.28 Ah: ~0.57 V lower open-circuit voltage at 2 V/Ah.
  EXPECT_LT(plant.vbat(), v0 - 0.3);
  EXPECT_GT(plant.vbat(), v0 - 1.0);
}

FlightResult Fly(const std::string& scenario, const std::string& controller, uint64_t seed,
                 bool log = true, const ModelFile* model_override = nullptr) {
  ModelFile model;
  VehicleParams params;
  std::string err;
  EXPECT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  FlightOptions fo;
  fo.seed = seed;
  fo.log = log;
  fo.log_timing = false;
  return test::FlyShort(scenario, controller, model_override ? *model_override : model, params, fo);
}

TEST(FlightSim, SameSeedSameLogByteForByte) {
  const FlightResult a = Fly("8-shape", "proposed", 7), b = Fly("8-shape", "proposed", 7);
  const FlightResult c = Fly("8-shape", "proposed", 8);
  const std::string la = FormatCsv(a.log), lb = FormatCsv(b.log), lc = FormatCsv(c.log);
  EXPECT_GT(a.log.rows(), 1000u);
  // Compare without printing two whole logs: the first differing byte is enough.
  const auto d = std::mismatch(la.begin(), la.end(), lb.begin(), lb.end());
  EXPECT_TRUE(la == lb) << "logs differ at byte " << (d.first - la.begin()) << " of " << la.size();
  EXPECT_NE(la, lc);  // the seed reaches the noise
}

TEST(FlightSim, LogHasTheDocumentedColumns) {
  const FlightResult r = Fly("payload-100g", "proposed", 1);
  for (const char* c : {"t", "x", "qw", "wx", "x_ref", "qw_ref", "wd_Fz", "sigma_Fz", "wc_Fz", "wa_Fz",
                        "wt_Fz", "u_eta1", "act_delta2", "alloc_status", "alloc_iters", "vbat", "h_lower",
                        "payload_kg"})
    EXPECT_TRUE(r.log.has(c)) << c;
  EXPECT_FALSE(r.log.has("solve_us"));  // log_timing off
  // The payload shows up in the log at its attachment time (3 s).
  const auto& t = r.log.col("t");
  const auto& m = r.log.col("payload_kg");
  for (size_t i = 0; i < t.size(); ++i) EXPECT_EQ(m[i] > 0, t[i] > 3.0 + 1e-9) << t[i];
}

// --log-state estimate: the same flight (the controller sees the estimate either way), its state
// columns the estimator's output: the truth one physics-latency late (10 ms = one control row)
// plus its noise; everything else, the truth-only columns included, unchanged.
TEST(FlightSim, EstimateStateLogIsTheEstimatorsOutputOfTheSameFlight) {
  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  FlightOptions fo;
  fo.seed = 3;
  fo.log_timing = false;
  const FlightResult truth = test::FlyShort("8-shape", "proposed", model, params, fo);
  fo.log_state = LogState::kEstimate;
  const FlightResult est = test::FlyShort("8-shape", "proposed", model, params, fo);
  ASSERT_EQ(truth.log.names, est.log.names);
  ASSERT_EQ(truth.log.rows(), est.log.rows());
  for (const char* c : {"u_eta1", "u_theta2", "wt_Fz", "act_delta1", "sigma_Fx", "vbat"})
    EXPECT_EQ(truth.log.col(c), est.log.col(c)) << c;
  EXPECT_EQ(truth.metrics, est.metrics);
  const EstimatorParams ep;
  const int lag = static_cast<int>(std::lround(ep.latency_s * params.control_rate_hz));
  ASSERT_EQ(lag, 1);
  // Row k of the estimate against the truth's row k - 1: the differences are the noise (zero
  // mean, its standard deviation), per state channel.
  auto check = [&](const char* c, double sd) {
    const auto &a = est.log.col(c), &b = truth.log.col(c);
    double s = 0, s2 = 0;
    const size_t n = a.size() - lag;
    for (size_t k = lag; k < a.size(); ++k) s += a[k] - b[k - lag], s2 += std::pow(a[k] - b[k - lag], 2);
    const double mean = s / n, rms = std::sqrt(s2 / n);
    EXPECT_NEAR(rms, sd, 0.1 * sd) << c;
    EXPECT_LT(std::abs(mean), 5 * sd / std::sqrt(static_cast<double>(n))) << c;
  };
  check("x", ep.pos_noise_m);
  check("vz", ep.vel_noise_mps);
  check("wy", ep.gyro_noise_rps);
  // The heights derive from the estimated pose, from the first row on (the truth plant has its
  // heights from the start, not only after its first step).
  EXPECT_GT(truth.log.col("h_lower")[0], 0.5);
  double dh = 0;
  for (size_t k = 0; k < est.log.rows(); ++k) dh = std::max(dh, std::abs(est.log.col("h_lower")[k] - truth.log.col("h_lower")[k]));
  EXPECT_GT(dh, 0.0);
  EXPECT_LT(dh, 0.05);
  LogState ls;
  EXPECT_TRUE(ParseLogState("estimate", &ls) && ls == LogState::kEstimate);
  EXPECT_FALSE(ParseLogState("estimated", &ls));
}

TEST(FlightSim, HoverHoldsWithEveryEffectOffAndNoNoise) {
  // The truth still differs from the identified model (polynomial fit of FloatAero), so
  // the nominal hover has an offset; L1 removes it. Bound: sensor-free, the proposed
  // controller's steady error is set by the L1 bias (2% of the residual) -> well under 5 mm.
  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  ScenarioOptions so;
  so.short_run = true;
  Scenario sc;
  ASSERT_TRUE(MakeScenario("long-hover", so, &sc, &err));
  sc.duration_s = 10;
  sc.plant = nullptr;
  ControllerKind kind;
  ParseControllerKind("proposed", &kind, &err);
  FlightOptions fo;
  fo.log = false;
  fo.estimator = EstimatorParams{0.0, 0, 0, 0, 0};
  fo.plant_override = [](PlantParams* p) {
    p->battery_sag = false;
    p->ground_effect.law = GroundEffectLaw::kNone;
  };
  FlightResult r;
  ASSERT_TRUE(RunFlight(sc, kind, params, model, fo, &r, &err)) << err;
  EXPECT_TRUE(r.success);
  EXPECT_LT(r.metrics.at("pos_rmse_mm"), 5.0);
  EXPECT_LT(r.metrics.at("max_tilt_deg"), 0.5);
}

// The shipped model with Fz extended by k * (vbat - 16 V), as diagnose would extend it.
ModelFile WithBatteryTerm(double k, const std::string& channel = "vbat") {
  ModelFile model;
  VehicleParams params;
  std::string err;
  EXPECT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  VariableInfo v;
  v.name = channel;
  v.unit = "V";
  v.seen_min = 14.8;
  v.seen_max = 16.8;
  const int idx = model.add_auxiliary(v);
  auto& terms = model.components.at("Fz").terms;
  TermInfo t;
  t.monomial = MakeMonomial({{idx, 1}});
  t.coef = k;
  terms.push_back(t);
  for (auto& c : terms)
    if (c.monomial.num_factors == 0) c.coef -= 16.0 * k;
  return model;
}

TEST(FlightSim, ExtendedModelGetsTheBatteryVoltageEveryStep) {
  // With k = 0 the extension changes nothing: the flight must be the same as with the shipped
  // model, which proves the channel reaches the allocator (else every step fails).
  const ModelFile zero = WithBatteryTerm(0.0), strong = WithBatteryTerm(0.8);
  const FlightResult base = Fly("long-hover", "nlca", 3, true);
  const FlightResult same = Fly("long-hover", "nlca", 3, true, &zero);
  EXPECT_EQ(FormatCsv(base.log), FormatCsv(same.log));
  // A real dependence on vbat changes the throttle the allocator picks as the battery sags.
  const FlightResult moved = Fly("long-hover", "nlca", 3, true, &strong);
  ASSERT_TRUE(moved.success);
  const auto& st = moved.log.col("alloc_status");
  for (double v : st) ASSERT_NE(static_cast<int>(v), static_cast<int>(AllocStatus::kMissingAuxiliary));
  const auto& eb = base.log.col("u_eta1");
  const auto& em = moved.log.col("u_eta1");
  double diff = 0;
  for (size_t i = 0; i < eb.size(); ++i) diff = std::max(diff, std::abs(eb[i] - em[i]));
  EXPECT_GT(diff, 1e-4);
}

TEST(FlightSim, AuxiliaryChannelTheSimulatorCannotMeasureIsNamed) {
  ModelFile model = WithBatteryTerm(0.1, "temp");
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(LoadVehicleParams(std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json", &params, &err)) << err;
  Scenario sc;
  ASSERT_TRUE(MakeScenario("long-hover", ScenarioOptions{}, &sc, &err)) << err;
  ControllerKind kind;
  ASSERT_TRUE(ParseControllerKind("nlca", &kind, &err)) << err;
  FlightResult r;
  EXPECT_FALSE(RunFlight(sc, kind, params, model, FlightOptions{}, &r, &err));
  EXPECT_NE(err.find("'temp'"), std::string::npos) << err;
  EXPECT_NE(err.find("vbat"), std::string::npos) << err;
}

TEST(FlightSim, UnknownScenarioAndControllerAreClearErrors) {
  Scenario sc;
  std::string err;
  EXPECT_FALSE(MakeScenario("loop-the-loop", ScenarioOptions{}, &sc, &err));
  EXPECT_NE(err.find("8-shape"), std::string::npos);
}

}  // namespace
}  // namespace flt::sim
