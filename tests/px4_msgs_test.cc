// The PX4 message codec (runtime/io/px4/px4_msgs): byte offsets of every field checked
// against offsets computed by hand from the .msg files (XCDR1, little-endian, each field
// aligned to its size counted after the 4-byte encapsulation header), round trips, and
// refusal of short or foreign-endian buffers.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "runtime/io/px4/px4_msgs.h"

namespace flt::px4 {
namespace {

template <typename T>
T At(const std::vector<uint8_t>& b, size_t data_offset) {  // offset after the header
  T v;
  std::memcpy(&v, b.data() + kEncapsulationBytes + data_offset, sizeof(T));
  return v;
}

TEST(Px4Msgs, EncapsulationHeaderIsCdrLittleEndian) {
  std::vector<uint8_t> b(64);
  OffboardControlMode m;
  ASSERT_GT(Encode(m, b.data(), b.size()), 0u);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x01);
  EXPECT_EQ(b[2], 0x00);
  EXPECT_EQ(b[3], 0x00);
}

TEST(Px4Msgs, OffboardControlModeLayout) {
  // uint64 timestamp @0, then 7 bools @8..14: 15 bytes.
  OffboardControlMode m;
  m.timestamp = 0x0102030405060708ull;
  m.direct_actuator = true;
  m.velocity = true;
  std::vector<uint8_t> b(64);
  ASSERT_EQ(Encode(m, b.data(), b.size()), kOffboardControlModeSize);
  EXPECT_EQ(kOffboardControlModeSize, 4u + 15u);
  EXPECT_EQ(At<uint64_t>(b, 0), m.timestamp);
  EXPECT_EQ(b[4 + 8], 0);   // position
  EXPECT_EQ(b[4 + 9], 1);   // velocity
  EXPECT_EQ(b[4 + 14], 1);  // direct_actuator
  OffboardControlMode d;
  ASSERT_TRUE(Decode(b.data(), kOffboardControlModeSize, &d));
  EXPECT_TRUE(d.direct_actuator && d.velocity && !d.position);
}

TEST(Px4Msgs, VehicleCommandLayout) {
  // ts@0 p1@8 p2@12 p3@16 p4@20 p5(f64)@24 p6@32 p7@40 command@44 target_system@48
  // target_component@49 source_system@50 (pad 51) source_component(u16)@52 confirmation@54
  // from_external@55: 56 bytes.
  VehicleCommand c;
  c.timestamp = 7;
  c.param1 = 1.0f;
  c.param2 = 6.0f;
  c.param5 = 12.5;
  c.param7 = -3.0f;
  c.command = kCmdDoSetMode;
  c.target_system = 1;
  c.target_component = 1;
  c.source_system = 9;
  c.source_component = 1001;
  c.confirmation = 3;
  c.from_external = true;
  std::vector<uint8_t> b(128);
  ASSERT_EQ(Encode(c, b.data(), b.size()), kVehicleCommandSize);
  EXPECT_EQ(kVehicleCommandSize, 4u + 56u);
  EXPECT_EQ(At<float>(b, 8), 1.0f);
  EXPECT_EQ(At<float>(b, 12), 6.0f);
  EXPECT_EQ(At<double>(b, 24), 12.5);
  EXPECT_EQ(At<float>(b, 40), -3.0f);
  EXPECT_EQ(At<uint32_t>(b, 44), 176u);
  EXPECT_EQ(b[4 + 48], 1);
  EXPECT_EQ(b[4 + 49], 1);
  EXPECT_EQ(b[4 + 50], 9);
  EXPECT_EQ(b[4 + 51], 0);  // padding before the uint16
  EXPECT_EQ(At<uint16_t>(b, 52), 1001);
  EXPECT_EQ(b[4 + 54], 3);
  EXPECT_EQ(b[4 + 55], 1);
  VehicleCommand d;
  ASSERT_TRUE(Decode(b.data(), kVehicleCommandSize, &d));
  EXPECT_EQ(d.source_component, 1001);
  EXPECT_EQ(d.command, 176u);
  EXPECT_EQ(d.param5, 12.5);
  // The v1.14 layout (uint8 source_component) has no padding: 54 bytes.
  c.source_component = 191;
  ASSERT_EQ(Encode(c, b.data(), b.size(), Px4CommandLayout::kSourceComponentU8), kVehicleCommandSizeU8);
  EXPECT_EQ(b[4 + 51], 191);
  EXPECT_EQ(b[4 + 52], 3);
}

TEST(Px4Msgs, ActuatorMotorsLayout) {
  // ts@0 ts_sample@8 reversible_flags(u16)@16 (pad 18..19) control[12]@20..67: 68 bytes.
  ActuatorMotors m;
  m.timestamp = 1;
  m.timestamp_sample = 2;
  m.reversible_flags = 0x0003;
  for (int i = 0; i < 12; ++i) m.control[i] = 0.1f * i;
  std::vector<uint8_t> b(128);
  ASSERT_EQ(Encode(m, b.data(), b.size()), kActuatorMotorsSize);
  EXPECT_EQ(kActuatorMotorsSize, 4u + 68u);
  EXPECT_EQ(At<uint64_t>(b, 8), 2u);
  EXPECT_EQ(At<uint16_t>(b, 16), 3u);
  EXPECT_EQ(At<float>(b, 20), 0.0f);
  EXPECT_EQ(At<float>(b, 20 + 4 * 11), 0.1f * 11);
  ActuatorMotors d;
  ASSERT_TRUE(Decode(b.data(), kActuatorMotorsSize, &d));
  EXPECT_EQ(d.control, m.control);
}

TEST(Px4Msgs, ActuatorServosLayout) {
  // ts@0 ts_sample@8 control[8]@16..47: 48 bytes.
  ActuatorServos m;
  for (int i = 0; i < 8; ++i) m.control[i] = -0.5f + 0.1f * i;
  std::vector<uint8_t> b(128);
  ASSERT_EQ(Encode(m, b.data(), b.size()), kActuatorServosSize);
  EXPECT_EQ(kActuatorServosSize, 4u + 48u);
  EXPECT_EQ(At<float>(b, 16), -0.5f);
  EXPECT_EQ(At<float>(b, 16 + 28), m.control[7]);
}

TEST(Px4Msgs, VehicleThrustSetpointLayout) {
  // ts@0 ts_sample@8 xyz[3]@16..27: 28 bytes (PX4 v1.15.4's ucdr_topic_size_vehicle_thrust_setpoint).
  VehicleThrustSetpoint m;
  m.timestamp = 0x0102030405060708ull;
  m.timestamp_sample = 42;
  m.xyz = {0.0f, 0.25f, -0.6f};
  std::vector<uint8_t> b(64);
  ASSERT_EQ(Encode(m, b.data(), b.size()), kVehicleThrustSetpointSize);
  EXPECT_EQ(kVehicleThrustSetpointSize, 4u + 28u);
  EXPECT_EQ(At<uint64_t>(b, 0), m.timestamp);
  EXPECT_EQ(At<uint64_t>(b, 8), 42u);
  EXPECT_EQ(At<float>(b, 20), 0.25f);
  EXPECT_EQ(At<float>(b, 24), -0.6f);
  VehicleThrustSetpoint d;
  ASSERT_TRUE(Decode(b.data(), kVehicleThrustSetpointSize, &d));
  EXPECT_EQ(d.xyz, m.xyz);
  EXPECT_FALSE(Decode(b.data(), kVehicleThrustSetpointSize - 1, &d));
  EXPECT_EQ(Encode(m, b.data(), kVehicleThrustSetpointSize - 1), 0u);
}

TEST(Px4Msgs, VehicleOdometryLayout) {
  // ts@0 ts_sample@8 pose_frame@16 (pad) position[3]@20 q[4]@32 velocity_frame@48 (pad)
  // velocity@52 angular_velocity@64 position_variance@76 orientation_variance@88
  // velocity_variance@100 reset_counter@112 quality@113: 114 bytes.
  VehicleOdometry m;
  m.timestamp_sample = 99;
  m.position = {1, 2, 3};
  m.q = {0.5f, 0.5f, -0.5f, 0.5f};
  m.velocity = {4, 5, 6};
  m.angular_velocity = {7, 8, 9};
  m.velocity_variance = {0, 0, 0.25f};
  m.reset_counter = 5;
  m.quality = -1;
  std::vector<uint8_t> b(256);
  ASSERT_EQ(Encode(m, b.data(), b.size()), kVehicleOdometrySize);
  EXPECT_EQ(kVehicleOdometrySize, 4u + 114u);
  EXPECT_EQ(b[4 + 16], kPoseFrameNed);
  EXPECT_EQ(At<float>(b, 20), 1.0f);
  EXPECT_EQ(At<float>(b, 28), 3.0f);
  EXPECT_EQ(At<float>(b, 32), 0.5f);
  EXPECT_EQ(At<float>(b, 40), -0.5f);
  EXPECT_EQ(b[4 + 48], kVelocityFrameNed);
  EXPECT_EQ(At<float>(b, 52), 4.0f);
  EXPECT_EQ(At<float>(b, 64), 7.0f);
  EXPECT_EQ(At<float>(b, 108), 0.25f);
  EXPECT_EQ(b[4 + 112], 5);
  EXPECT_EQ(static_cast<int8_t>(b[4 + 113]), -1);
  VehicleOdometry d;
  ASSERT_TRUE(Decode(b.data(), kVehicleOdometrySize, &d));
  EXPECT_EQ(d.timestamp_sample, 99u);
  EXPECT_EQ(d.q, m.q);
  EXPECT_EQ(d.angular_velocity, m.angular_velocity);
}

TEST(Px4Msgs, VehicleStatusLayoutPerRelease) {
  // Common prefix: ts@0 armed_time@8 takeoff_time@16 arming_state@24 latest_arming_reason@25
  // latest_disarming_reason@26 (pad) nav_state_timestamp@32 nav_state_user_intention@40
  // nav_state@41 executor_in_charge@42 (pad) valid_nav_states_mask@44
  // can_set_nav_states_mask@48 failure_detector_status@52 hil_state@54 vehicle_type@55
  // failsafe@56 failsafe_and_user_took_over@57 failsafe_defer_state@58, then one-byte flags
  // (system_id @67 in both): v1.16 ends at 80, v1.15 at 82 (the two avoidance flags @77, @78).
  VehicleStatus s;
  s.arming_state = kArmingStateArmed;
  s.nav_state = kNavStateOffboard;
  s.nav_state_timestamp = 1234;
  s.valid_nav_states_mask = 0xABCD;
  s.failure_detector_status = 0x0102;
  s.failsafe = true;
  s.system_id = 42;
  std::vector<uint8_t> b(256);
  ASSERT_EQ(Encode(s, Px4Version::kV1_16, b.data(), b.size()), VehicleStatusSize(Px4Version::kV1_16));
  EXPECT_EQ(VehicleStatusSize(Px4Version::kV1_16), 4u + 80u);
  EXPECT_EQ(b[4 + 24], kArmingStateArmed);
  EXPECT_EQ(At<uint64_t>(b, 32), 1234u);
  EXPECT_EQ(b[4 + 41], kNavStateOffboard);
  EXPECT_EQ(At<uint32_t>(b, 44), 0xABCDu);
  EXPECT_EQ(At<uint16_t>(b, 52), 0x0102u);
  EXPECT_EQ(b[4 + 56], 1);
  EXPECT_EQ(b[4 + 67], 42);
  VehicleStatus d;
  ASSERT_TRUE(Decode(b.data(), VehicleStatusSize(Px4Version::kV1_16), &d));
  EXPECT_EQ(d.arming_state, kArmingStateArmed);
  EXPECT_EQ(d.nav_state, kNavStateOffboard);
  EXPECT_TRUE(d.failsafe);
  ASSERT_EQ(Encode(s, Px4Version::kV1_15, b.data(), b.size()), VehicleStatusSize(Px4Version::kV1_15));
  EXPECT_EQ(VehicleStatusSize(Px4Version::kV1_15), 4u + 82u);
  EXPECT_EQ(b[4 + 67], 42);
  ASSERT_TRUE(Decode(b.data(), VehicleStatusSize(Px4Version::kV1_15), &d));
  EXPECT_EQ(d.nav_state, kNavStateOffboard);
  EXPECT_STREQ(VehicleStatusTopic(Px4Version::kV1_15).topic, "rt/fmu/out/vehicle_status");
  EXPECT_STREQ(VehicleStatusTopic(Px4Version::kV1_16).topic, "rt/fmu/out/vehicle_status_v1");
}

TEST(Px4Msgs, RefusesShortBuffersAndBigEndian) {
  std::vector<uint8_t> b(256);
  VehicleOdometry m;
  ASSERT_EQ(Encode(m, b.data(), b.size()), kVehicleOdometrySize);
  VehicleOdometry d;
  for (size_t n = 0; n < kVehicleOdometrySize; ++n) EXPECT_FALSE(Decode(b.data(), n, &d)) << n;
  b[1] = 0x00;  // CDR_BE
  EXPECT_FALSE(Decode(b.data(), kVehicleOdometrySize, &d));
  EXPECT_EQ(Encode(m, b.data(), kVehicleOdometrySize - 1), 0u);
  VehicleStatus s;
  EXPECT_FALSE(Decode(b.data(), kVehicleStatusPrefixSize - 1, &s));
}

TEST(Px4Msgs, VersionNames) {
  Px4Version v;
  ASSERT_TRUE(ParsePx4Version("v1.15", &v));
  EXPECT_EQ(v, Px4Version::kV1_15);
  ASSERT_TRUE(ParsePx4Version("1.16", &v));
  EXPECT_EQ(v, Px4Version::kV1_16);
  EXPECT_FALSE(ParsePx4Version("1.14", &v));
}

}  // namespace
}  // namespace flt::px4
