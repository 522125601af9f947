// float-ident import-flight: each format's conversion to the flight-log contract with known
// values (frames, units, quaternion order), its errors (file:line:column, file:offset), and the
// shared real flights (NanoBench CSV, Crazyflie uSD), checked against what physics says.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "ident/flightlog/flight_import.h"
#include "ident/flightlog/ulog_reader.h"
#include "tests/flightlog_writers.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using flightlog::FlightImport;
using flightlog::FlightImportOptions;
using flightlog::ImportFlight;

std::string Comments(const FlightImport& r) {
  std::string s;
  for (const auto& c : r.comments) s += c + "\n";
  return s;
}

const char* kNanoHeader =
    "t,px,py,pz,qx,qy,qz,qw,vx,vy,vz,wx_vicon,wy_vicon,wz_vicon,imu_acc_x,imu_acc_y,imu_acc_z,imu_gyro_x,"
    "imu_gyro_y,imu_gyro_z,motor_motor_m1,motor_motor_m2,motor_motor_m3,motor_motor_m4,pwr_pm_vbat,roll\n";

TEST(ImportFlight, NanobenchFramesAndUnits) {
  // Yawed 90 deg about z (scalar last: qz = qw = 1/sqrt2): the world x rate is the body's -y.
  const double s = std::sqrt(0.5);
  std::string text = kNanoHeader;
  for (int i = 0; i < 3; ++i) {
    char b[512];
    std::snprintf(b, sizeof b,
                  "%.2f,1,2,3,0,0,%.17g,%.17g,0.1,0.2,0.3,0.5,0,0.25,0.1,0,1.0,0.01,0.02,0.03,32767.5,65535,0,13107,3.7,4\n",
                  1772422003.5 + 0.01 * i, s, s);
    text += b;
  }
  FlightImport r;
  std::string err;
  ASSERT_TRUE(ImportFlight("nanobench", text, "nb.csv", {}, &r, &err)) << err;
  const CsvTable& l = r.log;
  EXPECT_NEAR(l.col("t")[2], 0.02, 1e-6);  // from the first row (epoch seconds carry ~0.2 us)
  EXPECT_EQ(l.col("z")[0], 3);
  EXPECT_NEAR(l.col("qw")[0], s, 1e-12);    // scalar first now
  EXPECT_NEAR(l.col("qz")[0], s, 1e-12);
  EXPECT_NEAR(l.col("qx")[0], 0, 1e-12);
  // w_world = (0.5, 0, 0.25): in a body yawed +90 deg, world x is body -y.
  EXPECT_NEAR(l.col("wx")[0], 0, 1e-12);
  EXPECT_NEAR(l.col("wy")[0], -0.5, 1e-12);
  EXPECT_NEAR(l.col("wz")[0], 0.25, 1e-12);
  EXPECT_NEAR(l.col("imu_az")[0], 9.80665, 1e-12);  // g -> m/s^2
  EXPECT_NEAR(l.col("imu_ax")[0], 0.980665, 1e-12);
  EXPECT_EQ(l.col("imu_wz")[0], 0.03);
  EXPECT_DOUBLE_EQ(l.col("u_m1")[0], 0.5);
  EXPECT_DOUBLE_EQ(l.col("u_m2")[0], 1.0);
  EXPECT_DOUBLE_EQ(l.col("u_m4")[0], 0.2);
  EXPECT_EQ(l.col("vbat")[0], 3.7);
  EXPECT_FALSE(l.has("roll"));
  const std::string c = Comments(r);
  EXPECT_NE(c.find("roles: vbat=condition"), std::string::npos) << c;
  EXPECT_NE(c.find("imu_ax=response"), std::string::npos) << c;
  EXPECT_NE(c.find("dropped (estimator, Euler angles, PID terms): roll"), std::string::npos) << c;
  EXPECT_NE(c.find("state latency"), std::string::npos) << c;
  EXPECT_TRUE(r.absent.empty());

  // Errors a user can act on.
  EXPECT_FALSE(ImportFlight("nanobench", "t,px\n1,2\n", "nb.csv", {}, &r, &err));
  EXPECT_NE(err.find("nb.csv:1: no column 'py'"), std::string::npos) << err;
  std::string bad = text;
  bad.replace(bad.rfind("3.7"), 3, "x.y");
  EXPECT_FALSE(ImportFlight("nanobench", bad, "nb.csv", {}, &r, &err));
  EXPECT_NE(err.find("nb.csv:4:"), std::string::npos) << err;  // line 4, with the column
  EXPECT_NE(err.find("'pwr_pm_vbat'"), std::string::npos) << err;
  // Time that goes backwards (a row out of order): its line.
  std::string back = text;
  back.replace(back.find("1772422003.51"), 13, "1772422002.51");
  EXPECT_FALSE(ImportFlight("nanobench", back, "nb.csv", {}, &r, &err));
  EXPECT_NE(err.find("nb.csv:3: row 2: time goes backwards"), std::string::npos) << err;
  std::string over = text;
  over.replace(over.find("65535"), 5, "70000");
  EXPECT_FALSE(ImportFlight("nanobench", over, "nb.csv", {}, &r, &err));
  EXPECT_NE(err.find("nb.csv:2:"), std::string::npos) << err;
  EXPECT_NE(err.find("value 70000 in column 'motor_motor_m2' is outside its physical range [0, 65535] PWM counts"),
            std::string::npos)
      << err;
}

test::UsdWriter CrazyflieUsd(uint16_t version) {
  return test::UsdWriter(version, {{0xffff,
                                    "fixedFrequency",
                                    {{"acc.x", 'f'}, {"acc.y", 'f'}, {"acc.z", 'f'}, {"gyro.x", 'f'}, {"gyro.y", 'f'},
                                     {"gyro.z", 'f'}, {"motor.m1", 'I'}, {"motor.m2", 'I'}, {"motor.m3", 'I'},
                                     {"motor.m4", 'I'}}},
                                   {7, "power", {{"pm.vbat", 'f'}, {"temp", 'h'}}}});
}

TEST(ImportFlight, CrazyflieUsdVersionsEventsAndCrc) {
  for (uint16_t version : {1, 2}) {
    SCOPED_TRACE(version);
    auto w = CrazyflieUsd(version);
    const uint64_t unit = version == 2 ? 1000 : 1;  // us or ms per ms
    for (int i = 0; i <= 10; ++i) {
      w.Record(0xffff, (100 + i) * unit, {0.0, 0.5, 1.0, 90.0, 0, -180.0, 65535.0 * i / 10, 0, 0, 65535});
      if (i % 5 == 0) w.Record(7, (100 + i) * unit, {4.0 - 0.01 * i, -3});
    }
    const std::string bytes = w.Finish();
    FlightImport r;
    std::string err;
    ASSERT_TRUE(ImportFlight("cfusd", bytes, "log", {}, &r, &err)) << err;
    const CsvTable& l = r.log;
    ASSERT_EQ(l.rows(), 11u);
    EXPECT_NEAR(l.col("t")[10], 0.010, 1e-12);
    EXPECT_NEAR(l.col("imu_ay")[0], 0.5 * 9.80665, 1e-6);
    EXPECT_NEAR(l.col("imu_wx")[0], M_PI / 2, 1e-6);  // deg/s -> rad/s
    EXPECT_NEAR(l.col("imu_wz")[0], -M_PI, 1e-6);
    EXPECT_NEAR(l.col("u_m1")[5], 0.5, 1e-5);
    EXPECT_EQ(l.col("u_m4")[3], 1.0);
    // The slower event, interpolated onto the motors' rows.
    EXPECT_NEAR(l.col("vbat")[2], 4.0 - 0.02, 1e-6);
    EXPECT_EQ(l.col("temp")[4], -3);  // an unknown variable travels under its own name
    std::string c = Comments(r);
    EXPECT_NE(c.find("absent: x y z vx vy vz qw qx qy qz wx wy wz"), std::string::npos) << c;
    EXPECT_EQ(c.find("absent: x y z vx vy vz qw qx qy qz wx wy wz vbat"), std::string::npos) << c;
    EXPECT_NE(c.find("CRC-32 checked"), std::string::npos) << c;
    // A flipped byte: the CRC names where the data ends.
    std::string bad = bytes;
    bad[bad.size() / 2] ^= 0x40;
    EXPECT_FALSE(ImportFlight("cfusd", bad, "log", {}, &r, &err));
    EXPECT_NE(err.find("log:offset " + std::to_string(bytes.size() - 4) + ": CRC-32"), std::string::npos) << err;
  }
  // A record of an event type the header does not define, with a valid CRC: its offset.
  auto w = CrazyflieUsd(2);
  w.Record(0xffff, 1000, {0, 0, 1, 0, 0, 0, 0, 0, 0, 0});
  const size_t header_and_one = w.Finish().size() - 4;
  w.Record(9, 2000, {});
  FlightImport r;
  std::string err;
  EXPECT_FALSE(ImportFlight("cfusd", w.Finish(), "log", {}, &r, &err));
  EXPECT_NE(err.find("log:offset " + std::to_string(header_and_one) + ": record of unknown event type id 9"),
            std::string::npos)
      << err;
  // One gyro axis only (found by the fuzzer): it travels, the summary does not read the others.
  test::UsdWriter one(2, {{1, "e", {{"gyro.x", 'f'}, {"motor.m1", 'H'}, {"acc.z", 'f'}}}});
  for (int i = 0; i < 5; ++i) one.Record(1, 1000 * i, {10, 30000, 1});
  ASSERT_TRUE(ImportFlight("cfusd", one.Finish(), "log", {}, &r, &err)) << err;
  EXPECT_TRUE(r.log.has("imu_wx"));
  EXPECT_FALSE(r.log.has("imu_wy"));
  EXPECT_FALSE(ImportFlight("cfusd", std::string("\xBD\x02\x00\x01\x00\x00\x00\x00\x00", 9), "log", {}, &r, &err));
  EXPECT_NE(err.find("log:offset 0: magic byte 0xBD"), std::string::npos) << err;
}

// A ULog with the topics the importer reads, NED/FRD values known.
std::string PacketF(std::initializer_list<float> v) {
  std::string s;
  for (float f : v) test::PutF32(&s, f);
  return s;
}

std::string TestUlog(bool truncate_last) {
  test::UlogWriter w;
  w.Info("sys_name", "PX4");
  w.Format("actuator_motors:uint64_t timestamp;uint64_t timestamp_sample;uint16_t reversible_flags;float[12] control;uint8_t[6] _padding0;");
  w.Format("vec3:float x;float y;float z;");  // a nested format, to be flattened
  w.Format("vehicle_odometry:uint64_t timestamp;uint64_t timestamp_sample;float[3] position;float[4] q;float[3] velocity;"
           "float[3] angular_velocity;uint8_t pose_frame;uint8_t velocity_frame;uint8_t[6] _padding0;");
  w.Format("sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;int32_t accelerometer_timestamp_relative;"
           "float[3] accelerometer_m_s2;vec3 extra;");
  w.Format("battery_status:uint64_t timestamp;float voltage_v;float current_a;");
  w.Format("unused_topic:uint64_t timestamp;float a;");
  w.Subscribe(0, "actuator_motors");
  w.Subscribe(1, "vehicle_odometry");
  w.Subscribe(2, "sensor_combined");
  w.Subscribe(3, "battery_status");
  w.Subscribe(4, "unused_topic");
  const double s = std::sqrt(0.5);
  for (int i = 0; i <= 100; ++i) {
    const uint64_t t = 1000000 + 10000 * static_cast<uint64_t>(i);  // 100 Hz commands
    std::string m;
    test::PutLe(&m, t, 8);
    test::PutLe(&m, t, 8);
    test::PutLe(&m, 0, 2);
    const float nan = std::nanf("");
    m += PacketF({0.25f, 0.5f, 0.75f, i < 50 ? 1.0f : 0.0f, nan, nan, nan, nan, nan, nan, nan, nan});
    w.Data(0, m);  // trailing padding left out, as the logger does
    // Odometry at 50 Hz, 4 ms old: NED position (1, 2, -3) (3 m up), velocity north 1, down 0.5;
    // FRD body yawed 90 deg (east): q = (s, 0, 0, s); a roll rate of 0.1 rad/s and yaw rate 0.2.
    if (i % 2 == 0) {
      std::string o;
      test::PutLe(&o, t, 8);
      test::PutLe(&o, t - 4000, 8);
      o += PacketF({1, 2, -3, static_cast<float>(s), 0, 0, static_cast<float>(s), 1, 0, 0.5f, 0.1f, 0, 0.2f});
      o.push_back(1);  // NED
      o.push_back(1);
      o += std::string(6, '\0');
      w.Data(1, o);
    }
    std::string c;
    test::PutLe(&c, t, 8);
    c += PacketF({0.1f, 0, 0.2f});
    test::PutLe(&c, 5000, 4);
    test::PutLe(&c, 0, 4);
    c += PacketF({0, 0, -9.80665f, 7, 8, 9});
    w.Data(2, c);
    if (i % 10 == 0) {
      std::string b;
      test::PutLe(&b, t, 8);
      b += PacketF({static_cast<float>(16.8 - 0.01 * i), 12.5f});
      w.Data(3, b);
    }
    if (i == 50) w.Dropout(20);
  }
  std::string bytes = w.bytes();
  if (truncate_last) bytes += std::string("\x30\x00\x44\x00\x00", 5);  // a data message cut off
  return bytes;
}

TEST(ImportFlight, UlogTopicsFramesAndLatency) {
  for (bool cut : {false, true}) {
    SCOPED_TRACE(cut);
    FlightImport r;
    std::string err;
    ASSERT_TRUE(ImportFlight("ulog", TestUlog(cut), "log.ulg", {}, &r, &err)) << err;
    const CsvTable& l = r.log;
    ASSERT_EQ(l.rows(), 101u);  // every command row lies within the other topics' span
    EXPECT_NEAR(l.col("t")[100], 1.0, 1e-9);
    // NED -> z up (x north, y west): (1, 2, -3) -> (1, -2, 3); velocity (1, 0, 0.5) -> (1, 0, -0.5).
    EXPECT_NEAR(l.col("x")[10], 1, 1e-6);
    EXPECT_NEAR(l.col("y")[10], -2, 1e-6);
    EXPECT_NEAR(l.col("z")[10], 3, 1e-6);
    EXPECT_NEAR(l.col("vz")[10], -0.5, 1e-6);
    // Yawed to the east in NED (a turn to the right seen from above) is yawed to -y in ours:
    // q_ours = (s, 0, 0, -s).
    const double s = std::sqrt(0.5);
    EXPECT_NEAR(l.col("qw")[10], s, 1e-6);
    EXPECT_NEAR(l.col("qz")[10], -s, 1e-6);
    // The body's forward axis points west (y up in ours means left of north: west is +y? x north,
    // y west): east is -y, and the rotated body x must be (0, -1, 0).
    const Eigen::Quaterniond q(l.col("qw")[10], l.col("qx")[10], l.col("qy")[10], l.col("qz")[10]);
    EXPECT_NEAR((q * Eigen::Vector3d::UnitX() - Eigen::Vector3d(0, -1, 0)).norm(), 0, 1e-6);
    // FRD rates (0.1, 0, 0.2) -> FLU (0.1, 0, -0.2); FRD specific force (0, 0, -g) -> (0, 0, +g).
    EXPECT_NEAR(l.col("wx")[10], 0.1, 1e-6);
    EXPECT_NEAR(l.col("wz")[10], -0.2, 1e-6);
    EXPECT_NEAR(l.col("imu_az")[10], 9.80665, 1e-5);
    EXPECT_NEAR(l.col("imu_wz")[10], -0.2, 1e-6);
    EXPECT_NEAR(l.col("imu_wx")[10], 0.1, 1e-6);
    // Commands: NaN motors never commanded are not columns; a commanded motor is 0..1.
    EXPECT_TRUE(l.has("u_m4"));
    EXPECT_FALSE(l.has("u_m5"));
    EXPECT_NEAR(l.col("u_m3")[10], 0.75, 1e-6);
    EXPECT_EQ(l.col("u_m4")[60], 0);
    // Battery at 10 Hz, interpolated.
    EXPECT_NEAR(l.col("vbat")[15], 16.8 - 0.15, 1e-5);
    EXPECT_NEAR(l.col("current_a")[15], 12.5, 1e-5);
    // Latency from the odometry's own timestamps.
    EXPECT_NEAR(r.state_latency_s, 0.004, 1e-9);
    const std::string c = Comments(r);
    EXPECT_NE(c.find("state latency 0.004 s (median timestamp - timestamp_sample of vehicle_odometry)"), std::string::npos) << c;
    EXPECT_NE(c.find("1 logging dropouts, 0.020 s"), std::string::npos) << c;
    EXPECT_NE(c.find("PX4"), std::string::npos) << c;
    EXPECT_EQ(c.find("cut off") != std::string::npos, cut) << c;
  }
}

TEST(ImportFlight, UlogRefusesWhatItCannotReadSafely) {
  flightlog::UlogFile f;
  std::string err;
  EXPECT_FALSE(flightlog::ReadUlog("ULog", "a.ulg", {}, nullptr, &f, &err));
  EXPECT_NE(err.find("a.ulg:offset 0: not a ULog file"), std::string::npos) << err;
  // An incompatible flag this reader does not know.
  std::string b = TestUlog(false);
  b[16 + 3 + 8] = 2;
  EXPECT_FALSE(flightlog::ReadUlog(b, "a.ulg", {"actuator_motors"}, nullptr, &f, &err));
  EXPECT_NE(err.find("a.ulg:offset 27: unknown incompatible flag bits"), std::string::npos) << err;
  // Data for a message id that no subscription names.
  test::UlogWriter w;
  w.Format("t:uint64_t timestamp;");
  w.Subscribe(0, "t");
  const size_t at = w.bytes().size();
  w.Data(5, std::string(8, '\0'));
  EXPECT_FALSE(flightlog::ReadUlog(w.bytes(), "a.ulg", {"t"}, nullptr, &f, &err));
  EXPECT_NE(err.find("a.ulg:offset " + std::to_string(at) + ": data for message id 5"), std::string::npos) << err;
  // A format that names itself: nested without end.
  test::UlogWriter loop;
  loop.Format("a:uint64_t timestamp;a inner;");
  loop.Subscribe(0, "a");
  EXPECT_FALSE(flightlog::ReadUlog(loop.bytes(), "a.ulg", {"a"}, nullptr, &f, &err));
  EXPECT_NE(err.find("nested deeper than 8"), std::string::npos) << err;
  // Nested formats flatten to numeric leaves.
  EXPECT_TRUE(flightlog::ReadUlog(TestUlog(false), "a.ulg", {"sensor_combined"}, nullptr, &f, &err)) << err;
  ASSERT_NE(f.find("sensor_combined"), nullptr);
  EXPECT_GE(f.find("sensor_combined")->field("extra.z"), 0);
  EXPECT_EQ(f.find("sensor_combined")->values[f.find("sensor_combined")->field("extra.y")][0], 8);
  // Vectors with a missing part (found by the fuzzer): imported without the partial vector.
  test::UlogWriter part;
  part.Format("actuator_motors:uint64_t timestamp;float[2] control;");
  part.Format("vehicle_odometry:uint64_t timestamp;float[3] position;float[4] q;float[3] velocity;float[1] angular_velocity;");
  part.Subscribe(0, "actuator_motors");
  part.Subscribe(1, "vehicle_odometry");
  for (int i = 0; i < 3; ++i) {
    std::string m;
    test::PutLe(&m, 1000 * i, 8);
    m += PacketF({0.5f, 0.5f});
    part.Data(0, m);
    std::string o;
    test::PutLe(&o, 1000 * i, 8);
    o += PacketF({0, 0, -1, 1, 0, 0, 0, 0, 0, 0, 0.3f});
    part.Data(1, o);
  }
  FlightImport pr;
  ASSERT_TRUE(ImportFlight("ulog", part.bytes(), "a.ulg", {}, &pr, &err)) << err;
  EXPECT_TRUE(pr.log.has("z"));
  EXPECT_FALSE(pr.log.has("wx"));
  // No commands: nothing to make rows of.
  test::UlogWriter none;
  FlightImport r;
  EXPECT_FALSE(ImportFlight("ulog", none.bytes(), "a.ulg", {}, &r, &err));
  EXPECT_NE(err.find("no actuator_motors or actuator_outputs"), std::string::npos) << err;
}

TEST(ImportFlight, GenericMapsUnitsAndFrames) {
  const std::string text =
      "time (ms),n (m),e (m),d (m),qw,qx,qy,qz,acc_x (g),acc_y (g),acc_z (g),p (deg/s),q (deg/s),r (deg/s),pwm (us),vb (mV),junk\n"
      "0,1,2,-3,1,0,0,0,0,0,-1,10,0,-20,1500,16000,7\n"
      "10,1,2,-3,1,0,0,0,0,0,-1,10,0,-20,2000,15900,7\n";
  FlightImportOptions o;
  o.maps = {"time=t", "n=x", "e=y", "d=z", "qw=qw", "qx=qx", "qy=qy", "qz=qz", "acc_x=imu_ax", "acc_y=imu_ay", "acc_z=imu_az",
            "p=wx", "q=wy", "r=wz", "pwm=u_rotor", "vb=vbat"};
  o.world = flightlog::WorldFrame::kNed;
  o.body = flightlog::BodyFrame::kFrd;
  FlightImport r;
  std::string err;
  ASSERT_TRUE(ImportFlight("generic", text, "g.csv", o, &r, &err)) << err;
  const CsvTable& l = r.log;
  EXPECT_NEAR(l.col("t")[1], 0.01, 1e-12);
  EXPECT_EQ(l.col("z")[0], 3);
  EXPECT_EQ(l.col("y")[0], -2);
  EXPECT_NEAR(l.col("imu_az")[0], 9.80665, 1e-12);
  EXPECT_NEAR(l.col("wx")[0], 10 * M_PI / 180, 1e-12);
  EXPECT_NEAR(l.col("wz")[0], 20 * M_PI / 180, 1e-12);
  EXPECT_NEAR(l.col("u_rotor")[1], 1.0, 1e-12);
  EXPECT_NEAR(l.col("vbat")[1], 15.9, 1e-12);
  EXPECT_NE(Comments(r).find("dropped (not mapped): 'junk'"), std::string::npos) << Comments(r);
  o.maps = {"time=t", "n=x"};
  EXPECT_FALSE(ImportFlight("generic", text, "g.csv", o, &r, &err));
  EXPECT_NE(err.find("x y z are a vector"), std::string::npos) << err;
  o.maps = {"time=t", "junk=speed"};
  EXPECT_FALSE(ImportFlight("generic", text, "g.csv", o, &r, &err));
  EXPECT_NE(err.find("'speed' is not a flight-log column"), std::string::npos) << err;
}

TEST(ImportFlight, TheCommandLineWritesNothingOnFailure) {
  test::TempDir d;
  test::WriteFile(d.file("bad.csv"), "t,px\n1,2\n");
  auto r = test::RunTool("float-ident", "import-flight nanobench " + d.file("bad.csv") + " -o " + d.file("out.csv"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("no column 'py'"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(d.file("out.csv")));
  test::WriteFile(d.file("log.ulg"), TestUlog(false));
  r = test::RunTool("float-ident", "import-flight ulog " + d.file("log.ulg") + " -o " + d.file("out.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(test::FileExists(d.file("out.csv")));
}

// In the air: from take-off (0.1 m above the ground it stood on, every rotor turning) to the
// landing. A rotor at idle for 0.3 s while the vehicle stays up (a hard correction) is still in
// the air; one that stops for 2 s while the vehicle is up is not; on the ground it never is.
TEST(ImportFlight, InAirBridgesAMomentaryIdleRotorButNotALanding) {
  CsvTable l;
  std::vector<double> t, z, u1, u2;
  for (int k = 0; k <= 1000; ++k) {  // 10 s at 100 Hz
    const double s = k * 0.01;
    t.push_back(s);
    z.push_back(s < 1 || s > 9 ? 0.0 : 1.0);
    const bool dip = s >= 3.0 && s < 3.3, stop = s >= 6.0 && s < 8.0;
    u1.push_back(s < 0.5 || s > 9.5 ? 0.0 : 0.5);
    u2.push_back(s < 0.5 || s > 9.5 || dip || stop ? 0.0 : 0.5);
  }
  l.add_column("t", t);
  l.add_column("z", z);
  l.add_column("u_m1", u1);
  l.add_column("u_m2", u2);
  l.line_of_row.assign(t.size(), 0);
  const std::vector<bool> air = flightlog::InAir(l, {"u_m1", "u_m2"}, 0.05);
  auto at = [&](double s) { return static_cast<bool>(air[static_cast<size_t>(std::lround(s * 100))]); };
  EXPECT_FALSE(at(0.7));  // rotors on, still on the ground
  EXPECT_TRUE(at(2.0));
  EXPECT_TRUE(at(3.1));   // the dip
  EXPECT_FALSE(at(7.0));  // 2 s stopped: not bridged
  EXPECT_TRUE(at(8.5));
  EXPECT_FALSE(at(9.2));  // landed
}

// The shared real flights: what the importers make of them must be physically consistent.
TEST(ImportFlight, RealNanobenchFlightsAreConsistentWithPhysics) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no NanoBench flights to import";
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(shared + "/realdata/nanobench-cf21"))
    if (e.path().extension() == ".csv") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 15u);
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    FlightImport r;
    std::string err;
    ASSERT_TRUE(ImportFlight("nanobench", test::ReadFile(f), f, {}, &r, &err)) << err;
    const auto& s = r.summary;
    std::printf("%-28s %s\n", std::filesystem::path(f).filename().c_str(), flightlog::FormatSummary(s).c_str());
    EXPECT_NEAR(s.rate_hz, 100, 1);  // the dataset's 100 Hz
    // A one-cell LiPo: 4.2 V full, under 3.0 V only when sagging at the end of a flight.
    EXPECT_GT(s.vbat_min, 2.7);
    EXPECT_LT(s.vbat_max, 4.3);
    // The frames are right when the IMU's specific force, R^T (dv/dt + g z), is what the
    // Vicon's motion makes it (a wrong quaternion order or direction, a frame flip or a unit
    // error decorrelates them): the alignment's correlation, after smoothing both to ~0.1 s.
    double lat = 0, corr = 0;
    std::string why;
    ASSERT_TRUE(flightlog::EstimateStateLatency(r.log, &lat, &corr, &why)) << why;
    EXPECT_GT(corr, 0.7);
    // After the import moved the onboard columns (or found the state late), the state is not
    // ahead of the IMU by more than the estimate's spread between runs (two rows).
    EXPECT_GT(lat, -0.02);
    // The gyro and Vicon's rates rotated into the body agree in flight, each through a 0.1 s
    // moving average (the gyro's vibration, the differentiation's noise): a rate in the wrong
    // frame or unit would not.
    const size_t n = r.log.rows();
    double sxy = 0, sxx = 0, syy = 0;
    for (const char* a : {"x", "y", "z"}) {
      const auto& g = r.log.col(std::string("imu_w") + a);
      const auto& v = r.log.col(std::string("w") + a);
      for (size_t i = 5; i + 5 < n; ++i) {
        if (!(r.log.col("u_m1")[i] > 0.05)) continue;
        double gs = 0, vs = 0;
        for (size_t j = i - 5; j <= i + 5; ++j) gs += g[j], vs += v[j];
        sxy += gs * vs, sxx += gs * gs, syy += vs * vs;
      }
    }
    const double rc = sxy / std::sqrt(sxx * syy), ratio = std::sqrt(sxx / syy);
    std::printf("  gyro vs Vicon rates: correlation %.2f, RMS ratio %.2f; state vs IMU: lag %.3f s, correlation %.2f\n",
                rc, ratio, lat, corr);
    // Correlated well above chance (they share the motion; slow flights' rates are small against
    // the noise), and of one size to within a factor of 2 (the Vicon rates, differentiated, carry
    // more noise than the gyro): a deg/rad mix-up would make the ratio 57.
    EXPECT_GT(rc, 0.5);
    EXPECT_GT(ratio, 0.5);
    EXPECT_LT(ratio, 2.0);
    // Where it hovers (the trajectories start at once: some flights have no hover row), at a
    // command the motors can give: between the stand's dead band and full.
    if (s.hover_rows > 0) {
      EXPECT_GT(s.hover_command, 0.3);
      EXPECT_LT(s.hover_command, 1.0);
    }
  }
}

TEST(ImportFlight, RealCrazyflieUsdLogs) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no Crazyflie uSD logs to import";
  for (const char* name : {"log10", "log15"}) {
    SCOPED_TRACE(name);
    const std::string f = shared + "/realdata/crazyflie-arpl-usd/" + name;
    FlightImport r;
    std::string err;
    ASSERT_TRUE(ImportFlight("cfusd", test::ReadFile(f), f, {}, &r, &err)) << err;
    std::printf("%-8s %s\n", name, flightlog::FormatSummary(r.summary).c_str());
    EXPECT_NEAR(r.summary.rate_hz, 1000, 20);  // "about 1 kHz"
    EXPECT_TRUE(r.log.has("imu_az") && r.log.has("u_m4"));
    EXPECT_FALSE(r.log.has("x"));
    // At rest before take-off (motors off) the IMU reads +1 g up in the body frame.
    double az = 0;
    int n = 0;
    for (size_t i = 0; i < r.log.rows() && r.log.col("u_m1")[i] == 0; ++i) az += r.log.col("imu_az")[i], ++n;
    ASSERT_GT(n, 100);
    EXPECT_NEAR(az / n, 9.80665, 0.03 * 9.80665);
    EXPECT_GT(r.summary.hover_rows, 100);
  }
}

}  // namespace
}  // namespace flt
