// diagnose-flight on flights that hide an effect: "measured" flights from the flight simulator
// with a plant that carries an effect the nominal plant (data/plant.json) lacks, each at a size
// a careful engineer would care about, in the scenario where it shows; plus clean flights.
// Required: the cause named (parameter, sign, size), a held-out gain, the same findings without
// the simulator's truth-only columns, and no finding on clean flights.
// The flights log what a vehicle logs, the estimator's state (float-sim run --log-state
// estimate: 10 ms late, noisy), diagnosed with that latency; FLOAT_DIAGNOSE_FLIGHT_STATE=truth
// flies the simulator's exact state instead (for comparison).
// FLOAT_DIAGNOSE_FLIGHT_SEEDS=N (default 2) sets the seeds per kind; the rates are printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <map>

#include "ident/diagnose/flight_adapter.h"
#include "sim/plant/plant_file.h"
#include "tests/sim_test_model.h"

namespace flt::diagnose {
namespace {

struct Kind {
  std::string name, scenario, param_prefix, axis;
  std::function<void(sim::PlantParams*)> effect;
  double truth;  // the parameter's true change
};

std::vector<Kind> Kinds() {
  return {
      {"ground effect over the table (lower rotor -6% instead of +7%)", "table-overflight", "ground_effect:lower", "Fz",
       [](sim::PlantParams* p) {
         p->ground_effect.law = sim::GroundEffectLaw::kTable;
         p->ground_effect.h_over_r = {0.5, 1, 1.5, 2, 3, 4};
         p->ground_effect.gain = {std::vector<double>{1.06, 1.02, 1.01, 1.005, 1, 1},
                                  std::vector<double>{0.92, 0.94, 0.97, 0.99, 1, 1}};
       },
       std::nan("")},
      {"quadratic drag 0.3 N/(m/s)^2 along x", "8-shape", "drag.quadratic[0]", "Fx",
       [](sim::PlantParams* p) { p->drag.quadratic = Vec3(0.3, 0.3, 0); }, 0.3},
      {"centre of mass 4 mm forward", "8-shape", "cg_offset_m[0]", "Ty", [](sim::PlantParams* p) { p->cg_offset.x() = 0.004; },
       0.004},
      {"upper rotor 5% weak", "8-shape", "rotor_gain:upper", "Fz", [](sim::PlantParams* p) { p->aero.rotor_gain[0] = 0.95; },
       -0.05},
      {"theta servos 3x slower (60 ms)", "pitch-transition", "servo_tau_s[", "Fx",
       [](sim::PlantParams* p) { p->servo_tau_s[0] = p->servo_tau_s[1] = 0.06; }, 0.04},
      // Nominal 35 ms puts the motor pole at 29 rad/s; at 100 ms (2.9x, a heavier propeller or
      // an ESC's filtering) it is at 10 rad/s, near the attitude and yaw loops: the phase lag at
      // the altitude loop's 4 rad/s grows from 8 to 22 deg, and in the vertical steps the
      // attitude error grows from 0.05 to 2.4 deg RMS. Only fast thrust changes show it.
      {"both motors 2.9x slower (100 ms)", "vertical-steps", "motor_tau_s[", "Fz",
       [](sim::PlantParams* p) { p->motor_tau_s[0] = p->motor_tau_s[1] = 0.1; }, 0.065},
      {"upper motor 2.9x slower (100 ms)", "vertical-steps", "motor_tau_s[0]", "Fz",
       [](sim::PlantParams* p) { p->motor_tau_s[0] = 0.1; }, 0.065},
  };
}

using Inputs = test::SimFlightInputs;
const Inputs& Load() { return test::LoadSimFlightInputs(); }

// The logged state: what a vehicle logs (the estimator's output: latency and noise), or with
// FLOAT_DIAGNOSE_FLIGHT_STATE=truth the simulator's exact state (for comparison).
sim::LogState LogState() {
  const char* s = std::getenv("FLOAT_DIAGNOSE_FLIGHT_STATE");
  sim::LogState ls = sim::LogState::kEstimate;
  if (s && !sim::ParseLogState(s, &ls)) ADD_FAILURE() << "FLOAT_DIAGNOSE_FLIGHT_STATE=" << s;
  return ls;
}

CsvTable Fly(const std::string& scenario, const std::function<void(sim::PlantParams*)>& effect, uint64_t seed) {
  const Inputs& in = Load();
  sim::FlightOptions fo;
  fo.seed = seed;
  fo.log_timing = false;
  fo.log_state = LogState();
  fo.plant = in.nominal;
  if (effect) effect(&*fo.plant);
  return test::FlyShort(scenario, "proposed", in.model, in.params, fo).log;
}

CsvTable WithoutTruthColumns(CsvTable t) {
  DropTruthOnlyColumns(&t);
  return t;
}

// The options a user gives for the log: an estimate-state log is the estimator's latency late
// (float-sim writes it in a comment; a vehicle's estimator documents it).
FlightDiagnoseOptions OptionsFor() {
  FlightDiagnoseOptions o;
  o.state_latency_s = LogState() == sim::LogState::kEstimate ? sim::EstimatorParams{}.latency_s : 0.0;
  return o;
}

FlightDiagnosis Diagnose(const CsvTable& log) {
  FlightDiagnosis d;
  std::string err;
  EXPECT_TRUE(DiagnoseFlight(log, Load().nominal, OptionsFor(), &d, &err)) << err;
  return d;
}

// The diagnosis of the clean flight (nominal plant) of a scenario and seed, flown once for both
// tests that need it.
const FlightDiagnosis& CleanDiagnosis(const std::string& scenario, int seed) {
  static std::map<std::pair<std::string, int>, FlightDiagnosis> clean;
  auto key = std::make_pair(scenario, seed);
  if (!clean.count(key)) clean[key] = Diagnose(WithoutTruthColumns(Fly(scenario, nullptr, seed)));
  return clean[key];
}

// The held-out residual RMS on axis a of that clean flight: the noise floor.
double HeldoutFloor(const std::string& scenario, int seed, int a) { return CleanDiagnosis(scenario, seed).heldout_rmse_before[a]; }

int Seeds() {
  const char* s = std::getenv("FLOAT_DIAGNOSE_FLIGHT_SEEDS");
  return s ? std::max(1, std::atoi(s)) : 2;
}

const FlightFinding* OnAxis(const FlightDiagnosis& d, const std::string& axis) {
  for (const auto& f : d.findings)
    if (f.axis == axis) return &f;
  return nullptr;
}

int AxisIndex(const std::string& a) {
  const char* ax[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
  for (int i = 0; i < 6; ++i)
    if (a == ax[i]) return i;
  return -1;
}

// The low-pass of the wrench comparison: -3 dB at its bandwidth, zero phase (a sinusoid keeps
// its timing), a constant unchanged up to the ends; one matrix column per series.
TEST(FlightReplay, LowPassIsZeroPhaseWithItsStatedBandwidth) {
  const int n = 2000;
  const double dt = 0.01, hz = 5.0;
  std::vector<double> t(n);
  Eigen::MatrixXd m(n, 3);
  for (int k = 0; k < n; ++k) {
    t[k] = k * dt;
    m(k, 0) = std::sin(2 * M_PI * hz * t[k]);
    m(k, 1) = std::sin(2 * M_PI * 0.5 * t[k]);
    m(k, 2) = 3.0;
  }
  const Eigen::MatrixXd in = m;
  SmoothRows(&m, t, hz);
  double g = 0, g_slow = 0, shift = 0;
  const int a = 200, b = n - 200;
  for (int k = a; k < b; ++k) {
    g += m(k, 0) * in(k, 0), g_slow += m(k, 1) * in(k, 1);
    shift += m(k, 0) * std::cos(2 * M_PI * hz * t[k]);  // a delay would correlate with the cosine
  }
  const double half = 0.5 * (b - a);
  EXPECT_NEAR(g / half, 1 / std::sqrt(2.0), 0.01);
  EXPECT_NEAR(g_slow / half, 1.0, 0.01);
  EXPECT_NEAR(shift / half, 0.0, 1e-3);
  for (int k = 0; k < n; ++k) ASSERT_NEAR(m(k, 2), 3.0, 1e-12) << k;
  EXPECT_NEAR(KernelSigmaRows(t, hz), std::sqrt(std::log(2.0)) / (2 * M_PI * hz * dt), 1e-9);
}

// The state moved onto the commands' time line: row k holds the state logged at t_k + latency;
// the commands stay; the rows past the last state go.
TEST(FlightReplay, StateAlignmentMovesTheStateEarlierByTheLatency) {
  CsvTable log;
  log.names = {"t", "x", "qw", "qx", "qy", "qz", "u_eta1"};
  log.cols.assign(log.names.size(), {});
  for (int k = 0; k < 50; ++k) {
    const double tk = 0.01 * k;
    log.cols[0].push_back(tk);
    log.cols[1].push_back(2.0 * tk);
    log.cols[2].push_back(1.0);
    log.cols[3].push_back(0.01 * k);
    log.cols[4].push_back(0.0);
    log.cols[5].push_back(0.0);
    log.cols[6].push_back(0.5 + tk);
    log.line_of_row.push_back(k + 2);
  }
  const CsvTable a = AlignStateTime(log, 0.015);  // one and a half rows
  ASSERT_EQ(a.rows(), 48u);                         // t_k + 0.015 <= 0.49
  for (size_t k = 0; k < a.rows(); ++k) {
    EXPECT_NEAR(a.col("x")[k], 2.0 * (0.01 * k + 0.015), 1e-12) << k;
    EXPECT_EQ(a.col("u_eta1")[k], log.col("u_eta1")[k]);
    EXPECT_EQ(a.col("t")[k], log.col("t")[k]);
    const double nq = std::hypot(a.col("qw")[k], a.col("qx")[k]);
    EXPECT_NEAR(nq, 1.0, 1e-12);
  }
  EXPECT_EQ(AlignStateTime(log, 0.0).rows(), log.rows());
}

TEST(DiagnoseFlight, HiddenEffectsAreNamedWithAHeldOutGain) {
  const int seeds = Seeds();
  for (const Kind& k : Kinds()) {
    int named = 0, signed_ok = 0, sized = 0, gain = 0, within_se = 0, ambiguous = 0;
    double worst_rel = 0;
    std::vector<double> z_scores;  // |size - truth| / se: about 0.67 median if the se is honest
    for (int s = 1; s <= seeds; ++s) {
      const FlightDiagnosis d = Diagnose(WithoutTruthColumns(Fly(k.scenario, k.effect, s)));
      const FlightFinding* hit = nullptr;
      for (const auto& f : d.findings)
        if (f.axis == k.axis && f.param.rfind(k.param_prefix, 0) == 0) hit = &f;
      if (hit && hit->engine.ambiguous && std::getenv("FLOAT_DIAGNOSE_FLIGHT_VERBOSE"))
        std::printf("%s, seed %d: %s", k.name.c_str(), s, FormatFlightDiagnosis(d).c_str());
      if (!hit) {
        ADD_FAILURE() << k.name << ", seed " << s << ": not named on " << k.axis << "; " << FormatFlightDiagnosis(d);
        continue;
      }
      ++named;
      // The ground-effect kind lowers the lower rotor's gain at the table's height: c < 0 in every shape.
      const bool sign = std::isnan(k.truth) ? hit->value < 0 : (hit->value > 0) == (k.truth > 0);
      EXPECT_TRUE(sign) << k.name << ": " << hit->value;
      signed_ok += sign;
      // Size: within 3 standard errors or 25% (the linearised lag and a shape fitted at two
      // heights are not exact); the ground-effect law is checked through the held-out gain.
      const bool size_ok = std::isnan(k.truth) || std::abs(hit->value - k.truth) <= std::max(3 * hit->se, 0.25 * std::abs(k.truth));
      sized += size_ok;
      within_se += !std::isnan(k.truth) && std::abs(hit->value - k.truth) <= 3 * hit->se;
      ambiguous += hit->engine.ambiguous;
      if (!std::isnan(k.truth)) worst_rel = std::max(worst_rel, std::abs(hit->value - k.truth) / std::abs(k.truth));
      if (!std::isnan(k.truth) && hit->se > 0) z_scores.push_back(std::abs(hit->value - k.truth) / hit->se);
      EXPECT_TRUE(size_ok) << k.name << ": " << hit->value << " +- " << hit->se << " vs " << k.truth;
      // Held-out gain: the extension removes at least 3/4 of the residual's variance above the
      // noise floor (the same RMS halving as without noise), the floor being the held-out
      // residual of the clean flight of that scenario and seed (the estimator's noise through
      // the low-pass; 0 on a truth-state log).
      const int a = AxisIndex(k.axis);
      const double floor = HeldoutFloor(k.scenario, s, a);
      const double before2 = std::pow(d.heldout_rmse_before[a], 2), after2 = std::pow(d.heldout_rmse_after[a], 2);
      const bool g = after2 < before2 && after2 - floor * floor <= 0.25 * (before2 - floor * floor);
      gain += g;
      EXPECT_TRUE(g) << k.name << ": held-out " << d.heldout_rmse_before[a] << " -> " << d.heldout_rmse_after[a]
                     << " (clean flight's " << floor << ")";
    }
    std::sort(z_scores.begin(), z_scores.end());
    const std::string zs = z_scores.empty() ? std::string("n/a")
                                            : std::to_string(z_scores[z_scores.size() / 2]).substr(0, 4) + " median, " +
                                                  std::to_string(z_scores.back()).substr(0, 4) + " max";
    std::printf("[rates] %-60s named %d/%d, right sign %d/%d, size within uncertainty %d/%d (within 3 se %d, |error|/se %s, "
                "worst size error %s), held-out gain %d/%d, marked ambiguous %d\n",
                k.name.c_str(), named, seeds, signed_ok, seeds, sized, seeds, within_se, zs.c_str(),
                std::isnan(k.truth) ? "n/a: a law" : (std::to_string(100 * worst_rel).substr(0, 4) + "%").c_str(), gain, seeds, ambiguous);
  }
}

TEST(DiagnoseFlight, CleanFlightsShowNothing) {
  const int seeds = Seeds();
  int false_findings = 0, flights = 0;
  for (const char* sc : {"8-shape", "table-overflight", "pitch-transition", "vertical-steps", "ground-steps"})
    for (int s = 1; s <= seeds; ++s) {
      const FlightDiagnosis& d = CleanDiagnosis(sc, s);
      ++flights;
      false_findings += !d.findings.empty();
      EXPECT_TRUE(d.findings.empty()) << sc << ", seed " << s << ": " << FormatFlightDiagnosis(d);
    }
  std::printf("[rates] clean flights with a finding: %d/%d\n", false_findings, flights);
}

// Where two causes cannot be told apart in one flight: the lower rotor 5% weak, hovering at one
// height 1.6 radii over the floor, scales that rotor's thrust exactly as a ground-effect law
// would (both a constant factor at one height): the finding must be marked ambiguous, name the
// other cause and the manoeuvre that separates them (a change of height). The same flight with
// the steps to 4.1 radii names the rotor gain alone. The mass and the upper rotor, ambiguous on
// Fz alone, are ruled out by Tz in both.
TEST(DiagnoseFlight, AmbiguousCausesNameTheManoeuvreThatSeparatesThem) {
  const int seeds = Seeds();
  int hover_ok = 0, steps_ok = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const auto weak_lower = [](sim::PlantParams* p) { p->aero.rotor_gain[1] = 0.95; };
    const CsvTable whole = WithoutTruthColumns(Fly("ground-steps", weak_lower, seed));
    CsvTable hover = whole;  // the hover before the first step (4 s)
    size_t rows = 0;
    while (rows < hover.rows() && hover.col("t")[rows] < 4.0) ++rows;
    for (auto& c : hover.cols) c.resize(rows);
    hover.line_of_row.resize(rows);
    const FlightDiagnosis dh = Diagnose(hover);
    const FlightFinding* h = OnAxis(dh, "Fz");
    ASSERT_TRUE(h) << FormatFlightDiagnosis(dh);
    const bool gain_or_ge = h->param == "rotor_gain:lower" || h->param.rfind("ground_effect:lower", 0) == 0;
    EXPECT_TRUE(gain_or_ge) << FormatFlightDiagnosis(dh);
    EXPECT_TRUE(h->engine.ambiguous) << FormatFlightDiagnosis(dh);
    bool names_other = false, names_mass = false;
    for (const auto& al : h->engine.alternatives) {
      names_other |= h->param == "rotor_gain:lower" ? al.id.rfind("ground_effect:lower", 0) == 0 : al.id == "rotor_gain:lower";
      names_mass |= al.id == "mass_kg";
    }
    EXPECT_TRUE(names_other) << FormatFlightDiagnosis(dh);
    EXPECT_FALSE(names_mass) << "Tz rules the mass out: " << FormatFlightDiagnosis(dh);
    const bool manoeuvre = h->experiment.find("height") != std::string::npos && h->experiment.find("ground-steps") != std::string::npos;
    EXPECT_TRUE(manoeuvre) << h->experiment;
    const nlohmann::json j = FlightFindingsJson(dh);
    EXPECT_TRUE(j["findings"][0]["ambiguous"].get<bool>());
    EXPECT_TRUE(j["findings"][0].contains("experiment"));
    hover_ok += gain_or_ge && h->engine.ambiguous && names_other && !names_mass && manoeuvre;

    const FlightDiagnosis dw = Diagnose(whole);
    const FlightFinding* w = OnAxis(dw, "Fz");
    ASSERT_TRUE(w) << FormatFlightDiagnosis(dw);
    EXPECT_EQ(w->param, "rotor_gain:lower") << FormatFlightDiagnosis(dw);
    EXPECT_FALSE(w->engine.ambiguous) << FormatFlightDiagnosis(dw);
    const bool size_ok = std::abs(w->value + 0.05) <= std::max(3 * w->se, 0.0125);
    EXPECT_TRUE(size_ok) << w->value << " +- " << w->se;
    const bool gain = dw.heldout_rmse_after[2] < 0.5 * dw.heldout_rmse_before[2];
    EXPECT_TRUE(gain);
    steps_ok += w->param == "rotor_gain:lower" && !w->engine.ambiguous && size_ok && gain;
  }
  std::printf("[rates] lower rotor -5%%: hover at 1.6 R ambiguous with its ground effect, naming the height change: %d/%d; "
              "with the steps named alone (size, held-out gain): %d/%d\n", hover_ok, seeds, steps_ok, seeds);
}

// A pair no flight separates: a thrust gain of both rotors and the mass (the force needed scales
// with the mass as the thrust with the gain, on every axis). A 5% thrust loss must never be
// claimed as a mass error alone (nor the reverse): ambiguous, and the way out is not a
// manoeuvre but the scale.
TEST(DiagnoseFlight, MassAndAThrustGainOfBothRotorsStayAmbiguous) {
  const int seeds = Seeds();
  int ok = 0, flights = 0;
  for (int seed = 1; seed <= seeds; ++seed)
    for (const auto& [name, effect] : std::vector<std::pair<std::string, std::function<void(sim::PlantParams*)>>>{
             {"thrust -5%", [](sim::PlantParams* p) { p->aero.rotor_gain = {0.95, 0.95}; }},
             {"mass +100 g", [](sim::PlantParams* p) { p->body.mass += 0.1; }}}) {
      ++flights;
      const FlightDiagnosis d = Diagnose(WithoutTruthColumns(Fly("vertical-steps", effect, seed)));
      const FlightFinding* f = OnAxis(d, "Fz");
      ASSERT_TRUE(f) << name << ": " << FormatFlightDiagnosis(d);
      const bool pair = f->param == "mass_kg" || f->param == "rotor_gain:both";
      bool other = false;
      for (const auto& al : f->engine.alternatives) other |= (al.id == "mass_kg" || al.id == "rotor_gain:both") && al.id != f->param;
      const bool says = f->experiment.find("weigh") != std::string::npos;
      EXPECT_TRUE(pair && f->engine.ambiguous && other && says) << name << ": " << FormatFlightDiagnosis(d);
      EXPECT_LT(d.heldout_rmse_after[2], 0.5 * d.heldout_rmse_before[2]) << name;
      ok += pair && f->engine.ambiguous && other && says;
    }
  std::printf("[rates] mass +100 g / thrust -5%% of both rotors: ambiguous with each other, 'weigh the vehicle': %d/%d\n", ok, flights);
}

// Channel roles as on the bench (ident/diagnose/roles.h): a response is never a cause, and a
// malformed roles comment is an error that names where it is.
TEST(DiagnoseFlight, ChannelRolesAreTheBenchRoles) {
  CsvTable log = WithoutTruthColumns(Fly("vertical-steps", nullptr, 1));
  log.comments.push_back("roles: vbat=response");
  const FlightDiagnosis d = Diagnose(log);
  bool noted = false;
  for (const auto& n : d.notes) noted |= n.find("vbat is a response") != std::string::npos;
  EXPECT_TRUE(noted);
  log.comments.back() = "roles: vbat=sometimes";
  FlightDiagnosis bad;
  std::string err;
  EXPECT_FALSE(DiagnoseFlight(log, Load().nominal, FlightDiagnoseOptions{}, &bad, &err));
  EXPECT_NE(err.find("sometimes"), std::string::npos) << err;
}

TEST(DiagnoseFlight, TruthOnlyColumnsDoNotChangeTheFindings) {
  const CsvTable log = Fly("8-shape", [](sim::PlantParams* p) { p->cg_offset.x() = 0.004; }, 3);
  ASSERT_TRUE(log.has("wt_Fz") && log.has("act_eta1") && log.has("payload_kg"));
  const FlightDiagnosis a = Diagnose(log), b = Diagnose(WithoutTruthColumns(log));
  ASSERT_EQ(a.findings.size(), b.findings.size());
  for (size_t i = 0; i < a.findings.size(); ++i) {
    EXPECT_EQ(a.findings[i].param, b.findings[i].param);
    EXPECT_EQ(a.findings[i].value, b.findings[i].value);
  }
  EXPECT_EQ(FlightFindingsJson(a).dump(), FlightFindingsJson(b).dump());
}

TEST(DiagnoseFlight, APayloadIsAnEventWithItsMassAndOffset) {
  const FlightDiagnosis d = Diagnose(WithoutTruthColumns(Fly("payload-100g", nullptr, 1)));
  const FlightFinding* m = nullptr;
  for (const auto& f : d.findings)
    if (f.param.rfind("event:mass@3s", 0) == 0) m = &f;
  std::string notes;
  for (const auto& n : d.notes) notes += "  note: " + n + "\n";
  ASSERT_TRUE(m) << FormatFlightDiagnosis(d) << notes;
  EXPECT_NEAR(m->value, 0.1, 0.01);  // 100 g at t = 3 s
  EXPECT_TRUE(m->plant_keys.empty());  // a world change, not a plant key
}

TEST(DiagnoseFlight, TheExtendedPlantFileFliesCloserToTheMeasuredFlight) {
  const Kind k = Kinds()[0];
  const CsvTable log = Fly(k.scenario, k.effect, 1);
  const FlightDiagnosis d = Diagnose(WithoutTruthColumns(log));
  ASSERT_FALSE(d.findings.empty());
  // Through the file: written, read back, flown.
  sim::PlantFile f;
  f.params = d.extended;
  sim::PlantFile g;
  std::string err;
  ASSERT_TRUE(sim::ParsePlantFile(sim::PlantFileJson(f), "ext.json", &g, &err)) << err;
  const CsvTable before = Fly(k.scenario, nullptr, 1);
  const Inputs& in = Load();
  sim::FlightOptions fo;
  fo.seed = 1;
  fo.log_timing = false;
  fo.plant = g.params;
  const CsvTable after = test::FlyShort(k.scenario, "proposed", in.model, in.params, fo).log;
  auto trace = [&](const CsvTable& sim) {
    double s = 0;
    for (size_t i = 0; i < log.rows(); ++i) s += std::pow(sim.col("z")[i] - log.col("z")[i], 2);
    return std::sqrt(s / log.rows());
  };
  EXPECT_LT(trace(after), 0.3 * trace(before)) << trace(before) << " -> " << trace(after);
}

}  // namespace
}  // namespace flt::diagnose
