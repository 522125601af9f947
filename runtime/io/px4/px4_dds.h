#pragma once
// The PX4 uXRCE-DDS link over Fast-DDS (library float_px4; the rest of runtime/ does not see
// DDS). Two ends of the same topics (docs/px4.md has the table):
//   - OpenPx4DdsLink: the runtime's end, a VehicleLink. Writes /fmu/in/offboard_control_mode,
//     vehicle_command, actuator_motors, actuator_servos; reads /fmu/out/vehicle_odometry and
//     the vehicle status, BEST_EFFORT like PX4's writers.
//   - Px4FlightStackPeer: PX4's end, played by `float-sim sitl`.
// Both are plain DDS participants with the ROS 2 / px4_msgs names, so a ROS 2 node or the
// MicroXRCE agent on the vehicle sees the same topics. Discovery and data are confined to
// loopback: builtin transports off, one UDPv4 transport whitelisted to 127.0.0.1, unicast
// locators and the initial peer on 127.0.0.1, no multicast, no shared-memory data sharing.
//
// Threads: Fast-DDS delivers samples on its own threads into a mutex-guarded slot per topic;
// the Poll* calls only copy from a slot (no DDS call, no allocation, no throw). The Publish /
// SendCommand calls copy into an outbox that a writer thread drains with DataWriter::write
// (which allocates), so the loop's calls never allocate (tests/px4_link_test.cc).
// Clock: received_us is CLOCK_MONOTONIC in microseconds (std::chrono::steady_clock).
// Odometry-driven cycles: the odometry listener posts a semaphore; WaitOdometry blocks on it
// (sem_clockwait on CLOCK_MONOTONIC: no allocation, no exception) until a sample not yet polled
// is there or the deadline passes.
#include <memory>
#include <optional>
#include <string>

#include "runtime/io/px4/px4_msgs.h"
#include "runtime/loop/vehicle_link.h"

namespace flt::px4 {

// PX4's MAVLink ids: the autopilot is system MAV_SYS_ID (default 1), component 1
// (MAV_COMP_ID_AUTOPILOT1); commander accepts a vehicle_command whose target_system is its
// own id (or 0) and whose target_component is its own (or 0).
struct Px4LinkOptions {
  int domain_id = 0;  // 0..232 (UDP port range of the RTPS well-known ports)
  // The release whose status topic to read; empty: both (vehicle_status of v1.15 and
  // vehicle_status_v1 of v1.16), the release detected from the one PX4 publishes.
  std::optional<Px4Version> version;
  Px4OutputMap outputs;
  uint8_t target_system = 1, target_component = 1;
  uint8_t source_system = 1;
  uint16_t source_component = 191;  // MAV_COMP_ID_ONBOARD_COMPUTER
  std::string participant_name = "float-runtime";
  // Connected() also turns false when PX4 has gone silent: neither odometry nor status for
  // this long once the first sample came. DDS matching alone would notice a vanished agent
  // only when its lease expires (participant lease 3 s here, 20 s by default) and a
  // silent-but-alive one never. A loop's link-loss detection time is its own timeout plus this.
  double peer_silence_s = 0.1;
};

uint64_t MonotonicUs() noexcept;

// The runtime's end. nullptr + *error when the participant or an endpoint cannot be created
// (bad domain id, no loopback). Connected() turns true once PX4 (or float-sim sitl) matches.
std::unique_ptr<VehicleLink> OpenPx4DdsLink(const Px4LinkOptions& options, std::string* error);

// PX4's end (the simulator). Same loopback rules; the status is written in options.version's
// layout on its topic name.
class Px4FlightStackPeer {
 public:
  virtual ~Px4FlightStackPeer() = default;
  // A runtime is matched on offboard_control_mode and on the odometry topic.
  virtual bool RuntimeMatched() const noexcept = 0;
  // The newest heartbeat since the last call; *count: heartbeats received so far.
  virtual bool PollOffboard(OffboardControlMode* m, uint64_t* count) noexcept = 0;
  // Commands in arrival order (a queue of 16; older ones are dropped when it overflows).
  virtual bool PollCommand(VehicleCommand* m) noexcept = 0;
  // The newest motors / servos since the last call (each independently).
  virtual bool PollMotors(ActuatorMotors* m, uint64_t* received_us) noexcept = 0;
  virtual bool PollServos(ActuatorServos* m) noexcept = 0;
  // The newest collective thrust the runtime announced (for PX4's land detector).
  virtual bool PollThrustSetpoint(VehicleThrustSetpoint* m) noexcept = 0;
  virtual bool PublishOdometry(const VehicleOdometry& m) noexcept = 0;
  virtual bool PublishStatus(const VehicleStatus& m) noexcept = 0;
};
std::unique_ptr<Px4FlightStackPeer> OpenPx4FlightStackPeer(int domain_id, Px4Version version,
                                                           std::string* error);

}  // namespace flt::px4
