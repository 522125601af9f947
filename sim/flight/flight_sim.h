#pragma once
// The flight simulator: truth plant at the physics rate (RK4, 1 kHz by default) in lockstep
// with the 100 Hz controller (runtime/control) fed by the simulated estimator. Deterministic
// for a given seed: the log is the same byte for byte, except the wall-clock solver time
// column, which FlightOptions::log_timing turns off.
//
// Flight log (one row per control step): t; x y z; vx vy vz;
// qw qx qy qz; wx wy wz (body rates); x_ref y_ref z_ref, vx_ref vy_ref vz_ref, qw_ref ...;
// wd_*, sigma_*, wc_*, wa_* (allocator-achieved), wt_* (true aero wrench) over
// Fx Fy Fz Tx Ty Tz; u_eta1 ... u_delta2 (commands) and act_* (actuator positions);
// alloc_status, ctrl_status (enum codes), alloc_iters, solve_us; vbat, h_upper, h_lower,
// payload_kg, and the attachments' channels (tether_N, drawer_m, hook_N).
// The state columns (x ... wz) and the rotor heights are the truth plant's by default
// (LogState::kTruth), or what a vehicle logs (kEstimate): the estimator's output the controller
// used at that step (EstimatorParams: delayed by its latency, with its noise), the heights
// derived from that pose and the scene. The truth-only columns (wt_*, act_*, payload_kg), vbat
// and the attachments' channels are the plant's either way, and so are the metrics.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "runtime/control/flight_controller.h"
#include "runtime/io/csv_table.h"
#include "sim/flight/estimator.h"
#include "sim/scenarios/scenario.h"

namespace flt::sim {

using AllocatorFactory = std::function<std::unique_ptr<Allocator>(
    bool nonlinear, const ModelFile& model, const AllocatorConfig& config, std::string* error)>;
// The allocator the simulator uses by default (see flight_sim.cc).
AllocatorFactory DefaultAllocatorFactory(const std::string& nonlinear_backend);

enum class LogState { kTruth, kEstimate };
// "truth" / "estimate"; false for anything else.
bool ParseLogState(const std::string& name, LogState* out);

struct FlightOptions {
  uint64_t seed = 1;
  double physics_hz = 1000.0;
  bool log = true;
  bool log_timing = true;  // solve_us column (wall time: the one non-deterministic column)
  LogState log_state = LogState::kTruth;  // whose state the log's x ... wz columns hold
  // Allocator without its wall-clock deadline (iteration budget only), so that the flight
  // does not depend on the host's speed. Off: the deadline as on the drone (benchmarks).
  bool deterministic_allocator = true;
  EstimatorParams estimator;
  AllocatorFactory allocator;  // empty: DefaultAllocatorFactory("fast")
  // The truth plant (a plant file, sim/plant/plant_file.h); empty: the nominal plant with the
  // vehicle parameters' mass and inertia. The scenario's world changes (table, payload,
  // mismatch) apply on top of either, then plant_override.
  std::optional<PlantParams> plant;
  std::function<void(PlantParams*)> plant_override;  // tests: e.g. switch effects off
};

struct FlightResult {
  std::string scenario, controller, allocator;
  bool success = false;
  std::string failure;  // why, when !success
  double failed_at_s = -1;
  std::map<std::string, double> metrics;
  CsvTable log;
  double sim_s = 0, wall_s = 0;
  double solve_us_mean = 0, solve_us_max = 0;
  int alloc_limited_steps = 0, steps = 0;
};

// The truth plant a flight starts with, built one way for float-sim run, float-sim sitl and the
// runtime's in-process simulator link: the plant file's parameters (or, without one, the nominal
// plant with the vehicle parameters' mass, inertia and gravity), the model's rotor heights, the
// scenario's world, then `override_fn`; the scenario's attachments; at rest on the reference's
// first point with the model's hover command (an extended model trimmed at the middle of the
// auxiliary ranges it was fitted on).
struct FlightStart {
  std::unique_ptr<TruthPlant> plant;
  BodyState s0;
  Vec6 u0 = Vec6::Zero();
};
bool MakeFlightStart(const Scenario& sc, const VehicleParams& params, const ModelFile& model,
                     const std::optional<PlantParams>& plant_file,
                     const std::function<void(PlantParams*)>& override_fn, FlightStart* out,
                     std::string* error);

// The allocator a multirotor plant flies with (runtime/airframe/multirotor_allocator.h), its
// torque maps linearised at the vehicle parameters' hover thrust.
std::unique_ptr<Allocator> MakeAirframeAllocator(const Airframe& af, const VehicleParams& params, std::string* error);

// An airframe plant (options.plant->airframe) flies with its own allocator whatever the
// controller's allocation kind, and needs the vehicle parameters' underactuated geometric
// control; its log has u_<actuator>, act_<actuator>, h_<rotor> and imu_ax..imu_az columns.
bool RunFlight(const Scenario& scenario, const ControllerKind& kind, const VehicleParams& params,
               const ModelFile& model, const FlightOptions& options, FlightResult* out,
               std::string* error);

// The generic metrics over the scenario's evaluation window of a trace (one entry per
// control step, truth): pos_rmse_mm, z_rmse_mm, max_abs_ez_mm, mean_ez_mm, att_rmse_deg,
// max_att_dev_deg, max_tilt_deg, then the scenario's own. RunFlight and float-sim sitl share it.
void ComputeFlightMetrics(const Scenario& sc, const FlightTrace& tr,
                          std::map<std::string, double>* m);

// The run JSON of DESIGN.md ("float-sim run ... --json FILE").
std::string FlightResultJson(const FlightResult& r, const Scenario& s);

}  // namespace flt::sim
