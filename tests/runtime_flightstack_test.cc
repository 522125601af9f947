// The runtime loop against what a real flight stack does that the simulators used not to
// (found flying PX4 v1.15.4 SITL, issue 20), on a scripted PX4-like link in simulated time:
//   - PX4 disarms by itself or leaves offboard mid-flight: the loop stops commanding that cycle
//     (nothing more sent: no actuators, no heartbeat, no disarm), names it in the summary
//     (flight-stack-disarmed / flight-stack-mode, status "failsafe") and in the log;
//   - PX4's local origin is wherever its estimator put it: a vehicle resting on the ground 0.84 m
//     below it flies the reference relative to where it armed, inside a fence that is too;
//   - the odometry's source clock steps forward or back: no sample is dropped, no failsafe;
//   - odometry-driven cycles: one cycle per new sample, the watchdog when samples stop, no
//     allocation in any of it.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>

#include "runtime/io/csv_table.h"
#include "runtime/loop/runtime_loop.h"
#include "tests/sim_test_model.h"
#include "tests/test_util.h"

namespace flt {
namespace {

// PX4 as the real one behaves on the link: offboard after heartbeats, arms in offboard, reports
// the vehicle standing still at `p_local` (its local frame, our axes), on the ground unless
// `airborne`; odometry every `odom_period_us` on its own phase, timestamps on its own clock.
class Px4LikeLink : public VehicleLink, public LoopClock {
 public:
  uint64_t now = 1000000, odom_period_us = 10000, odom_phase_us = 3000;
  int64_t source_clock_offset_us = 0;  // the odometry's timestamp = now + this
  Vec3 p_local = Vec3::Zero();
  bool airborne = false, offboard = false, armed = false;
  uint8_t nav_state = 2, disarm_reason = 0;
  uint64_t gap_from_us = 0, gap_to_us = 0;  // no odometry in [from, to)
  // What came out, and when (loop clock).
  int actuators = 0, heartbeats = 0, disarms = 0;
  uint64_t last_actuator_us = 0, last_heartbeat_us = 0;
  bool signal = false;  // SignalsOdometry()
  // Allocations between successive WaitOdometry calls (one cycle of Run() each).
  size_t run_allocations = 0;
  int waits = 0;

  void Disarm(uint8_t reason) {
    armed = false;
    disarm_reason = reason;
    status_dirty_ = true;
  }
  void Mode(uint8_t n) {
    nav_state = n;
    offboard = n == 14;
    status_dirty_ = true;
  }

  bool Connected() const noexcept override { return true; }
  bool PollOdometry(LinkOdometry* out) noexcept override {
    const uint64_t t = LatestSampleAt(now);
    if (t == 0 || t == polled_us_) return false;
    polled_us_ = t;
    out->timestamp_us = static_cast<uint64_t>(static_cast<int64_t>(t) + source_clock_offset_us);
    out->received_us = t;
    out->p = p_local;
    out->v.setZero();
    out->w.setZero();
    out->q.setIdentity();
    return true;
  }
  bool PollStatus(LinkStatus* out) noexcept override {
    if (!status_dirty_ && now - last_status_us_ < 500000) return false;  // 2 Hz + on change
    status_dirty_ = false;
    last_status_us_ = now;
    out->received_us = now;
    out->armed = armed;
    out->offboard = offboard;
    out->airborne = airborne && armed;
    out->nav_state = nav_state;
    out->disarm_reason = disarm_reason;
    return true;
  }
  bool PublishOffboardHeartbeat(uint64_t t) noexcept override {
    ++heartbeats;
    last_heartbeat_us_ = last_heartbeat_us = t;
    return true;
  }
  bool SendCommand(LinkCommand c, uint64_t) noexcept override {
    if (c == LinkCommand::kSetOffboard && heartbeats > 0) Mode(14);
    if (c == LinkCommand::kArm && offboard) armed = status_dirty_ = true;
    if (c == LinkCommand::kDisarm) ++disarms, armed = false, status_dirty_ = true;
    return true;
  }
  bool PublishActuators(const LinkActuators& a) noexcept override {
    ++actuators;
    last_actuator_us = a.timestamp_us;
    return true;
  }
  bool SignalsOdometry() const noexcept override { return signal; }
  bool WaitOdometry(LoopClock*, uint64_t deadline_us) noexcept override {
    if (guard_) run_allocations += guard_->count();
    guard_.reset();
    ++waits;
    // The first sample time after the one polled last (and not before now), outside the gap.
    const uint64_t from = std::max(now, polled_us_ + 1);
    uint64_t t = from <= odom_phase_us ? odom_phase_us
                                       : (from - odom_phase_us + odom_period_us - 1) / odom_period_us * odom_period_us + odom_phase_us;
    while (t >= gap_from_us && t < gap_to_us) t += odom_period_us;
    const bool got = t <= deadline_us;
    now = std::max(now, got ? t : deadline_us);
    guard_.emplace();
    return got;
  }
  uint64_t NowUs() noexcept override { return now; }
  void SleepUntilUs(uint64_t t) noexcept override { now = std::max(now, t); }

 private:
  // The newest sample time at or before t (0: none yet or in the gap).
  uint64_t LatestSampleAt(uint64_t t) const {
    if (t < odom_phase_us) return 0;
    const uint64_t s = (t - odom_phase_us) / odom_period_us * odom_period_us + odom_phase_us;
    if (s >= gap_from_us && s < gap_to_us) return 0;
    return s;
  }
  uint64_t polled_us_ = 0, last_status_us_ = 0, last_heartbeat_us_ = 0;
  bool status_dirty_ = true;
  std::optional<test::AllocationGuard> guard_;
};

LoopConfig Config(double hover_s = 6.0) {
  LoopConfig c;
  std::string err;
  EXPECT_TRUE(test::LoadSimTestInputs(&c.model, &c.params, &err)) << err;
  EXPECT_TRUE(ParseControllerKind("proposed", &c.kind, &err));
  std::vector<ReferenceSample> s(2);
  s[0].p = s[1].p = Vec3(0, 0, 1);  // long-hover's pose: 1 m up
  s[1].t = hover_s;
  EXPECT_TRUE(c.reference.Set(s, &err)) << err;
  c.params.failsafe.startup_timeout_s = 5;
  c.params.failsafe.end_action = FailsafeAction::kMotorsOff;
  c.trigger = CycleTrigger::kClock;
  return c;
}

// Cycles on the 100 Hz grid; `event(k, link)` runs before cycle k. Returns the cycle count.
template <typename Event>
int Fly(RuntimeLoop* loop, Px4LikeLink* link, Event event, int max_cycles = 3000) {
  uint64_t next = link->now;
  int k = 0;
  for (; k < max_cycles; ++k) {
    event(k, link);
    if (!loop->Cycle(next)) break;
    next += 10000;
    link->SleepUntilUs(next);
  }
  return k;
}

const FailsafeEvent* Find(const LoopSummary& s, FailsafeKind k) {
  for (const FailsafeEvent& e : s.failsafes)
    if (e.kind == k) return &e;
  return nullptr;
}

TEST(RuntimeFlightStack, Px4DisarmingByItselfStopsTheCommandingAtOnce) {
  test::TempDir dir;
  Px4LikeLink link;
  link.airborne = true;
  link.p_local = Vec3(0, 0, 1);
  LoopConfig c = Config();
  c.log_path = dir.file("flight.csv");
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  uint64_t disarmed_at = 0;
  int heartbeats_then = 0;
  Fly(&loop, &link, [&](int, Px4LikeLink* l) {
    if (disarmed_at == 0 && loop.phase() == LoopPhase::kFly && l->actuators > 200) {
      l->Disarm(7);  // auto preflight disarming
      disarmed_at = l->now;
      heartbeats_then = l->heartbeats;
    }
  });
  ASSERT_NE(disarmed_at, 0u);
  const LoopSummary& s = loop.Finish();
  EXPECT_EQ(s.status, "failsafe");
  const FailsafeEvent* e = Find(s, FailsafeKind::kFlightStackDisarmed);
  ASSERT_NE(e, nullptr) << s.reason;
  EXPECT_EQ(e->action, FailsafeAction::kMotorsOff);
  EXPECT_EQ(e->detail, 7);
  EXPECT_NE(s.reason.find("auto preflight disarming"), std::string::npos) << s.reason;
  // Nothing after the cycle that saw it: no actuators, no heartbeat, no disarm of our own.
  EXPECT_LT(link.last_actuator_us, disarmed_at);
  EXPECT_EQ(link.heartbeats, heartbeats_then);
  EXPECT_EQ(link.disarms, 0);
  EXPECT_EQ(loop.phase(), LoopPhase::kDone);
  const auto j = nlohmann::json::parse(LoopSummaryJson(s));
  EXPECT_EQ(j["failsafes"][0]["kind"], "flight-stack-disarmed");
  EXPECT_EQ(j["failsafes"][0]["disarm_reason"], 7);
  // The log's failsafe column names the kind on the last row.
  CsvTable log;
  ASSERT_TRUE(ReadCsvFile(dir.file("flight.csv"), [](std::string_view) { return ColumnSpec{}; }, &log, &err)) << err;
  ASSERT_GT(log.rows(), 100u);
  EXPECT_EQ(log.col("failsafe").back(), static_cast<double>(FailsafeKind::kFlightStackDisarmed));
}

TEST(RuntimeFlightStack, Px4LeavingOffboardHandsOverWithoutDisarming) {
  Px4LikeLink link;
  link.airborne = true;
  link.p_local = Vec3(0, 0, 1);
  LoopConfig c = Config();
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  uint64_t hold_at = 0;
  int heartbeats_then = 0, actuators_then = 0;
  Fly(&loop, &link, [&](int, Px4LikeLink* l) {
    if (hold_at == 0 && loop.phase() == LoopPhase::kFly && l->actuators > 200) {
      l->Mode(4);  // Hold
      hold_at = l->now;
      heartbeats_then = l->heartbeats;
      actuators_then = l->actuators;
    }
  });
  ASSERT_NE(hold_at, 0u);
  const LoopSummary& s = loop.Finish();
  EXPECT_EQ(s.status, "failsafe");
  const FailsafeEvent* e = Find(s, FailsafeKind::kFlightStackMode);
  ASSERT_NE(e, nullptr) << s.reason;
  EXPECT_EQ(e->action, FailsafeAction::kHandOver);
  EXPECT_EQ(e->detail, 4);
  EXPECT_NE(s.reason.find("Hold"), std::string::npos) << s.reason;
  EXPECT_EQ(link.actuators, actuators_then);
  EXPECT_EQ(link.heartbeats, heartbeats_then);
  EXPECT_EQ(link.disarms, 0);  // PX4 flies the vehicle: never disarm it from under PX4
  EXPECT_TRUE(link.armed);
}

TEST(RuntimeFlightStack, AVehicleArmedOnTheGroundFliesRelativeToWhereItArmed) {
  // PX4 SIH at rest: 0.84 m below PX4's local origin, displaced horizontally; the fence floor is
  // -0.5 m. Absolute positions would trip the geofence at once.
  test::TempDir dir;
  Px4LikeLink link;
  link.airborne = false;
  link.p_local = Vec3(3.0, -2.0, -0.84);
  LoopConfig c = Config(2.0);
  c.log_path = dir.file("flight.csv");
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  Fly(&loop, &link, [](int, Px4LikeLink*) {});
  const LoopSummary& s = loop.Finish();
  EXPECT_EQ(s.status, "success") << s.reason;
  EXPECT_EQ(Find(s, FailsafeKind::kGeofence), nullptr);
  ASSERT_TRUE(s.have_origin);
  EXPECT_FALSE(s.origin_airborne);
  EXPECT_NEAR((s.origin - Vec3(3.0, -2.0, -0.84)).norm(), 0.0, 1e-6);  // reference (0, 0): above it
  CsvTable log;
  ASSERT_TRUE(ReadCsvFile(dir.file("flight.csv"), [](std::string_view) { return ColumnSpec{}; }, &log, &err)) << err;
  ASSERT_GT(log.rows(), 10u);
  EXPECT_NEAR(log.col("z")[0], 0.0, 1e-6);      // on the ground of the reference's world
  EXPECT_NEAR(log.col("z_ref")[0], 1.0, 1e-6);  // 1 m above where it armed
  EXPECT_NEAR(log.col("x")[0], 0.0, 1e-6);
}

TEST(RuntimeFlightStack, AVehicleHeldInTheAirFliesFromTheReferenceStart) {
  // The simulators hold the vehicle at the reference's start pose (here 1 m up in PX4's local
  // frame, which itself is offset): no jump of the reference at take-off.
  Px4LikeLink link;
  link.airborne = true;
  link.p_local = Vec3(-0.5, 0.3, 1.0 - 0.84);
  LoopConfig c = Config(2.0);
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  Fly(&loop, &link, [](int, Px4LikeLink*) {});
  const LoopSummary& s = loop.Finish();
  EXPECT_EQ(s.status, "success") << s.reason;
  EXPECT_TRUE(s.origin_airborne);
  EXPECT_NEAR((s.origin - Vec3(-0.5, 0.3, -0.84)).norm(), 0.0, 1e-6);
}

class ClockStep : public ::testing::TestWithParam<int64_t> {};

TEST_P(ClockStep, OfTheOdometrySourceKeepsEverySample) {
  // PX4's time sync steps the odometry time mid-flight (forward: a resync seen on the real SITL;
  // back: an NTP correction on the companion). Samples keep arriving every 10 ms.
  Px4LikeLink link;
  link.now = 100000000;  // the source clock is 100 s in: room to step back
  link.airborne = true;
  link.p_local = Vec3(0, 0, 1);
  LoopConfig c = Config(4.0);
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  int flight_k = -1;
  Fly(&loop, &link, [&](int k, Px4LikeLink* l) {
    if (flight_k < 0 && loop.phase() == LoopPhase::kFly) flight_k = k;
    if (flight_k >= 0 && k == flight_k + 150) l->source_clock_offset_us += GetParam();
  });
  const LoopSummary& s = loop.Finish();
  EXPECT_EQ(s.status, "success") << s.reason;
  EXPECT_TRUE(s.failsafes.empty()) << LoopSummaryJson(s);
  EXPECT_EQ(s.odometry_time_steps, 1u);
  EXPECT_GT(s.flight_cycles, 390u);
  EXPECT_GT(s.odometry_rate_hz, 95.0);  // every sample counted as new, before and after the step
}

INSTANTIATE_TEST_SUITE_P(Directions, ClockStep, ::testing::Values(int64_t{-5000000}, int64_t{322000}),
                         [](const ::testing::TestParamInfo<int64_t>& i) {
                           return std::string(i.param < 0 ? "Back5s" : "Forward322ms");
                         });

TEST(RuntimeFlightStack, OdometryDrivenCyclesRunOnEachSampleAndOnTheWatchdog) {
  Px4LikeLink link;
  link.airborne = true;
  link.signal = true;
  link.p_local = Vec3(0, 0, 1);
  link.odom_phase_us = 3700;  // off the 10 ms grid: a fixed clock would wait 6.3 ms per sample
  LoopConfig c = Config(3.0);
  c.trigger = CycleTrigger::kOdometry;
  // 60 ms without odometry in flight: the watchdog keeps cycling (and the stale-odometry
  // failsafe, 0.1 s, does not fire on a shorter gap).
  link.gap_from_us = 1000000 + 2500000;
  link.gap_to_us = link.gap_from_us + 60000;
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  const LoopSummary& s = loop.Run();
  EXPECT_EQ(s.status, "success") << s.reason;
  EXPECT_EQ(s.trigger, "odometry");
  EXPECT_EQ(link.run_allocations, 0u);
  EXPECT_GT(link.waits, 300);
  // Each sample is commanded in the cycle it starts: no wait for a clock tick.
  EXPECT_LT(s.latency_p99_us, 1.0);
  // 60 ms of gap at 1.5 periods per watchdog cycle: 3 or 4 of them.
  EXPECT_GE(s.watchdog_cycles, 3u);
  EXPECT_LE(s.watchdog_cycles, 5u);
  // The same flight on the fixed clock: the sample waits for the next tick (6.3 ms here).
  Px4LikeLink link2;
  link2.airborne = true;
  link2.signal = true;
  link2.p_local = Vec3(0, 0, 1);
  link2.odom_phase_us = 3700;
  c.trigger = CycleTrigger::kClock;
  RuntimeLoop loop2;
  ASSERT_TRUE(loop2.Configure(c, &link2, &link2, &err)) << err;
  const LoopSummary& s2 = loop2.Run();
  EXPECT_EQ(s2.trigger, "clock");
  EXPECT_NEAR(s2.latency_p50_us, 6300, 600);
}

}  // namespace
}  // namespace flt
