// Logs that hide nothing must give no finding; a confounded log must be reported ambiguous.
//
// Null: the log is generated from a polynomial truth (the shipped model) with white noise and
// the distractor channels t, vbat and temp, then fitted by the real pipeline and diagnosed on
// every component. The selection bounds the chance of any finding in one component by alpha
// (Bonferroni); 20 seeds x 4 components at alpha = 0.01 allow about one false finding by that
// bound alone, while the held-out and effect-size requirements make it rarer still: the test
// requires none, and prints the count.
// Physical null: the same on a log from the physical truth (sim/aero), which the second-order
// model does NOT describe exactly: the diagnosis then rightly reports input structure
// (couplings, higher-order terms), but must not blame a distractor channel, time or the
// command order for it.
// Confounded: one battery discharge makes vbat and t move together; a battery-sag effect must
// be reported as ambiguous between them (with the experiment that separates them), never as a
// confident time drift.
#include <gtest/gtest.h>

#include "ident/io/bench_log.h"
#include "tests/diagnose_cases.h"

namespace flt::test {
namespace {

constexpr int kSeeds = 20;

TEST(DiagnoseNull, NoFindingInLogsThatHideNothing) {
  int with_findings = 0, findings = 0;
  for (int s = 1; s <= kSeeds; ++s) {
    const CaseResult c = RunCase(HiddenEffect::kNone, 0, 2000 + s);
    findings += c.findings;
    with_findings += c.findings > 0;
    if (c.findings) std::printf("    null seed %d:%s\n", 2000 + s, c.summary.c_str());
  }
  std::printf("[rates] null (polynomial truth): %d/%d logs with a finding, %d findings over %d component diagnoses\n",
              with_findings, kSeeds, findings, 4 * kSeeds);
  EXPECT_EQ(with_findings, 0);
}

TEST(DiagnoseNull, PhysicalTruthBlamesNoDistractor) {
  int blamed = 0, structure = 0;
  for (int s = 1; s <= kSeeds; ++s) {
    EffectLogOptions o;
    o.seed = 3000 + s;
    CsvTable log = SimulateEffectBench(AeroTruth(FloatAero()), o, nullptr);
    IdentifyResult fit;
    std::string err;
    ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
    diagnose::BenchDiagnosis d;
    const diagnose::BenchOptions bo0;
    ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, log, bo0, &d, &err)) << err;
    for (const auto& c : d.components)
      for (const auto& f : c.findings) {
        const auto fam = f.hypothesis.family;
        if (fam == diagnose::Family::kHigherOrder || fam == diagnose::Family::kCoupling) {
          ++structure;
        } else {
          ++blamed;
          std::printf("    physical seed %d: %s: %s\n", 3000 + s, c.component.c_str(), f.hypothesis.id.c_str());
        }
      }
  }
  std::printf("[rates] null (physical truth): %d input-structure findings (real model misfit), %d findings blaming "
              "t/vbat/temp/order over %d logs\n", structure, blamed, kSeeds);
  EXPECT_EQ(blamed, 0);
}

TEST(DiagnoseNull, OneBatteryDischargeIsAmbiguousBetweenVbatAndTime) {
  int ambiguous = 0, confident_wrong = 0, missed = 0, with_experiment = 0;
  for (int s = 1; s <= kSeeds; ++s) {
    EffectLogOptions o;
    o.effect = HiddenEffect::kBatterySag;
    o.size = 1.0;
    o.one_battery = true;
    o.seed = 4000 + s;
    CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), o, nullptr);
    IdentifyResult fit;
    std::string err;
    ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
    diagnose::BenchOptions bo;
    bo.only = {"Fz"};
    diagnose::BenchDiagnosis d;
    const diagnose::BenchOptions bo0;
    ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, log, bo, &d, &err)) << err;
    ASSERT_EQ(d.components.size(), 1u);
    const auto& fs = d.components[0].findings;
    if (fs.empty()) {
      ++missed;
      continue;
    }
    const auto& f = fs[0];
    std::set<std::string> vars(f.variables.begin(), f.variables.end());
    for (const auto& a : f.alternatives) vars.insert(a.variables.begin(), a.variables.end());
    const bool names_both = vars.count("vbat") && vars.count("t");
    if (f.ambiguous && names_both) {
      ++ambiguous;
      with_experiment += !f.experiment.empty();
    } else {
      std::printf("    confounded seed %d: %s%s\n", 4000 + s, f.hypothesis.id.c_str(), f.ambiguous ? " (ambiguous)" : "");
    }
    std::set<std::string> own(f.variables.begin(), f.variables.end());
    if (!f.ambiguous && !own.count("vbat")) ++confident_wrong;
  }
  std::printf("[rates] confounded vbat/t: ambiguous %d/%d (with experiment %d), confident wrong %d, missed %d\n", ambiguous,
              kSeeds, with_experiment, confident_wrong, missed);
  EXPECT_GE(ambiguous, kSeeds * 9 / 10);
  EXPECT_EQ(with_experiment, ambiguous);
  EXPECT_EQ(confident_wrong, 0);
}

}  // namespace
}  // namespace flt::test
