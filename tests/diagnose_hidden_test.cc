// Hidden effects of issue 11, each with its null twin, over seeds: a supply-limited stand
// (thrust follows eta * vbat / v_ref; current, power, speed and efficiency logged as responses)
// and servo backlash on theta1 and on theta2, at one noise sigma (sim/bench/effects.h).
//   detected      a confident finding on the component with the right cause (Matches)
//   response      any finding that names a response channel (must never happen)
//   twin findings findings in the null twin's log (same channels and plan, nothing hidden)
// CI runs FLOAT_DIAGNOSE_SEEDS (default 3) seeds per case; the 20-seed rates of the closing
// note: FLOAT_DIAGNOSE_SEEDS=20 build/bin/diagnose_hidden_test.
#include <gtest/gtest.h>

#include <cstdlib>

#include "tests/diagnose_cases.h"

namespace flt::test {
namespace {

int Seeds() {
  const char* s = std::getenv("FLOAT_DIAGNOSE_SEEDS");
  const int n = s ? std::atoi(s) : 3;
  return n > 0 ? n : 3;
}

struct Rates {
  int n = 0, detected = 0, detected_any = 0, wrong = 0, response = 0, findings_logs = 0;
};

Rates Measure(HiddenEffect e, bool twin) {
  Rates r;
  const int seeds = Seeds();
  for (int s = 1; s <= seeds; ++s) {
    EffectLogOptions o;
    o.effect = twin ? HiddenEffect::kNone : e;
    o.size = 1.0;
    o.seed = 5000 + s;
    o.supply_stand = e == HiddenEffect::kSupplyLimited;
    o.approach_both = e != HiddenEffect::kSupplyLimited;
    const CaseResult c = RunCaseWith(o, e);
    ++r.n;
    r.detected += c.detected;
    r.detected_any += c.detected_any;
    r.wrong += c.confident_wrong;
    r.response += c.response_named;
    r.findings_logs += c.findings > 0;
    if ((!twin && !c.detected) || (twin && c.findings > 0) || c.response_named)
      std::printf("    %s%s seed %d:%s\n", HiddenEffectName(e), twin ? " (null twin)" : "", 5000 + s, c.summary.c_str());
  }
  if (twin)
    std::printf("[rates] %-16s null twin: logs with a finding %d/%d, response named %d/%d\n", HiddenEffectName(e),
                r.findings_logs, r.n, r.response, r.n);
  else
    std::printf("[rates] %-16s size 1.00: detected with the right cause %d/%d (on any component %d/%d), confident wrong "
                "cause %d/%d, response named %d/%d\n", HiddenEffectName(e), r.detected, r.n, r.detected_any, r.n, r.wrong, r.n,
                r.response, r.n);
  return r;
}

TEST(DiagnoseHidden, SupplyLimitedStandNamesTheVoltageNeverAResponse) {
  const Rates r = Measure(HiddenEffect::kSupplyLimited, false);
  EXPECT_EQ(r.response, 0);
  EXPECT_GE(r.detected * 10, r.n * 8);  // size 1 on 240 rows: t ~ 15, far past the threshold
  const Rates z = Measure(HiddenEffect::kSupplyLimited, true);
  EXPECT_EQ(z.response, 0);
  EXPECT_LE(z.findings_logs * 10, z.n * 1 + 9);  // alpha = 0.01 per log: at most one in a few
}

TEST(DiagnoseHidden, BacklashOnTheta1IsTheDirectionOfApproach) {
  const Rates r = Measure(HiddenEffect::kBacklashTheta1, false);
  EXPECT_GE(r.detected * 10, r.n * 8);
  const Rates z = Measure(HiddenEffect::kBacklashTheta1, true);
  EXPECT_LE(z.findings_logs * 10, z.n * 1 + 9);
}

TEST(DiagnoseHidden, BacklashOnTheta2IsTheDirectionOfApproach) {
  const Rates r = Measure(HiddenEffect::kBacklashTheta2, false);
  EXPECT_GE(r.detected * 10, r.n * 8);
  const Rates z = Measure(HiddenEffect::kBacklashTheta2, true);
  EXPECT_LE(z.findings_logs * 10, z.n * 1 + 9);
}

}  // namespace
}  // namespace flt::test

namespace flt::test {
namespace {

// On the shipped plan every +d is reached from below and every -d from above, so through the
// split backlash is a change of shape (renamed stall). The raw Fx rows still show the
// direction of approach, and when the split also names a shape term in the same input, the
// diagnosis says they may be one effect and which experiment separates them.
TEST(DiagnoseHidden, ShippedPlanBacklashIsFoundOnTheRawRowsAndFlagged) {
  const int seeds = Seeds();
  int raw = 0, stall = 0, flagged = 0;
  for (int s = 1; s <= seeds; ++s) {
    EffectLogOptions o;
    o.effect = HiddenEffect::kBacklashTheta1;
    o.size = 1.0;
    o.seed = 7000 + s;
    o.shipped_plan = true;
    const CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), o, nullptr);
    IdentifyResult fit;
    std::string err;
    ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
    const diagnose::BenchOptions bo;
    diagnose::BenchDiagnosis d;
    ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, log, bo, &d, &err)) << err;
    bool r = false, st = false, fl = false;
    for (const auto& c : d.components)
      for (const auto& f : c.findings) {
        r |= c.component == "Fx" && f.hypothesis.id == "order:dir_theta1";
        st |= c.component == "Fx_upper" && f.hypothesis.family == diagnose::Family::kHigherOrder;
      }
    for (const auto& n : d.notes) fl |= n.find("from both sides") != std::string::npos;
    raw += r;
    stall += st;
    flagged += st && fl;
  }
  std::printf("[rates] backlash_theta1 on the shipped plan: history on raw Fx %d/%d, stall through the split %d/%d "
              "(flagged with the experiment %d/%d)\n", raw, seeds, stall, seeds, flagged, stall);
  EXPECT_GE(raw * 10, seeds * 8);
  EXPECT_EQ(flagged, stall);
}

}  // namespace
}  // namespace flt::test
