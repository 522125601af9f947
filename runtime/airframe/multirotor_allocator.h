#pragma once
// Allocation for a multirotor without control surfaces (a quadrotor-X, a hexarotor): the
// desired collective thrust and body torques -> one thrust per rotor -> one command per rotor
// through the inverse of that rotor's thrust map at the measured battery voltage.
//
//   T = P [Fz, Tx, Ty, Tz]^T,  P = pinv(B4)   (B4: rows Fz Tx Ty Tz of RotorEffectiveness)
//
// Fx and Fy are not actuated (the attitude makes lateral force: an underactuated controller,
// runtime/control "underactuated", asks for none); they are reported as achieved, never counted
// as unattained. Saturation is resolved in priority order: roll and pitch torque first (the
// collective thrust shifts to make room for them; if no shift fits, they are scaled down), then
// yaw (scaled down, no shift), the collective last. Each rotor's thrust stays within what its
// map gives between its lowest command (eta_floor) and 1 at the measured voltage; the command
// is bounded [eta_floor, 1] (a failed rotor: config.failed_value, removed from P).
//
// Real-time contract (runtime/alloc/allocator.h): the factory may allocate; Allocate(), Reset(),
// SetFault() and SetAuxiliary() never allocate, never throw and return a status. Auxiliary
// values: exactly one (vbat, V) when any map uses vbat, else none. The torque maps are
// linearised at hover (k = Q/T at mass*g/N per rotor); achieved = B * T at the commanded thrusts.
// Motor rate limits are not enforced here (the plant's motor lag is the rotor's dynamics).
#include <memory>
#include <string>

#include "runtime/airframe/airframe.h"
#include "runtime/alloc/allocator.h"

namespace flt {

struct MultirotorAllocatorConfig {
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  // where the controller's torques are about, body frame
  double hover_thrust_n = 0;  // total thrust at hover (mass * g): the torque maps' linearisation point
  double vbat_nominal = std::numeric_limits<double>::quiet_NaN();  // NaN: the maps' own middle
  // |achieved - requested| on Fz, Tx, Ty, Tz within which a command counts as attained.
  Vec6 tolerance = (Vec6() << 1e-4, 1e-4, 1e-4, 1e-6, 1e-6, 1e-6).finished();
  Vec6 failed_value = Vec6::Zero();  // command of a failed rotor
};

// Refused (nullptr, *error) for an airframe with surfaces, two rotors on one command, more than
// six rotors, maps not loaded, or rotors that cannot make thrust and three independent torques.
std::unique_ptr<Allocator> MakeMultirotorAllocator(const Airframe& af, const MultirotorAllocatorConfig& config,
                                                   std::string* error);

}  // namespace flt
