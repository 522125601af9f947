// Issue 22, bench side: an effect hidden in a simulated rig's one-sided lateral plan (every +d
// reached from below, every -d from above) leaves backlash in theta1 and a theta1^3 stall term
// ambiguous; diagnose --experiment designs the sweep plan that separates them; the plan file is
// read back as `record` reads it (ParsePlanCsv) and run on the same simulated rig with the same
// effect; both logs are diagnosed jointly, which must name the true cause, with the right sign,
// not ambiguous, and the predicted separation must be met.
//   backlash hidden: the joint verdict is backlash, its size (deg) within 3 SE of the truth and
//                    > 0 (the surface lags the command), and the raw Fx rows' history finding
//                    on theta1 is not ambiguous;
//   stall hidden:    the joint verdict is a change of shape, the split's theta1 shape finding has
//                    the stall's sign (negative), and no history finding on theta1 is made.
// Seeds: FLOAT_BENCH_EXPERIMENT_SEEDS (default 1, CI); the rates are printed.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "ident/bench/plan.h"
#include "ident/diagnose/bench_experiment.h"
#include "tests/diagnose_cases.h"
#include "tests/test_util.h"

namespace flt::test {
namespace {

int Seeds() {
  const char* s = std::getenv("FLOAT_BENCH_EXPERIMENT_SEEDS");
  const int n = s ? std::atoi(s) : 1;
  return n > 0 ? n : 1;
}

struct Outcome {
  bool ambiguous = false, designed = false, named = false, sign = false, size_ok = false, not_ambiguous = false,
       separation_met = false;
  double predicted = 0, realized = 0;
  std::string summary;
  bool ok() const { return ambiguous && designed && named && sign && size_ok && not_ambiguous && separation_met; }
};

Outcome RunLoop(HiddenEffect effect, uint64_t seed) {
  Outcome o;
  EffectLogOptions lo;
  lo.effect = effect;
  lo.size = 1.0;
  lo.seed = seed;
  lo.shipped_plan = true;  // one-sided: every +d from below, every -d from above
  EffectLogInfo info;
  const CsvTable log1 = SimulateEffectBench(ModelTruth(TruthModel()), lo, &info);
  IdentifyResult fit;
  std::string err;
  if (!Identify(log1, "test", IdentifyOptions{}, &fit, &err)) {
    ADD_FAILURE() << err;
    return o;
  }
  const diagnose::BenchOptions bo;
  diagnose::BenchDiagnosis d1;
  if (!diagnose::DiagnoseBench(fit.model, log1, bo, &d1, &err)) {
    ADD_FAILURE() << err;
    return o;
  }
  o.ambiguous = !diagnose::FindBenchAmbiguities(fit.model, {log1}, d1).empty();
  diagnose::BenchExperimentOptions eo;
  eo.seed = seed;
  diagnose::BenchExperiment e;
  if (!diagnose::DesignBenchExperiment(fit.model, {log1}, d1, eo, &e, &err)) {
    ADD_FAILURE() << err;
    return o;
  }
  o.designed = e.designed;
  o.predicted = e.predicted_separation_se;
  o.summary = " predicted " + std::to_string(e.predicted_separation_se) + " SE on " + std::to_string(e.rows) + " rows;";
  if (!e.designed) {
    o.summary += " " + e.note;
    return o;
  }
  // The plan file as written, read back as `record` reads it.
  Plan plan;
  if (!ParsePlanCsv(diagnose::BenchExperimentCsv(e), "experiment.csv", &plan, &err)) {
    ADD_FAILURE() << err;
    return o;
  }
  EXPECT_EQ(plan.rig, Rig::kLateral);
  std::vector<std::array<double, 6>> points;
  for (const auto& p : plan.points) points.push_back({p.u[0], p.u[1], p.u[2], p.u[3], p.u[4], p.u[5]});
  EffectLogOptions ro = lo;
  ro.seed = seed + 1000003;  // the second session's own noise
  const CsvTable log2 = SimulateEffectPlan(ModelTruth(TruthModel()), points, ro, info.amplitude);
  diagnose::BenchDiagnosis dj;
  if (!diagnose::DiagnoseBench(fit.model, {log1, log2}, bo, &dj, &err)) {
    ADD_FAILURE() << err;
    return o;
  }
  if (dj.resolutions.empty()) {
    o.summary += " no joint verdict";
    return o;
  }
  const diagnose::BenchResolution& r = dj.resolutions[0];
  o.summary += " verdict " + r.verdict + " (" + r.text + ")";
  bool history_finding = false, history_ambiguous = false, shape_negative = false;
  for (const auto& c : dj.components)
    for (const auto& f : c.findings) {
      o.summary += " " + c.component + ":" + f.hypothesis.id + (f.ambiguous ? "(ambiguous)" : "");
      if (c.component == "Fx" && f.hypothesis.family == diagnose::Family::kOrder &&
          std::find(f.variables.begin(), f.variables.end(), "theta1") != f.variables.end()) {
        history_finding = true;
        history_ambiguous |= f.ambiguous;
      }
      if (c.component == "Fx_upper" && f.hypothesis.family == diagnose::Family::kHigherOrder &&
          std::find(f.variables.begin(), f.variables.end(), "theta1") != f.variables.end())
        shape_negative |= f.coef < 0 && !f.ambiguous;
    }
  if (effect == HiddenEffect::kBacklashTheta1) {
    o.named = r.verdict == "backlash" && history_finding;
    o.sign = r.backlash_deg > 0;
    o.size_ok = std::abs(r.backlash_deg - info.amplitude) <= 3 * r.backlash_se;
    o.not_ambiguous = !history_ambiguous;
    o.realized = r.history_se;
  } else {
    o.named = r.verdict == "shape" && !history_finding;
    o.sign = shape_negative;
    o.size_ok = true;  // the stall's size is the split's finding, checked by its sign here
    o.not_ambiguous = shape_negative;
    o.realized = r.shape_se;
  }
  o.separation_met = o.realized >= diagnose::kMinBenchSeparationSe;
  return o;
}

void Measure(HiddenEffect effect, uint64_t base) {
  const int seeds = Seeds();
  int ambiguous = 0, ok = 0;
  for (int s = 1; s <= seeds; ++s) {
    const Outcome o = RunLoop(effect, base + s);
    ambiguous += o.ambiguous;
    ok += o.ok();
    std::printf("    %s seed %d: ambiguous %d designed %d named %d sign %d size %d not-ambiguous %d met %d "
                "(predicted %.2f SE, realized %.2f SE)%s\n",
                HiddenEffectName(effect), static_cast<int>(base + s), o.ambiguous, o.designed, o.named, o.sign, o.size_ok,
                o.not_ambiguous, o.separation_met, o.predicted, o.realized, o.ok() ? "" : o.summary.c_str());
  }
  std::printf("[rates] %s on a one-sided plan: ambiguous %d/%d, settled by the designed plan %d/%d\n",
              HiddenEffectName(effect), ambiguous, seeds, ok, seeds);
  EXPECT_EQ(ambiguous, seeds);
  // Issue 22: at least 9 of 10 seeds (one seed in CI: it must pass).
  EXPECT_GE(ok * 10, seeds * 9);
}

TEST(BenchExperiment, BacklashHiddenInAOneSidedPlanIsNamedByTheDesignedPlan) { Measure(HiddenEffect::kBacklashTheta1, 22000); }

TEST(BenchExperiment, StallHiddenInAOneSidedPlanIsNamedByTheDesignedPlan) { Measure(HiddenEffect::kStall, 22100); }

// One log: the joint path is the single-log diagnosis exactly (same findings, same numbers).
TEST(BenchExperiment, OneLogInTheJointPathIsTheSingleLogDiagnosis) {
  EffectLogOptions lo;
  lo.effect = HiddenEffect::kBacklashTheta1;
  lo.seed = 22200;
  lo.shipped_plan = true;
  const CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), lo, nullptr);
  IdentifyResult fit;
  std::string err;
  ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
  const diagnose::BenchOptions bo;
  diagnose::BenchDiagnosis a, b;
  ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, log, bo, &a, &err)) << err;
  ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, std::vector<CsvTable>{log}, bo, &b, &err)) << err;
  EXPECT_EQ(diagnose::FindingsJson(a, bo).dump(), diagnose::FindingsJson(b, bo).dump());
  EXPECT_TRUE(b.resolutions.empty());
}

// The history features start again at each log's first row: a log joined to itself has the
// same direction column in both halves.
TEST(BenchExperiment, DirectionOfApproachStartsAgainAtEachLog) {
  EffectLogOptions lo;
  lo.effect = HiddenEffect::kNone;
  lo.seed = 22300;
  lo.approach_both = true;
  const CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), lo, nullptr);
  IdentifyResult fit;
  std::string err;
  ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
  diagnose::BenchOptions bo;
  bo.only = {"Fx"};
  diagnose::BenchDiagnosis d;
  ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, {log, log}, bo, &d, &err)) << err;
  ASSERT_EQ(d.components.size(), 1u);
  const diagnose::Problem& p = d.components[0].problem;
  ASSERT_EQ(p.segment_starts.size(), 1u);
  const int n = p.segment_starts[0], c = p.index_of_name("dir_theta1");
  ASSERT_GE(c, 0);
  ASSERT_EQ(p.x.rows(), 2 * n);
  EXPECT_EQ(p.x(0, c), 0.0);
  EXPECT_EQ(p.x(n, c), 0.0);  // not the direction from the first log's last row
  for (int r = 0; r < n; ++r) EXPECT_EQ(p.x(r, c), p.x(n + r, c)) << r;
}


// The files a user gets on the shipped example: diagnose --experiment writes the plan (in plan's
// format, read back by the parser record uses) and the JSON's "experiment_design" with the
// alternatives' predictions on every plan row; report --findings shows them.
TEST(BenchExperiment, TheShippedLogsPlanAndItsReport) {
  TempDir dir;
  const std::string src = FLOAT_SOURCE_DIR;
  RunResult r = RunTool("float-ident", "diagnose " + src + "/data/model.json " + src + "/data/bench_log.csv --experiment " +
                                          dir.file("plan.csv") + " --json " + dir.file("f.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  ASSERT_TRUE(FileExists(dir.file("plan.csv"))) << r.out;
  Plan plan;
  std::string err;
  ASSERT_TRUE(ParsePlanCsv(ReadFile(dir.file("plan.csv")), dir.file("plan.csv"), &plan, &err)) << err;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir.file("f.json")));
  const nlohmann::json& e = j["experiment_design"];
  ASSERT_TRUE(e["designed"].get<bool>()) << e.dump(1);
  EXPECT_EQ(e["rows"].get<size_t>(), plan.points.size());
  EXPECT_EQ(e["predictions"]["x"].size(), plan.points.size());
  EXPECT_GE(e["predicted_separation_se"].get<double>(), diagnose::kMinBenchSeparationSe);
  r = RunTool("float-ident", "report " + src + "/data/model.json " + src + "/data/bench_log.csv --findings " + dir.file("f.json") +
                                 " -o " + dir.file("r.html"));
  ASSERT_EQ(r.status, 0) << r.out;
  const std::string html = ReadFile(dir.file("r.html"));
  EXPECT_NE(html.find("The experiment that separates the alternatives"), std::string::npos);
  EXPECT_NE(html.find("The alternatives' predictions on the plan"), std::string::npos);
}

}  // namespace
}  // namespace flt::test
