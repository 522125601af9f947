#pragma once
// The vehicle's 100 Hz loop (float-runtime): odometry from the flight stack -> geometric
// controller (+ L1) -> allocator (model.json) -> actuator commands, with the start-up state
// machine, the failsafes and the per-cycle log. A cycle runs when a new odometry sample arrives
// (CycleTrigger::kOdometry: at most one per quarter period, the fixed clock as the watchdog: a
// cycle at the latest 1.5 periods after the last) or on the fixed clock's absolute-time sleeps
// (kClock).
//
// Frames: the reference and the geofence are relative to where the vehicle armed. At take-off
// the loop fixes the origin of its world in the flight stack's local frame: a vehicle that arms
// on the ground (LinkStatus::airborne false) has the reference's start (x0, y0) above it and
// z = 0 at its height; one held in the air (the simulators) is at the reference's start pose.
// Every position the loop uses, logs and fences is in that world.
//
// The flight stack's own decisions end the loop's commanding at once: disarmed by itself
// (flight-stack-disarmed: motors off, nothing more sent) or out of offboard (flight-stack-mode:
// hand-over, nothing more sent, no disarm).
//
// Odometry time: a sample is new when its source timestamp differs from the last one (a repeat
// is stale); the source clock may step either way (PX4's time sync, an NTP correction on the
// companion): a step is counted, never a reason to drop samples.
//
//   wait-link -> wait-odometry (at >= failsafe.odometry_rate_min_hz over 1 s) -> heartbeat
//   (offboard_control_mode streamed for failsafe.heartbeat_s) -> request-offboard -> arming
//   -> fly (t = 0 of the reference) -> [end of the reference or a failsafe] descend /
//   blind-descent -> disarming (motors off, heartbeat kept, disarm repeated every 0.5 s until
//   the flight stack reports disarmed, at most 10 s: PX4 refuses while its land detector has
//   not seen the landing) -> done. A start-up step that does not complete
//   within failsafe.startup_timeout_s refuses to arm, with the reason.
//
// Failsafes (vehicle.json "failsafe"; docs/runtime.md "Failsafes" has the table): each condition is
// detected as documented at FailsafeKind and acts by its configured FailsafeAction; actions
// only escalate (fallback-linear < descend < blind-descent < motors-off). Whatever the
// controller returns, the published command is finite and within the actuator limits.
//
// Configure() may allocate (start-up checks of the model and the parameters happen there,
// false + the reason); Cycle() never allocates, never throws, and keeps going on a status.
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "runtime/airframe/airframe.h"
#include "runtime/alloc/allocator.h"
#include "runtime/control/flight_controller.h"
#include "runtime/loop/log_writer.h"
#include "runtime/loop/loop_clock.h"
#include "runtime/loop/reference.h"
#include "runtime/loop/timing_stats.h"
#include "runtime/loop/vehicle_link.h"

namespace flt {

enum class LoopPhase : uint8_t {
  kWaitLink = 0,
  kWaitOdometry,
  kHeartbeat,
  kRequestOffboard,
  kArming,
  kFly,
  kDescend,
  kBlindDescent,
  kDone,
  kRefused,
  kDisarming,  // after the flight: motors off, disarm repeated until the flight stack confirms
};
const char* ToString(LoopPhase p);

enum class CycleTrigger : uint8_t { kClock, kOdometry };
const char* ToString(CycleTrigger t);  // "clock", "odometry"
bool ParseCycleTrigger(const std::string& s, CycleTrigger* out);

using AllocatorMaker = std::function<std::unique_ptr<Allocator>(
    const std::string& backend, const ModelFile& model, const AllocatorConfig& config, std::string* error)>;

struct LoopConfig {
  ControllerKind kind;          // e.g. ParseControllerKind("proposed")
  std::string backend = "fast";  // nonlinear allocator backend
  VehicleParams params;
  ModelFile model;             // the FLOAT's wrench model (unused with an airframe)
  // Another multirotor (the plant file's "airframe", maps loaded): its own allocator
  // (runtime/airframe, quad-X and the like), its rotors' commands u[0..n-1] (fraction 0..1,
  // every one a motor), the vehicle parameters' underactuated geometric control. Empty: the FLOAT.
  std::shared_ptr<const Airframe> airframe;
  TrajectoryReference reference;
  double duration_s = -1;       // > 0: stop the reference after this long
  // Allocator deadline as on the vehicle; off (iteration budget only) for deterministic
  // simulated-time runs, as float-sim run does.
  bool allocator_deadline = true;
  AllocatorMaker make_allocator;  // empty: MakeAllocator (tests wrap it to inject failures)
  std::string log_path;           // empty: no flight log
  LogWriterOptions log;
  std::vector<std::string> log_comments;
  CycleTrigger trigger = CycleTrigger::kOdometry;  // what starts a cycle in Run()
  bool realtime = false;         // try SCHED_FIFO + mlockall in Run()
  int realtime_priority = 80;
  // Operator stop requests (SIGINT/SIGTERM handler increments it): 1 = the operator-stop
  // action, 2 or more = motors off now.
  const std::atomic<int>* stop_requests = nullptr;
};

struct FailsafeEvent {
  FailsafeKind kind = FailsafeKind::kCount;
  double t_detect_s = 0;  // seconds from the start of the reference
  FailsafeAction action = FailsafeAction::kNone;
  int detail = -1;  // flight-stack kinds: PX4's disarm reason / nav_state (raw), else -1
};

struct LoopSummary {
  std::string status = "not-run";  // success | failsafe | stopped | refused | error
  std::string reason;              // why, unless success
  std::string scheduling;          // SCHED_FIFO or why not
  uint64_t cycles = 0, flight_cycles = 0, deadline_misses = 0;
  double cycle_p50_us = 0, cycle_p99_us = 0, cycle_max_us = 0;
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;
  double latency_p50_us = 0, latency_p99_us = 0, latency_max_us = 0;
  double alloc_share = 0, alloc_share_max = 0;  // solve time / control period (flight cycles)
  double flight_s = 0;
  uint64_t log_rows = 0, log_rows_dropped = 0;
  std::vector<FailsafeEvent> failsafes;
  std::string trigger;                     // "odometry" | "clock"
  std::string link;                        // VehicleLink::Describe() at the end
  uint64_t odometry_samples = 0;           // new samples received (whole run)
  double odometry_rate_hz = 0;             // new samples per second in flight
  bool have_delivery = false;              // the link counts what its transport delivered:
  uint64_t odometry_delivered = 0;         //   samples that reached the link (whole run)
  uint64_t odometry_lost = 0;              //   samples the source sent that never reached it
  uint64_t odometry_time_steps = 0;        // source clock steps (> 0.1 s off the arrival times)
  uint64_t watchdog_cycles = 0;            // odometry trigger: cycles run by the watchdog
  bool disarm_confirmed = false;           // the flight stack reported disarmed after our disarm
  bool have_origin = false, origin_airborne = false;
  Vec3 origin = Vec3::Zero();              // the loop's world origin in the link's frame (m)
};
// The summary JSON of DESIGN.md ("float-runtime ... --json FILE"), plus extensions.
std::string LoopSummaryJson(const LoopSummary& s);

class RuntimeLoop {
 public:
  RuntimeLoop();
  ~RuntimeLoop();
  // Start-up checks of the model and the parameters (the link and the odometry rate are
  // checked by the state machine). false + the reason: refused to arm.
  bool Configure(const LoopConfig& config, VehicleLink* link, LoopClock* clock, std::string* error);
  // One cycle scheduled at `scheduled_us` on the loop clock. false once done (or refused).
  bool Cycle(uint64_t scheduled_us) noexcept;
  // Cycles at the control rate until done; closes the log; fills the summary.
  const LoopSummary& Run();
  // Closes the log and finalises the summary (Run() calls it).
  const LoopSummary& Finish();

  LoopPhase phase() const { return phase_; }
  const LinkActuators& last_command() const { return cmd_; }
  const LoopSummary& summary() const { return sum_; }
  const Vec6& hover_command() const { return u_hover_; }
  const ActuatorLimits& limits() const { return limits_; }
  bool using_fallback() const { return use_fallback_; }

 private:
  void Fire(FailsafeKind k, uint64_t now, int detail = -1) noexcept;
  void TakeOff(uint64_t scheduled_us) noexcept;
  void Escalate(FailsafeAction a, uint64_t now) noexcept;
  void Refuse(const char* reason) noexcept;
  bool OdometryValid(const LinkOdometry& o) const noexcept;
  void FlyStep(uint64_t now) noexcept;
  void ClampCommand(Vec6* u) const noexcept;
  void LogRow(uint64_t now, double cycle_us, double jitter_us, double latency_us, bool miss) noexcept;
  double RefTime(uint64_t now) const noexcept;

  LoopConfig cfg_;
  VehicleLink* link_ = nullptr;
  LoopClock* clock_ = nullptr;
  FlightController ctrl_, fallback_;
  bool have_fallback_ = false, use_fallback_ = false;
  ActuatorLimits limits_;
  Vec6 u_hover_ = Vec6::Zero(), u_blind_ = Vec6::Zero(), u_prev_ = Vec6::Zero();
  uint64_t period_us_ = 10000;
  int n_act_ = 6, n_motors_ = 2;  // commands in u, of which the first n_motors_ are motors
  double ref_duration_s_ = 0;

  LoopPhase phase_ = LoopPhase::kWaitLink;
  uint64_t loop_start_us_ = 0, phase_start_us_ = 0, last_command_sent_us_ = 0, t0_us_ = 0;
  bool started_ = false;
  // Odometry and link bookkeeping.
  LinkOdometry odom_;
  LinkStatus status_;
  bool have_odom_ = false, have_status_ = false, odom_fresh_ = false;
  uint64_t last_odom_new_us_ = 0, last_link_ok_us_ = 0, rate_window_us_ = 0;
  uint64_t last_odom_ts_ = 0, last_odom_rx_ = 0, flight_odom_samples_ = 0;
  Vec3 origin_ = Vec3::Zero();  // subtracted from every odometry position (set at take-off)
  int rate_count_ = 0;
  double measured_rate_hz_ = 0;
  // Failsafe state.
  FailsafeAction mode_ = FailsafeAction::kNone;
  int active_kind_ = -1;
  std::array<bool, static_cast<int>(FailsafeKind::kCount)> fired_{};
  int range_count_ = 0, fence_count_ = 0, alloc_fail_count_ = 0;
  uint64_t mode_start_us_ = 0;
  Vec3 descent_origin_ = Vec3::Zero(), descent_v0_ = Vec3::Zero();
  double descent_z0_ = 0;
  uint64_t touchdown_since_us_ = 0;  // descent: since when the vehicle has been held (0: not)
  static constexpr double kTouchdownGapM = 0.2, kTouchdownSinkMps = 0.1;
  Mat3 descent_R_ = Mat3::Identity();
  bool disarm_sent_ = false;
  uint64_t disarm_start_us_ = 0;
  // Outputs and figures.
  LinkActuators cmd_;
  ControlOutput co_;
  ControlReference ref_;
  ControlStatus cs_ = ControlStatus::kNotConfigured;
  TimingHistogram cycle_h_, jitter_h_, latency_h_;
  double alloc_share_sum_ = 0;
  LoopSummary sum_;
  LogWriter log_;
  std::array<double, kLogMaxColumns> row_{};
  int n_base_cols_ = 0;
  bool finished_ = false, computed_ = false, flew_ = false;
  const char* refuse_reason_ = nullptr;
  char reason_buf_[320] = {};  // the longest fixed text (~80) plus a link description (< 200)
};

}  // namespace flt
