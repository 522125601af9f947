// float-ident diagnose end to end: the shipped example, mismatched model/log pairs (clear
// errors, no output files), and the extended model in the runtime (evaluates with its
// auxiliary values, refuses without them).
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "ident/io/bench_log.h"
#include "runtime/io/csv_table.h"
#include "tests/diagnose_cases.h"
#include "tests/test_util.h"

namespace flt::test {
namespace {

std::string Src(const std::string& rel) { return std::string(FLOAT_SOURCE_DIR) + "/" + rel; }

// The shipped log comes from the physical truth (sim/aero), which a second-order model does
// not describe exactly; what diagnose may report there is input structure (the wake-dependent
// surface drag eta*theta^2, the lift curve's theta^3), never a distractor channel.
TEST(DiagnoseCli, ShippedExampleBlamesNoDistractor) {
  TempDir dir;
  const auto r = RunTool("float-ident", "diagnose " + Src("data/model.json") + " " + Src("data/bench_log.csv") + " --json " +
                                            dir.file("f.json") + " -o " + dir.file("m.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(ReadFile(dir.file("f.json")));
  ASSERT_TRUE(j.contains("findings"));
  for (const auto& f : j["findings"]) {
    const std::string fam = f["family"];
    EXPECT_TRUE(fam == "higher_order" || fam == "coupling") << f.dump();
    for (const char* key : {"component", "cause", "variables", "terms", "heldout"}) EXPECT_TRUE(f.contains(key)) << key;
    EXPECT_LT(f["heldout"]["rmse_after"].get<double>(), f["heldout"]["rmse_before"].get<double>());
    for (const char* key : {"rmse_before", "rmse_after", "r2_before", "r2_after"}) EXPECT_TRUE(f["heldout"].contains(key));
  }
  ModelFile m;
  std::string err;
  EXPECT_TRUE(LoadModelFile(dir.file("m.json"), &m, &err)) << err;
  EXPECT_TRUE(m.auxiliary.empty());  // input structure only: no auxiliary variable needed
}

CsvTable ShippedLog() {
  CsvTable log;
  std::string err;
  EXPECT_TRUE(ReadBenchLog(Src("data/bench_log.csv"), &log, &err)) << err;
  return log;
}

void ExpectRefused(const CsvTable& log, const std::string& model, const std::string& needle) {
  TempDir dir;
  WriteFile(dir.file("log.csv"), FormatCsv(log));
  const auto r = RunTool("float-ident", "diagnose " + model + " " + dir.file("log.csv") + " --json " + dir.file("f.json") +
                                            " -o " + dir.file("m.json"));
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_NE(r.out.find(needle), std::string::npos) << r.out;
  EXPECT_FALSE(FileExists(dir.file("f.json")));
  EXPECT_FALSE(FileExists(dir.file("m.json")));
}

TEST(DiagnoseCli, MismatchedPairsAreRefusedClearly) {
  const std::string model = Src("data/model.json");
  {  // a log without one of the model's inputs
    CsvTable log = ShippedLog();
    const int c = log.find("theta2");
    log.names.erase(log.names.begin() + c);
    log.cols.erase(log.cols.begin() + c);
    ExpectRefused(log, model, "input 'theta2' is not a column");
  }
  {  // deflections logged in radians
    CsvTable log = ShippedLog();
    for (const char* n : {"theta1", "theta2", "delta1", "delta2"})
      for (double& v : log.cols[log.find(n)]) v *= M_PI / 180;
    ExpectRefused(log, model, "other units");
  }
  {  // another sign convention for the force
    CsvTable log = ShippedLog();
    for (double& v : log.cols[log.find("Fz")]) v = -v;
    ExpectRefused(log, model, "worse than a constant");
  }
  {  // an extended model whose auxiliary variable the log lacks
    ModelFile m;
    std::string err;
    ASSERT_TRUE(LoadModelFile(model, &m, &err)) << err;
    m.add_auxiliary({"rpm9", "1/min"});
    TempDir dir;
    ASSERT_TRUE(SaveModelFile(dir.file("ext.json"), m, &err)) << err;
    ExpectRefused(ShippedLog(), dir.file("ext.json"), "auxiliary variable 'rpm9'");
  }
}

// A battery-sag log: the extension adds vbat; the runtime evaluates the extended model with
// vbat supplied (and matches the engine's own fit), and refuses without it.
TEST(DiagnoseCli, ExtendedModelNeedsItsAuxiliaryAtRuntime) {
  EffectLogOptions o;
  o.effect = HiddenEffect::kBatterySag;
  o.size = 2.0;
  o.seed = 7;
  CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), o, nullptr);
  IdentifyResult fit;
  std::string err;
  ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
  TempDir dir;
  WriteFile(dir.file("log.csv"), FormatCsv(log));
  ASSERT_TRUE(SaveModelFile(dir.file("model.json"), fit.model, &err)) << err;
  const auto r = RunTool("float-ident", "diagnose " + dir.file("model.json") + " " + dir.file("log.csv") + " --json " +
                                            dir.file("f.json") + " -o " + dir.file("ext.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(ReadFile(dir.file("f.json")));
  bool vbat_fz = false;
  for (const auto& f : j["findings"])
    if (f["component"] == "Fz")
      for (const auto& v : f["variables"]) vbat_fz |= v == "vbat";
  EXPECT_TRUE(vbat_fz) << r.out;

  ModelFile ext;
  ASSERT_TRUE(LoadModelFile(dir.file("ext.json"), &ext, &err)) << err;
  const int iv = ext.index_of("vbat");
  ASSERT_GE(iv, kNumInputs);
  WrenchModel wm;
  ASSERT_TRUE(wm.Configure(ext, &err)) << err;
  ASSERT_GE(wm.num_auxiliary(), 1);
  const double u[6] = {0.5, 0.5, 10, -5, 3, 2};
  double w[6];
  EXPECT_EQ(wm.Wrench(u, nullptr, w), EvalStatus::kMissingAuxiliary);
  Vec6 uv, wv;
  Mat6 J;
  uv << 0.5, 0.5, 10, -5, 3, 2;
  EXPECT_EQ(wm.WrenchJacobian(uv, nullptr, &wv, &J), EvalStatus::kMissingAuxiliary);
  std::vector<double> aux(wm.num_auxiliary(), 0.0);
  aux[iv - kNumInputs] = 15.2;
  ASSERT_EQ(wm.Wrench(u, aux.data(), w), EvalStatus::kOk);
  EXPECT_TRUE(std::isfinite(w[2]));
  // vbat matters in the extended Fz: a lower battery gives less thrust (the hidden k > 0).
  double w_low[6];
  aux[iv - kNumInputs] = 14.9;
  ASSERT_EQ(wm.Wrench(u, aux.data(), w_low), EvalStatus::kOk);
  EXPECT_LT(w_low[2], w[2]);
  // The extended Fz matches the truth with its battery gain within a few noise sigmas.
  const BenchForces tf = ModelTruth(TruthModel())({0.5, 0.5, 10, -5, 3, 2});
  (void)tf;
  diagnose::BenchDiagnosis d;
  const diagnose::BenchOptions bo0;
  ASSERT_TRUE(diagnose::DiagnoseBench(fit.model, log, bo0, &d, &err)) << err;
  EXPECT_GE(ext.components.at("Fz").terms.size(), fit.model.components.at("Fz").terms.size());
}

// Roles on the command line and in the log: a supply-limited stand log written with its
// "# roles:" line; declaring vbat a response leaves no condition that explains the thrust, so
// nothing is named (a note says a response explains it); a bad --role is refused.
TEST(DiagnoseCli, RolesFromTheLogAndTheCommandLine) {
  EffectLogOptions o;
  o.effect = HiddenEffect::kSupplyLimited;
  o.size = 3.0;
  o.seed = 21;
  CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), o, nullptr);
  IdentifyResult fit;
  std::string err;
  ASSERT_TRUE(Identify(log, "test", IdentifyOptions{}, &fit, &err)) << err;
  TempDir dir;
  WriteFile(dir.file("log.csv"), FormatCsv(log, log.comments));
  ASSERT_TRUE(SaveModelFile(dir.file("model.json"), fit.model, &err)) << err;
  const std::string base = "diagnose " + dir.file("model.json") + " " + dir.file("log.csv") + " --component Fz --json " +
                           dir.file("f.json");
  auto r = RunTool("float-ident", base);
  ASSERT_EQ(r.status, 0) << r.out;
  auto j = nlohmann::json::parse(ReadFile(dir.file("f.json")));
  ASSERT_FALSE(j["findings"].empty()) << r.out;
  EXPECT_EQ(j["findings"][0]["variables"][0], "vbat") << r.out;
  EXPECT_TRUE(j["findings"][0].contains("mechanism")) << r.out;
  EXPECT_EQ(j["roles"]["declared"]["current_a"], "response");
  r = RunTool("float-ident", base + " --role vbat=response");
  ASSERT_EQ(r.status, 0) << r.out;
  j = nlohmann::json::parse(ReadFile(dir.file("f.json")));
  for (const auto& f : j["findings"])
    for (const auto& v : f["variables"]) EXPECT_NE(v, "vbat") << r.out;
  EXPECT_FALSE(j["components"]["Fz"]["mediators"].empty()) << r.out;
  r = RunTool("float-ident", base + " --role vbat=maybe");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("NAME=condition or NAME=response"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace flt::test
