#pragma once
// The seven PX4 uORB messages the runtime exchanges with PX4 over uXRCE-DDS, and their byte
// layout on the wire: XCDR1 (plain CDR), little-endian, a 4-byte encapsulation header
// {0x00, 0x01, 0x00, 0x00} and every field aligned to its own size counted from the end of
// that header. Hand-written (no fastddsgen, no exceptions): the messages have fixed sizes,
// and a decoder that only ever reads inside the buffer it was given is easy to fuzz.
//
// Layouts, checked against the .msg files of the releases we support (docs/px4.md):
//   OffboardControlMode, ActuatorMotors, ActuatorServos, VehicleOdometry,
//     VehicleThrustSetpoint: the same in PX4 v1.15 and v1.16 (msg/ and msg/versioned/,
//     MESSAGE_VERSION 0). VehicleThrustSetpoint as v1.15.4's generated ucdr serializer writes
//     it (28 bytes; no golden vector yet: tests/px4_msgs_test.cc checks the offsets).
//   VehicleCommand: v1.15 and v1.16 both carry `uint16 source_component` (mode executors, since
//     the non-versioned msg/VehicleCommand.msg that has COMPONENT_MODE_EXECUTOR_START = 1000);
//     v1.14 had uint8. Px4CommandLayout keeps both so a v1.14-era agent can be named, but
//     v1.14 is not supported (no direct_actuator, docs/px4.md).
//   VehicleStatus: topic vehicle_status (v1.15, 82 bytes) and vehicle_status_v1 (v1.16,
//     MESSAGE_VERSION 1, 80 bytes). The fields up to `failsafe_defer_state` have the same
//     offsets in both; v1.15 also has avoidance_system_required/_valid. The decoder reads every
//     field of the release the length says (VehicleStatusVersionOfLength); the encoder writes
//     the chosen release's.
// Checked byte for byte against PX4's own serializers (tests/px4_golden_test.cc, the golden
// vectors in ../shared/px4).
// Every Encode writes at most k*Size bytes and returns the byte count (0: buffer too small);
// every Decode returns false for a short buffer or a wrong encapsulation header. Neither
// allocates nor throws.
#include <array>
#include <cstddef>
#include <cstdint>

namespace flt::px4 {

enum class Px4Version : uint8_t { kV1_15, kV1_16 };
// "1.15" / "v1.15" / "1.16" / "v1.16"; false otherwise.
bool ParsePx4Version(const char* s, Px4Version* out);
const char* ToString(Px4Version v);  // "v1.15", "v1.16"

inline constexpr size_t kEncapsulationBytes = 4;

struct OffboardControlMode {
  uint64_t timestamp = 0;  // us
  bool position = false, velocity = false, acceleration = false, attitude = false,
       body_rate = false, thrust_and_torque = false, direct_actuator = false;
};
inline constexpr size_t kOffboardControlModeSize = kEncapsulationBytes + 15;

// VEHICLE_CMD_* and the params the runtime uses (MAVLink COMMAND_LONG semantics).
inline constexpr uint32_t kCmdDoSetMode = 176;          // param1 1 (custom), param2 6 (offboard)
inline constexpr uint32_t kCmdComponentArmDisarm = 400;  // param1 1 arm, 0 disarm
struct VehicleCommand {
  uint64_t timestamp = 0;
  float param1 = 0, param2 = 0, param3 = 0, param4 = 0;
  double param5 = 0, param6 = 0;
  float param7 = 0;
  uint32_t command = 0;
  uint8_t target_system = 0, target_component = 0, source_system = 0;
  uint16_t source_component = 0;  // uint16 since mode executors (v1.15, v1.16)
  uint8_t confirmation = 0;
  bool from_external = false;
};
enum class Px4CommandLayout : uint8_t { kSourceComponentU16, kSourceComponentU8 };
inline constexpr size_t kVehicleCommandSize = kEncapsulationBytes + 56;  // u16 layout
inline constexpr size_t kVehicleCommandSizeU8 = kEncapsulationBytes + 54;

struct ActuatorMotors {
  uint64_t timestamp = 0, timestamp_sample = 0;
  uint16_t reversible_flags = 0;
  std::array<float, 12> control{};  // [-1, 1] (0..1 for non-reversible), NaN = off
};
inline constexpr size_t kActuatorMotorsSize = kEncapsulationBytes + 68;

struct ActuatorServos {
  uint64_t timestamp = 0, timestamp_sample = 0;
  std::array<float, 8> control{};  // [-1, 1], NaN = disarmed
};
inline constexpr size_t kActuatorServosSize = kEncapsulationBytes + 48;

// The collective thrust the runtime commands, for PX4's land detector only: in offboard
// direct_actuator PX4's own controllers publish none, and v1.15's multicopter land detector then
// reads "low throttle" and can declare a hovering vehicle landed and auto-disarm it (PX4 issue
// 26839, fixed after v1.15.4). PX4's control allocation is off in direct_actuator, so nothing
// else acts on it.
struct VehicleThrustSetpoint {
  uint64_t timestamp = 0, timestamp_sample = 0;
  std::array<float, 3> xyz{};  // normalised thrust along FRD body x, y, z: [-1, 1] (up is -z)
};
inline constexpr size_t kVehicleThrustSetpointSize = kEncapsulationBytes + 28;

inline constexpr uint8_t kPoseFrameNed = 1;
inline constexpr uint8_t kVelocityFrameNed = 1;
struct VehicleOdometry {
  uint64_t timestamp = 0, timestamp_sample = 0;
  uint8_t pose_frame = kPoseFrameNed;
  std::array<float, 3> position{};  // m, NED
  std::array<float, 4> q{1, 0, 0, 0};  // w x y z, FRD body -> NED (Hamilton)
  uint8_t velocity_frame = kVelocityFrameNed;
  std::array<float, 3> velocity{};          // m/s, NED
  std::array<float, 3> angular_velocity{};  // rad/s, FRD body
  std::array<float, 3> position_variance{}, orientation_variance{}, velocity_variance{};
  uint8_t reset_counter = 0;
  int8_t quality = 0;
};
inline constexpr size_t kVehicleOdometrySize = kEncapsulationBytes + 114;

inline constexpr uint8_t kArmingStateDisarmed = 1, kArmingStateArmed = 2;
inline constexpr uint8_t kNavStateOffboard = 14;
inline constexpr uint8_t kNavStatePosctl = 2;
inline constexpr uint8_t kNavStateAutoLoiter = 4;  // "Hold"
// latest_disarming_reason (PX4's arm_disarm_reason_t), the ones float-sim sitl plays.
inline constexpr uint8_t kDisarmReasonCommandExternal = 4, kDisarmReasonAutoDisarmLand = 6,
                         kDisarmReasonAutoDisarmPreflight = 7;
// Every field of the message, in .msg order. v1.15 (topic vehicle_status, 82 bytes) has the two
// avoidance flags before rc_calibration_in_progress; v1.16 (vehicle_status_v1, 80) does not.
struct VehicleStatus {
  uint64_t timestamp = 0, armed_time = 0, takeoff_time = 0;  // us; takeoff_time 0 while landed
  uint8_t arming_state = kArmingStateDisarmed;
  uint8_t latest_arming_reason = 0, latest_disarming_reason = 0;
  uint64_t nav_state_timestamp = 0;
  uint8_t nav_state_user_intention = 0, nav_state = 0, executor_in_charge = 0;
  uint32_t valid_nav_states_mask = 0, can_set_nav_states_mask = 0;
  uint16_t failure_detector_status = 0;
  uint8_t hil_state = 0, vehicle_type = 1;
  bool failsafe = false, failsafe_and_user_took_over = false;
  uint8_t failsafe_defer_state = 0;
  bool gcs_connection_lost = false;
  uint8_t gcs_connection_lost_counter = 0;
  bool high_latency_data_link_lost = false;
  bool is_vtol = false, is_vtol_tailsitter = false, in_transition_mode = false,
       in_transition_to_fw = false;
  uint8_t system_type = 0, system_id = 1, component_id = 1;
  bool safety_button_available = false, safety_off = true, power_input_valid = true,
       usb_connected = false;
  bool open_drone_id_system_present = false, open_drone_id_system_healthy = false,
       parachute_system_present = false, parachute_system_healthy = false;
  bool avoidance_system_required = false, avoidance_system_valid = false;  // v1.15 only
  bool rc_calibration_in_progress = false, calibration_enabled = false;
  bool pre_flight_checks_pass = true;
};
inline constexpr size_t kVehicleStatusPrefixSize = kEncapsulationBytes + 59;  // .. defer_state
size_t VehicleStatusSize(Px4Version v);  // v1.15: 4 + 82, v1.16: 4 + 80
// The release a vehicle_status payload of `len` bytes (header included) was written by: the
// v1.15 layout from 4 + 82 bytes on (a sender may pad to a multiple of 4), v1.16 below.
Px4Version VehicleStatusVersionOfLength(size_t len);

size_t Encode(const OffboardControlMode& m, uint8_t* buf, size_t cap) noexcept;
size_t Encode(const VehicleCommand& m, uint8_t* buf, size_t cap,
              Px4CommandLayout layout = Px4CommandLayout::kSourceComponentU16) noexcept;
size_t Encode(const ActuatorMotors& m, uint8_t* buf, size_t cap) noexcept;
size_t Encode(const ActuatorServos& m, uint8_t* buf, size_t cap) noexcept;
size_t Encode(const VehicleThrustSetpoint& m, uint8_t* buf, size_t cap) noexcept;
size_t Encode(const VehicleOdometry& m, uint8_t* buf, size_t cap) noexcept;
size_t Encode(const VehicleStatus& m, Px4Version v, uint8_t* buf, size_t cap) noexcept;

bool Decode(const uint8_t* buf, size_t len, OffboardControlMode* m) noexcept;
bool Decode(const uint8_t* buf, size_t len, VehicleCommand* m,
            Px4CommandLayout layout = Px4CommandLayout::kSourceComponentU16) noexcept;
bool Decode(const uint8_t* buf, size_t len, ActuatorMotors* m) noexcept;
bool Decode(const uint8_t* buf, size_t len, ActuatorServos* m) noexcept;
bool Decode(const uint8_t* buf, size_t len, VehicleThrustSetpoint* m) noexcept;
bool Decode(const uint8_t* buf, size_t len, VehicleOdometry* m) noexcept;
bool Decode(const uint8_t* buf, size_t len, VehicleStatus* m) noexcept;  // either release, by length

// ROS 2 / px4_msgs naming: "rt/fmu/in/<topic>" and "px4_msgs::msg::dds_::<Type>_".
struct TopicNames {
  const char* topic;
  const char* type;
};
inline constexpr TopicNames kOffboardControlModeTopic{"rt/fmu/in/offboard_control_mode",
                                                      "px4_msgs::msg::dds_::OffboardControlMode_"};
inline constexpr TopicNames kVehicleCommandTopic{"rt/fmu/in/vehicle_command",
                                                 "px4_msgs::msg::dds_::VehicleCommand_"};
inline constexpr TopicNames kActuatorMotorsTopic{"rt/fmu/in/actuator_motors",
                                                 "px4_msgs::msg::dds_::ActuatorMotors_"};
inline constexpr TopicNames kActuatorServosTopic{"rt/fmu/in/actuator_servos",
                                                 "px4_msgs::msg::dds_::ActuatorServos_"};
inline constexpr TopicNames kVehicleThrustSetpointTopic{"rt/fmu/in/vehicle_thrust_setpoint",
                                                       "px4_msgs::msg::dds_::VehicleThrustSetpoint_"};
inline constexpr TopicNames kVehicleOdometryTopic{"rt/fmu/out/vehicle_odometry",
                                                  "px4_msgs::msg::dds_::VehicleOdometry_"};
TopicNames VehicleStatusTopic(Px4Version v);  // rt/fmu/out/vehicle_status[_v1]

}  // namespace flt::px4
