// The runtime loop flying the simulator in process (simulated time, no DDS): the hand-shake,
// the reference, and the same order of tracking error as float-sim run.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/runtime_test_util.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using test::FlyLoop;
using test::LoopRun;

void CompareWithFloatSimRun(const std::string& scenario) {
  LoopRun run;
  FlyLoop(scenario, "proposed", sim::SimLinkOptions{}, [](LoopConfig*) {}, &run);
  ASSERT_EQ(run.summary.status, "success") << run.summary.reason;
  EXPECT_TRUE(run.summary.failsafes.empty());
  const auto m = run.link.Metrics();
  ASSERT_GT(m.at("samples"), 100);

  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  sim::FlightOptions fo;
  fo.log = false;
  const sim::FlightResult ref = test::FlyShort(scenario, "proposed", model, params, fo);
  ASSERT_TRUE(ref.success) << ref.failure;
  const double a = m.at("pos_rmse_mm"), b = ref.metrics.at("pos_rmse_mm");
  // Same plant, controller, estimator model; the noise sequence differs (the estimator is
  // also sampled during the hand-shake) and the hover trim comes from the allocator instead
  // of the simulator's, so the same order, the 30 % (or 2 mm) bound.
  std::printf("%s: loop pos_rmse %.2f mm (%d samples), float-sim run %.2f mm\n", scenario.c_str(), a,
              static_cast<int>(m.at("samples")), b);
  EXPECT_LT(std::abs(a - b), std::max(0.3 * b, 2.0)) << scenario << ": loop " << a << " mm, float-sim run " << b << " mm";
  EXPECT_LT(m.at("max_tilt_deg"), 35.0);
  // The reference was flown to its end, one control cycle per period.
  EXPECT_NEAR(run.summary.flight_s, run.scenario.duration_s, 0.02);
  EXPECT_EQ(run.summary.deadline_misses, 0u);  // simulated time: the cycle takes no time
}

TEST(RuntimeLoopSim, LongHoverMatchesFloatSimRun) { CompareWithFloatSimRun("long-hover"); }
TEST(RuntimeLoopSim, EightShapeMatchesFloatSimRun) { CompareWithFloatSimRun("8-shape"); }

TEST(RuntimeLoopSim, HandshakeTakesTheHeartbeatSecondBeforeFlight) {
  LoopRun run;
  FlyLoop("long-hover", "lca", sim::SimLinkOptions{}, [](LoopConfig* c) { c->duration_s = 1.0; }, &run);
  ASSERT_EQ(run.summary.status, "success") << run.summary.reason;
  // wait-odometry (1 s rate window) + heartbeat (1 s) come before the flight's 1 s.
  EXPECT_GE(run.summary.cycles, 300u);
  EXPECT_NEAR(run.summary.flight_cycles, 101, 1);
  EXPECT_TRUE(run.link.motors_off());
  EXPECT_FALSE(run.link.armed());  // disarmed at the end
}

TEST(RuntimeLoopSim, RefusesWithoutOffboard) {
  LoopRun run;
  sim::SimLinkOptions so;
  so.heartbeat_required_s = 1e6;  // this "PX4" never accepts offboard
  FlyLoop("long-hover", "lca", so, [](LoopConfig* c) { c->params.failsafe.startup_timeout_s = 4; }, &run);
  EXPECT_EQ(run.summary.status, "refused");
  EXPECT_NE(run.summary.reason.find("offboard"), std::string::npos) << run.summary.reason;
  EXPECT_FALSE(run.link.armed());
  EXPECT_EQ(run.summary.flight_cycles, 0u);
}

}  // namespace
}  // namespace flt
