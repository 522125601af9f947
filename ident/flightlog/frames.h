#pragma once
// Frames and units of imported flight logs, converted here and nowhere else in import-flight.
//
// The flight-log contract (DESIGN.md "Flight log"): world frame z up, body frame FLU (x forward,
// y left, z up), quaternion body -> world with the scalar FIRST (qw qx qy qz), rates in rad/s in
// the body frame, the IMU's specific force in m/s^2 in the body frame, time in s.
//  - PX4 NED / FRD -> ours by T = diag(1, -1, -1) (x north, y west, z up; body FLU), the same map
//    as the PX4 link (runtime/io/px4/px4_frames.h): vectors flip y and z, a quaternion
//    (w, x, y, z) becomes (w, x, -y, -z).
//  - A quaternion stored scalar-last (x, y, z, w) is reordered; every quaternion is normalised
//    and its sign chosen with w >= 0 (q and -q are one rotation).
//  - A world-frame angular velocity (motion capture) -> body: w_body = R^T w_world.
//  - g -> m/s^2 with standard gravity 9.80665; deg -> rad; deg/s -> rad/s.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace flt::flightlog {

inline constexpr double kStandardGravity = 9.80665;  // m/s^2 per g
inline constexpr double kDegToRad = 0.017453292519943295;

enum class WorldFrame { kZUp, kNed };  // kZUp: ours already
enum class BodyFrame { kFlu, kFrd };

Eigen::Vector3d WorldToOurs(WorldFrame f, const Eigen::Vector3d& v);
Eigen::Vector3d BodyToOurs(BodyFrame f, const Eigen::Vector3d& v);
// q: body (frame b) -> world (frame w), Hamilton, given scalar first. Returns ours (FLU -> z up),
// normalised, w >= 0; NaN in, NaN out.
Eigen::Quaterniond QuatToOurs(WorldFrame w, BodyFrame b, const Eigen::Quaterniond& q);
Eigen::Quaterniond QuatFromScalarLast(double x, double y, double z, double w);
// A world-frame vector in the body frame of q (ours, body -> world).
Eigen::Vector3d WorldVectorToBody(const Eigen::Quaterniond& q, const Eigen::Vector3d& v_world);

// Factor from `unit` to the contract's unit of a quantity: "m" (m, mm, cm), "m/s" (m/s, mm/s),
// "rad" (rad, deg), "rad/s" (rad/s, deg/s), "m/s^2" (m/s^2, m/s2, g, mg), "s" (s, ms, us, ns),
// "V" (V, mV), "A" (A, mA), "1" (no unit). False when the unit is not one of these.
bool FlightUnitFactor(const std::string& quantity, const std::string& unit, double* factor);

}  // namespace flt::flightlog
