// Hidden effects, one kind at a time, over many seeds: the diagnosis must find the effect on
// the right component, named by the right cause and family, with a held-out gain.
//
// Sizes (sim/bench/effects.h): "near the noise" = the part of the effect a refitted second-order
// model cannot absorb has RMS equal to the noise of the observation (size 1); "weaker" = half
// of that (size 0.5). With the logs' 240 vertical rows (Fz) and 90 split pairs (Fx_upper) a size-1
// effect gives a t-statistic around sqrt(n) ~ 9..15, far beyond the Bonferroni threshold
// (|t| ~ 4): the bar of the issue, >= 95 % named cleanly, applies. At size 0.5 the expected
// t-statistic is 5..8, close to the threshold for the smaller Fx_upper set: we state the rate
// and require at least half.
#include <gtest/gtest.h>

#include "tests/diagnose_cases.h"

namespace flt::test {
namespace {

constexpr int kSeeds = 20;

struct Rates {
  int detected = 0, clean = 0, wrong = 0;
};

Rates Measure(HiddenEffect e, double size) {
  Rates r;
  const Expected x = ExpectedFor(e);
  for (int s = 1; s <= kSeeds; ++s) {
    const CaseResult c = RunCase(e, size, 1000 + s, false, {x.component});
    r.detected += c.detected;
    r.clean += c.clean;
    r.wrong += c.confident_wrong;
    if (!c.clean) std::printf("    %s size %.2f seed %d not clean:%s\n", HiddenEffectName(e), size, 1000 + s, c.summary.c_str());
  }
  std::printf("[rates] %-12s size %.2f: detected %2d/%d, named cleanly %2d/%d, confident wrong cause %d/%d\n",
              HiddenEffectName(e), size, r.detected, kSeeds, r.clean, kSeeds, r.wrong, kSeeds);
  return r;
}

// A finding with a wrong cause beside the right one is a false discovery in the other
// hypotheses: the selection bounds its chance per log by alpha = 0.01, so over 20 seeds more
// than one (probability 1.7 % at that bound) means the bound does not hold.
constexpr int kMaxWrong = 1;

void CheckKind(HiddenEffect e) {
  const Rates near = Measure(e, 1.0);
  EXPECT_GE(near.clean, (kSeeds * 95 + 99) / 100) << HiddenEffectName(e) << " at the noise level";
  EXPECT_LE(near.wrong, kMaxWrong);
  const Rates weak = Measure(e, 0.5);
  EXPECT_GE(weak.detected, kSeeds / 2) << HiddenEffectName(e) << " at half the noise level";
  EXPECT_LE(weak.wrong, kMaxWrong);
}

TEST(DiagnoseEffects, BatterySagIsAGainInVbat) { CheckKind(HiddenEffect::kBatterySag); }
TEST(DiagnoseEffects, StallIsAHigherOrderTermInTheta1) { CheckKind(HiddenEffect::kStall); }
TEST(DiagnoseEffects, RotorSurfaceCoupling) { CheckKind(HiddenEffect::kCoupling); }
TEST(DiagnoseEffects, TemperatureDriftIsTemp) { CheckKind(HiddenEffect::kTempDrift); }
TEST(DiagnoseEffects, TimeDrift) { CheckKind(HiddenEffect::kTimeDrift); }
TEST(DiagnoseEffects, HysteresisIsTheCommandOrder) { CheckKind(HiddenEffect::kHysteresis); }

}  // namespace
}  // namespace flt::test
