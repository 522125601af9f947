#include "ident/diagnose/flight_battery.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "ident/diagnose/flight_ambiguity.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "sim/flight/flight_sim.h"
#include "sim/plant/plant_file.h"

namespace flt::diagnose {

namespace {

const char* kXyz[3] = {"x", "y", "z"};

// The ground-effect law of rotor i with c exp(-(h/R)/1) added (as a table, like the hypothesis).
void AddGroundEffect(sim::PlantParams* p, int i, double c) {
  sim::GroundEffectParams& g = p->ground_effect;
  if (g.law != sim::GroundEffectLaw::kTable) {
    sim::GroundEffectParams t = g;
    t.law = sim::GroundEffectLaw::kTable;
    t.h_over_r = {0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0};
    for (int r = 0; r < 2; ++r) {
      t.gain[r].clear();
      for (double x : t.h_over_r) t.gain[r].push_back(g.Gain(r, x * g.rotor_radius_m));
    }
    g = t;
  }
  for (size_t j = 0; j < g.h_over_r.size(); ++j) g.gain[i][j] = std::max(0.0, g.gain[i][j] + c * std::exp(-g.h_over_r[j]));
}

CsvTable WithoutTruthColumns(CsvTable t) {
  for (int i = static_cast<int>(t.names.size()) - 1; i >= 0; --i)
    if (t.names[i].rfind("wt_", 0) == 0 || t.names[i].rfind("act_", 0) == 0 || t.names[i] == "payload_kg") {
      t.names.erase(t.names.begin() + i);
      t.cols.erase(t.cols.begin() + i);
    }
  return t;
}

bool Fly(const BatteryInputs& in, const std::string& scenario, const sim::PlantParams& plant, uint64_t seed, CsvTable* log,
         std::string* error) {
  sim::ScenarioOptions so;
  so.short_run = in.short_run;
  sim::Scenario sc;
  if (!sim::MakeScenario(scenario, so, &sc, error)) return false;
  ControllerKind kind;
  if (!ParseControllerKind("proposed", &kind, error)) return false;
  sim::FlightOptions fo;
  fo.seed = seed;
  fo.log_timing = false;
  fo.log_state = sim::LogState::kEstimate;
  fo.plant = plant;
  sim::FlightResult r;
  if (!sim::RunFlight(sc, kind, in.params, in.model, fo, &r, error)) return false;
  *log = WithoutTruthColumns(r.log);
  return true;
}

FlightDiagnoseOptions OptionsFor(const BatteryInputs& in) {
  FlightDiagnoseOptions o = in.options;
  o.state_latency_s = sim::EstimatorParams{}.latency_s;  // what float-sim writes in the log's comment
  return o;
}

// The largest ratio, over the axes, of the change of the replayed wrench (through the
// low-pass, after the warm-up) to the smallest effect worth a finding, for the change c.
bool Matters(const BatteryInputs& in, const BatteryKind& kind, const CsvTable& aligned, const FlightReplay& r0, double c,
             double* ratio, std::string* error) {
  const FlightDiagnoseOptions o = OptionsFor(in);
  sim::PlantParams q = in.nominal;
  kind.apply(&q, c);
  FlightReplay r1;
  if (!ReplayFlight(aligned, q, &r1, error, o.smooth_hz)) return false;
  *ratio = 0;
  for (int a = 0; a < 6; ++a) {
    double s = 0;
    int m = 0;
    for (int k = 0; k < r0.n; ++k)
      if (r0.t[k] - r0.t.front() >= o.warmup_s) s += std::pow(r1.residual(k, a) - r0.residual(k, a), 2), ++m;
    const double floor = a < 3 ? o.min_force_n : o.min_torque_nm;
    if (m) *ratio = std::max(*ratio, std::sqrt(s / m) / floor);
  }
  return true;
}

}  // namespace

// Not payload-*, long-hover, tether, drawer: their world changes the vehicle (a payload, a
// drifting rotor mismatch, a tether's pull), so no flight of theirs is clean.
std::vector<std::string> BatteryScenarios() { return {"8-shape", "pitch-transition", "table-overflight", "vertical-steps", "ground-steps"}; }

std::vector<BatteryKind> BatteryKinds() {
  using P = sim::PlantParams;
  std::vector<BatteryKind> k;
  for (int j = 0; j < 2; ++j)
    k.push_back({std::string("wind_mps[") + std::to_string(j) + "]", std::string("steady wind along world ") + kXyz[j],
                 [j](P* p, double c) { p->wind[j] += c; }, [j](const P& p) { return p.wind[j]; }, 0, 1.0, {}});
  k.push_back({"mass_kg", "mass", [](P* p, double c) { p->body.mass += c; }, [](const P& p) { return p.body.mass; }, 0, 0.05, {}});
  for (int j = 0; j < 3; ++j)
    k.push_back({std::string("inertia_kgm2[") + std::to_string(j) + "]", std::string("inertia about body ") + kXyz[j],
                 [j](P* p, double c) { p->body.inertia(j, j) += c; }, [j](const P& p) { return p.body.inertia(j, j); }, 0, 0.003, {}});
  for (int j = 0; j < 2; ++j)
    k.push_back({std::string("cg_offset_m[") + std::to_string(j) + "]", std::string("centre of mass along body ") + kXyz[j],
                 [j](P* p, double c) { p->cg_offset[j] += c; }, [j](const P& p) { return p.cg_offset[j]; }, 0, 0.002, {}});
  const char* rotor[2] = {"upper", "lower"};
  for (int i = 0; i < 2; ++i)
    k.push_back({std::string("rotor_gain:") + rotor[i], std::string(rotor[i]) + " rotor's thrust gain",
                 [i](P* p, double c) { p->aero.rotor_gain[i] += c; }, [i](const P& p) { return p.aero.rotor_gain[i]; }, 0, 0.02, {}});
  k.push_back({"rotor_gain:both", "both rotors' thrust gain", [](P* p, double c) { p->aero.rotor_gain[0] += c, p->aero.rotor_gain[1] += c; },
               [](const P& p) { return p.aero.rotor_gain[0]; }, 0, 0.02, {}});
  for (int i = 0; i < 2; ++i)
    k.push_back({std::string("surface_gain[") + std::to_string(i) + "]", std::string(rotor[i]) + " surfaces' lift gain",
                 [i](P* p, double c) { p->surface_gain[i] += c; }, [i](const P& p) { return p.surface_gain[i]; }, 0, 0.1, {}});
  for (int i = 0; i < 2; ++i)
    k.push_back({std::string("motor_tau_s[") + std::to_string(i) + "]", std::string(rotor[i]) + " motor's lag",
                 [i](P* p, double c) { p->motor_tau_s[i] += c; }, [i](const P& p) { return p.motor_tau_s[i]; }, +1, 0.02, {}});
  k.push_back({"motor_tau_s[both]", "both motors' lag", [](P* p, double c) { p->motor_tau_s[0] += c, p->motor_tau_s[1] += c; },
               [](const P& p) { return p.motor_tau_s[0]; }, +1, 0.02, {}});
  const char* servo[4] = {"theta1", "theta2", "delta1", "delta2"};
  for (int i = 0; i < 4; ++i)
    k.push_back({std::string("servo_tau_s[") + std::to_string(i) + "]", std::string(servo[i]) + " servo's lag",
                 [i](P* p, double c) { p->servo_tau_s[i] += c; }, [i](const P& p) { return p.servo_tau_s[i]; }, +1, 0.02, {}});
  k.push_back({"servo_tau_s[theta]", "both theta servos' lag", [](P* p, double c) { p->servo_tau_s[0] += c, p->servo_tau_s[1] += c; },
               [](const P& p) { return p.servo_tau_s[0]; }, +1, 0.02, {}});
  k.push_back({"servo_tau_s[delta]", "both delta servos' lag", [](P* p, double c) { p->servo_tau_s[2] += c, p->servo_tau_s[3] += c; },
               [](const P& p) { return p.servo_tau_s[2]; }, +1, 0.02, {}});
  k.push_back({"servo_rate_dps", "servos' slew rate", [](P* p, double c) { p->servo_rate_dps += c; }, [](const P& p) { return p.servo_rate_dps; },
               -1, -50, {}});
  for (int j = 0; j < 3; ++j) {
    const std::string jj = std::to_string(j);
    k.push_back({"drag.linear[" + jj + "]", std::string("linear drag along body ") + kXyz[j], [j](P* p, double c) { p->drag.linear[j] += c; },
                 [j](const P& p) { return p.drag.linear[j]; }, 0, 0.1, {}});
    k.push_back({"drag.quadratic[" + jj + "]", std::string("quadratic drag along body ") + kXyz[j],
                 [j](P* p, double c) { p->drag.quadratic[j] += c; }, [j](const P& p) { return p.drag.quadratic[j]; }, +1, 0.1, {}});
    k.push_back({"drag.angular[" + jj + "]", std::string("angular damping about body ") + kXyz[j],
                 [j](P* p, double c) { p->drag.angular[j] += c; }, [j](const P& p) { return p.drag.angular[j]; }, 0, 0.002, {}});
  }
  k.push_back({"drag.flapping", "the rotors' flapping moment", [](P* p, double c) { p->drag.flapping += c; },
               [](const P& p) { return p.drag.flapping; }, 0, 0.01, {}});
  k.push_back({"battery.thrust_exponent", "thrust against battery voltage", [](P* p, double c) { p->battery.thrust_exponent += c; },
               [](const P& p) { return p.battery.thrust_exponent; }, 0, 0.5, {}});
  for (int i = 0; i < 2; ++i)
    k.push_back({std::string("ground_effect:") + rotor[i] + ":exp1", std::string(rotor[i]) + " rotor's ground effect",
                 [i](P* p, double c) { AddGroundEffect(p, i, c); }, [](const P&) { return 0.0; }, 0, 0.1,
                 {"table-overflight", "ground-steps"}});
  return k;
}

double BatteryRng::Uniform() {  // splitmix64
  uint64_t z = (x_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

std::vector<std::string> BatteryRng::Scenarios() {
  std::vector<std::string> s = BatteryScenarios();
  for (size_t i = s.size(); i > 1; --i) std::swap(s[i - 1], s[static_cast<size_t>(Uniform() * i)]);
  return s;
}

const char* BatteryOutcomeName(BatteryOutcome o) {
  switch (o) {
    case BatteryOutcome::kRight: return "right";
    case BatteryOutcome::kAmbiguousRight: return "ambiguous with the truth";
    case BatteryOutcome::kSizeOff: return "right key, size off";
    case BatteryOutcome::kMissed: return "missed";
    case BatteryOutcome::kUnexplained: return "unexplained reported";
    case BatteryOutcome::kAmbiguousWrong: return "ambiguous without the truth";
    case BatteryOutcome::kWrong: return "confidently wrong";
    case BatteryOutcome::kNothing: return "nothing (clean)";
  }
  return "?";
}

bool LoadBatteryInputs(const std::string& dir, BatteryInputs* in, std::string* error) {
  if (!LoadVehicleParams(dir + "/data/vehicle.json", &in->params, error)) return false;
  if (!LoadModelFile(dir + "/data/model.json", &in->model, error)) return false;
  sim::PlantFile f;
  if (!sim::LoadPlantFile(dir + "/data/plant.json", &f, error)) return false;
  in->nominal = f.params;
  in->nominal.aero.z_upper_m = in->model.z_upper_m;
  in->nominal.aero.z_lower_m = in->model.z_lower_m;
  return true;
}

BatteryOutcome ScoreDiagnosis(const FlightDiagnosis& d, const std::string& key, double size, std::string* named) {
  named->clear();
  std::set<std::string> seen;
  for (const FlightFinding& f : d.findings)
    if (seen.insert(f.param).second)
      *named += (named->empty() ? "" : "; ") + f.param + " " + FmtG(f.value, "%.3g") + (f.engine.ambiguous ? " (ambiguous)" : "");
  for (const FlightUnexplained& u : d.unexplained) *named += (named->empty() ? "" : "; ") + ("unexplained " + u.axis);
  auto is_truth = [&](const std::string& id) { return !key.empty() && EffectGroup(id) == EffectGroup(key); };
  bool right = false, size_off = false, amb_right = false, amb_wrong = false;
  for (const FlightFinding& f : d.findings) {
    if (!f.engine.ambiguous) {
      if (!is_truth(f.param)) return BatteryOutcome::kWrong;
      const bool sign = (f.value > 0) == (size > 0);
      const bool sized = f.param != key || std::abs(f.value - size) <= std::max(3 * f.se, 0.15 * std::abs(size));
      (sign && sized ? right : size_off) = true;
      continue;
    }
    bool with = is_truth(f.param);
    for (const Alternative& al : f.engine.alternatives) with |= is_truth(al.id);
    (with ? amb_right : amb_wrong) = true;
  }
  if (key.empty()) {
    if (amb_wrong) return BatteryOutcome::kAmbiguousWrong;
    return d.unexplained.empty() ? BatteryOutcome::kNothing : BatteryOutcome::kUnexplained;
  }
  if (size_off) return BatteryOutcome::kSizeOff;
  if (right) return BatteryOutcome::kRight;
  if (amb_right) return BatteryOutcome::kAmbiguousRight;
  if (amb_wrong) return BatteryOutcome::kAmbiguousWrong;
  return d.unexplained.empty() ? BatteryOutcome::kMissed : BatteryOutcome::kUnexplained;
}

bool RunBatteryFlight(const BatteryInputs& in, const BatteryKind& kind, const std::vector<std::string>& scenarios, uint64_t seed,
                      double u01, double sign_u, BatteryFlight* out, std::string* error) {
  *out = BatteryFlight{};
  out->kind = kind.key.empty() ? "clean" : kind.key;
  out->seed = seed;
  const FlightDiagnoseOptions o = OptionsFor(in);
  for (const std::string& sc : scenarios) {
    if (!kind.scenarios.empty() && std::find(kind.scenarios.begin(), kind.scenarios.end(), sc) == kind.scenarios.end()) continue;
    CsvTable clean;
    if (!Fly(in, sc, in.nominal, seed, &clean, error)) return false;
    out->scenario = sc;
    FlightDiagnosis d;
    if (kind.key.empty()) {
      if (!DiagnoseFlight(clean, in.nominal, o, &d, error)) return false;
      out->outcome = ScoreDiagnosis(d, "", 0, &out->named);
      out->report = FormatFlightDiagnosis(d);
      for (const std::string& n : d.notes) out->report += "  note: " + n + "\n";
      return true;
    }
    // The size at which the change first matters here, in the direction(s) it may take.
    const CsvTable aligned = AlignStateTime(clean, o.state_latency_s);
    FlightReplay r0;
    if (!ReplayFlight(aligned, in.nominal, &r0, error, o.smooth_hz)) return false;
    FlightHypothesis bound;
    bound.id = kind.key;
    bound.nominal = kind.nominal(in.nominal);
    ApplyFlightBound(&bound);
    std::vector<int> signs = kind.sign ? std::vector<int>{kind.sign} : sign_u < 0.5 ? std::vector<int>{1, -1} : std::vector<int>{-1, 1};
    for (int sg : signs) {
      const double probe = sg * std::abs(kind.probe);
      double ratio = 0;
      if (!Matters(in, kind, aligned, r0, probe, &ratio, error)) return false;
      if (!(ratio > 0)) continue;
      double c1 = probe / ratio;
      const double limit = sg > 0 ? bound.hi : -bound.lo;  // the largest |c| this way
      if (std::abs(c1) < limit) {  // once more at that size (lags are not linear in their size)
        if (!Matters(in, kind, aligned, r0, c1, &ratio, error)) return false;
        if (ratio > 0) c1 /= ratio;
      }
      if (!(std::abs(c1) < 0.95 * limit)) continue;
      const double span = std::min(10.0, 0.95 * limit / std::abs(c1));
      out->first_matters = std::abs(c1);
      out->ratio = std::pow(span, u01);
      out->size = c1 * out->ratio;
      sim::PlantParams truth = in.nominal;
      kind.apply(&truth, out->size);
      CsvTable log;
      if (!Fly(in, sc, truth, seed, &log, error)) return false;
      {
        const CsvTable aligned_e = AlignStateTime(log, o.state_latency_s);
        FlightReplay r0e;
        if (!ReplayFlight(aligned_e, in.nominal, &r0e, error, o.smooth_hz)) return false;
        if (!Matters(in, kind, aligned_e, r0e, out->size, &out->seen_ratio, error)) return false;
      }
      std::string why;
      if (!DiagnoseFlight(log, in.nominal, o, &d, &why)) {  // e.g. a flight that ended at once
        out->skipped = true;
        out->named = why;
        return true;
      }
      out->outcome = ScoreDiagnosis(d, kind.key, out->size, &out->named);
      out->report = FormatFlightDiagnosis(d);
      for (const std::string& n : d.notes) out->report += "  note: " + n + "\n";
      return true;
    }
  }
  out->skipped = true;
  return true;
}

}  // namespace flt::diagnose
