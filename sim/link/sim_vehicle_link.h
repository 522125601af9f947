#pragma once
// The flight simulator behind the vehicle-link interface, in the same process: the runtime
// loop (runtime/loop) flies sim/flight's TruthPlant as it would fly PX4, without DDS and
// without wall-clock sleeps. The link is also the loop's clock: SleepUntilUs(t) steps the
// plant (RK4 at physics_hz, the last command held) up to simulated time t, so a run is
// deterministic for a seed.
//
// It plays the flight stack's side of the hand-shake as PX4 does: it reports odometry (the
// simulated estimator: latency + noise) at the control rate, switches to offboard only after
// a second of heartbeats, arms only in offboard, and starts the plant (frozen in hover at the
// reference's first pose until then) at the first motor command. Faults of the SITL contract
// (DESIGN.md: odometry-loss, odometry-stale, odometry-nan, link-loss) are injected at a time
// from the start of the flight. It records the truth for the float-sim run metrics.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "runtime/loop/loop_clock.h"
#include "runtime/loop/reference.h"
#include "runtime/loop/vehicle_link.h"
#include "sim/flight/estimator.h"
#include "sim/flight/truth_plant.h"
#include "sim/scenarios/scenario.h"

namespace flt::sim {

struct SimFault {
  std::string kind;  // odometry-loss | odometry-stale | odometry-nan | link-loss
  double t_s = 0;    // from the start of the flight (the reference's t = 0)
};
// Parses "KIND@T" (float-sim sitl --fault); false + message.
bool ParseSimFault(const std::string& text, SimFault* out, std::string* error);

struct SimLinkOptions {
  uint64_t seed = 1;
  double physics_hz = 1000.0;
  EstimatorParams estimator;
  std::optional<PlantParams> plant;  // plant file; empty: the nominal plant
  std::vector<SimFault> faults;
  double heartbeat_required_s = 1.0;  // PX4: setpoints for a second before offboard
};

class SimVehicleLink : public VehicleLink, public LoopClock {
 public:
  bool Configure(const Scenario& sc, const VehicleParams& params, const ModelFile& model,
                 const SimLinkOptions& opt, std::string* error);

  bool Connected() const noexcept override;
  bool PollOdometry(LinkOdometry* out) noexcept override;
  bool PollStatus(LinkStatus* out) noexcept override;
  bool PublishOffboardHeartbeat(uint64_t now_us) noexcept override;
  bool SendCommand(LinkCommand c, uint64_t now_us) noexcept override;
  bool PublishActuators(const LinkActuators& a) noexcept override;
  uint64_t NowUs() noexcept override { return now_us_; }
  void SleepUntilUs(uint64_t t_us) noexcept override;

  // Truth, for tests and the metrics.
  const TruthPlant& plant() const { return *plant_; }
  bool flying() const { return flying_; }
  bool armed() const { return armed_; }
  double flight_time_s() const;
  double max_tilt_deg() const { return max_tilt_deg_; }
  const Vec6& last_command() const { return u_cmd_; }
  bool motors_off() const { return motors_off_; }
  // float-sim run's generic metrics over the scenario's evaluation window, on the truth.
  std::map<std::string, double> Metrics() const;

 private:
  void PhysicsStep() noexcept;
  bool FaultActive(const char* kind) const noexcept;

  Scenario sc_;
  std::unique_ptr<TruthPlant> plant_;
  std::unique_ptr<Estimator> est_;
  SimLinkOptions opt_;
  uint64_t now_us_ = 1000000;  // the simulated monotonic clock starts at 1 s
  uint64_t physics_us_ = 1000, odom_period_us_ = 10000;
  uint64_t flight_start_us_ = 0, hb_since_us_ = 0, hb_last_us_ = 0;
  bool flying_ = false, armed_ = false, offboard_ = false, motors_off_ = true;
  Vec6 u_cmd_ = Vec6::Zero();
  LinkOdometry odom_;
  bool odom_pending_ = false, status_pending_ = true;
  bool link_lost_ = false;
  double max_tilt_deg_ = 0;
  FlightTrace trace_;
};

// The simulator paced by the wall clock (float-runtime --link sim --paced): the loop sleeps
// on CLOCK_MONOTONIC as on the vehicle, the plant is stepped to each wake-up time first, so
// jitter, cycle time and odometry-to-command latency are the host's real figures.
class PacedSimClock : public LoopClock {
 public:
  explicit PacedSimClock(SimVehicleLink* sim) : sim_(sim) { offset_ = wall_.NowUs() - sim->NowUs(); }
  uint64_t NowUs() noexcept override { return wall_.NowUs() - offset_; }
  void SleepUntilUs(uint64_t t_us) noexcept override {
    sim_->SleepUntilUs(t_us);
    wall_.SleepUntilUs(t_us + offset_);
  }

 private:
  SimVehicleLink* sim_;
  MonotonicClock wall_;
  uint64_t offset_ = 0;
};

// The scenario's reference sampled at rate_hz over its duration (float-runtime --reference
// SCENARIO).
bool ScenarioTrajectory(const Scenario& sc, double rate_hz, TrajectoryReference* out, std::string* error);

}  // namespace flt::sim
