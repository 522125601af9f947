// Channel roles (ident/diagnose/roles.h, DESIGN.md "Channel roles"): parsing with positions,
// the command line's override, and the engine's rules: a response is never named as a cause,
// it is reported as the mechanism; an undeclared channel is tested from the data.
#include <gtest/gtest.h>

#include "ident/diagnose/bench_adapter.h"
#include "ident/diagnose/roles.h"
#include "tests/diagnose_cases.h"

namespace flt::test {
namespace {

using diagnose::ChannelRoles;
using diagnose::Role;

TEST(DiagnoseRoles, ParsesHeaderCommentsAndOptions) {
  ChannelRoles r;
  std::string err;
  const std::string text =
      "# imported\n# roles: vbat=condition, current_a=response\n#roles:rpm=response\n# runtime: voltage_v=vbat\nt,eta1\n";
  ASSERT_TRUE(diagnose::ParseRoleComments(text, "log.csv", &r, &err)) << err;
  EXPECT_EQ(r.of("vbat"), Role::kCondition);
  EXPECT_EQ(r.of("current_a"), Role::kResponse);
  EXPECT_EQ(r.of("rpm"), Role::kResponse);
  EXPECT_EQ(r.of("temp"), Role::kUndeclared);
  EXPECT_EQ(r.runtime_name.at("voltage_v"), "vbat");
  // The command line wins over the log.
  ChannelRoles cli;
  ASSERT_TRUE(diagnose::ParseRoleOption("current_a=condition", &cli, &err)) << err;
  diagnose::MergeRoles(cli, &r);
  EXPECT_EQ(r.of("current_a"), Role::kCondition);
  // Errors name file:line:column.
  ChannelRoles bad;
  EXPECT_FALSE(diagnose::ParseRoleComments("t,eta1\n# roles: vbat=condition, rpm=outcome\n", "b.csv", &bad, &err));
  EXPECT_NE(err.find("b.csv:2:26:"), std::string::npos) << err;
  EXPECT_NE(err.find("condition or response"), std::string::npos) << err;
  EXPECT_FALSE(diagnose::ParseRoleComments("# roles: vbat\n", "c.csv", &bad, &err));
  EXPECT_NE(err.find("c.csv:1:10:"), std::string::npos) << err;
  EXPECT_FALSE(diagnose::ParseRoleOption("vbat", &bad, &err));
  EXPECT_FALSE(diagnose::ParseRuntimeNameOption("=vbat", &bad, &err));
  // What a writer formats is read back.
  const auto lines = diagnose::FormatRoleComments({{"t", Role::kCondition}, {"amps", Role::kResponse}}, {{"v", "vbat"}});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "roles: t=condition, amps=response");
  ChannelRoles back;
  ASSERT_TRUE(diagnose::ParseRoleCommentList(lines, "w", &back, &err)) << err;
  EXPECT_EQ(back.of("amps"), Role::kResponse);
  EXPECT_EQ(back.runtime_name.at("v"), "vbat");
}

// A supply-limited stand log and its fit.
struct StandCase {
  CsvTable log;
  IdentifyResult fit;
};
StandCase Stand(uint64_t seed, bool keep_roles) {
  EffectLogOptions o;
  o.effect = HiddenEffect::kSupplyLimited;
  o.size = 2.0;
  o.seed = seed;
  StandCase c;
  c.log = SimulateEffectBench(ModelTruth(TruthModel()), o, nullptr);
  if (!keep_roles) c.log.comments.clear();
  std::string err;
  EXPECT_TRUE(Identify(c.log, "test", IdentifyOptions{}, &c.fit, &err)) << err;
  return c;
}

TEST(DiagnoseRoles, AResponseIsTheMechanismNeverTheCause) {
  const StandCase c = Stand(11, true);
  diagnose::BenchOptions bo;
  bo.only = {"Fz"};
  diagnose::BenchDiagnosis d;
  std::string err;
  ASSERT_TRUE(diagnose::DiagnoseBench(c.fit.model, c.log, bo, &d, &err)) << err;
  ASSERT_EQ(d.components.size(), 1u);
  const auto& fz = d.components[0];
  ASSERT_FALSE(fz.findings.empty());
  for (const auto& f : fz.findings) EXPECT_FALSE(NamesResponse(f)) << f.hypothesis.id;
  const auto& f = fz.findings[0];
  EXPECT_NE(std::find(f.variables.begin(), f.variables.end(), "vbat"), f.variables.end()) << f.hypothesis.id;
  // The responses follow the thrust, which carries the voltage's effect: one is the mechanism.
  ASSERT_FALSE(f.mechanism.empty());
  EXPECT_NE(f.mechanism.find("which"), std::string::npos) << f.mechanism;
  EXPECT_NE(f.mechanism.find("the cause is vbat"), std::string::npos) << f.mechanism;
  // Every form of the vbat cause is reported with its held-out RMSE, the winner first.
  ASSERT_GE(f.forms.size(), 2u);
  EXPECT_EQ(f.forms[0].id, f.hypothesis.id);
  for (size_t k = 1; k < f.forms.size(); ++k) EXPECT_LE(f.forms[0].heldout_rmse, f.forms[k].heldout_rmse);
  // In flight: vbat is a channel the runtime reads.
  const auto j = diagnose::FindingsJson(d, bo);
  EXPECT_TRUE(j["findings"][0]["flight_usable"].get<bool>());
  // Declaring the responses conditions on the command line makes them candidates again (the
  // contract is the declaration, not a list of names in the engine).
  diagnose::BenchOptions as_conditions = bo;
  for (const char* r : {"current_a", "power_w", "speed_rpm", "efficiency_gf_w"}) as_conditions.roles.role[r] = diagnose::Role::kCondition;
  diagnose::BenchDiagnosis d2;
  ASSERT_TRUE(diagnose::DiagnoseBench(c.fit.model, c.log, as_conditions, &d2, &err)) << err;
  bool mechanism = false;
  for (const auto& g : d2.components[0].findings) mechanism |= !g.mechanism.empty();
  EXPECT_FALSE(mechanism);  // no response left to be a mechanism
}

TEST(DiagnoseRoles, UndeclaredChannelsAreTestedFromTheData) {
  const StandCase c = Stand(12, false);  // no "# roles:" line at all
  diagnose::BenchOptions bo;
  bo.only = {"Fz"};
  diagnose::BenchDiagnosis d;
  std::string err;
  ASSERT_TRUE(diagnose::DiagnoseBench(c.fit.model, c.log, bo, &d, &err)) << err;
  const auto& checks = d.components[0].role_checks;
  auto role_of = [&](const std::string& n) {
    for (const auto& k : checks)
      if (k.name == n) return k.role;
    return std::string("missing");
  };
  // Current, power and speed are functions of the commands and the measured thrust; the
  // supply set point and the room make vbat and temp vary on their own.
  for (const char* r : {"current_a", "power_w", "speed_rpm"}) EXPECT_EQ(role_of(r), "response") << r;
  EXPECT_EQ(role_of("vbat"), "condition");
  EXPECT_EQ(role_of("temp"), "condition");
  EXPECT_EQ(role_of("t"), "condition");
  for (const auto& k : checks) std::printf("[roles] %-16s %-10s -> %-9s %s\n", k.name.c_str(), k.declared.c_str(), k.role.c_str(), k.verdict.c_str());
  // The efficiency (thrust / (vbat * current)) also depends on vbat, a condition, so the commands
  // and the thrust leave ~7 % of its variance: the data test keeps it a condition, and only a
  // declaration makes it a response (the importer writes one). The three the test classifies
  // as responses are never named.
  for (const auto& f : d.components[0].findings)
    for (const auto& v : f.variables) EXPECT_TRUE(v != "current_a" && v != "power_w" && v != "speed_rpm") << f.hypothesis.id;
}

}  // namespace
}  // namespace flt::test
