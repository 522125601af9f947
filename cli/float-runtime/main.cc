// float-runtime: the binary on the drone. Loads the model and the vehicle parameters, flies a
// reference with the geometric controller + L1 + allocator at the control rate, talks to PX4
// (DDS) or to the in-process simulator, survives what goes wrong, logs every cycle.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/float-runtime/dds_link_hook.h"
#include "runtime/airframe/airframe.h"
#include "runtime/io/atomic_file.h"
#include "runtime/loop/runtime_loop.h"
#include "sim/link/sim_vehicle_link.h"

namespace {

std::atomic<int> g_stops{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free counter");
extern "C" void OnStop(int) { g_stops.fetch_add(1); }

constexpr const char* kDescription = R"(float-runtime: fly a reference on the vehicle (or the in-process simulator).

  float-runtime --model model.json --params vehicle.json --reference 8-shape \
      --log flight.csv --json summary.json

What it does, in order (vehicle.json "failsafe" sets every time and threshold):
  1. start-up checks: the model (valid, no channel the runtime cannot read), the vehicle
     parameters (units, limits, gains), the reference; then the link must come up and
     odometry must arrive at >= odometry_rate_min_hz. Otherwise it refuses to arm and says why.
  2. streams the offboard heartbeat for heartbeat_s (>= 1 s), requests offboard, arms.
  3. flies the reference at control_rate_hz on absolute-time sleeps; t = 0 of the reference is
     the first cycle after arming. At its end: controlled descent to land_z_m, motors off,
     disarm (end_action "motors-off" stops at once).
  4. failsafes (docs/runtime.md "Failsafes"): stale odometry, NaN/out-of-range state, allocator failure
     or overrun (linear allocator, then controlled descent), link loss, geofence, operator stop
     (Ctrl-C / SIGTERM: the configured action, default a controlled descent; a second signal
     stops the motors at once), and the flight stack's own decisions: PX4 disarming by itself
     (flight-stack-disarmed) or leaving offboard, e.g. Hold (flight-stack-mode) stop the
     commanding at once. The log is closed in every case.
  The reference and the geofence are relative to where the vehicle armed: on the ground, the
  reference's start (x0, y0) is above it and z = 0 at its height (PX4's local origin is wherever
  PX4 put it); held in the air (the simulators), it is at the reference's start.

Outputs: --log, one CSV row per flight cycle in the simulator's flight-log columns (what the
vehicle knows; truth-only columns empty) plus timing columns, streamed (a crash loses at most
the last 0.1 s, a power loss the last 0.5 s); --json, the summary: status, cycles,
deadline_misses, cycle_us {p50,p99,max}, alloc_share, failsafes [{kind,t_detect_s,action}].
Exit status: 0 flown (or stopped by the operator), 2 refused to arm, 3 a failsafe acted,
1 a usage or file error.

Links: --link dds (PX4 through the uXRCE-DDS agent, DDS domain --domain) or --link sim (the
flight simulator in this process, in simulated time: no sleeps, deterministic for --seed;
--fault KIND@T injects odometry-loss, odometry-stale, odometry-nan or link-loss at T s).)";

bool IsCsvPath(const std::string& ref) {
  std::error_code ec;
  return (ref.size() > 4 && ref.substr(ref.size() - 4) == ".csv") || std::filesystem::is_regular_file(ref, ec);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace flt;
  cli::SetToolName("float-runtime");
  CLI::App app{kDescription, "float-runtime"};
  std::string model_path, plant_path, params_path, reference, log_path, json_path, controller = "proposed",
                                                                    backend = "fast", link_kind = "dds";
  int domain = 0;
  std::string px4_version = "auto", cycle = "odometry";
  double duration = -1;
  uint64_t seed = 1;
  bool short_run = false, realtime = false, paced = false;
  std::vector<std::string> faults;
  app.add_option("--model,-m", model_path, "the FLOAT's wrench model JSON (float-ident fit); not with an airframe --plant")
      ->check(CLI::ExistingFile);
  app.add_option("--plant", plant_path,
                 "plant file whose \"airframe\" describes another multirotor (docs/airframes.md): fly it with its own "
                 "allocator (quad-X and the like), rotor k on PX4's motor k; the vehicle parameters need "
                 "\"geometric\": {\"underactuated\": true}. Without an airframe key the FLOAT, as without --plant")
      ->check(CLI::ExistingFile);
  app.add_option("--params,-p", params_path, "vehicle parameters JSON (data/vehicle.json)")->required()->check(CLI::ExistingFile);
  app.add_option("--reference,-r", reference,
                 "scenario name (its reference trajectory: 8-shape, long-hover, ...) or a trajectory CSV "
                 "with columns t,x,y,z,vx,vy,vz,ax,ay,az,yaw_deg (s, m, m/s, m/s^2, deg; t from 0)")
      ->required();
  app.add_option("--log", log_path, "flight log CSV, streamed every cycle");
  app.add_option("--json", json_path, "summary JSON, written atomically at the end");
  app.add_option("--duration", duration, "stop the reference after S seconds (default: its end)");
  app.add_option("--controller", controller, "lca | l1-lca | nlca | proposed")->capture_default_str();
  app.add_option("--backend", backend, "nonlinear allocator backend: fast | ipopt")->capture_default_str();
  app.add_option("--link", link_kind, "dds (PX4) | sim (in-process simulator)")->capture_default_str()
      ->check(CLI::IsMember({"dds", "sim"}));
  app.add_option("--domain", domain, "DDS domain id of the PX4 agent (--link dds)")->capture_default_str();
  app.add_option("--px4", px4_version,
                 "PX4 release whose status topic to read (--link dds): auto (the one PX4 publishes: "
                 "vehicle_status = v1.15, vehicle_status_v1 = v1.16) | 1.15 | 1.16")
      ->capture_default_str();
  app.add_option("--cycle", cycle,
                 "what starts a control cycle: odometry (each new sample, at most one per quarter period, "
                 "the fixed clock as a watchdog at 1.5 periods) | clock (fixed rate, unsynchronised with "
                 "the odometry); links that cannot signal a sample (--link sim) run on the clock")
      ->capture_default_str()
      ->check(CLI::IsMember({"odometry", "clock"}));
  app.add_flag("--realtime", realtime, "run the loop SCHED_FIFO with locked memory when permitted (reported when not)");
  app.add_option("--seed", seed, "simulator noise seed (--link sim)")->capture_default_str();
  app.add_option("--fault", faults, "simulator fault KIND@T (--link sim; repeatable)");
  app.add_flag("--paced", paced, "--link sim on the wall clock (real sleeps, real timing figures) instead of simulated time");
  app.add_flag("--short", short_run, "shortened scenario variants, as the tests fly them");
  CLI11_PARSE(app, argc, argv);
  auto fail = [](const std::string& msg, int code = 1) {
    std::fprintf(stderr, "float-runtime: %s\n", msg.c_str());
    return code;
  };

  // Start-up checks of the inputs.
  std::string err;
  LoopConfig cfg;
  if (!ParseControllerKind(controller, &cfg.kind, &err)) return fail(err);
  cfg.backend = backend;
  if (!plant_path.empty()) {
    auto af = std::make_shared<Airframe>();
    bool has_airframe = false;
    if (!LoadAirframeOfPlantFile(plant_path, af.get(), &has_airframe, &err)) return fail("refused: plant: " + err, 2);
    if (has_airframe) cfg.airframe = af;
  }
  if (!cfg.airframe && model_path.empty()) return fail("--model is required (the FLOAT's wrench model), unless --plant has an airframe");
  if (cfg.airframe && !model_path.empty()) return fail("--model is the FLOAT's; an airframe --plant carries its own thrust maps");
  if (!cfg.airframe && !LoadModelFile(model_path, &cfg.model, &err)) return fail("refused: model: " + err, 2);
  if (!LoadVehicleParams(params_path, &cfg.params, &err)) return fail("refused: vehicle parameters: " + err, 2);
  if (cfg.airframe) cfg.params.px4_outputs.airframe_motors = cfg.airframe->num_actuators();
  cfg.duration_s = duration;
  ParseCycleTrigger(cycle, &cfg.trigger);
  cfg.log_path = log_path;
  cfg.realtime = realtime;
  cfg.stop_requests = &g_stops;
  cfg.log_comments = {cfg.airframe ? "plant: " + plant_path + " (airframe " + cfg.airframe->name + ")" : "model: " + model_path,
                      "params: " + params_path, "reference: " + reference,
                      "controller: " + controller + ", link: " + link_kind};
  sim::Scenario scenario;
  sim::ScenarioOptions so;
  so.short_run = short_run;
  if (IsCsvPath(reference)) {
    if (!LoadTrajectoryCsv(reference, &cfg.reference, &err)) return fail(err);
    // For --link sim: the long-hover world flying the trajectory.
    if (!sim::MakeScenario("long-hover", so, &scenario, &err)) return fail(err);
    const TrajectoryReference traj = cfg.reference;
    scenario.name = reference;
    scenario.reference = [traj](double t, ControlReference* r) { traj.Sample(t, r); };
    scenario.duration_s = traj.duration();
    scenario.eval_start_s = 0;
    scenario.eval_end_s = traj.duration();
  } else {
    if (!sim::MakeScenario(reference, so, &scenario, &err)) return fail(err);
    if (!sim::ScenarioTrajectory(scenario, cfg.params.control_rate_hz, &cfg.reference, &err)) return fail(err);
  }

  if (duration > 0) {  // the simulator's metrics cover the reference that is flown
    scenario.duration_s = std::min(scenario.duration_s, duration);
    scenario.eval_end_s = std::min(scenario.eval_end_s, duration);
  }

  // The link (and its clock).
  std::unique_ptr<VehicleLink> dds;
  sim::SimVehicleLink simlink;
  MonotonicClock wall;
  std::unique_ptr<sim::PacedSimClock> paced_clock;
  VehicleLink* link = nullptr;
  LoopClock* clock = nullptr;
  if (link_kind == "sim" && cfg.airframe)
    return fail("--link sim flies the FLOAT; fly another airframe in simulation with float-sim run --plant");
  if (link_kind == "sim") {
    sim::SimLinkOptions lo;
    lo.seed = seed;
    for (const std::string& f : faults) {
      sim::SimFault sf;
      if (!sim::ParseSimFault(f, &sf, &err)) return fail(err);
      lo.faults.push_back(sf);
    }
    if (!simlink.Configure(scenario, cfg.params, cfg.model, lo, &err)) return fail(err);
    link = &simlink;
    clock = &simlink;
    if (paced) {
      paced_clock = std::make_unique<sim::PacedSimClock>(&simlink);
      clock = paced_clock.get();
    } else {
      cfg.allocator_deadline = false;  // simulated time: deterministic, as float-sim run
      cfg.log.wait_when_full = true;   // and far faster than real time: the log must keep up
    }
  } else {
    if (!faults.empty()) return fail("--fault needs --link sim (inject PX4-side faults with float-sim sitl --fault)");
    dds = cli::MakeDdsVehicleLink(domain, px4_version, cfg.params, &err);
    if (!dds) return fail(err);
    link = dds.get();
    clock = &wall;
  }

  RuntimeLoop loop;
  if (!loop.Configure(cfg, link, clock, &err)) return fail("refused: " + err, 2);
  struct sigaction sa {};
  sa.sa_handler = OnStop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const LoopSummary& s = loop.Run();

  if (!s.link.empty()) std::fprintf(stderr, "float-runtime: link: %s\n", s.link.c_str());
  std::fprintf(stderr, "float-runtime: %s%s%s; %llu cycles (%llu in flight), %llu deadline misses, cycle p50/p99/max "
               "%.0f/%.0f/%.0f us, allocator %.1f %% of the cycle\n",
               s.status.c_str(), s.reason.empty() ? "" : ": ", s.reason.c_str(),
               static_cast<unsigned long long>(s.cycles), static_cast<unsigned long long>(s.flight_cycles),
               static_cast<unsigned long long>(s.deadline_misses), s.cycle_p50_us, s.cycle_p99_us, s.cycle_max_us,
               100 * s.alloc_share);
  if (!json_path.empty()) {
    std::string text = LoopSummaryJson(s);
    if (link_kind == "sim") {  // the simulator's truth, as float-sim run measures it
      nlohmann::ordered_json j = nlohmann::ordered_json::parse(text);
      nlohmann::ordered_json m;
      for (const auto& [k, v] : simlink.Metrics()) m[k] = v;
      j["sim"] = m;
      text = j.dump(2) + "\n";
    }
    if (!WriteFileAtomically(json_path, text, &err)) return fail(err);
  }
  if (s.status == "refused") return 2;
  if (s.status == "failsafe") return 3;
  return s.status == "success" || s.status == "stopped" ? 0 : 1;
}
