#include "runtime/io/px4/px4_frames.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flt::px4 {
namespace {
Eigen::Vector3d FlipYZ(const Eigen::Vector3d& v) { return Eigen::Vector3d(v.x(), -v.y(), -v.z()); }
Eigen::Quaterniond ConjugateByX(const Eigen::Quaterniond& q) {
  return Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z());
}
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
}  // namespace

Eigen::Vector3d NedToOurs(const Eigen::Vector3d& ned) noexcept { return FlipYZ(ned); }
Eigen::Vector3d OursToNed(const Eigen::Vector3d& ours) noexcept { return FlipYZ(ours); }
Eigen::Vector3d FrdToFlu(const Eigen::Vector3d& frd) noexcept { return FlipYZ(frd); }
Eigen::Vector3d FluToFrd(const Eigen::Vector3d& flu) noexcept { return FlipYZ(flu); }
Eigen::Quaterniond PxQuatToOurs(const Eigen::Quaterniond& q) noexcept { return ConjugateByX(q); }
Eigen::Quaterniond OursQuatToPx(const Eigen::Quaterniond& q) noexcept { return ConjugateByX(q); }

bool OdometryToOurs(const VehicleOdometry& m, LinkOdometry* out) noexcept {
  if (m.pose_frame != kPoseFrameNed || m.velocity_frame != kVelocityFrameNed) return false;
  auto v3 = [](const std::array<float, 3>& a) { return Eigen::Vector3d(a[0], a[1], a[2]); };
  out->timestamp_us = m.timestamp_sample != 0 ? m.timestamp_sample : m.timestamp;
  out->p = NedToOurs(v3(m.position));
  out->v = NedToOurs(v3(m.velocity));
  out->q = PxQuatToOurs(Eigen::Quaterniond(m.q[0], m.q[1], m.q[2], m.q[3]));
  out->w = FrdToFlu(v3(m.angular_velocity));
  return true;
}

void OdometryFromOurs(const LinkOdometry& o, uint64_t timestamp_us, VehicleOdometry* m) noexcept {
  auto put = [](const Eigen::Vector3d& v, std::array<float, 3>* a) {
    for (int i = 0; i < 3; ++i) (*a)[i] = static_cast<float>(v[i]);
  };
  m->timestamp = timestamp_us;
  m->timestamp_sample = o.timestamp_us;
  m->pose_frame = kPoseFrameNed;
  m->velocity_frame = kVelocityFrameNed;
  put(OursToNed(o.p), &m->position);
  put(OursToNed(o.v), &m->velocity);
  put(FluToFrd(o.w), &m->angular_velocity);
  const Eigen::Quaterniond q = OursQuatToPx(o.q);
  m->q = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
          static_cast<float>(q.z())};
}

void ActuatorsToPx4(const LinkActuators& a, const Px4OutputMap& map, ActuatorMotors* motors,
                    ActuatorServos* servos) noexcept {
  motors->timestamp = a.timestamp_us;
  motors->timestamp_sample = a.sample_us != 0 ? a.sample_us : a.timestamp_us;
  motors->reversible_flags = 0;
  motors->control.fill(kNaN);
  servos->timestamp = a.timestamp_us;
  servos->timestamp_sample = motors->timestamp_sample;
  servos->control.fill(kNaN);
  if (map.airframe_motors > 0) {  // another multirotor: rotor k -> PX4 motor k, no servos
    for (int k = 0; k < std::min(map.airframe_motors, 6); ++k) {
      if (a.motors_off) continue;
      const double eta = std::isfinite(a.u[k]) ? std::clamp(a.u[k], 0.0, 1.0) : 0.0;
      motors->control[k] = static_cast<float>(map.motor_min + eta * (1.0 - map.motor_min));
    }
    return;
  }
  for (int k = 0; k < 2; ++k) {
    const int slot = map.motor_index[k];
    if (slot < 0 || slot >= 12 || a.motors_off) continue;
    const double eta = std::isfinite(a.u[k]) ? std::clamp(a.u[k], 0.0, 1.0) : 0.0;
    motors->control[slot] = static_cast<float>(map.motor_min + eta * (1.0 - map.motor_min));
  }
  for (int k = 0; k < 4; ++k) {
    const int slot = map.servo_index[k];
    if (slot < 0 || slot >= 8) continue;
    const double d = std::isfinite(a.u[2 + k]) ? a.u[2 + k] : 0.0;
    const double s = map.servo_sign[k] * d / map.servo_full_scale_deg[k];
    servos->control[slot] = static_cast<float>(std::clamp(s, -1.0, 1.0));
  }
}

void ActuatorsFromPx4(const ActuatorMotors& motors, const ActuatorServos& servos,
                      const Px4OutputMap& map, std::array<double, 6>* u, bool* motors_off) noexcept {
  int stopped = 0;
  for (int k = 0; k < 2; ++k) {
    const int slot = map.motor_index[k];
    const float m = slot >= 0 && slot < 12 ? motors.control[slot] : kNaN;
    if (!std::isfinite(m)) {
      (*u)[k] = 0.0;
      ++stopped;
      continue;
    }
    const double span = 1.0 - map.motor_min;
    (*u)[k] = span > 0 ? std::clamp((m - map.motor_min) / span, 0.0, 1.0) : 0.0;
  }
  *motors_off = stopped == 2;
  for (int k = 0; k < 4; ++k) {
    const int slot = map.servo_index[k];
    const float s = slot >= 0 && slot < 8 ? servos.control[slot] : kNaN;
    const double c = std::isfinite(s) ? std::clamp(static_cast<double>(s), -1.0, 1.0) : 0.0;
    (*u)[2 + k] = c * map.servo_full_scale_deg[k] / map.servo_sign[k];
  }
}

}  // namespace flt::px4
