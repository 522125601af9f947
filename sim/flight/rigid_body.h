#pragma once
// Rigid-body dynamics of the paper (Section V-A), integrated with fixed-step RK4:
//   m p_dd = m g + R T_B + F_ext,   J w_dot = -w x J w + tau_B + tau_ext
// with inertial z up, g = [0, 0, -g], attitude as a unit quaternion (body -> inertial),
// body rates w. The body wrench [T_B; tau_B] is held over a step (zero-order hold of the
// actuators at the physics rate); external forces are re-evaluated at every RK4 stage by a
// callback so that stiff contacts (tether, drawer) integrate consistently.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace flt::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

struct BodyState {
  Vec3 p = Vec3::Zero();
  Vec3 v = Vec3::Zero();
  Quat q = Quat::Identity();
  Vec3 w = Vec3::Zero();
};

struct BodyDerivative {
  Vec3 p_dot, v_dot;
  Eigen::Vector4d q_dot;  // (w, x, y, z)
  Vec3 w_dot;
};

struct MassProperties {
  double mass = 1.85;
  Mat3 inertia = Mat3::Identity();
};

// External wrench at a state: inertial force at the CoM (N) and body torque (N*m).
struct ExternalWrench {
  Vec3 force_inertial = Vec3::Zero();
  Vec3 torque_body = Vec3::Zero();
};

template <class ExternalFn>
BodyDerivative Derivative(const BodyState& s, const MassProperties& mp, const Vec3& force_body,
                          const Vec3& torque_body, double gravity, ExternalFn&& external) {
  const ExternalWrench e = external(s);
  const Mat3 R = s.q.toRotationMatrix();
  BodyDerivative d;
  d.p_dot = s.v;
  d.v_dot = Vec3(0, 0, -gravity) + (R * force_body + e.force_inertial) / mp.mass;
  const Quat wq(0, s.w.x(), s.w.y(), s.w.z());
  const Quat qd = s.q * wq;
  d.q_dot = 0.5 * Eigen::Vector4d(qd.w(), qd.x(), qd.y(), qd.z());
  d.w_dot = mp.inertia.ldlt().solve(torque_body + e.torque_body - s.w.cross(mp.inertia * s.w));
  return d;
}

inline BodyState Advance(const BodyState& s, const BodyDerivative& d, double h) {
  BodyState r;
  r.p = s.p + h * d.p_dot;
  r.v = s.v + h * d.v_dot;
  r.q = Quat(s.q.w() + h * d.q_dot[0], s.q.x() + h * d.q_dot[1], s.q.y() + h * d.q_dot[2],
             s.q.z() + h * d.q_dot[3]);
  r.w = s.w + h * d.w_dot;
  return r;
}

// One RK4 step of length h; the quaternion is renormalised after the step.
template <class ExternalFn>
BodyState Rk4Step(const BodyState& s, const MassProperties& mp, const Vec3& force_body,
                  const Vec3& torque_body, double gravity, double h, ExternalFn&& external) {
  const BodyDerivative k1 = Derivative(s, mp, force_body, torque_body, gravity, external);
  const BodyDerivative k2 = Derivative(Advance(s, k1, h / 2), mp, force_body, torque_body, gravity, external);
  const BodyDerivative k3 = Derivative(Advance(s, k2, h / 2), mp, force_body, torque_body, gravity, external);
  const BodyDerivative k4 = Derivative(Advance(s, k3, h), mp, force_body, torque_body, gravity, external);
  BodyDerivative sum;
  sum.p_dot = (k1.p_dot + 2 * k2.p_dot + 2 * k3.p_dot + k4.p_dot) / 6;
  sum.v_dot = (k1.v_dot + 2 * k2.v_dot + 2 * k3.v_dot + k4.v_dot) / 6;
  sum.q_dot = (k1.q_dot + 2 * k2.q_dot + 2 * k3.q_dot + k4.q_dot) / 6;
  sum.w_dot = (k1.w_dot + 2 * k2.w_dot + 2 * k3.w_dot + k4.w_dot) / 6;
  BodyState r = Advance(s, sum, h);
  r.q.normalize();
  return r;
}

}  // namespace flt::sim
