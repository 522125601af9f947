// The recorder's raw file end to end, as a user runs it: plan -> record (simulated bench)
// -> steady -> fit, for both rigs. steady must split at the recorder's steps (equal
// consecutive setpoints included), use its settling rows (a short --settle that the fixed
// 0.5 s default would reject), keep the rig's channels and carry the rig line, so that fit
// takes the vertical rig's Fz/Tz rows and the lateral rig's Fx pairs. The progress written to
// a captured log has no carriage return.
#include <gtest/gtest.h>

#include "runtime/model/model_file.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using test::RunTool;
using test::TempDir;

void RecordSteadyFit(const std::string& rig, const std::string& plan_args, const std::vector<std::string>& components) {
  TempDir d;
  const std::string plan = d.file("plan.csv"), raw = d.file("raw.csv"), steady = d.file("steady.csv");
  auto r = RunTool("float-ident", "plan --rig " + rig + " " + plan_args + " -o " + plan);
  ASSERT_EQ(r.status, 0) << r.out;
  // 2 kHz: 0.15 s settles the simulated bench (tau 30 ms) to well below its noise; 0.05 s
  // gives 100 samples per setpoint.
  r = RunTool("float-ident", "record --plan " + plan + " --sensor sim --actuators sim --sim-rate 2000 --settle 0.15 --record 0.05 -o " + raw);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(r.out.find('\r'), std::string::npos) << "carriage returns in a captured log";
  const std::string raw_text = test::ReadFile(raw);
  EXPECT_NE(raw_text.find("# rig: " + rig), std::string::npos);
  // Steps in the plan (the data rows of the plan file).
  const std::string plan_text = test::ReadFile(plan);
  int steps = -1;  // the header
  for (size_t p = 0; p < plan_text.size(); p = plan_text.find('\n', p) + 1) {
    if (plan_text[p] != '#' && plan_text[p] != '\n') ++steps;
    if (plan_text.find('\n', p) == std::string::npos) break;
  }
  r = RunTool("float-ident", "steady " + raw + " -o " + steady);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find(std::to_string(steps) + " setpoints: " + std::to_string(steps) + " kept, 0 dropped"), std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
  EXPECT_NE(test::ReadFile(steady).find("# rig: " + rig), std::string::npos);
  r = RunTool("float-ident", "fit " + steady + " -o " + d.file("m.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  ModelFile m;
  std::string err;
  ASSERT_TRUE(LoadModelFile(d.file("m.json"), &m, &err)) << err;
  for (const auto& c : components) {
    ASSERT_TRUE(m.components.count(c)) << c << "\n" << r.out;
    EXPECT_GT(m.components.at(c).r2, 0.9) << c;
  }
  EXPECT_EQ(m.components.size(), components.size()) << r.out;
}

TEST(CliRecordSteadyFit, VerticalRig) { RecordSteadyFit("vertical", "--budget 30", {"Fz", "Tz"}); }

TEST(CliRecordSteadyFit, LateralRig) { RecordSteadyFit("lateral", "--budget 12", {"Fx_upper", "Fx_lower"}); }

}  // namespace
}  // namespace flt
