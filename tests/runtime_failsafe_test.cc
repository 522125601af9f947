// Each failsafe of the runtime loop, injected through the in-process simulator link (the
// fault kinds of the SITL contract) or the loop's own inputs: detected within its stated
// detection time, acting as configured, the vehicle upright; and the start-up refusals.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "tests/runtime_test_util.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using test::FlyLoop;
using test::LoopRun;

constexpr double kCycle = 0.01;  // s, vehicle.json control_rate_hz = 100

sim::SimLinkOptions Fault(const std::string& kind, double t) {
  sim::SimLinkOptions so;
  so.faults.push_back({kind, t});
  return so;
}

const FailsafeEvent* Find(const LoopSummary& s, FailsafeKind k) {
  for (const FailsafeEvent& e : s.failsafes)
    if (e.kind == k) return &e;
  return nullptr;
}

TEST(RuntimeFailsafe, OdometryLossIsDetectedAsStaleAndDescendsBlind) {
  LoopRun run;
  FlyLoop("long-hover", "proposed", Fault("odometry-loss", 2.0), [](LoopConfig*) {}, &run);
  EXPECT_EQ(run.summary.status, "failsafe");
  const FailsafeEvent* e = Find(run.summary, FailsafeKind::kOdometryStale);
  ASSERT_NE(e, nullptr);
  const double timeout = VehicleParams().failsafe.odometry_timeout_s;
  EXPECT_GT(e->t_detect_s, 2.0 + timeout - kCycle);
  EXPECT_LE(e->t_detect_s, 2.0 + timeout + 2 * kCycle);
  EXPECT_EQ(e->action, FailsafeAction::kBlindDescent);
  // Blind descent (level trim, 92 % of hover thrust) for blind_descent_s, then motors off.
  EXPECT_TRUE(run.link.motors_off());
  EXPECT_NEAR(run.link.flight_time_s(), e->t_detect_s + VehicleParams().failsafe.blind_descent_s, 0.05);
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
  EXPECT_LT(run.link.plant().state().p.z(), 1.0);  // it came down
}

TEST(RuntimeFailsafe, StaleOdometryRepeatsAreNotNewSamples) {
  LoopRun run;
  FlyLoop("long-hover", "proposed", Fault("odometry-stale", 1.5), [](LoopConfig*) {}, &run);
  const FailsafeEvent* e = Find(run.summary, FailsafeKind::kOdometryStale);
  ASSERT_NE(e, nullptr);
  EXPECT_LE(e->t_detect_s, 1.5 + VehicleParams().failsafe.odometry_timeout_s + 2 * kCycle);
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
}

TEST(RuntimeFailsafe, NanOdometryIsDetectedAtTheFirstSample) {
  LoopRun run;
  FlyLoop("long-hover", "proposed", Fault("odometry-nan", 2.0), [](LoopConfig*) {}, &run);
  const FailsafeEvent* e = Find(run.summary, FailsafeKind::kStateInvalid);
  ASSERT_NE(e, nullptr);
  EXPECT_NEAR(e->t_detect_s, 2.0, kCycle + 1e-9);
  EXPECT_EQ(e->action, FailsafeAction::kBlindDescent);
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
  // The NaN never reached the actuators.
  EXPECT_TRUE(run.link.last_command().allFinite());
}

TEST(RuntimeFailsafe, LinkLossStopsTheMotors) {
  LoopRun run;
  FlyLoop("long-hover", "proposed", Fault("link-loss", 2.0), [](LoopConfig*) {}, &run);
  const FailsafeEvent* e = Find(run.summary, FailsafeKind::kLinkLoss);
  ASSERT_NE(e, nullptr);
  const double timeout = VehicleParams().failsafe.link_timeout_s;
  EXPECT_GT(e->t_detect_s, 2.0 + timeout - kCycle);
  EXPECT_LE(e->t_detect_s, 2.0 + timeout + 2 * kCycle);
  EXPECT_EQ(e->action, FailsafeAction::kMotorsOff);
  EXPECT_EQ(run.loop.phase(), LoopPhase::kDone);
  EXPECT_TRUE(run.loop.last_command().motors_off);
}

TEST(RuntimeFailsafe, GeofenceDescendsInPlaceAndLands) {
  LoopRun run;
  FlyLoop("8-shape", "proposed", sim::SimLinkOptions{},
          [](LoopConfig* c) { c->params.failsafe.geofence_max_m.x() = 0.3; }, &run);
  const FailsafeEvent* e = Find(run.summary, FailsafeKind::kGeofence);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->action, FailsafeAction::kDescend);
  EXPECT_EQ(run.summary.status, "failsafe");
  // Controlled descent to land_z_m, then motors off; upright throughout.
  EXPECT_LE(run.link.plant().state().p.z(), VehicleParams().failsafe.land_z_m + 0.02);
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
  EXPECT_TRUE(run.link.motors_off());
}

TEST(RuntimeFailsafe, OutOfRangeSpeedDescends) {
  LoopRun run;
  FlyLoop("8-shape", "proposed", sim::SimLinkOptions{},
          [](LoopConfig* c) { c->params.failsafe.state_max_speed_mps = 0.3; }, &run);
  const FailsafeEvent* e = Find(run.summary, FailsafeKind::kStateOutOfRange);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->action, FailsafeAction::kDescend);
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
}

// An allocator that refuses every command after `fail_after` solves.
class FailingAllocator : public Allocator {
 public:
  FailingAllocator(std::unique_ptr<Allocator> inner, int fail_after) : inner_(std::move(inner)), left_(fail_after) {}
  const char* name() const override { return inner_->name(); }
  AllocStatus Allocate(const Vec6& w, double dt, AllocationResult* out) noexcept override {
    if (left_ > 0) {
      --left_;
      return inner_->Allocate(w, dt, out);
    }
    out->u.setConstant(std::nan(""));
    return out->status = AllocStatus::kInvalidCommand;
  }
  void Reset(const Vec6& u0) noexcept override { inner_->Reset(u0); }
  AllocStatus SetFault(int a, ActuatorFault f, double v) noexcept override { return inner_->SetFault(a, f, v); }
  AllocStatus SetAuxiliary(const double* v, int n) noexcept override { return inner_->SetAuxiliary(v, n); }

 private:
  std::unique_ptr<Allocator> inner_;
  int left_;
};

AllocatorMaker FailAfter(int primary_solves, int lca_solves) {
  return [=](const std::string& backend, const ModelFile& m, const AllocatorConfig& c,
             std::string* error) -> std::unique_ptr<Allocator> {
    std::unique_ptr<Allocator> a = MakeAllocator(backend, m, c, error);
    if (!a) return a;
    // The first 30 solves of each are its start-up trim (Configure).
    return std::make_unique<FailingAllocator>(std::move(a), 30 + (backend == "lca" ? lca_solves : primary_solves));
  };
}

TEST(RuntimeFailsafe, AllocatorFailureFallsBackToLinearAndKeepsFlying) {
  LoopRun run;
  FlyLoop("long-hover", "proposed", sim::SimLinkOptions{},
          [](LoopConfig* c) { c->make_allocator = FailAfter(200, 1 << 30); }, &run);
  ASSERT_EQ(run.summary.failsafes.size(), 1u);
  const FailsafeEvent& e = run.summary.failsafes[0];
  EXPECT_EQ(e.kind, FailsafeKind::kAllocator);
  EXPECT_EQ(e.action, FailsafeAction::kFallbackLinear);
  // Detected after alloc_max_failures failed cycles (the first failure at cycle 200 + 1).
  EXPECT_NEAR(e.t_detect_s, (200 + VehicleParams().failsafe.alloc_max_failures - 1) * kCycle, 1e-6);
  EXPECT_TRUE(run.loop.using_fallback());
  // The linear allocator flies the rest of the reference, close to it.
  EXPECT_NEAR(run.summary.flight_s, run.scenario.duration_s, 0.02);
  EXPECT_LT(run.link.Metrics().at("pos_rmse_mm"), 20.0);
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
}

TEST(RuntimeFailsafe, AllocatorOverrunEscalatesLinearThenDescentThenBlind) {
  LoopRun run;
  // Every solve "overruns" a near-zero budget: fast -> lca -> controlled descent on lca,
  // still overrunning -> blind descent.
  FlyLoop("long-hover", "proposed", sim::SimLinkOptions{},
          [](LoopConfig* c) { c->params.failsafe.alloc_overrun_share = 1e-12; }, &run);
  ASSERT_EQ(run.summary.failsafes.size(), 3u);
  const FailsafeAction want[3] = {FailsafeAction::kFallbackLinear, FailsafeAction::kDescend, FailsafeAction::kBlindDescent};
  const int n = VehicleParams().failsafe.alloc_max_failures;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(run.summary.failsafes[i].kind, FailsafeKind::kAllocator);
    EXPECT_EQ(run.summary.failsafes[i].action, want[i]) << i;
    EXPECT_NEAR(run.summary.failsafes[i].t_detect_s, ((i + 1) * n - 1) * kCycle, 1e-6) << i;
  }
  EXPECT_LT(run.link.max_tilt_deg(), 35.0);
  EXPECT_TRUE(run.link.motors_off());
}

// Raises the operator-stop counter when the simulated flight reaches given times.
class StopClock : public LoopClock {
 public:
  StopClock(sim::SimVehicleLink* l, std::atomic<int>* stops, double t1, double t2) : l_(l), s_(stops), t1_(t1), t2_(t2) {}
  uint64_t NowUs() noexcept override {
    const double t = l_->flight_time_s();
    if (l_->flying()) s_->store((t >= t2_ - 1e-9 ? 2 : 0) + (t >= t1_ - 1e-9 && t < t2_ - 1e-9 ? 1 : 0));
    return l_->NowUs();
  }
  void SleepUntilUs(uint64_t t) noexcept override { l_->SleepUntilUs(t); }

 private:
  sim::SimVehicleLink* l_;
  std::atomic<int>* s_;
  double t1_, t2_;
};

void FlyWithStops(double t1, double t2, LoopRun* run) {
  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  sim::ScenarioOptions opt;
  opt.short_run = true;
  ASSERT_TRUE(sim::MakeScenario("long-hover", opt, &run->scenario, &err)) << err;
  static std::atomic<int> stops;
  stops = 0;
  LoopConfig c;
  ASSERT_TRUE(ParseControllerKind("proposed", &c.kind, &err));
  c.params = params;
  c.model = model;
  c.allocator_deadline = false;
  c.stop_requests = &stops;
  ASSERT_TRUE(sim::ScenarioTrajectory(run->scenario, 100, &c.reference, &err)) << err;
  ASSERT_TRUE(run->link.Configure(run->scenario, params, model, sim::SimLinkOptions{}, &err)) << err;
  StopClock clock(&run->link, &stops, t1, t2);
  ASSERT_TRUE(run->loop.Configure(c, &run->link, &clock, &err)) << err;
  run->summary = run->loop.Run();
}

TEST(RuntimeFailsafe, OperatorStopDescendsAndASecondStopCutsTheMotors) {
  LoopRun a;
  FlyWithStops(2.0, 1e9, &a);
  EXPECT_EQ(a.summary.status, "stopped");
  const FailsafeEvent* e = Find(a.summary, FailsafeKind::kOperatorStop);
  ASSERT_NE(e, nullptr);
  EXPECT_NEAR(e->t_detect_s, 2.0, kCycle + 1e-9);
  EXPECT_EQ(e->action, FailsafeAction::kDescend);
  EXPECT_LE(a.link.plant().state().p.z(), VehicleParams().failsafe.land_z_m + 0.02);
  EXPECT_FALSE(a.link.armed());

  LoopRun b;
  FlyWithStops(2.0, 2.5, &b);
  ASSERT_EQ(b.summary.failsafes.size(), 2u);
  EXPECT_EQ(b.summary.failsafes[1].action, FailsafeAction::kMotorsOff);
  EXPECT_NEAR(b.summary.failsafes[1].t_detect_s, 2.5, kCycle + 1e-9);
  EXPECT_NEAR(b.link.flight_time_s(), 2.5, kCycle + 1e-9);
  EXPECT_TRUE(b.link.motors_off());
}

TEST(RuntimeStartup, RefusesWhenOdometryIsSlowerThanExpected) {
  LoopRun run;
  FlyLoop("long-hover", "lca", sim::SimLinkOptions{}, [](LoopConfig* c) {
    c->params.failsafe.odometry_rate_min_hz = 150;  // the simulator sends 100 Hz
    c->params.failsafe.startup_timeout_s = 3;
  }, &run);
  EXPECT_EQ(run.summary.status, "refused");
  EXPECT_NE(run.summary.reason.find("odometry not at the expected rate: 100.0 Hz"), std::string::npos)
      << run.summary.reason;
  EXPECT_FALSE(run.link.armed());
}

}  // namespace
}  // namespace flt
