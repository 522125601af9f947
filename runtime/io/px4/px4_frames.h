#pragma once
// Frames and units at the PX4 boundary, and nowhere else (DESIGN.md: we are z up).
//   world: PX4 NED  ->  ours: x = north, y = -east, z = -down  (x north, y west, z up)
//   body:  PX4 FRD  ->  ours: FLU (x forward, y left, z up)
// Both maps are T = diag(1, -1, -1), a rotation by pi about x, so a rotation R (body -> world)
// becomes T R T, i.e. the quaternion (w, x, y, z) becomes (w, x, -y, -z); vectors (position,
// velocity, body rates) flip their y and z. Each map is its own inverse. Actuators: throttle
// 0..1 maps linearly onto actuator_motors [motor_min, 1], deflection d (deg) onto
// servo_sign * d / full_scale clamped to [-1, 1] (Px4OutputMap, from vehicle.json).
// Pure functions: no allocation, no exceptions.
#include "runtime/io/px4/px4_msgs.h"
#include "runtime/loop/vehicle_link.h"

namespace flt::px4 {

Eigen::Vector3d NedToOurs(const Eigen::Vector3d& ned) noexcept;  // position, velocity
Eigen::Vector3d OursToNed(const Eigen::Vector3d& ours) noexcept;
Eigen::Vector3d FrdToFlu(const Eigen::Vector3d& frd) noexcept;   // body rates
Eigen::Vector3d FluToFrd(const Eigen::Vector3d& flu) noexcept;
// Quaternion FRD body -> NED  <->  FLU body -> ours (both Hamilton, w first).
Eigen::Quaterniond PxQuatToOurs(const Eigen::Quaterniond& q_ned_frd) noexcept;
Eigen::Quaterniond OursQuatToPx(const Eigen::Quaterniond& q_ours) noexcept;

// vehicle_odometry -> our odometry (timestamp_sample as the measurement time). False when the
// message is not NED-referenced (pose_frame / velocity_frame), leaving *out unchanged; NaN
// values pass through (the loop's state check decides).
bool OdometryToOurs(const VehicleOdometry& m, LinkOdometry* out) noexcept;
void OdometryFromOurs(const LinkOdometry& o, uint64_t timestamp_us, VehicleOdometry* m) noexcept;

// Our actuator command -> actuator_motors / actuator_servos. Unused slots are NaN; with
// a.motors_off every motor slot is NaN (PX4: motor stopped).
void ActuatorsToPx4(const LinkActuators& a, const Px4OutputMap& map, ActuatorMotors* motors,
                    ActuatorServos* servos) noexcept;
// The inverse (the simulator's PX4 side): throttle clamped to [0, 1]; a NaN motor is stopped
// (throttle 0, *motors_off set when every mapped motor is NaN); a NaN servo is centred (0 deg).
void ActuatorsFromPx4(const ActuatorMotors& motors, const ActuatorServos& servos,
                      const Px4OutputMap& map, std::array<double, 6>* u, bool* motors_off) noexcept;

}  // namespace flt::px4
