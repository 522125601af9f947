// The allocator backends (runtime/alloc): agreement of the fast solver with Ipopt, saturation
// of each actuator at each bound, outputs within bounds for any input, no allocation in a
// solve, faults, rate bounds, the weights' say on what gives, and the result's bookkeeping.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tests/alloc_test_util.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using test::DefaultConfig;
using test::ExpectWithin;
using test::Make;
using test::ModelWrench;
using test::RepoModel;
using test::Worse;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kHoverFz = 18.15;  // 1.85 kg * 9.81 m/s^2

Vec6 Hover() { return (Vec6() << 0, 0, kHoverFz, 0, 0, 0).finished(); }
Vec6 Centre(const ActuatorLimits& L) { return 0.5 * (L.min + L.max); }

TEST(Allocators, FactoryNamesTheBackendsItKnows) {
  const ModelFile m = RepoModel();
  std::string err;
  EXPECT_EQ(MakeAllocator("simplex", m, DefaultConfig(m), &err), nullptr);
  EXPECT_NE(err.find("lca, fast or ipopt"), std::string::npos) << err;
  for (const char* b : {"lca", "fast", "ipopt"}) {
    auto a = Make(b, m, DefaultConfig(m));
    ASSERT_TRUE(a);
    EXPECT_STREQ(a->name(), b);
  }
  AllocatorConfig bad = DefaultConfig(m);
  bad.limits.max[2] = bad.limits.min[2];
  EXPECT_EQ(MakeAllocator("fast", m, bad, &err), nullptr);
  EXPECT_NE(err.find("theta1"), std::string::npos) << err;
}

TEST(Allocators, DefaultLimitsAreTheFittedRangeAndHoverIsInsideThem) {
  const ModelFile m = RepoModel();
  const ActuatorLimits L = DefaultLimits(m);
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(L.min[i], m.inputs[i].seen_min);
    EXPECT_DOUBLE_EQ(L.max[i], m.inputs[i].seen_max);
  }
  EXPECT_DOUBLE_EQ(L.rate[0], 5.0);
  EXPECT_DOUBLE_EQ(L.rate[2], 300.0);
  auto a = Make("fast", m, DefaultConfig(m));
  AllocationResult r;
  EXPECT_EQ(a->Allocate(Hover(), kInf, &r), AllocStatus::kOk);
  EXPECT_GT(r.u[0], L.min[0]);
  EXPECT_LT(r.u[0], L.max[0]);
}

// Attainable commands (the wrench of random actuator settings): both solvers must attain them
// (within the configured tolerance), and the fast one must not be worse.
TEST(Allocators, FastAgreesWithIpoptOnAttainableCommands) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  auto fast = Make("fast", m, cfg);
  auto ipopt = Make("ipopt", m, cfg);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> s(0.05, 0.95);
  const int n = 100;
  for (int k = 0; k < n; ++k) {
    Vec6 u;
    for (int i = 0; i < 6; ++i) u[i] = cfg.limits.min[i] + s(rng) * (cfg.limits.max[i] - cfg.limits.min[i]);
    const Vec6 w = ModelWrench(m, u);
    AllocationResult rf, ri;
    fast->Reset(Centre(cfg.limits));
    ipopt->Reset(Centre(cfg.limits));
    EXPECT_EQ(fast->Allocate(w, kInf, &rf), AllocStatus::kOk) << "command " << w.transpose();
    ipopt->Allocate(w, kInf, &ri);
    for (int i = 0; i < 6; ++i) EXPECT_LE(std::abs(rf.achieved[i] - w[i]), cfg.tolerance[i]);
    EXPECT_FALSE(Worse(rf.cost, ri.cost)) << "fast " << rf.cost << " ipopt " << ri.cost;
  }
}

// Commands mostly outside the attainable set: the criterion, worse than the best known
// answer (here Ipopt's) on at most 0.5 % of commands.
TEST(Allocators, FastIsRarelyWorseThanIpoptOnUnattainableCommands) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  auto fast = Make("fast", m, cfg);
  auto ipopt = Make("ipopt", m, cfg);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> a(-1, 1);
  const int n = 200;
  int worse = 0, unattained = 0;
  for (int k = 0; k < n; ++k) {
    Vec6 w;
    w << 8 * a(rng), 8 * a(rng), 20 + 15 * a(rng), 0.8 * a(rng), 0.8 * a(rng), 0.2 * a(rng);
    AllocationResult rf, ri;
    fast->Reset(Centre(cfg.limits));
    ipopt->Reset(Centre(cfg.limits));
    fast->Allocate(w, kInf, &rf);
    ipopt->Allocate(w, kInf, &ri);
    ExpectWithin(rf.u, cfg.limits, "fast");
    ExpectWithin(ri.u, cfg.limits, "ipopt");
    worse += Worse(rf.cost, ri.cost);
    unattained += rf.status == AllocStatus::kSaturated;
  }
  EXPECT_GT(unattained, n / 2) << "the command set is meant to be mostly unattainable";
  EXPECT_LE(worse, static_cast<int>(0.005 * n)) << worse << " of " << n << " commands worse than Ipopt";
}

// Each actuator at each bound: the command is the wrench of an interior setting, and that one
// actuator's range is moved so the setting lies beyond it. The allocator must put the actuator
// on that bound, flag it, report kSaturated, and (fast) not be worse than Ipopt.
TEST(Allocators, EachActuatorSaturatesAtEachBound) {
  const ModelFile m = RepoModel();
  Vec6 target;
  target << 0.5, 0.51, 12, -9, 16, -14;
  const Vec6 w = ModelWrench(m, target);
  for (int i = 0; i < 6; ++i) {
    for (int side : {-1, 1}) {
      AllocatorConfig cfg = DefaultConfig(m);
      double& lo = cfg.limits.min[i];
      double& hi = cfg.limits.max[i];
      if (side < 0) lo = target[i] + 0.3 * (hi - target[i]);  // target below the lower bound
      else hi = target[i] - 0.3 * (target[i] - lo);           // target above the upper bound
      const double bound = side < 0 ? lo : hi;
      AllocationResult res[3];
      const char* names[3] = {"fast", "ipopt", "lca"};
      for (int b = 0; b < 3; ++b) {
        auto a = Make(names[b], m, cfg);
        a->Reset(Centre(cfg.limits));
        const AllocStatus st = a->Allocate(w, kInf, &res[b]);
        const std::string what = std::string(names[b]) + ", u" + std::to_string(i) + (side < 0 ? " at min" : " at max");
        ExpectWithin(res[b].u, cfg.limits, what);
        // Flags and positions agree for every backend.
        for (int j = 0; j < 6; ++j) {
          const double eps = 1e-9 * (cfg.limits.max[j] - cfg.limits.min[j]);
          EXPECT_EQ(res[b].saturated[j] == -1, res[b].u[j] <= cfg.limits.min[j] + eps) << what << " flag " << j;
          EXPECT_EQ(res[b].saturated[j] == 1, res[b].u[j] >= cfg.limits.max[j] - eps) << what << " flag " << j;
        }
        if (b == 2) continue;  // lca: clipping only, no optimality claim
        EXPECT_EQ(st, AllocStatus::kSaturated) << what;
        EXPECT_NEAR(res[b].u[i], bound, 1e-6 * (hi - lo)) << what;
        EXPECT_EQ(res[b].saturated[i], side) << what;
      }
      EXPECT_FALSE(Worse(res[0].cost, res[1].cost)) << "u" << i << " side " << side << ": fast " << res[0].cost
                                                    << " ipopt " << res[1].cost;
    }
  }
}

TEST(Allocators, OutputsStayWithinBoundsForRandomAndAdversarialInputs) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const char* name : {"fast", "lca", "ipopt"}) {
    auto a = Make(name, m, cfg);
    std::mt19937 rng(9);
    std::normal_distribution<double> n01(0, 1);
    std::uniform_int_distribution<int> pick(0, 9);
    AllocationResult r;
    Vec6 prev = Centre(cfg.limits);
    a->Reset(prev);
    const int steps = std::string(name) == "ipopt" ? 60 : 600;
    for (int k = 0; k < steps; ++k) {
      Vec6 w = Hover();
      double dt = 0.01;
      const int kind = pick(rng);
      const double scale = std::pow(10.0, kind - 3);  // 1e-3 .. 1e6
      for (int i = 0; i < 6; ++i) w[i] += scale * n01(rng);
      if (kind == 7) w[k % 6] = k % 2 ? nan : -kInf;
      if (kind == 8) dt = k % 3 == 0 ? -0.01 : k % 3 == 1 ? nan : kInf;
      if (kind == 9) dt = 0;
      const AllocStatus st = a->Allocate(w, dt, &r);
      const std::string what = std::string(name) + " step " + std::to_string(k);
      ExpectWithin(r.u, cfg.limits, what);
      if (!w.allFinite() || dt < 0 || std::isnan(dt)) {
        EXPECT_EQ(st, AllocStatus::kInvalidCommand) << what;
        EXPECT_EQ(r.u, prev) << what << ": a refused command holds the previous u";
      } else if (dt == 0) {
        EXPECT_EQ(r.u, prev) << what << ": no time, no change";
      } else if (std::isfinite(dt)) {
        for (int i = 0; i < 6; ++i) EXPECT_LE(std::abs(r.u[i] - prev[i]), cfg.limits.rate[i] * dt * (1 + 1e-12)) << what;
      }
      EXPECT_EQ(r.requested == w || !w.allFinite(), true) << what;
      prev = r.u;
    }
    // Reset clips what it is given into the bounds.
    a->Reset((Vec6() << nan, 5.0, -1e9, 1e9, kInf, 0).finished());
    a->Allocate(Hover(), 0, &r);
    ExpectWithin(r.u, cfg.limits, std::string(name) + " after a wild Reset");
  }
}

// The real-time contract: no heap allocation in Allocate/Reset/SetFault (fast and lca; the
// Ipopt reference allocates inside Ipopt and does not claim it).
TEST(Allocators, FastAndLcaNeverAllocateDuringASolve) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  for (const char* name : {"fast", "lca"}) {
    auto a = Make(name, m, cfg);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-1, 1);
    AllocationResult r;
    a->Reset(Centre(cfg.limits));
    size_t allocations = 0;
    {
      test::AllocationGuard guard;
      for (int k = 0; k < 500; ++k) {
        Vec6 w;
        w << 6 * u(rng), 6 * u(rng), kHoverFz + 8 * u(rng), 0.6 * u(rng), 0.6 * u(rng), 0.1 * u(rng);
        if (k % 50 == 7) w[2] = std::numeric_limits<double>::quiet_NaN();
        if (k == 200) a->SetFault(kTheta1, ActuatorFault::kStuck, 10.0);
        if (k == 300) a->SetFault(kTheta1, ActuatorFault::kNone, 0);
        if (k == 400) a->Reset(Centre(cfg.limits));
        a->Allocate(w, k % 3 ? 0.01 : kInf, &r);
      }
      allocations = guard.count();
    }
    EXPECT_EQ(allocations, 0u) << name;
  }
}

// A stuck actuator: the allocator must re-allocate with the others. Commands that stay
// attainable with the actuator at its stuck value (the wrench of settings that have it there)
// must be attained, starting from the healthy answer (where the actuator was when it stuck).
// Every actuator in turn, stuck a quarter of its range away from the healthy answer.
TEST(Allocators, StuckActuatorReallocationKeepsTheAttainableAxes) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> s(0.15, 0.85);
  for (const char* name : {"fast", "ipopt"}) {
    auto a = Make(name, m, cfg);
    auto healthy = Make(name, m, cfg);
    for (int i = 0; i < 6; ++i) {
      for (int k = 0; k < 4; ++k) {
        Vec6 u;
        for (int j = 0; j < 6; ++j) u[j] = cfg.limits.min[j] + s(rng) * (cfg.limits.max[j] - cfg.limits.min[j]);
        const Vec6 w = ModelWrench(m, u);
        AllocationResult h, r;
        healthy->Reset(Centre(cfg.limits));
        healthy->Allocate(w, kInf, &h);
        // Stuck a quarter of the range away from the healthy answer (inside the range).
        const double range = cfg.limits.max[i] - cfg.limits.min[i];
        const double stuck = h.u[i] + (h.u[i] < Centre(cfg.limits)[i] ? 0.25 : -0.25) * range;
        u[i] = stuck;
        const Vec6 w_stuck = ModelWrench(m, u);
        ASSERT_EQ(a->SetFault(i, ActuatorFault::kStuck, stuck), AllocStatus::kOk);
        a->Reset(h.u);
        const AllocStatus st = a->Allocate(w_stuck, kInf, &r);
        const std::string what = std::string(name) + ": u" + std::to_string(i) + " stuck at " + std::to_string(stuck);
        EXPECT_EQ(st, AllocStatus::kOk) << what;
        EXPECT_EQ(r.u[i], stuck) << what;
        EXPECT_EQ(r.saturated[i], 0) << what << ": a faulted actuator is not reported as saturated";
        for (int ax = 0; ax < 6; ++ax) EXPECT_LE(std::abs(r.achieved[ax] - w_stuck[ax]), cfg.tolerance[ax]) << what;
        ASSERT_EQ(a->SetFault(i, ActuatorFault::kNone, 0), AllocStatus::kOk);
      }
    }
  }
}

// Failed actuators are held at config.failed_value (motor off, surface centred) and the
// others re-allocated; the answer is as good as the reference's on the reduced problem.
TEST(Allocators, FailedActuatorsAreHeldAtTheSafeValue) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  auto a = Make("fast", m, cfg);
  auto ref = Make("ipopt", m, cfg);
  AllocationResult r, ri;
  Vec6 w = Hover();
  w[3] = 0.1;
  for (auto* x : {a.get(), ref.get()}) ASSERT_EQ(x->SetFault(kDelta2, ActuatorFault::kFailed, 0), AllocStatus::kOk);
  a->Allocate(w, kInf, &r);
  ref->Allocate(w, kInf, &ri);
  EXPECT_EQ(r.u[kDelta2], 0.0);
  EXPECT_EQ(ri.u[kDelta2], 0.0);
  EXPECT_FALSE(Worse(r.cost, ri.cost)) << r.cost << " vs " << ri.cost;
  // Upper rotor failed: motor off; the lower rotor alone cannot hover, so it runs at its limit.
  ASSERT_EQ(a->SetFault(kEta1, ActuatorFault::kFailed, 0), AllocStatus::kOk);
  EXPECT_EQ(a->Allocate(Hover(), kInf, &r), AllocStatus::kSaturated);
  EXPECT_EQ(r.u[kEta1], 0.0);
  EXPECT_DOUBLE_EQ(r.u[kEta2], cfg.limits.max[kEta2]);
  EXPECT_EQ(a->SetFault(6, ActuatorFault::kFailed, 0), AllocStatus::kInvalidCommand);
  EXPECT_EQ(a->SetFault(0, ActuatorFault::kStuck, std::numeric_limits<double>::quiet_NaN()),
            AllocStatus::kInvalidCommand);
}

// From hover to a large lateral command at 100 Hz: every step moves each actuator by at most
// its rate times dt, and the sequence settles on the answer without rate bounds.
TEST(Allocators, RateBoundsLimitEveryStepAndTheSequenceSettles) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  auto a = Make("fast", m, cfg);
  auto ref = Make("fast", m, cfg);
  AllocationResult r, target;
  a->Allocate(Hover(), kInf, &r);
  Vec6 w = Hover();
  w[0] = 3.0;
  w[4] = 0.1;
  ref->Allocate(w, kInf, &target);
  ASSERT_EQ(target.status, AllocStatus::kOk);
  Vec6 prev = r.u;
  bool limited = false;
  for (int k = 0; k < 200; ++k) {
    a->Allocate(w, 0.01, &r);
    for (int i = 0; i < 6; ++i) EXPECT_LE(std::abs(r.u[i] - prev[i]), cfg.limits.rate[i] * 0.01 * (1 + 1e-12));
    limited = limited || r.status == AllocStatus::kSaturated;
    prev = r.u;
  }
  EXPECT_TRUE(limited) << "the jump should have been rate-limited at first";
  EXPECT_EQ(r.status, AllocStatus::kOk);
  for (int i = 0; i < 6; ++i) EXPECT_LE(std::abs(r.achieved[i] - w[i]), cfg.tolerance[i]);
}

// A lateral force beyond the attainable set: by default Ty (weight 100) is held and Fx (1)
// gives; with the weights reversed Fx gets closer and Ty is sacrificed.
TEST(Allocators, TheWeightsDecideWhatGivesFirst) {
  const ModelFile m = RepoModel();
  AllocatorConfig cfg = DefaultConfig(m);
  Vec6 w = Hover();
  w[0] = 10.0;
  AllocationResult keep_ty, keep_fx;
  Make("fast", m, cfg)->Allocate(w, kInf, &keep_ty);
  cfg.weights[0] = 100;
  cfg.weights[4] = 0.01;
  Make("fast", m, cfg)->Allocate(w, kInf, &keep_fx);
  EXPECT_EQ(keep_ty.status, AllocStatus::kSaturated);
  EXPECT_LT(std::abs(keep_ty.achieved[4]), std::abs(keep_fx.achieved[4]));
  EXPECT_GT(keep_fx.achieved[0], keep_ty.achieved[0] + 0.1);
  // Fz (weight 10) is kept far better than Fx: the optimum trades them through the throttles,
  // e_Fz ~ e_Fx * (dFx/deta) / ((w_Fz / w_Fx) * dFz/deta) ~ 6 N * 13 / (10 * 30) ~ 0.25 N.
  EXPECT_LT(std::abs(keep_ty.achieved[2] - kHoverFz), 0.1 * std::abs(keep_ty.achieved[0] - w[0])) << "Fz is kept";
}

TEST(Allocators, ResultReportsRequestedAchievedAndCost) {
  const ModelFile m = RepoModel();
  const AllocatorConfig cfg = DefaultConfig(m);
  Vec6 w;
  w << 1.0, -2.0, 20.0, 0.05, -0.3, 0.02;
  for (const char* name : {"fast", "ipopt", "lca"}) {
    AllocationResult r;
    Make(name, m, cfg)->Allocate(w, kInf, &r);
    EXPECT_EQ(r.requested, w);
    const Vec6 achieved = ModelWrench(m, r.u);
    EXPECT_LT((r.achieved - achieved).cwiseAbs().maxCoeff(), 1e-12) << name;
    EXPECT_NEAR(r.cost, (achieved - w).cwiseAbs2().dot(cfg.weights), 1e-12 * (1 + r.cost)) << name;
    EXPECT_GE(r.solve_us, 0.0);
  }
}

TEST(Allocators, TheDeadlineStopsTheFastSolverWithinBounds) {
  const ModelFile m = RepoModel();
  AllocatorConfig cfg = DefaultConfig(m);
  cfg.deadline_us = 0;
  auto a = Make("fast", m, cfg);
  AllocationResult r;
  EXPECT_EQ(a->Allocate((Vec6() << 2, 1, 22, 0.1, 0.1, 0.0).finished(), kInf, &r), AllocStatus::kDeadline);
  ExpectWithin(r.u, cfg.limits, "deadline");
  EXPECT_EQ(r.iterations, 0);
}

}  // namespace
}  // namespace flt
