// The PX4 DDS link in one process: the runtime's end (OpenPx4DdsLink) against PX4's end
// (OpenPx4FlightStackPeer) on loopback, a domain of its own. What one end writes the other
// reads, converted at the boundary; the real-time calls do not allocate.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "runtime/io/px4/px4_dds.h"
#include "runtime/io/px4/px4_frames.h"
#include "runtime/loop/loop_clock.h"
#include "tests/test_util.h"

namespace flt::px4 {
namespace {

template <typename F>
bool WaitFor(F f, double seconds = 10) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(Px4Link, BothEndsTalkOnLoopback) {
  const int domain = 210 + static_cast<int>(getpid() % 20);
  std::string error;
  Px4LinkOptions lo;
  lo.domain_id = domain;
  lo.version = Px4Version::kV1_15;
  lo.outputs.motor_index = {3, 4};
  std::unique_ptr<VehicleLink> link = OpenPx4DdsLink(lo, &error);
  ASSERT_TRUE(link) << error;
  std::unique_ptr<Px4FlightStackPeer> peer = OpenPx4FlightStackPeer(domain, Px4Version::kV1_15, &error);
  ASSERT_TRUE(peer) << error;
  ASSERT_TRUE(WaitFor([&] { return link->Connected() && peer->RuntimeMatched(); })) << "no DDS match on loopback";

  // Runtime -> PX4: heartbeat, command, actuators.
  ASSERT_TRUE(link->PublishOffboardHeartbeat(123));
  OffboardControlMode ocm;
  uint64_t n = 0;
  ASSERT_TRUE(WaitFor([&] { return peer->PollOffboard(&ocm, &n); }));
  EXPECT_TRUE(ocm.direct_actuator);
  EXPECT_FALSE(ocm.position || ocm.velocity || ocm.attitude || ocm.body_rate || ocm.thrust_and_torque);
  EXPECT_EQ(ocm.timestamp, 123u);
  ASSERT_TRUE(link->SendCommand(LinkCommand::kSetOffboard, 5));
  VehicleCommand cmd;
  ASSERT_TRUE(WaitFor([&] { return peer->PollCommand(&cmd); }));
  EXPECT_EQ(cmd.command, kCmdDoSetMode);
  EXPECT_EQ(cmd.param1, 1.0f);
  EXPECT_EQ(cmd.param2, 6.0f);
  EXPECT_EQ(cmd.target_system, 1);
  EXPECT_EQ(cmd.target_component, 1);
  EXPECT_EQ(cmd.source_component, 191);
  EXPECT_TRUE(cmd.from_external);
  LinkActuators a;
  a.timestamp_us = 77;
  a.sample_us = 66;
  a.motors_off = false;
  a.u = {0.5, 0.25, 9, -9, 0, 45};
  ASSERT_TRUE(link->PublishActuators(a));
  ActuatorMotors mo;
  uint64_t rx = 0;
  ASSERT_TRUE(WaitFor([&] { return peer->PollMotors(&mo, &rx); }));
  EXPECT_FLOAT_EQ(mo.control[3], 0.5f);
  EXPECT_FLOAT_EQ(mo.control[4], 0.25f);
  EXPECT_TRUE(std::isnan(mo.control[0]));
  EXPECT_EQ(mo.timestamp_sample, 66u);
  ActuatorServos se;
  ASSERT_TRUE(WaitFor([&] { return peer->PollServos(&se); }));
  EXPECT_FLOAT_EQ(se.control[0], 0.2f);  // 9 / 45
  EXPECT_FLOAT_EQ(se.control[3], 1.0f);
  // The collective thrust for PX4's land detector: the mean of the two motors that are on,
  // upward (-z, FRD), stamped as the motors.
  int on = 0;
  for (float c : mo.control) on += std::isfinite(c);
  EXPECT_EQ(on, 2);
  VehicleThrustSetpoint th;
  ASSERT_TRUE(WaitFor([&] { return peer->PollThrustSetpoint(&th); }));
  EXPECT_FLOAT_EQ(th.xyz[2], -0.375f);
  EXPECT_EQ(th.xyz[0], 0.0f);
  EXPECT_EQ(th.timestamp_sample, 66u);

  // PX4 -> runtime: odometry (NED -> ours) and status.
  LinkOdometry truth;
  truth.timestamp_us = 999;
  truth.p = Eigen::Vector3d(0.1, 0.2, 1.0);
  VehicleOdometry om;
  OdometryFromOurs(truth, 1000, &om);
  ASSERT_TRUE(peer->PublishOdometry(om));
  LinkOdometry got;
  ASSERT_TRUE(WaitFor([&] { return link->PollOdometry(&got); }));
  EXPECT_NEAR(got.p.z(), 1.0, 1e-6);
  EXPECT_NEAR(got.p.y(), 0.2, 1e-6);
  EXPECT_EQ(got.timestamp_us, 999u);
  EXPECT_GT(got.received_us, 0u);
  VehicleStatus vs;
  vs.arming_state = kArmingStateArmed;
  vs.nav_state = kNavStateOffboard;
  ASSERT_TRUE(peer->PublishStatus(vs));
  LinkStatus ls;
  ASSERT_TRUE(WaitFor([&] { return link->PollStatus(&ls); }));
  EXPECT_TRUE(ls.armed);
  EXPECT_TRUE(ls.offboard);

  // The real-time calls: no allocation (Fast-DDS's write path on preallocated history
  // included), nothing new to poll returns false.
  {
    test::AllocationGuard g;
    bool any = false;
    for (int i = 0; i < 50; ++i) {
      any |= link->PollOdometry(&got);
      any |= link->PollStatus(&ls);
      link->PublishOffboardHeartbeat(1000 + i);
      link->PublishActuators(a);
      (void)link->Connected();
    }
    EXPECT_FALSE(any);
    EXPECT_EQ(g.count(), 0u) << "allocations in the real-time link calls";
  }
  // Silence: no odometry or status for longer than peer_silence_s reads as not connected.
  std::this_thread::sleep_for(std::chrono::duration<double>(lo.peer_silence_s + 0.05));
  EXPECT_FALSE(link->Connected());
  ASSERT_TRUE(peer->PublishStatus(vs));
  EXPECT_TRUE(WaitFor([&] { return link->Connected(); }, 2));
}

// --px4 auto: the runtime reads both status topics and takes the release from the one PX4
// publishes; before any, Describe() names what is missing. WaitOdometry wakes on a sample and
// times out without one, allocation-free.
class Px4LinkAuto : public ::testing::TestWithParam<Px4Version> {};

TEST_P(Px4LinkAuto, DetectsTheReleaseAndWaitsForOdometry) {
  const Px4Version v = GetParam();
  const int domain = 180 + static_cast<int>(getpid() % 14) * 2 + (v == Px4Version::kV1_15 ? 0 : 1);
  std::string error;
  Px4LinkOptions lo;
  lo.domain_id = domain;  // version left empty: auto
  std::unique_ptr<VehicleLink> link = OpenPx4DdsLink(lo, &error);
  ASSERT_TRUE(link) << error;
  char seen[256];
  link->Describe(seen, sizeof seen);
  EXPECT_NE(std::string(seen).find("rt/fmu/out/vehicle_status (PX4 v1.15)"), std::string::npos) << seen;
  EXPECT_NE(std::string(seen).find("rt/fmu/out/vehicle_status_v1 (PX4 v1.16)"), std::string::npos) << seen;
  std::unique_ptr<Px4FlightStackPeer> peer = OpenPx4FlightStackPeer(domain, v, &error);
  ASSERT_TRUE(peer) << error;
  ASSERT_TRUE(WaitFor([&] { return link->Connected() && peer->RuntimeMatched(); })) << "no DDS match on loopback";
  VehicleStatus vs;
  vs.arming_state = kArmingStateDisarmed;
  vs.latest_disarming_reason = kDisarmReasonAutoDisarmPreflight;
  vs.takeoff_time = 0;
  ASSERT_TRUE(peer->PublishStatus(vs));
  LinkStatus ls;
  ASSERT_TRUE(WaitFor([&] { return link->PollStatus(&ls); }));
  EXPECT_FALSE(ls.armed);
  EXPECT_FALSE(ls.airborne);
  EXPECT_EQ(ls.disarm_reason, kDisarmReasonAutoDisarmPreflight);
  link->Describe(seen, sizeof seen);
  EXPECT_NE(std::string(seen).find(std::string("PX4 ") + ToString(v)), std::string::npos) << seen;
  vs.arming_state = kArmingStateArmed;
  vs.takeoff_time = 5;
  ASSERT_TRUE(peer->PublishStatus(vs));
  ASSERT_TRUE(WaitFor([&] { return link->PollStatus(&ls); }));
  EXPECT_TRUE(ls.airborne);

  ASSERT_TRUE(link->SignalsOdometry());
  MonotonicClock clock;
  {
    test::AllocationGuard g;
    const uint64_t t0 = MonotonicUs();
    EXPECT_FALSE(link->WaitOdometry(&clock, t0 + 30000));  // nothing sent: the deadline
    const uint64_t waited = MonotonicUs() - t0;
    EXPECT_GE(waited, 29000u);
    EXPECT_LT(waited, 200000u);
    EXPECT_EQ(g.count(), 0u);
  }
  std::thread sender([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    VehicleOdometry om;
    om.timestamp_sample = 42;
    peer->PublishOdometry(om);
  });
  const uint64_t t0 = MonotonicUs();
  const bool got = link->WaitOdometry(&clock, t0 + 2000000);
  const uint64_t woke = MonotonicUs() - t0;
  sender.join();
  EXPECT_TRUE(got);
  EXPECT_LT(woke, 1000000u);  // woken by the sample, long before the 2 s deadline
  LinkOdometry o;
  ASSERT_TRUE(link->PollOdometry(&o));
  EXPECT_EQ(o.timestamp_us, 42u);
  EXPECT_FALSE(link->WaitOdometry(&clock, MonotonicUs() + 5000));  // polled: nothing new
}

INSTANTIATE_TEST_SUITE_P(Releases, Px4LinkAuto, ::testing::Values(Px4Version::kV1_15, Px4Version::kV1_16),
                         [](const ::testing::TestParamInfo<Px4Version>& i) {
                           return std::string(i.param == Px4Version::kV1_15 ? "v1_15" : "v1_16");
                         });

TEST(Px4Link, RefusesADomainOutsideTheRtpsPortRange) {
  Px4LinkOptions lo;
  lo.domain_id = 300;
  std::string error;
  EXPECT_FALSE(OpenPx4DdsLink(lo, &error));
  EXPECT_NE(error.find("out of range"), std::string::npos) << error;
}

}  // namespace
}  // namespace flt::px4
