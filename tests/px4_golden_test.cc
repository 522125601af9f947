// The PX4 message codec against PX4's own serializers: ../shared/px4/golden-v1.15.4.txt (PX4
// v1.15.4's generated uXRCE-DDS code) and golden-v1.16.0.txt (px4_msgs v1.16.0 through Fast-DDS
// types) hold, per message, the bytes written for a message whose fields follow a rule (that
// folder's README): field k of the .msg (j the element of an array) holds bool (k + j) odd,
// uint8 (17k + 3j + 1) mod 256, int8 ((17k + 3j + 1) mod 128) negated for odd k, uint16
// (1000k + 7j + 1) mod 65536, uint32 0x01020304 (k + 1) + j, uint64 0x0102030405060708 (k + 1)
// + j, float32 k + 0.25 j + 0.5, float64 1.5 k + 0.125 j + 0.1. Every message the runtime
// exchanges must encode to those bytes exactly and decode back to those values, field by field.
// Skipped, saying why, where ../shared is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <type_traits>
#include <vector>

#include "runtime/io/px4/px4_msgs.h"
#include "tests/test_util.h"

namespace flt::px4 {
namespace {

struct Golden {
  size_t length = 0;
  std::vector<uint8_t> bytes;  // without the encapsulation header
};

// "name length hex" per line; false + why when the file is unreadable or malformed.
bool LoadGolden(const std::string& path, std::map<std::string, Golden>* out, std::string* why) {
  std::ifstream f(path);
  if (!f) {
    *why = "cannot read " + path;
    return false;
  }
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty()) continue;
    std::istringstream ss(line);
    std::string name, hex;
    Golden g;
    if (!(ss >> name >> g.length >> hex) || hex.size() != 2 * g.length) {
      *why = path + ":" + std::to_string(n) + ": expected 'name length hex' with 2*length hex digits";
      return false;
    }
    for (size_t i = 0; i < g.length; ++i) g.bytes.push_back(static_cast<uint8_t>(std::stoul(hex.substr(2 * i, 2), nullptr, 16)));
    (*out)[name] = g;
  }
  return true;
}

// The README's rule: the value of element j of field k, for the field's type.
template <typename T>
T Rule(int k, int j = 0) {
  if constexpr (std::is_same_v<T, bool>) return (k + j) % 2 == 1;
  else if constexpr (std::is_same_v<T, uint8_t>) return static_cast<uint8_t>((17 * k + 3 * j + 1) % 256);
  else if constexpr (std::is_same_v<T, int8_t>) {
    const int v = (17 * k + 3 * j + 1) % 128;
    return static_cast<int8_t>(k % 2 ? -v : v);
  } else if constexpr (std::is_same_v<T, uint16_t>) return static_cast<uint16_t>((1000 * k + 7 * j + 1) % 65536);
  else if constexpr (std::is_same_v<T, uint32_t>) return static_cast<uint32_t>(0x01020304u * static_cast<uint32_t>(k + 1) + static_cast<uint32_t>(j));
  else if constexpr (std::is_same_v<T, uint64_t>) return 0x0102030405060708ull * static_cast<uint64_t>(k + 1) + static_cast<uint64_t>(j);
  else if constexpr (std::is_same_v<T, float>) return static_cast<float>(k) + 0.25f * static_cast<float>(j) + 0.5f;
  else if constexpr (std::is_same_v<T, double>) return 1.5 * k + 0.125 * j + 0.1;
  else static_assert(sizeof(T) == 0, "no rule for this type");
}

// Fills fields in .msg order: each call is the next k.
class Filler {
 public:
  template <typename T>
  Filler& operator()(T& field) {
    if constexpr (std::is_arithmetic_v<T>) field = Rule<T>(k_);
    else
      for (size_t j = 0; j < field.size(); ++j) field[j] = Rule<typename T::value_type>(k_, static_cast<int>(j));
    ++k_;
    return *this;
  }

 private:
  int k_ = 0;
};

OffboardControlMode RuleOffboard() {
  OffboardControlMode m;
  Filler f;
  f(m.timestamp)(m.position)(m.velocity)(m.acceleration)(m.attitude)(m.body_rate)(m.thrust_and_torque)(m.direct_actuator);
  return m;
}
VehicleCommand RuleCommand() {
  VehicleCommand m;
  Filler f;
  f(m.timestamp)(m.param1)(m.param2)(m.param3)(m.param4)(m.param5)(m.param6)(m.param7)(m.command)(m.target_system)(
      m.target_component)(m.source_system)(m.source_component)(m.confirmation)(m.from_external);
  return m;
}
ActuatorMotors RuleMotors() {
  ActuatorMotors m;
  Filler f;
  f(m.timestamp)(m.timestamp_sample)(m.reversible_flags)(m.control);
  return m;
}
ActuatorServos RuleServos() {
  ActuatorServos m;
  Filler f;
  f(m.timestamp)(m.timestamp_sample)(m.control);
  return m;
}
VehicleOdometry RuleOdometry() {
  VehicleOdometry m;
  Filler f;
  f(m.timestamp)(m.timestamp_sample)(m.pose_frame)(m.position)(m.q)(m.velocity_frame)(m.velocity)(m.angular_velocity)(
      m.position_variance)(m.orientation_variance)(m.velocity_variance)(m.reset_counter)(m.quality);
  return m;
}
VehicleStatus RuleStatus(Px4Version v) {
  VehicleStatus m;
  Filler f;
  f(m.timestamp)(m.armed_time)(m.takeoff_time)(m.arming_state)(m.latest_arming_reason)(m.latest_disarming_reason)(
      m.nav_state_timestamp)(m.nav_state_user_intention)(m.nav_state)(m.executor_in_charge)(m.valid_nav_states_mask)(
      m.can_set_nav_states_mask)(m.failure_detector_status)(m.hil_state)(m.vehicle_type)(m.failsafe)(
      m.failsafe_and_user_took_over)(m.failsafe_defer_state)(m.gcs_connection_lost)(m.gcs_connection_lost_counter)(
      m.high_latency_data_link_lost)(m.is_vtol)(m.is_vtol_tailsitter)(m.in_transition_mode)(m.in_transition_to_fw)(
      m.system_type)(m.system_id)(m.component_id)(m.safety_button_available)(m.safety_off)(m.power_input_valid)(
      m.usb_connected)(m.open_drone_id_system_present)(m.open_drone_id_system_healthy)(m.parachute_system_present)(
      m.parachute_system_healthy);
  if (v == Px4Version::kV1_15) f(m.avoidance_system_required)(m.avoidance_system_valid);
  else m.avoidance_system_required = m.avoidance_system_valid = false;  // not on the v1.16 wire
  f(m.rc_calibration_in_progress)(m.calibration_enabled)(m.pre_flight_checks_pass);
  return m;
}

// The decoded message is compared through its re-encoding (every field, no struct padding),
// and the fields the runtime acts on by value (DecodesTheFieldsTheRuntimeReads).
std::string Hex(const uint8_t* b, size_t n) {
  std::string s;
  char buf[4];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%02x", b[i]);
    s += buf;
  }
  return s;
}

struct Release {
  const char* file;
  Px4Version version;
};

class Px4Golden : public ::testing::TestWithParam<Release> {
 protected:
  void SetUp() override {
    const std::string shared = test::SharedDir();
    if (shared.empty()) GTEST_SKIP() << "../shared is absent: no PX4 golden vectors to check against";
    const std::string path = shared + "/px4/" + GetParam().file;
    if (!test::FileExists(path)) GTEST_SKIP() << path << " is absent";
    std::string why;
    ASSERT_TRUE(LoadGolden(path, &golden_, &why)) << why;
  }
  // The golden bytes with the encapsulation header the agent adds on the DDS side.
  std::vector<uint8_t> Wire(const std::string& name) {
    EXPECT_TRUE(golden_.count(name)) << name << " missing from " << GetParam().file;
    std::vector<uint8_t> w = {0x00, 0x01, 0x00, 0x00};
    if (golden_.count(name)) w.insert(w.end(), golden_[name].bytes.begin(), golden_[name].bytes.end());
    return w;
  }
  // Encodes `m` and compares with the golden bytes; decodes the golden bytes and compares the
  // re-encoding (every field, no padding) with the rule's message.
  template <typename T, typename Enc>
  void Check(const std::string& name, const T& m, size_t size, Enc encode) {
    const std::vector<uint8_t> wire = Wire(name);
    ASSERT_EQ(wire.size(), size) << name << ": golden length " << wire.size() - 4 << ", ours " << size - 4;
    std::vector<uint8_t> ours(size + 16, 0xEE);
    ASSERT_EQ(encode(m, ours.data(), ours.size()), size) << name;
    EXPECT_EQ(Hex(ours.data(), size), Hex(wire.data(), wire.size())) << name << ": encoding differs from PX4's";
    T d;
    ASSERT_TRUE(Decode(wire.data(), wire.size(), &d)) << name;
    std::vector<uint8_t> again(size + 16, 0xEE);
    ASSERT_EQ(encode(d, again.data(), again.size()), size);
    EXPECT_EQ(Hex(again.data(), size), Hex(wire.data(), wire.size())) << name << ": a decoded field differs";
  }
  std::map<std::string, Golden> golden_;
};

TEST_P(Px4Golden, EveryMessageByteForByte) {
  const Px4Version v = GetParam().version;
  auto plain = [](const auto& m, uint8_t* b, size_t n) { return Encode(m, b, n); };
  Check("offboard_control_mode", RuleOffboard(), kOffboardControlModeSize, plain);
  Check("vehicle_command", RuleCommand(), kVehicleCommandSize, plain);
  Check("actuator_motors", RuleMotors(), kActuatorMotorsSize, plain);
  Check("actuator_servos", RuleServos(), kActuatorServosSize, plain);
  Check("vehicle_odometry", RuleOdometry(), kVehicleOdometrySize, plain);
  Check("vehicle_status", RuleStatus(v), VehicleStatusSize(v),
        [v](const VehicleStatus& m, uint8_t* b, size_t n) { return Encode(m, v, b, n); });
  EXPECT_EQ(golden_.size(), 6u) << "a message in " << GetParam().file << " the runtime does not check";
}

// Decoded values, not only re-encodings: the fields the runtime acts on.
TEST_P(Px4Golden, DecodesTheFieldsTheRuntimeReads) {
  const Px4Version v = GetParam().version;
  VehicleStatus s;
  const std::vector<uint8_t> st = Wire("vehicle_status");
  ASSERT_TRUE(Decode(st.data(), st.size(), &s));
  EXPECT_EQ(VehicleStatusVersionOfLength(st.size()), v);
  EXPECT_EQ(s.arming_state, Rule<uint8_t>(3));
  EXPECT_EQ(s.latest_disarming_reason, Rule<uint8_t>(5));
  EXPECT_EQ(s.takeoff_time, Rule<uint64_t>(2));
  EXPECT_EQ(s.nav_state, Rule<uint8_t>(8));
  EXPECT_EQ(s.failsafe, Rule<bool>(15));
  EXPECT_EQ(s.pre_flight_checks_pass, Rule<bool>(v == Px4Version::kV1_15 ? 40 : 38));
  VehicleOdometry o;
  const std::vector<uint8_t> od = Wire("vehicle_odometry");
  ASSERT_TRUE(Decode(od.data(), od.size(), &o));
  EXPECT_EQ(o.timestamp_sample, Rule<uint64_t>(1));
  EXPECT_EQ(o.q[3], Rule<float>(4, 3));
  EXPECT_EQ(o.angular_velocity[2], Rule<float>(7, 2));
  EXPECT_EQ(o.quality, Rule<int8_t>(12));
  // A sender that pads the payload to a multiple of 4 does not change the release read.
  std::vector<uint8_t> padded = st;
  while (padded.size() % 4) padded.push_back(0);
  VehicleStatus p;
  ASSERT_TRUE(Decode(padded.data(), padded.size(), &p));
  EXPECT_EQ(p.pre_flight_checks_pass, s.pre_flight_checks_pass);
}

INSTANTIATE_TEST_SUITE_P(Releases, Px4Golden,
                         ::testing::Values(Release{"golden-v1.15.4.txt", Px4Version::kV1_15},
                                           Release{"golden-v1.16.0.txt", Px4Version::kV1_16}),
                         [](const ::testing::TestParamInfo<Release>& i) {
                           return i.param.version == Px4Version::kV1_15 ? std::string("v1_15_4") : std::string("v1_16_0");
                         });

}  // namespace
}  // namespace flt::px4
