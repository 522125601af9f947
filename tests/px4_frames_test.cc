// Frame and unit conversions at the PX4 boundary (runtime/io/px4/px4_frames): one test per
// conversion, each from a physical case whose answer is known without the code.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/io/px4/px4_frames.h"

namespace flt::px4 {
namespace {

constexpr double kTol = 1e-12;

TEST(Px4Frames, PositionNorthEastDown) {
  // 1 m north, 2 m east, 3 m below the origin: ours x = 1, y = -2 (east is -y: y points
  // west), z = -3 (below).
  const Eigen::Vector3d ours = NedToOurs(Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(ours.x(), 1, kTol);
  EXPECT_NEAR(ours.y(), -2, kTol);
  EXPECT_NEAR(ours.z(), -3, kTol);
  EXPECT_TRUE(OursToNed(ours).isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST(Px4Frames, VelocityClimbIsNegativeDown) {
  // Climbing at 1 m/s while flying east at 2 m/s: NED (0, 2, -1) -> ours (0, -2, 1).
  const Eigen::Vector3d ours = NedToOurs(Eigen::Vector3d(0, 2, -1));
  EXPECT_NEAR(ours.y(), -2, kTol);
  EXPECT_NEAR(ours.z(), 1, kTol);
}

TEST(Px4Frames, QuaternionLevelYawAndRoll) {
  // Level, nose north: identity in both frames.
  EXPECT_TRUE(PxQuatToOurs(Eigen::Quaterniond::Identity()).isApprox(Eigen::Quaterniond::Identity()));
  // Level, nose east (PX4 yaw +90 deg about down): in ours the nose points to -y, a yaw of
  // -90 deg about our up axis. Check by rotating the body x axis.
  const Eigen::Quaterniond q_east(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond q = PxQuatToOurs(q_east);
  EXPECT_TRUE((q * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d(0, -1, 0), 1e-12));
  // Right wing down 30 deg (PX4 roll +30 about forward): our body y (left) points up-ish.
  const Eigen::Quaterniond q_roll(Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond qr = PxQuatToOurs(q_roll);
  const Eigen::Vector3d left = qr * Eigen::Vector3d::UnitY();
  EXPECT_NEAR(left.z(), std::sin(M_PI / 6), 1e-12);
  // Consistency with the vector maps for any rotation: ours(R v_frd) == q_ours * flu(v).
  const Eigen::Quaterniond g = Eigen::Quaterniond(0.3, -0.5, 0.7, 0.2).normalized();
  const Eigen::Vector3d v_frd(0.2, -1.0, 0.4);
  EXPECT_TRUE(NedToOurs(g * v_frd).isApprox(PxQuatToOurs(g) * FrdToFlu(v_frd), 1e-12));
  EXPECT_TRUE(OursQuatToPx(PxQuatToOurs(g)).isApprox(g, 1e-15));
}

TEST(Px4Frames, BodyRatesFrdToFlu) {
  // PX4 positive yaw rate (nose turning right, about down) is a negative rate about our up
  // axis; roll rate unchanged, pitch rate flips with y.
  const Eigen::Vector3d w = FrdToFlu(Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_NEAR(w.x(), 0.1, kTol);
  EXPECT_NEAR(w.y(), -0.2, kTol);
  EXPECT_NEAR(w.z(), -0.3, kTol);
  EXPECT_TRUE(FluToFrd(w).isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
}

TEST(Px4Frames, OdometryMessageRoundTrip) {
  LinkOdometry o;
  o.timestamp_us = 1000;
  o.p = Eigen::Vector3d(1, 2, 3);
  o.v = Eigen::Vector3d(-1, 0.5, 0.25);
  o.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  o.w = Eigen::Vector3d(0.1, -0.2, 0.3);
  VehicleOdometry m;
  OdometryFromOurs(o, 2000, &m);
  EXPECT_FLOAT_EQ(m.position[2], -3.0f);  // 3 m up is -3 m down
  EXPECT_EQ(m.timestamp_sample, 1000u);
  LinkOdometry back;
  ASSERT_TRUE(OdometryToOurs(m, &back));
  EXPECT_TRUE(back.p.isApprox(o.p, 1e-6));
  EXPECT_TRUE(back.v.isApprox(o.v, 1e-6));
  EXPECT_TRUE(back.w.isApprox(o.w, 1e-6));
  EXPECT_NEAR(back.q.angularDistance(o.q), 0, 1e-6);
  m.pose_frame = 2;  // FRD world frame with arbitrary heading: not accepted
  EXPECT_FALSE(OdometryToOurs(m, &back));
}

TEST(Px4Frames, ActuatorNormalisationFromOutputMap) {
  Px4OutputMap map;
  map.motor_index = {2, 5};
  map.servo_index = {0, 1, 6, 7};
  map.servo_full_scale_deg = {30, 30, 40, 40};
  map.servo_sign = {1, -1, 1, 1};
  map.motor_min = 0.1;
  LinkActuators a;
  a.motors_off = false;
  a.u = {0.5, 1.2, 15, 15, -50, 20};  // eta2 beyond 1, delta1 beyond full scale
  ActuatorMotors mo;
  ActuatorServos se;
  ActuatorsToPx4(a, map, &mo, &se);
  EXPECT_FLOAT_EQ(mo.control[2], 0.1f + 0.5f * 0.9f);  // motor_min + eta (1 - motor_min)
  EXPECT_FLOAT_EQ(mo.control[5], 1.0f);                // clamped
  EXPECT_TRUE(std::isnan(mo.control[0]));              // unused slot: off
  EXPECT_FLOAT_EQ(se.control[0], 0.5f);                // 15 / 30
  EXPECT_FLOAT_EQ(se.control[1], -0.5f);               // reversed servo
  EXPECT_FLOAT_EQ(se.control[6], -1.0f);               // -50 / 40 clamped
  EXPECT_FLOAT_EQ(se.control[7], 0.5f);
  EXPECT_TRUE(std::isnan(se.control[3]));
  std::array<double, 6> u{};
  bool off = true;
  ActuatorsFromPx4(mo, se, map, &u, &off);
  EXPECT_FALSE(off);
  EXPECT_NEAR(u[0], 0.5, 1e-6);
  EXPECT_NEAR(u[1], 1.0, 1e-6);
  EXPECT_NEAR(u[2], 15, 1e-5);
  EXPECT_NEAR(u[3], 15, 1e-5);
  EXPECT_NEAR(u[4], -40, 1e-5);
  a.motors_off = true;
  ActuatorsToPx4(a, map, &mo, &se);
  EXPECT_TRUE(std::isnan(mo.control[2]) && std::isnan(mo.control[5]));
  ActuatorsFromPx4(mo, se, map, &u, &off);
  EXPECT_TRUE(off);
  EXPECT_EQ(u[0], 0.0);
}

}  // namespace
}  // namespace flt::px4
