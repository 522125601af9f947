// The runtime loop against a scripted fake link and clock: no allocation in any cycle
// (hand-shake, flight, failsafes, log), commands inside the actuator limits whatever the
// inputs, the start-up refusals, the flight log's columns and its streaming, the summary JSON.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "runtime/io/csv_table.h"
#include "runtime/io/flight_log_schema.h"
#include "runtime/loop/runtime_loop.h"
#include "sim/flight/flight_sim.h"
#include "tests/sim_test_model.h"
#include "tests/test_util.h"

namespace flt {
namespace {

// A flight stack that accepts everything at once and reports whatever odometry the test sets.
class FakeLink : public VehicleLink, public LoopClock {
 public:
  bool connected = true;
  LinkOdometry odom;
  bool send_odom = true;
  uint64_t now = 1000000;
  bool offboard = false, armed = false;
  bool airborne = true;  // held in the air at the reference's start, as the simulators
  int actuators_published = 0, heartbeats = 0;
  LinkActuators last;

  bool Connected() const noexcept override { return connected; }
  bool PollOdometry(LinkOdometry* out) noexcept override {
    if (!send_odom || !connected) return false;
    odom.timestamp_us = odom.received_us = now;
    *out = odom;
    return true;
  }
  bool PollStatus(LinkStatus* out) noexcept override {
    out->offboard = offboard;
    out->armed = armed;
    out->airborne = airborne && armed;
    out->received_us = now;
    return connected;
  }
  bool PublishOffboardHeartbeat(uint64_t) noexcept override { return ++heartbeats > 0; }
  bool SendCommand(LinkCommand c, uint64_t) noexcept override {
    if (c == LinkCommand::kSetOffboard) offboard = true;
    if (c == LinkCommand::kArm) armed = true;
    if (c == LinkCommand::kDisarm) armed = false;
    return true;
  }
  bool PublishActuators(const LinkActuators& a) noexcept override {
    last = a;
    ++actuators_published;
    return true;
  }
  uint64_t NowUs() noexcept override { return now; }
  void SleepUntilUs(uint64_t t) noexcept override { now = std::max(now, t); }
};

LoopConfig Config(const std::string& controller = "proposed") {
  LoopConfig c;
  std::string err;
  EXPECT_TRUE(test::LoadSimTestInputs(&c.model, &c.params, &err)) << err;
  EXPECT_TRUE(ParseControllerKind(controller, &c.kind, &err));
  std::vector<ReferenceSample> s(2);
  s[0].p = s[1].p = Vec3(0, 0, 1);
  s[1].t = 3.0;
  EXPECT_TRUE(c.reference.Set(s, &err)) << err;
  c.params.failsafe.startup_timeout_s = 5;
  return c;
}

bool Within(const LinkActuators& a, const ActuatorLimits& l) {
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(a.u[i]) || a.u[i] < l.min[i] - 1e-12 || a.u[i] > l.max[i] + 1e-12) return false;
  return true;
}

TEST(RuntimeLoop, NoCycleAllocatesFromHandshakeThroughFailsafeWithTheLogOn) {
  test::TempDir dir;
  FakeLink link;
  link.odom.p = Vec3(0, 0, 1);
  LoopConfig c = Config();
  c.log_path = dir.file("flight.csv");
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  size_t allocations = 0;
  uint64_t next = link.now;
  bool running = true;
  int k = 0;
  for (; running && k < 2000; ++k) {
    if (loop.phase() == LoopPhase::kFly && k % 50 == 0) link.odom.p.x() += 0.001;  // a little motion
    if (k == 400) link.odom.w = Vec3(0, 0, std::numeric_limits<double>::quiet_NaN());  // -> blind descent
    test::AllocationGuard g;
    running = loop.Cycle(next);
    allocations += g.count();
    next += 10000;
    link.SleepUntilUs(next);
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_FALSE(running);
  const LoopSummary& s = loop.Finish();
  // The NaN sample at once; the NaN persists, so no valid sample comes either: stale too.
  ASSERT_EQ(s.failsafes.size(), 2u);
  EXPECT_EQ(s.failsafes[0].kind, FailsafeKind::kStateInvalid);
  EXPECT_EQ(s.failsafes[1].kind, FailsafeKind::kOdometryStale);
  EXPECT_GT(s.flight_cycles, 100u);
  EXPECT_GT(s.log_rows, 100u);
  EXPECT_EQ(s.log_rows_dropped, 0u);
}

TEST(RuntimeLoop, CommandsStayWithinLimitsWhateverComesIn) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> big(-1e6, 1e6);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 20; ++trial) {
    FakeLink link;
    LoopConfig c = Config(trial % 2 ? "proposed" : "lca");
    c.params.failsafe.state_max_speed_mps = 100;  // let the junk through to the controller
    c.params.failsafe.state_max_rate_dps = 5000;
    c.params.failsafe.state_max_tilt_deg = 180;
    c.params.failsafe.geofence_min_m = Vec3(-1e4, -1e4, -1e4);
    c.params.failsafe.geofence_max_m = Vec3(1e4, 1e4, 1e4);
    RuntimeLoop loop;
    std::string err;
    ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
    uint64_t next = link.now;
    for (int k = 0; k < 600 && loop.Cycle(next); ++k) {
      if (loop.phase() == LoopPhase::kFly || loop.phase() == LoopPhase::kDescend) {
        const double junk[] = {big(rng), nan, inf, -inf, 0.0, big(rng) * 1e-6};
        link.odom.p = Vec3(big(rng) * 1e-3, big(rng) * 1e-3, big(rng) * 1e-3);
        link.odom.v = Vec3(big(rng) * 1e-4, 0, junk[k % 6] * (k % 7 == 0));
        link.odom.q = Eigen::Quaterniond(Eigen::Vector4d::Random().normalized());
        link.odom.w = Vec3::Random() * 10;
      }
      if (link.actuators_published > 0) {
        ASSERT_TRUE(Within(link.last, loop.limits())) << trial << " " << k;
      }
      next += 10000;
      link.SleepUntilUs(next);
    }
  }
}

// A vehicle that arms on the ground and never leaves it (it cannot lift, or it landed), whose
// height estimate drifts 0.3 m up meanwhile (PX4's at rest, seen through the real SITL): the
// descent at the reference's end must see the touchdown (commanded below, not sinking) and turn
// the motors off after touchdown_s, not descend until descent_max_s (PX4 disarms it at 10 s).
TEST(RuntimeLoop, DescentEndsAtTouchdownWhenTheHeightEstimateDriftedUp) {
  FakeLink link;
  link.airborne = false;
  link.odom.p = Vec3(0, 0, 0);
  LoopConfig c = Config();
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  uint64_t next = link.now;
  bool running = true;
  for (int k = 0; running && k < 4000; ++k) {
    if (loop.phase() == LoopPhase::kFly) link.odom.p.z() = std::min(0.3, link.odom.p.z() + 0.001);
    running = loop.Cycle(next);
    next += 10000;
    link.SleepUntilUs(next);
  }
  EXPECT_FALSE(running);
  const LoopSummary& s = loop.Finish();
  EXPECT_TRUE(s.failsafes.empty());
  EXPECT_FALSE(link.armed);
  // 3 s of reference, the descent's reference 0.2 m below after ~1.2 s at 0.3 m/s (tau 0.5 s),
  // then touchdown_s (1 s): motors off about 5.2 s after take-off; descent_max_s is 20 s.
  EXPECT_GT(s.flight_s, 3.0 + c.params.failsafe.touchdown_s);
  EXPECT_LT(s.flight_s, 3.0 + c.params.failsafe.touchdown_s + 2.5);
}

TEST(RuntimeStartup, RefusesWhenTheLinkIsNotUp) {
  FakeLink link;
  link.connected = false;
  LoopConfig c = Config();
  c.params.failsafe.startup_timeout_s = 2;
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  const LoopSummary& s = loop.Run();
  EXPECT_EQ(s.status, "refused");
  EXPECT_NE(s.reason.find("link not up"), std::string::npos) << s.reason;
  EXPECT_FALSE(link.armed);
  EXPECT_EQ(link.heartbeats, 0);
  EXPECT_NEAR(s.cycles, 201, 1);  // 2 s at 100 Hz
}

TEST(RuntimeStartup, RefusesAModelWithAChannelTheRuntimeCannotRead) {
  FakeLink link;
  LoopConfig c = Config();
  VariableInfo v;
  v.name = "vbat";
  c.model.auxiliary.push_back(v);
  RuntimeLoop loop;
  std::string err;
  EXPECT_FALSE(loop.Configure(c, &link, &link, &err));
  EXPECT_NE(err.find("'vbat'"), std::string::npos) << err;
}

TEST(RuntimeStartup, RefusesAModelWithoutAComponent) {
  FakeLink link;
  LoopConfig c = Config();
  c.model.components.erase("Fz");
  RuntimeLoop loop;
  std::string err;
  EXPECT_FALSE(loop.Configure(c, &link, &link, &err));
  EXPECT_NE(err.find("model refused"), std::string::npos) << err;
}

TEST(RuntimeLoop, SummaryJsonHasTheContractFields) {
  FakeLink link;
  link.odom.p = Vec3(0, 0, 1);
  LoopConfig c = Config("lca");
  c.params.failsafe.end_action = FailsafeAction::kMotorsOff;
  RuntimeLoop loop;
  std::string err;
  ASSERT_TRUE(loop.Configure(c, &link, &link, &err)) << err;
  const LoopSummary& s = loop.Run();
  EXPECT_EQ(s.status, "success") << s.reason;
  const auto j = nlohmann::json::parse(LoopSummaryJson(s));
  for (const char* k : {"status", "cycles", "deadline_misses", "cycle_us", "alloc_share", "failsafes"})
    EXPECT_TRUE(j.contains(k)) << k;
  for (const char* k : {"p50", "p99", "max"}) EXPECT_TRUE(j["cycle_us"].contains(k)) << k;
  EXPECT_TRUE(j["failsafes"].is_array());
  EXPECT_EQ(j["cycles"].get<uint64_t>(), s.cycles);
  // 1 s rate window + 1 s heartbeat + the hand-shake cycles + 3 s of reference.
  EXPECT_NEAR(s.flight_cycles, 301, 1);
}

TEST(FlightLog, SchemaIsTheSimulatorsColumnsInOrder) {
  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  sim::FlightOptions fo;
  fo.log_timing = true;
  const sim::FlightResult r = test::FlyShort("long-hover", "lca", model, params, fo);
  const std::vector<std::string> base = FlightLogBaseColumns(true);
  ASSERT_GE(r.log.names.size(), base.size());
  for (size_t i = 0; i < base.size(); ++i) EXPECT_EQ(r.log.names[i], base[i]) << i;
  EXPECT_TRUE(FlightLogTruthOnly("wt_Fz") && FlightLogTruthOnly("act_eta1") && FlightLogTruthOnly("payload_kg"));
  EXPECT_FALSE(FlightLogTruthOnly("wa_Fz") || FlightLogTruthOnly("u_eta1"));
}

TEST(FlightLog, RowsReachTheFileWithinTheFlushPeriodAndReadBack) {
  test::TempDir dir;
  const std::string path = dir.file("log.csv");
  LogWriter w;
  std::string err;
  LogWriterOptions o;
  o.flush_s = 0.05;
  o.sync_s = 0.1;
  ASSERT_TRUE(w.Open(path, {"t", "x", "y"}, {"test log"}, o, &err)) << err;
  double row[3] = {0, 1.5, std::nan("")};
  for (int i = 0; i < 10; ++i) {
    row[0] = i * 0.01;
    ASSERT_TRUE(w.Push(row));
  }
  // Without Close(): on disk after a flush period (a crash would lose at most that much).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  CsvTable t;
  ASSERT_TRUE(ParseCsv(test::ReadFile(path), path, [](std::string_view) { return ColumnSpec{}; }, &t, &err)) << err;
  EXPECT_EQ(t.rows(), 10u);
  EXPECT_TRUE(std::isnan(t.col("y")[3]));  // empty cell = not measured
  ASSERT_TRUE(w.Close(&err)) << err;
  EXPECT_EQ(w.rows_written(), 10u);
}

TEST(FlightLog, AFullRingDropsAndCountsInsteadOfBlocking) {
  test::TempDir dir;
  LogWriter w;
  std::string err;
  LogWriterOptions o;
  o.capacity_rows = 4;
  o.flush_s = 10;  // the writer does not drain during the test
  o.sync_s = 10;
  ASSERT_TRUE(w.Open(dir.file("l.csv"), {"t"}, {}, o, &err)) << err;
  double v = 1;
  int ok = 0;
  for (int i = 0; i < 10; ++i) ok += w.Push(&v);
  EXPECT_EQ(ok, 4);
  EXPECT_EQ(w.rows_dropped(), 6u);
}

}  // namespace
}  // namespace flt

namespace flt {
namespace {

TEST(TimingHistogram, PercentilesToTheMicrosecondAndTheExactMax) {
  TimingHistogram h;
  for (int i = 1; i <= 1000; ++i) h.Add(i);  // 1 .. 1000 us
  h.Add(250000);                             // beyond the bins: counted, max exact
  EXPECT_NEAR(h.Percentile(0.5), 501, 1.0);
  EXPECT_NEAR(h.Percentile(0.99), 991, 1.0);
  EXPECT_EQ(h.max(), 250000);
  EXPECT_EQ(h.Percentile(1.0), 250000);
  EXPECT_EQ(h.count(), 1001u);
  TimingHistogram e;
  EXPECT_EQ(e.Percentile(0.5), 0);
  e.Add(std::nan(""));  // counts as 0, never poisons the figures
  EXPECT_EQ(e.max(), 0);
}

}  // namespace
}  // namespace flt
