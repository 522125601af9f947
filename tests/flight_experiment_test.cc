// The loop that settles an ambiguous flight finding (issue 22, flight side): a flight hides one
// cause of a pair the diagnosis reports as ambiguous; diagnose-flight designs the manoeuvre that
// separates the pair (flight_experiment.h), the simulator flies it with the true plant, and the
// joint diagnosis of both logs must name the true cause alone, with the right sign and within
// 3 SE, the designed flight meeting its predicted separation. Also the pieces it rests on: a
// joined log replays each flight as if alone, and the trajectory file round-trips.
// FLOAT_EXPERIMENT_SEEDS=N (default 1) sets the seeds per pair; the rates are printed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>

#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_experiment.h"
#include "sim/flight/flight_sim.h"
#include "sim/plant/plant_file.h"
#include "sim/scenarios/scenario.h"
#include <nlohmann/json.hpp>

#include "tests/sim_test_model.h"
#include "tests/test_util.h"

namespace flt::diagnose {
namespace {

using Inputs = test::SimFlightInputs;
const Inputs& Load() { return test::LoadSimFlightInputs(); }

using Effect = std::function<void(sim::PlantParams*)>;

// What a vehicle logs (the estimator's state, 10 ms late), without the simulator's truth columns.
CsvTable Fly(const sim::Scenario& sc, const Effect& effect, uint64_t seed) {
  const Inputs& in = Load();
  sim::FlightOptions fo;
  fo.seed = seed;
  fo.log_timing = false;
  fo.log_state = sim::LogState::kEstimate;
  fo.plant = in.nominal;
  if (effect) effect(&*fo.plant);
  sim::FlightResult r;
  std::string err;
  ControllerKind kind;
  EXPECT_TRUE(ParseControllerKind("proposed", &kind, &err)) << err;
  EXPECT_TRUE(sim::RunFlight(sc, kind, in.params, in.model, fo, &r, &err)) << err;
  CsvTable t = r.log;
  DropTruthOnlyColumns(&t);
  t.source = sc.name;
  return t;
}

CsvTable FlyScenario(const std::string& name, const Effect& effect, uint64_t seed) {
  sim::Scenario sc;
  std::string err;
  EXPECT_TRUE(sim::MakeScenario(name, sim::ScenarioOptions{}, &sc, &err)) << err;
  return Fly(sc, effect, seed);
}

FlightDiagnoseOptions Options() {
  FlightDiagnoseOptions o;
  o.state_latency_s = sim::EstimatorParams{}.latency_s;
  return o;
}

// The simulator flies as the tests' flights were logged: the estimator's state.
ExperimentSetup SimSetup() {
  ExperimentSetup es;
  es.params = Load().params;
  es.model = Load().model;
  es.estimate_state = true;
  es.opt = Options();
  return es;
}

int Seeds() {
  const char* s = std::getenv("FLOAT_EXPERIMENT_SEEDS");
  return s ? std::max(1, std::atoi(s)) : 1;
}

// Two flights joined: every interval of the second replays as the second alone (actuators
// restarted at its first command, the low-pass not reaching across the gap), the first's
// likewise up to the interval that spans the gap, which is marked and never used.
TEST(FlightExperiment, AJoinedLogReplaysEachFlightAsIfAlone) {
  const CsvTable a = FlyScenario("vertical-steps", nullptr, 1), b = FlyScenario("vertical-steps", nullptr, 2);
  CsvTable j;
  std::vector<double> off;
  std::string err;
  ASSERT_TRUE(JoinFlightLogs({a, b}, &j, &off, &err)) << err;
  ASSERT_EQ(j.rows(), a.rows() + b.rows());
  EXPECT_NEAR(off[1], a.col("t").back() + kJoinGapS - b.col("t").front(), 1e-9);
  FlightReplay ra, rb, rj;
  const double hz = FlightDiagnoseOptions{}.smooth_hz;
  ASSERT_TRUE(ReplayFlight(a, Load().nominal, &ra, &err, hz)) << err;
  ASSERT_TRUE(ReplayFlight(b, Load().nominal, &rb, &err, hz)) << err;
  ASSERT_TRUE(ReplayFlight(j, Load().nominal, &rj, &err, hz)) << err;
  ASSERT_EQ(rj.segment_start, (std::vector<int>{0, ra.n + 1}));
  EXPECT_TRUE(rj.gap[ra.n]);
  double worst = 0, worst_b = 0;
  int at = -1;
  for (int k = 0; k < ra.n; ++k) {
    const double e = (rj.residual.row(k) - ra.residual.row(k)).cwiseAbs().maxCoeff();
    if (e > worst) worst = e, at = k;
  }
  for (int k = 0; k < rb.n; ++k) worst_b = std::max(worst_b, (rj.residual.row(ra.n + 1 + k) - rb.residual.row(k)).cwiseAbs().maxCoeff());
  EXPECT_LT(worst, 1e-9) << "N or N*m, at interval " << at << " of " << ra.n;
  EXPECT_LT(worst_b, 1e-9) << "N or N*m";
  // The state alignment (estimator latency) aligns each flight within itself.
  const CsvTable aj = AlignStateTime(j, 0.01), aa = AlignStateTime(a, 0.01), ab = AlignStateTime(b, 0.01);
  EXPECT_EQ(aj.rows(), aa.rows() + ab.rows());
  EXPECT_DOUBLE_EQ(aj.col("z")[aa.rows()], ab.col("z")[0]);
  // Logs of different vehicles' columns are refused, naming the column.
  CsvTable c = b;
  c.names.erase(c.names.begin() + c.find("vbat"));
  c.cols.erase(c.cols.begin() + b.find("vbat"));
  c.source = "other.csv";
  EXPECT_FALSE(JoinFlightLogs({a, c}, &j, &off, &err));
  EXPECT_NE(err.find("other.csv: has no column 'vbat'"), std::string::npos) << err;
}

TEST(FlightExperiment, TheTrajectoryFileRoundTrips) {
  std::vector<ReferenceSample> s(301);
  for (size_t k = 0; k < s.size(); ++k) {
    const double t = k * 0.01;
    s[k].t = t;
    s[k].p = Vec3(0.1 * t, -0.2 * t * t, 1 + 0.3 * std::sin(t));
    s[k].v = Vec3(0.1, -0.4 * t, 0.3 * std::cos(t));
    s[k].a = Vec3(0, -0.4, -0.3 * std::sin(t));
    s[k].q = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * t, Vec3::UnitZ()));
  }
  const std::string text = FormatTrajectoryCsv(s, {"a comment"});
  TrajectoryReference r;
  std::string err;
  ASSERT_TRUE(ParseTrajectoryCsv(text, "t.csv", &r, &err)) << err;
  ASSERT_EQ(r.samples().size(), s.size());
  for (size_t k = 0; k < s.size(); ++k) {
    EXPECT_LT((r.samples()[k].p - s[k].p).norm(), 1e-12);
    EXPECT_LT((r.samples()[k].a - s[k].a).norm(), 1e-12);
    EXPECT_LT(r.samples()[k].q.angularDistance(s[k].q), 1e-9);
  }
  sim::Scenario sc;
  EXPECT_TRUE(sim::TrajectoryScenario(r, "t.csv", &sc, &err)) << err;
  EXPECT_DOUBLE_EQ(sc.duration_s, 3.0);
  s.resize(101);
  ASSERT_TRUE(r.Set(s, &err)) << err;
  EXPECT_FALSE(sim::TrajectoryScenario(r, "short.csv", &sc, &err));
  EXPECT_NE(err.find("at least 2 s"), std::string::npos) << err;
}

const FlightFinding* Ambiguous(const FlightDiagnosis& d) {
  for (const auto& f : d.findings)
    if (f.engine.ambiguous) return &f;
  return nullptr;
}

// One pair: the flight of `scenario` hides `effect`; the first diagnosis must be ambiguous
// between `truth` and `other`; then the designed experiment, flown with the true plant, and the
// joint diagnosis. Returns whether every step held (each failure says why).
bool Is(const std::string& id, const std::string& prefix) { return id.rfind(prefix, 0) == 0; }

// truth, other: hypothesis ids or their prefixes ("ground_effect:lower" for any of its shapes);
// truth_value NaN: a law, any size.
bool SettlesThePair(const CsvTable& first, const Effect& effect, const std::string& truth, const std::string& other,
                    double truth_value, uint64_t seed) {
  FlightDiagnosis d;
  std::string err;
  EXPECT_TRUE(DiagnoseFlight(first, Load().nominal, Options(), &d, &err)) << err;
  const FlightFinding* f = Ambiguous(d);
  if (!f) {
    ADD_FAILURE() << "seed " << seed << ": not ambiguous: " << FormatFlightDiagnosis(d);
    return false;
  }
  bool pair = Is(f->param, truth) || Is(f->param, other);
  bool alt = false;
  for (const auto& a : f->engine.alternatives) alt |= Is(a.id, Is(f->param, truth) ? other : truth);
  EXPECT_TRUE(pair && alt) << "seed " << seed << ": " << FormatFlightDiagnosis(d);
  const ExperimentSetup es = SimSetup();
  FlightExperiment ex;
  EXPECT_TRUE(DesignFlightExperiment(first, d, *f, es, &ex, &err)) << err;
  if (!ex.designed) {
    ADD_FAILURE() << "seed " << seed << ": no experiment: " << ex.note;
    return false;
  }
  EXPECT_GE(ex.separation_se, kMinSeparationSe) << ex.note;
  TrajectoryReference traj;
  sim::Scenario sc;
  EXPECT_TRUE(traj.Set(ex.trajectory, &err) && sim::TrajectoryScenario(traj, "experiment.csv", &sc, &err)) << err;
  const CsvTable second = Fly(sc, effect, seed + 100);
  // The prediction met: the flown experiment separates the two as sized on the first flight by
  // at least half the predicted standard errors (the noise of one flight, not the design's).
  double met = 0, diff[6];
  int rows = 0;
  EXPECT_TRUE(SeparationOnLog(second, *f->base_plant, *f->chosen_plant, *f->alternative_plants.front(), d, Options(), &met, diff,
                              &rows, &err))
      << err;
  EXPECT_GE(met, 0.5 * ex.separation_se) << ex.note;
  CsvTable joined;
  std::vector<double> off;
  EXPECT_TRUE(JoinFlightLogs({first, second}, &joined, &off, &err)) << err;
  FlightDiagnosis dj;
  EXPECT_TRUE(DiagnoseFlight(joined, Load().nominal, Options(), &dj, &err)) << err;
  const FlightFinding* named = nullptr;
  for (const auto& g : dj.findings)
    if (Is(g.param, truth) || Is(g.param, other)) named = named ? named : &g;
  const bool sized = std::isnan(truth_value) ||
                     (std::abs(named ? named->value - truth_value : 1e300) <= 3 * (named ? named->se : 0) + 1e-12 && named->value * truth_value > 0);
  const bool right = named && Is(named->param, truth) && !named->engine.ambiguous && sized;
  std::printf("  seed %llu: %s ambiguous with %s; experiment %s, %.1f SE predicted (this flight %.1f), %.1f met; joint: %s %+.5g +- %.2g%s\n",
              static_cast<unsigned long long>(seed), f->param.c_str(), ex.alternative.c_str(), ex.name.c_str(), ex.separation_se,
              ex.this_flight_se, met, named ? named->param.c_str() : "nothing", named ? named->value : 0.0, named ? named->se : 0.0,
              named && named->engine.ambiguous ? " (ambiguous)" : "");
  EXPECT_TRUE(right) << "seed " << seed << ", experiment " << ex.name << " (" << ex.separation_se
                     << " SE): " << FormatFlightDiagnosis(dj);
  return right && pair && alt && met >= 0.5 * ex.separation_se;
}

// One motor's lag against both motors' (climb steps change both rotors' thrust together): the
// upper motor 25 ms slower. The design picks a yaw manoeuvre (the rotors' thrusts apart, Tz).
TEST(FlightExperiment, OneMotorsLagAgainstBothMotorsIsSettledByTheDesignedFlight) {
  const Effect lag = [](sim::PlantParams* p) { p->motor_tau_s[0] += 0.025; };
  int ok = 0;
  for (int seed = 1; seed <= Seeds(); ++seed)
    ok += SettlesThePair(FlyScenario("vertical-steps", lag, seed), lag, "motor_tau_s[0]", "motor_tau_s[both]", 0.025, seed);
  std::printf("[rates] upper motor +25 ms vs both motors: settled by the designed flight %d/%d\n", ok, Seeds());
}

// The first `seconds` of a flight.
CsvTable First(CsvTable t, double seconds) {
  size_t rows = 0;
  while (rows < t.rows() && t.col("t")[rows] < seconds) ++rows;
  for (auto& c : t.cols) c.resize(rows);
  t.line_of_row.resize(rows);
  return t;
}

// One rotor's thrust gain against its ground-effect law, in a hover at one height over the floor
// (the first 4 s of ground-steps: the lower rotor at 1.6 radii): both a constant factor there.
// The design picks a change of height; both ways round (the law: the lower rotor's ground
// effect 6 % weaker than Cheeseman-Bennett's near the floor, a table law).
TEST(FlightExperiment, ARotorsGainAgainstItsGroundEffectIsSettledByTheDesignedFlight) {
  int ok = 0, n = 0;
  for (int seed = 1; seed <= Seeds(); ++seed) {
    const Effect weak = [](sim::PlantParams* p) { p->aero.rotor_gain[1] = 0.95; };
    ok += SettlesThePair(First(FlyScenario("ground-steps", weak, seed), 4.0), weak, "rotor_gain:lower", "ground_effect:lower", -0.05,
                         seed);
    ++n;
  }
  std::printf("[rates] lower rotor -5%% in a hover at 1.6 R vs its ground effect: settled by the designed flight %d/%d\n", ok, n);
}

// Mass against a thrust gain of both rotors: proportional in every translation (the force needed
// scales with the mass as the thrust with the gain), so the first flight cannot tell them
// apart. The rotors' reaction torque scales with their thrust gain and not with the mass: a yaw
// manoeuvre separates them in this plant (as long as a real vehicle's torque scales with its
// thrust: air density, an ESC's calibration; a different propeller need not).
TEST(FlightExperiment, MassAgainstAThrustGainOfBothRotorsIsSettledThroughTheYawTorque) {
  int ok = 0, n = 0;
  for (int seed = 1; seed <= Seeds(); ++seed) {
    const Effect mass = [](sim::PlantParams* p) { p->body.mass += 0.1; };
    const Effect gain = [](sim::PlantParams* p) { p->aero.rotor_gain = {0.95, 0.95}; };
    ok += SettlesThePair(FlyScenario("vertical-steps", mass, seed), mass, "mass_kg", "rotor_gain:both", 0.1, seed);
    ok += SettlesThePair(FlyScenario("vertical-steps", gain, seed), gain, "rotor_gain:both", "mass_kg", -0.05, seed);
    n += 2;
  }
  std::printf("[rates] mass +100 g / thrust -5%% of both rotors: settled by the designed flight %d/%d\n", ok, n);
}

// Alternatives whose effects are proportional in every manoeuvre (here the same cause at two
// sizes: one explains the other exactly wherever it is flown) get no trajectory: the output
// names the measurement instead.
TEST(FlightExperiment, AlternativesNoManoeuvreSeparatesGetNoTrajectory) {
  const Effect mass = [](sim::PlantParams* p) { p->body.mass += 0.1; };
  const CsvTable first = FlyScenario("vertical-steps", mass, 1);
  FlightDiagnosis d;
  std::string err;
  ASSERT_TRUE(DiagnoseFlight(first, Load().nominal, Options(), &d, &err)) << err;
  const FlightFinding* f = Ambiguous(d);
  ASSERT_TRUE(f && f->base_plant) << FormatFlightDiagnosis(d);
  FlightFinding g = *f;
  auto a = std::make_shared<sim::PlantParams>(*f->base_plant), b = std::make_shared<sim::PlantParams>(*f->base_plant);
  a->body.mass += 0.1;
  b->body.mass += 0.05;
  g.chosen_plant = a;
  g.alternative_plants = {b};
  const ExperimentSetup es = SimSetup();
  FlightExperiment ex;
  ASSERT_TRUE(DesignFlightExperiment(first, d, g, es, &ex, &err)) << err;
  EXPECT_FALSE(ex.designed) << ex.note;
  EXPECT_TRUE(ex.trajectory.empty());
  EXPECT_FALSE(ex.measurement.empty());
  EXPECT_NE(ex.note.find("no trajectory"), std::string::npos) << ex.note;
  for (const auto& c : ex.candidates) EXPECT_LT(c.separation_se, 1e-6) << c.name;
}

// The README's four commands, through the tools' own files: the first diagnosis writes the
// experiment, the simulator flies it, the joint diagnosis names one cause; and the errors a user
// meets on the way.
TEST(FlightExperiment, TheFourCommandLoopRunsThroughTheToolsFiles) {
  test::TempDir dir;
  const std::string src = FLOAT_SOURCE_DIR, model = src + "/data/model.json", plant = src + "/data/plant.json";
  std::string text = test::ReadFile(plant);
  const std::string nominal = "\"motor_tau_s\": [0.035, 0.035]";
  const size_t at = text.find(nominal);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, nominal.size(), "\"motor_tau_s\": [0.06, 0.035]");
  test::WriteFile(dir.file("lag.json"), text);
  auto run = [](const std::string& tool, const std::string& args) {
    const test::RunResult r = test::RunTool(tool, args);
    EXPECT_EQ(r.status, 0) << tool << " " << args << "\n" << r.out;
    return r;
  };
  run("float-sim", "run vertical-steps --plant " + dir.file("lag.json") + " --log-state estimate --no-timing --log " + dir.file("a.csv"));
  const test::RunResult d1 = run("float-ident", "diagnose-flight " + dir.file("a.csv") + " --model " + model + " --plant " + plant +
                                                     " --params " + src + "/data/vehicle.json --experiment " + dir.file("exp.csv") +
                                                     " --json " + dir.file("a.json"));
  ASSERT_TRUE(test::FileExists(dir.file("exp.csv"))) << d1.out;
  const nlohmann::json j1 = nlohmann::json::parse(test::ReadFile(dir.file("a.json")));
  ASSERT_TRUE(j1.contains("experiment_design")) << j1.dump(1);
  const nlohmann::json& e = j1["experiment_design"];
  EXPECT_TRUE(e["designed"].get<bool>());
  EXPECT_GE(e["predicted_separation_se"].get<double>(), kMinSeparationSe);
  EXPECT_NE(test::ReadFile(dir.file("exp.csv")).find("# predicted separation"), std::string::npos);
  run("float-sim", "run --reference " + dir.file("exp.csv") + " --plant " + dir.file("lag.json") +
                       " --log-state estimate --no-timing --seed 7 --log " + dir.file("b.csv"));
  const test::RunResult d2 = run("float-ident", "diagnose-flight " + dir.file("a.csv") + " " + dir.file("b.csv") + " --model " + model +
                                                     " --plant " + plant + " --json " + dir.file("ab.json"));
  const nlohmann::json j2 = nlohmann::json::parse(test::ReadFile(dir.file("ab.json")));
  ASSERT_EQ(j2["logs"].size(), 2u) << j2.dump(1);
  bool named = false, amb = false;
  for (const auto& f : j2["findings"]) {
    named |= f["parameter"] == "motor_tau_s[0]";
    amb |= f["ambiguous"].get<bool>();
  }
  EXPECT_TRUE(named && !amb) << d2.out;
  // Two ways to name the flight, or logs of two vehicles: refused, saying why.
  const test::RunResult both = test::RunTool("float-sim", "run hover --reference " + dir.file("exp.csv"));
  EXPECT_NE(both.status, 0);
  EXPECT_NE(both.out.find("one of the two"), std::string::npos) << both.out;
}

}  // namespace
}  // namespace flt::diagnose
