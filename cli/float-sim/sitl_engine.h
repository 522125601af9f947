#pragma once
// float-sim sitl: the simulator as a second process that plays PX4 and the vehicle on the
// PX4 uXRCE-DDS topics (runtime/io/px4), in real time, for a runtime such as float-runtime.
//
// PX4's part, as PX4 does it (Commander / offboard):
//   - offboard signal: /fmu/in/offboard_control_mode with direct_actuator, valid while more
//     than 2 Hz arrive (>= 3 in the last second) and the last is younger than COM_OF_LOSS_T
//     (1 s); a lost signal in offboard ends the flight (PX4 would leave offboard);
//   - VEHICLE_CMD_DO_SET_MODE (176, param1 1, param2 6) switches to offboard only with a valid
//     signal; VEHICLE_CMD_COMPONENT_ARM_DISARM (400) arms (param1 1, valid signal needed) or
//     disarms; commands whose target_system / target_component is not 1 / 1 (or 0) are ignored;
//   - publishes vehicle_odometry (sim/flight Estimator: delayed, noisy truth, NED/FRD) at
//     odometry_hz and vehicle_status (the release's topic and layout) at status_hz and on change.
// The vehicle's part: the truth plant (sim/flight TruthPlant with the scenario's world and
// events) held at the scenario's start state (ref(0), hover trim) until the runtime is armed in
// offboard and its first actuator command with running motors arrives (commands with every
// motor NaN leave it sitting); that instant is the scenario's t = 0. From
// then the plant steps at physics_hz following the wall clock, with the newest actuator
// command (actuator_motors / actuator_servos mapped back through Px4OutputMap).
// The flight ends at the scenario's end (or duration_s), on disarm, on touchdown (z < 2 cm),
// on a lost offboard signal, or on the scenario's failure criterion (with a fault injected, only
// a tilt beyond it or a non-finite state ends the flight: the runtime's reaction is the point).
// Faults at scenario time T: odometry-loss (no more odometry), odometry-stale (the sample at T is
// repeated with its timestamps), odometry-nan (NaN position, velocity and attitude), link-loss
// (nothing out, nothing in: the last actuator command holds for COM_OF_LOSS_T = 1 s, then
// PX4's own failsafe would take over and the flight ends), px4-hold (PX4 switches to Hold:
// leaves offboard), px4-disarm (PX4 disarms by itself, kill switch), clock-step-forward /
// clock-step-back (the odometry's source clock steps by clock_step_s, as PX4's time sync does).
// After px4-hold / px4-disarm the flight ends takeover_watch_s later; actuator commands that
// still arrive are counted (actuator_msgs_after_takeover).
// As the real PX4 also: odometry in PX4's local frame (local_origin_m), status at 2 Hz and on
// change with takeoff_time set from arming (the vehicle is held in the air), and the auto
// preflight disarm: armed without a running-motor command for preflight_disarm_s.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "runtime/control/vehicle_params.h"
#include "runtime/io/px4/px4_msgs.h"
#include "runtime/loop/vehicle_link.h"
#include "runtime/model/model_file.h"
#include "sim/flight/estimator.h"
#include "sim/scenarios/scenario.h"

namespace flt::sim {

struct SitlFault {
  std::string kind;  // odometry-loss | odometry-stale | odometry-nan | link-loss
  double t_s = 0;    // scenario time
};
// "KIND@T" (T in seconds); false + message otherwise.
bool ParseSitlFault(const std::string& text, SitlFault* out, std::string* error);

struct SitlOptions {
  int domain = 0;
  px4::Px4Version version = px4::Px4Version::kV1_16;
  Px4OutputMap outputs;  // the vehicle's px4_outputs (the same map the runtime uses)
  // As the real PX4 over uXRCE-DDS: odometry at most 100 Hz (the client polls uORB at 100 Hz;
  // EKF2 runs faster), vehicle_status at 2 Hz and on every change.
  double odometry_hz = 100, status_hz = 2, physics_hz = 1000;
  // PX4's local origin relative to the vehicle's start (m, world z up): wherever its estimator
  // put it, not the vehicle's position (a resting PX4 SIH vehicle sat 0.84 m below it).
  Vec3 local_origin_m = Vec3(0.5, -0.3, 0.84);
  double preflight_disarm_s = 10;  // COM_DISARM_PRFLT: armed without a running-motor command
  double clock_step_s = 2;         // clock-step-forward / -back faults: the odometry time step
  double takeover_watch_s = 1;     // px4-hold / px4-disarm: how long to watch for commands after
  double wait_s = 30;        // a runtime must arm and command within this, else an error
  double duration_s = -1;    // < 0: the scenario's duration
  double offboard_loss_s = 1.0;  // PX4 COM_OF_LOSS_T
  // After the scenario's end keep playing until the runtime disarms, at most this long (0: exit
  // at the scenario's end, as DESIGN.md says float-sim sitl does).
  double landing_s = 0;
  uint64_t seed = 1;
  EstimatorParams estimator;
  std::optional<PlantParams> plant;  // plant file (--plant); empty: the nominal plant
  std::vector<SitlFault> faults;
  std::string controller = "proposed";  // label for the JSON (the runtime flies its own)
  const volatile bool* stop = nullptr;  // set by a signal handler: end the flight now
};

struct SitlEvent {
  std::string kind;  // offboard, armed, disarmed, motors-off, touchdown, offboard-lost, ...
  double t_s = 0;    // scenario time (negative: before t = 0)
  std::string detail;
};

struct SitlResult {
  std::string scenario, controller;
  bool success = false;
  std::string failure;
  double failed_at_s = -1;
  std::map<std::string, double> metrics;  // float-sim run metrics on the truth
  double max_tilt_deg = 0;                // whole flight
  std::vector<SitlFault> faults;          // as injected
  std::vector<SitlEvent> events;
  double sim_s = 0, wall_s = 0, wait_s = 0;
  int control_steps = 0;
  long odometry_sent = 0, actuator_msgs = 0, ignored_commands = 0, overruns = 0;
  long actuator_msgs_after_takeover = 0;     // commands that arrived after PX4 took over
  double last_actuator_after_takeover_ms = 0;  // the last one's arrival after the take-over
  // Odometry publication -> the actuator command computed from it arriving here (ms).
  std::vector<double> latency_ms;
};

// Runs one SITL flight. false + *error when no runtime connects and arms within wait_s, or
// the set-up fails (the DDS participant, the model).
bool RunSitl(const Scenario& sc, const VehicleParams& params, const ModelFile& model,
             const SitlOptions& opt, SitlResult* out, std::string* error);

std::string SitlResultJson(const SitlResult& r, const Scenario& sc, const SitlOptions& opt);

}  // namespace flt::sim
