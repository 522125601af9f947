#pragma once
// The vehicle link: what the 100 Hz loop (runtime/loop) exchanges with the flight stack, in
// OUR frames and units (DESIGN.md: world z up, body x forward / y left / z up; throttle 0..1,
// deflections in degrees). Implementations convert at their own boundary and nowhere else:
//   - the PX4 uXRCE-DDS link (runtime/io/px4: NED/FRD, normalised actuator topics);
//   - an in-process link to the flight simulator (tests, and the loop run against float-sim);
//   - test fakes.
// Every call below runs inside the real-time loop: it never blocks, never allocates, never
// throws. Construction and Open()-style set-up happen before the loop and may allocate.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>

#include "runtime/loop/loop_clock.h"

namespace flt {

// One odometry sample (PX4: vehicle_odometry), already in our frames.
struct LinkOdometry {
  uint64_t timestamp_us = 0;         // when the source measured it (source's clock)
  uint64_t received_us = 0;          // when the link received it (loop's monotonic clock)
  Eigen::Vector3d p = Eigen::Vector3d::Zero();      // inertial position, m (z up)
  Eigen::Vector3d v = Eigen::Vector3d::Zero();      // inertial velocity, m/s
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // body -> inertial (body z up)
  Eigen::Vector3d w = Eigen::Vector3d::Zero();      // body rates, rad/s (body z up)
};

// Flight-stack state (PX4: vehicle_status / vehicle_status_v1).
struct LinkStatus {
  uint64_t timestamp_us = 0;
  uint64_t received_us = 0;
  bool armed = false;
  bool offboard = false;      // nav_state == NAVIGATION_STATE_OFFBOARD
  bool failsafe = false;      // the flight stack's own failsafe is active
  // Airborne as the flight stack judges it (PX4: takeoff_time != 0, set when its land detector
  // saw the take-off since arming). A vehicle that arms on the ground reports false; the
  // simulators, which hold the vehicle in the air at the reference's start, report true.
  bool airborne = false;
  uint8_t nav_state = 0;      // raw, for the log
  uint8_t arming_state = 0;   // raw, for the log
  uint8_t disarm_reason = 0;  // raw (PX4: latest_disarming_reason, arm_disarm_reason_t)
};

// What the loop commands. u in physical units; motors_off = rotors stopped (PX4: NaN motors).
struct LinkActuators {
  uint64_t timestamp_us = 0;  // loop clock at publication
  // LinkOdometry::timestamp_us of the sample this command was computed from (PX4:
  // actuator_motors.timestamp_sample), 0 = unknown. Lets the flight stack side measure the
  // odometry -> actuator latency end to end.
  uint64_t sample_us = 0;
  std::array<double, 6> u{};  // eta1, eta2 (0..1), theta1, theta2, delta1, delta2 (deg)
  bool motors_off = true;
};

enum class LinkCommand : uint8_t {
  kSetOffboard,  // PX4: VEHICLE_CMD_DO_SET_MODE (176), param1 1, param2 6
  kArm,          // PX4: VEHICLE_CMD_COMPONENT_ARM_DISARM (400), param1 1
  kDisarm,       // 400, param1 0
};

// How our actuator units map to PX4's normalised outputs (vehicle.json "px4_outputs"; parsed
// with the vehicle parameters, used only by the PX4 link). Throttle 0..1 maps linearly onto
// actuator_motors [motor_min, 1]; a deflection d (deg) maps to servo_sign * d / full_scale,
// clamped to [-1, 1].
struct Px4OutputMap {
  std::array<int, 2> motor_index{0, 1};        // actuator_motors.control[] slot of eta1, eta2
  std::array<int, 4> servo_index{0, 1, 2, 3};  // actuator_servos.control[] slot of theta1,
                                               // theta2, delta1, delta2
  std::array<double, 4> servo_full_scale_deg{45, 45, 45, 45};  // deflection at +1
  std::array<double, 4> servo_sign{1, 1, 1, 1};                // -1: servo mounted reversed
  double motor_min = 0.0;  // normalised motor output at throttle 0 (armed)
  // Another multirotor (the plant file's "airframe"; set by float-runtime, not vehicle.json):
  // u[0..n-1] are its rotors' commands, each to actuator_motors.control[k] (PX4's motor k: the
  // airframe lists its rotors in PX4's motor order), through motor_min as above; no servos.
  int airframe_motors = 0;
};

class VehicleLink {
 public:
  virtual ~VehicleLink() = default;
  // True while a flight-stack peer is matched on every topic the loop needs.
  virtual bool Connected() const noexcept = 0;
  // The newest sample that arrived since the last call: true and *out filled, else false.
  virtual bool PollOdometry(LinkOdometry* out) noexcept = 0;
  virtual bool PollStatus(LinkStatus* out) noexcept = 0;
  // PX4: offboard_control_mode with direct_actuator = true, every other flag false.
  // The loop calls it every cycle (PX4 requires > 2 Hz, for 1 s before the mode switch).
  virtual bool PublishOffboardHeartbeat(uint64_t now_us) noexcept = 0;
  virtual bool SendCommand(LinkCommand c, uint64_t now_us) noexcept = 0;
  // PX4: actuator_motors + actuator_servos. The loop publishes them only while in offboard.
  virtual bool PublishActuators(const LinkActuators& a) noexcept = 0;
  // Odometry-driven cycles: returns true as soon as a sample not yet polled has arrived, false
  // once `clock` reaches deadline_us without one. A link that cannot tell arrival (the default,
  // SignalsOdometry() false) sleeps to the deadline; the loop then runs on its fixed clock.
  virtual bool SignalsOdometry() const noexcept { return false; }
  virtual bool WaitOdometry(LoopClock* clock, uint64_t deadline_us) noexcept {
    clock->SleepUntilUs(deadline_us);
    return false;
  }
  // Odometry as the transport saw it (whole run): samples delivered to the link, and samples
  // the source sent that never reached it (PX4 link: gaps in the DDS writer's sequence numbers).
  // False: the link cannot tell.
  virtual bool OdometryDelivery(uint64_t* delivered, uint64_t* lost) const noexcept {
    *delivered = *lost = 0;
    return false;
  }
  // What the link sees of its peer, one line (PX4: the release detected, the topics matched
  // and missing), for the refusal message and the summary. Writes at most cap bytes.
  virtual void Describe(char* buf, size_t cap) const noexcept {
    if (cap > 0) buf[0] = '\0';
  }
};

}  // namespace flt
