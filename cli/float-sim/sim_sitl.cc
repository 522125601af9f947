// float-sim sitl SCENARIO --domain N [--fault KIND@T] --json FILE: the simulator as PX4 and
// the vehicle on DDS (loopback only) for a runtime in another process (sitl_engine.h).
#include <algorithm>
#include <csignal>
#include <cstdio>

#include "cli/commands.h"
#include "cli/float-sim/sim_common.h"
#include "cli/float-sim/sitl_engine.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {
namespace {

volatile bool g_stop = false;

// The vehicle parameters' px4_outputs (the map the runtime normalises with) where this build's
// VehicleParams has it (the runtime-loop work adds it), else the documented default map.
template <typename P>
Px4OutputMap OutputsOf(const P& params) {
  if constexpr (requires { params.px4_outputs; }) return params.px4_outputs;
  else return Px4OutputMap{};
}
void OnSignal(int) { g_stop = true; }

struct SitlArgs {
  FlightSetupArgs setup;
  std::string scenario, controller = "proposed", json, px4 = "v1.15", runtime_cycle = "odometry";
  std::vector<double> local_origin{0.5, -0.3, 0.84};
  int domain = -1;
  std::vector<std::string> faults;
  double odometry_hz = 100, wait_s = 30, duration_s = -1, latency_ms = -1, landing_s = 0;
};

int Sitl(const SitlArgs& a) {
  const std::string cmd = "sitl";
  FlightSetup su;
  std::string error;
  if (!LoadFlightSetup(a.setup, &su, &error)) return Fail(cmd, error);
  sim::Scenario sc;
  if (!sim::MakeScenario(a.scenario, su.scenario, &sc, &error)) return Fail(cmd, error);
  sim::SitlOptions o;
  o.domain = a.domain;
  o.outputs = OutputsOf(su.params);
  if (!px4::ParsePx4Version(a.px4.c_str(), &o.version))
    return Fail(cmd, "--px4 '" + a.px4 + "': supported releases are v1.15 and v1.16");
  if (!(a.odometry_hz >= 10 && a.odometry_hz <= 1000))
    return Fail(cmd, "--odometry-hz must be within 10..1000 Hz");
  o.odometry_hz = a.odometry_hz;
  o.wait_s = a.wait_s;
  if (!(a.landing_s >= 0 && a.landing_s <= 600)) return Fail(cmd, "--landing-s must be within 0..600 s");
  o.landing_s = a.landing_s;
  o.duration_s = a.duration_s;
  o.seed = a.setup.seed;
  o.estimator = su.flight.estimator;
  o.plant = su.flight.plant;
  // float-sim run's estimator latency is the whole delay from the truth to the controller's
  // state. In SITL part of it is real: the loopback transport (~0.5 ms, measured: docs/px4.md)
  // and, for a runtime on --cycle clock (unsynchronised with the odometry), the sample's mean
  // age when the cycle picks it up (half the odometry period); a runtime on --cycle odometry
  // picks it up at once. The simulated part is the rest, so both flights see the same delay.
  const double pick_up_s = a.runtime_cycle == "clock" ? 0.5 / a.odometry_hz : 0.0;
  o.estimator.latency_s = a.latency_ms >= 0 ? a.latency_ms * 1e-3
                                            : std::max(0.0, o.estimator.latency_s - pick_up_s - 0.0005);
  if (a.local_origin.size() != 3) return Fail(cmd, "--local-origin takes three numbers: X,Y,Z in m");
  o.local_origin_m = Vec3(a.local_origin[0], a.local_origin[1], a.local_origin[2]);
  o.controller = a.controller;
  o.stop = &g_stop;
  for (const std::string& f : a.faults) {
    sim::SitlFault fault;
    if (!sim::ParseSitlFault(f, &fault, &error)) return Fail(cmd, error);
    o.faults.push_back(fault);
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::printf("float-sim sitl: %s on DDS domain %d (PX4 %s topics, loopback; PX4's local origin at %.2f, %.2f, %.2f m "
              "from the vehicle's start), waiting up to %.0f s for a runtime\n",
              sc.name.c_str(), o.domain, px4::ToString(o.version), o.local_origin_m.x(), o.local_origin_m.y(),
              o.local_origin_m.z(), o.wait_s);
  std::fflush(stdout);
  sim::SitlResult r;
  if (!sim::RunSitl(sc, su.params, su.model, o, &r, &error)) return Fail(cmd, error);
  std::printf("%s: %s after %.1f s flown (%.1f s waiting for the runtime)\n", r.scenario.c_str(),
              r.success ? "success" : "FAILURE", r.sim_s, r.wait_s);
  if (!r.success) std::printf("  %s\n", r.failure.c_str());
  for (const auto& [k, v] : r.metrics) std::printf("  %-22s %10.3f\n", k.c_str(), v);
  for (const auto& e : r.events) std::printf("  event %-16s t = %7.3f s  %s\n", e.kind.c_str(), e.t_s, e.detail.c_str());
  if (!a.json.empty() && !WriteFileAtomically(a.json, sim::SitlResultJson(r, sc, o), &error))
    return Fail(cmd, error);
  return r.success ? 0 : 2;
}

void AddSitl(CLI::App& app, int* status) {
  auto a = std::make_shared<SitlArgs>();
  CLI::App* c = app.add_subcommand(
      "sitl",
      "Play PX4 and the vehicle over DDS for a runtime in another process (software in the loop).\n"
      "  float-sim sitl 8-shape --domain 17 --json sitl.json &\n"
      "  float-runtime --model model.json --params vehicle.json --reference 8-shape --domain 17 ...\n"
      "Speaks PX4's uXRCE-DDS topics (rt/fmu/in/*, rt/fmu/out/*; docs/px4.md) on 127.0.0.1\n"
      "only. Answers the offboard handshake like PX4 (offboard_control_mode > 2 Hz, mode 176/1/6,\n"
      "arm 400/1), holds the vehicle at the scenario's start until the first actuator command in\n"
      "offboard (t = 0), then flies the truth plant in real time. Exits when the scenario ends;\n"
      "As the real PX4 over DDS: odometry at 100 Hz in PX4's local frame (--local-origin), status\n"
      "at 2 Hz and on change, auto preflight disarm 10 s after arming without a motor command.\n"
      "the JSON has the 'float-sim run' metrics on the truth, max_tilt_deg, the injected faults\n"
      "and the events seen (offboard, armed, scenario-end, disarmed, motors-off, touchdown, ...).\n"
      "Exit status: 0 success, 2 the flight failed or ended early, 1 error (e.g. no runtime).");
  c->add_option("scenario", a->scenario, "scenario name (as float-sim run)")->required();
  c->add_option("--domain", a->domain, "DDS domain id, 0..232 (one per test run)")->required()->check(CLI::Range(0, 232));
  c->add_option("--fault", a->faults,
                "inject KIND@T at scenario time T s: odometry-loss, odometry-stale, odometry-nan, link-loss, px4-hold (PX4 "
                "leaves offboard for Hold), px4-disarm (PX4 disarms by itself), clock-step-forward, clock-step-back "
                "(the odometry time steps by 2 s) (repeatable)");
  c->add_option("--json", a->json, "write the result JSON (DESIGN.md contract)");
  c->add_option("--px4", a->px4, "PX4 release whose topics and layouts to speak: v1.15 | v1.16")->capture_default_str();
  c->add_option("--odometry-hz", a->odometry_hz, "vehicle_odometry rate, Hz (PX4 over uXRCE-DDS: at most 100)")
      ->capture_default_str();
  c->add_option("--local-origin", a->local_origin,
                "PX4's local origin relative to the vehicle's start, X,Y,Z in m (world, z up): the odometry is "
                "relative to it, as PX4's is to wherever its estimator put its origin")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  c->add_option("--runtime-cycle", a->runtime_cycle,
                "the runtime's --cycle, for the default --latency-ms: odometry (picks each sample up at once) | clock")
      ->capture_default_str()
      ->check(CLI::IsMember({"odometry", "clock"}));
  c->add_option("--wait", a->wait_s, "seconds to wait for a runtime to arm and command")->capture_default_str();
  c->add_option("--latency-ms", a->latency_ms,
                "simulated estimator latency, ms (default: float-sim run's minus the real part of the delay: 0.5 ms "
                "transport, and half the odometry period for --runtime-cycle clock)");
  c->add_option("--duration", a->duration_s, "end the flight after S s (default: the scenario's end)");
  c->add_option("--landing-s", a->landing_s,
                "after the scenario's end (the metrics are complete) keep playing PX4 and the vehicle until the runtime "
                "has landed and disarmed, at most this long, s (0: exit at the scenario's end; the runtime then lands "
                "blind on its odometry-stale failsafe)")
      ->capture_default_str();
  c->add_option("--controller,-c", a->controller, "controller name for the JSON (the runtime flies its own)")->capture_default_str();
  AddFlightSetupOptions(c, &a->setup);
  c->callback([a, status] { *status = Sitl(*a); });
}
FLT_REGISTER_COMMAND(AddSitl);

}  // namespace
}  // namespace flt::cli
