// float-sim run SCENARIO: one flight, metrics to stdout (and --json), the flight log (--log).
#include <cstdio>

#include "cli/commands.h"
#include "cli/float-sim/sim_common.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {
namespace {

struct RunArgs {
  FlightSetupArgs setup;
  std::string scenario, reference, controller = "proposed", json, log;
  bool no_timing = false;
  std::string log_state = "truth";
};

std::string LatencyText(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", s);
  return b;
}

int Run(const RunArgs& a) {
  const std::string cmd = "run";
  FlightSetup su;
  std::string error;
  if (!LoadFlightSetup(a.setup, &su, &error)) return Fail(cmd, error);
  sim::Scenario sc;
  if (a.scenario.empty() == a.reference.empty())
    return Fail(cmd, "give a scenario name or --reference traj.csv (one of the two)");
  if (!a.reference.empty()) {
    TrajectoryReference traj;
    if (!LoadTrajectoryCsv(a.reference, &traj, &error) || !sim::TrajectoryScenario(traj, a.reference, &sc, &error))
      return Fail(cmd, error);
  } else if (!sim::MakeScenario(a.scenario, su.scenario, &sc, &error)) {
    return Fail(cmd, error);
  }
  ControllerKind kind;
  if (!ParseControllerKind(a.controller, &kind, &error)) return Fail(cmd, error);
  sim::FlightOptions fo = su.flight;
  fo.log = !a.log.empty();
  fo.log_timing = !a.no_timing;
  if (!sim::ParseLogState(a.log_state, &fo.log_state))
    return Fail(cmd, "--log-state: '" + a.log_state + "' is neither 'truth' nor 'estimate'");
  sim::FlightResult r;
  if (!sim::RunFlight(sc, kind, su.params, su.model, fo, &r, &error)) return Fail(cmd, error);
  std::printf("%s with %s (allocator %s): %s\n", r.scenario.c_str(), r.controller.c_str(),
              r.allocator.c_str(), r.success ? "success" : "FAILURE");
  if (!r.success) std::printf("  %s\n", r.failure.c_str());
  for (const auto& [k, v] : r.metrics) std::printf("  %-22s %10.3f\n", k.c_str(), v);
  std::printf("  simulated %.1f s in %.2f s wall (real-time factor %.1f)\n", r.sim_s, r.wall_s,
              r.wall_s > 0 ? r.sim_s / r.wall_s : 0.0);
  if (!sc.note.empty()) std::printf("  note: %s\n", sc.note.c_str());
  if (!a.log.empty()) {
    std::vector<std::string> comments = {
        "float-sim flight log: scenario " + r.scenario + ", controller " + r.controller +
            ", allocator " + r.allocator + ", seed " + std::to_string(a.setup.seed),
        (su.model_path.empty() ? std::string() : "model " + su.model_path + ", ") + "vehicle " + su.params_path +
            (su.plant_path.empty() ? std::string() : ", plant " + su.plant_path),
        "units: m, m/s, rad/s, N, N*m, throttle fraction, deg; " +
            std::string(fo.log_state == sim::LogState::kEstimate
                            ? "estimated state (what the controller used: state latency " +
                                  LatencyText(fo.estimator.latency_s) + " s, noise), heights from it"
                            : "truth state (not the estimate)")};
    if (!WriteFileAtomically(a.log, FormatCsv(r.log, comments), &error)) return Fail(cmd, error);
  }
  if (!a.json.empty() && !WriteFileAtomically(a.json, sim::FlightResultJson(r, sc), &error))
    return Fail(cmd, error);
  return 0;
}

void AddRun(CLI::App& app, int* status) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* c = app.add_subcommand(
      "run",
      "Fly one scenario with one controller.\n"
      "  float-sim run 8-shape --controller proposed --json out.json --log flight.csv\n"
      "Scenarios: 8-shape, pitch-transition, table-overflight, payload-100g, payload-200g,\n"
      "long-hover, tether, drawer (the paper's), vertical-steps (altitude steps of +-0.3 m in\n"
      "1 s: fast thrust changes), ground-steps (the same steps from a 0.3 m hover: ground effect\n"
      "against height; both for diagnose-flight); hover, circle (any airframe: a plant file with an\n"
      "\"airframe\", e.g. --plant data/crazyflie/plant.json, docs/airframes.md). The JSON holds status and the paper's metrics (mm, deg, s)\n"
      "next to the paper's own numbers; the log is one CSV row per 10 ms control step.");
  c->add_option("scenario", a->scenario, "scenario name (or --reference)");
  c->add_option("--reference", a->reference,
                "fly this trajectory instead of a scenario (float-runtime --reference format: t,x,y,z,vx,vy,vz,\n"
                "ax,ay,az,yaw_deg; e.g. the experiment float-ident diagnose-flight --experiment wrote),\n"
                "from its first sample")
      ->check(CLI::ExistingFile);
  c->add_option("--controller,-c", a->controller, "lca | l1-lca | nlca | proposed")
      ->capture_default_str();
  AddFlightSetupOptions(c, &a->setup);
  c->add_option("--json", a->json, "write the run's metrics as JSON (DESIGN.md contract)");
  c->add_option("--log", a->log, "write the flight log CSV");
  c->add_option("--log-state", a->log_state,
                 "whose state the log's x..wz columns (and h_upper, h_lower) hold: 'truth' (the\n"
                 "plant's, exact) or 'estimate' (what the controller used, as a vehicle logs it:\n"
                 "the estimator's output, 10 ms late, noise 0.5 mm, 4 mm/s, 0.1 deg, 0.005 rad/s).\n"
                 "wt_*, act_*, payload_kg, vbat and the metrics are the truth's either way")
      ->capture_default_str();
  c->add_flag("--no-timing", a->no_timing,
              "leave the wall-clock solve_us column out of the log (byte-identical logs)");
  c->callback([a, status] { *status = Run(*a); });
}
FLT_REGISTER_COMMAND(AddRun);

}  // namespace
}  // namespace flt::cli
