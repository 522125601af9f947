// vehicle.json's "failsafe" and "px4_outputs" sections: defaults, the shipped file, and every
// refusal naming file:line:column.
#include <gtest/gtest.h>

#include "runtime/control/vehicle_params.h"

namespace flt {
namespace {

std::string Refuse(const std::string& text) {
  VehicleParams p;
  std::string err;
  EXPECT_FALSE(ParseVehicleParams(text, "v.json", &p, &err)) << text;
  return err;
}

TEST(VehicleParamsFailsafe, ShippedFileParsesWithEverySection) {
  VehicleParams p;
  std::string err;
  ASSERT_TRUE(LoadVehicleParams(std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json", &p, &err)) << err;
  const FailsafeParams d;
  EXPECT_EQ(p.failsafe.odometry_timeout_s, d.odometry_timeout_s);
  EXPECT_EQ(p.failsafe.action, d.action);  // the file states the defaults
  EXPECT_EQ(p.px4_outputs.motor_index, (std::array<int, 2>{0, 1}));
  EXPECT_EQ(p.failsafe.end_action, FailsafeAction::kDescend);
}

TEST(VehicleParamsFailsafe, SetsThresholdsAndActions) {
  VehicleParams p;
  std::string err;
  ASSERT_TRUE(ParseVehicleParams(R"({"failsafe": {"odometry_timeout_s": 0.05, "geofence_max_m": [1, 2, 3],
      "actions": {"geofence": "motors-off", "allocator": "descend"}, "end_action": "motors-off",
      "state_detect_cycles": 5},
      "px4_outputs": {"motor_index": [2, 3], "servo_index": [4, 5, 6, 7], "servo_sign": [1, -1, 1, -1],
      "servo_full_scale_deg": [30, 30, 40, 40], "motor_min": 0.05}})",
                                 "v.json", &p, &err))
      << err;
  EXPECT_EQ(p.failsafe.odometry_timeout_s, 0.05);
  EXPECT_EQ(p.failsafe.geofence_max_m, Vec3(1, 2, 3));
  EXPECT_EQ(p.failsafe.action[static_cast<int>(FailsafeKind::kGeofence)], FailsafeAction::kMotorsOff);
  EXPECT_EQ(p.failsafe.action[static_cast<int>(FailsafeKind::kAllocator)], FailsafeAction::kDescend);
  EXPECT_EQ(p.failsafe.end_action, FailsafeAction::kMotorsOff);
  EXPECT_EQ(p.failsafe.state_detect_cycles, 5);
  EXPECT_EQ(p.px4_outputs.motor_index, (std::array<int, 2>{2, 3}));
  EXPECT_EQ(p.px4_outputs.servo_index, (std::array<int, 4>{4, 5, 6, 7}));
  EXPECT_EQ(p.px4_outputs.servo_sign[1], -1.0);
  EXPECT_EQ(p.px4_outputs.servo_full_scale_deg[2], 40.0);
  EXPECT_EQ(p.px4_outputs.motor_min, 0.05);
}

TEST(VehicleParamsFailsafe, RefusesWithFileLineColumn) {
  // An unknown key, at its line and column.
  std::string e = Refuse("{\n  \"failsafe\": {\n    \"odometry_timeout\": 0.1\n  }\n}");
  EXPECT_NE(e.find("v.json:3:5: unknown key 'failsafe.odometry_timeout'"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"actions\": {\"odometry-stale\": \"descend\"}}}");
  EXPECT_NE(e.find("no trusted state"), std::string::npos) << e;
  EXPECT_NE(e.find("v.json:1:"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"actions\": {\"geofence\": \"fallback-linear\"}}}");
  EXPECT_NE(e.find("cannot be \"fallback-linear\""), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"actions\": {\"geofence\": \"land\"}}}");
  EXPECT_NE(e.find("must be one of"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"actions\": {\"battery\": \"descend\"}}}");
  EXPECT_NE(e.find("unknown key 'failsafe.actions.battery'"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"geofence_min_m\": [0, 0, 0], \"geofence_max_m\": [1, 0, 1]}}");
  EXPECT_NE(e.find("geofence_min_m[1] must be below"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"odometry_timeout_s\": 0.015}}");  // < two 10 ms periods
  EXPECT_NE(e.find("odometry_timeout_s must be at least two control periods"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"heartbeat_s\": 0.5}}");  // PX4 needs a second
  EXPECT_NE(e.find("heartbeat_s"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"state_detect_cycles\": 2.5}}");
  EXPECT_NE(e.find("whole numbers"), std::string::npos) << e;
  e = Refuse("{\"failsafe\": {\"end_action\": \"blind-descent\"}}");
  EXPECT_NE(e.find("end_action"), std::string::npos) << e;
  e = Refuse("{\"px4_outputs\": {\"motor_index\": [1, 1]}}");
  EXPECT_NE(e.find("motor_index entries must differ"), std::string::npos) << e;
  e = Refuse("{\"px4_outputs\": {\"motor_index\": [0, 12]}}");  // actuator_motors has 12 slots
  EXPECT_NE(e.find("outside"), std::string::npos) << e;
  e = Refuse("{\"px4_outputs\": {\"servo_index\": [0, 1, 2, 8]}}");  // actuator_servos has 8
  EXPECT_NE(e.find("servo_index[3]"), std::string::npos) << e;
  e = Refuse("{\"px4_outputs\": {\"servo_sign\": [1, 0.5, 1, 1]}}");
  EXPECT_NE(e.find("1 or -1"), std::string::npos) << e;
  e = Refuse("{\"px4_outputs\": {\"servo_index\": [0, 1, 1, 3]}}");
  EXPECT_NE(e.find("servo_index entries must differ"), std::string::npos) << e;
  e = Refuse("{\"geometric\": {\"kp\": [2, 0, 2]}}");
  EXPECT_NE(e.find("geometric.kp must be positive"), std::string::npos) << e;
  EXPECT_NE(e.find("v.json:1:16:"), std::string::npos) << e;
}

}  // namespace
}  // namespace flt
