// float-ident import bitcraze: Bitcraze's Crazyflie thrust stand (four motors at one PWM, thrust
// in grams-force, no time column) into the bench log of one rotor (DESIGN.md, COORDINATION.md
// "Shared conventions"), and data/crazyflie/model.json rebuilt by the project's own commands.
#include <gtest/gtest.h>

#include <cmath>

#include "ident/diagnose/roles.h"
#include "ident/import/stand_import.h"
#include "ident/io/bench_log.h"
#include "runtime/model/model_file.h"
#include "tests/test_util.h"

namespace flt {
namespace {

const char* kHeader = "weight[g],pwm,vbat[V],rpm1,rpm2,rpm3,rpm4,v[V],i[A],p[W]\n";

std::string AllComments(const ImportResult& r) {
  std::string all;
  for (const auto& c : r.comments) all += c + "\n";
  return all;
}

TEST(ImportBitcraze, OneRotorsThrustFromTheStandsFourAndPwmAsAFraction) {
  const std::string text = std::string(kHeader) +
                           "-1.0,0,3.9,0,0,0,0,3.845,0.234,0.836\n"
                           "28.0,45000,3.4,18399,18399,18467,18045,3.47,2.231,7.706\n"
                           "50.0,65535,2.97,23000,23000,23000,23000,3.10,3.9,12.1\n";
  ImportResult r;
  std::string err;
  ASSERT_TRUE(ImportStandExport(text, "cf.csv", {}, &r, &err)) << err;
  EXPECT_EQ(r.format, "bitcraze");
  EXPECT_EQ(r.log.names, (std::vector<std::string>{"eta1", "Fz", "vbat", "rpm1", "rpm2", "rpm3", "rpm4",
                                                   "deck_voltage_v", "deck_current_a", "deck_power_w"}));
  // The stand weighs four rotors: one rotor's thrust is a quarter of it, gf -> N exactly.
  EXPECT_DOUBLE_EQ(r.log.col("Fz")[1], 28.0 * 9.80665e-3 / 4);
  EXPECT_DOUBLE_EQ(r.log.col("Fz")[0], -1.0 * 9.80665e-3 / 4);
  // The 16-bit PWM as a fraction: 65535 is full throttle.
  EXPECT_DOUBLE_EQ(r.log.col("eta1")[1], 45000.0 / 65535);
  EXPECT_DOUBLE_EQ(r.log.col("eta1")[2], 1.0);
  EXPECT_EQ(r.log.col("vbat")[2], 2.97);  // auxiliaries travel unchanged
  EXPECT_FALSE(r.log.has("t"));           // the stand logs no time; nothing is invented
  const std::string all = AllComments(r);
  EXPECT_NE(all.find("Fz is ONE rotor's thrust"), std::string::npos) << all;
  EXPECT_NE(all.find("/ 4"), std::string::npos) << all;
  EXPECT_NE(all.find("pwm / 65535"), std::string::npos) << all;
  EXPECT_NE(all.find("no time column"), std::string::npos) << all;
  EXPECT_NE(all.find("deck_voltage_v: the system-id deck's measurement"), std::string::npos) << all;

  // Roles, read back from the written text as `diagnose` reads them.
  const std::string csv = FormatCsv(r.log, r.comments);
  CsvTable back;
  ASSERT_TRUE(ParseBenchLog(csv, "out.csv", &back, &err)) << err;
  diagnose::ChannelRoles roles;
  ASSERT_TRUE(diagnose::ParseRoleComments(csv, "out.csv", &roles, &err)) << err;
  EXPECT_EQ(roles.of("vbat"), diagnose::Role::kCondition);
  EXPECT_EQ(roles.of("deck_voltage_v"), diagnose::Role::kCondition);
  for (const char* c : {"rpm1", "rpm2", "rpm3", "rpm4", "deck_current_a", "deck_power_w"})
    EXPECT_EQ(roles.of(c), diagnose::Role::kResponse) << c;
  ASSERT_EQ(roles.runtime_name.size(), 1u);  // one supply voltage is the runtime's: the vehicle's own
  EXPECT_EQ(roles.runtime_name.at("vbat"), "vbat");
}

TEST(ImportBitcraze, ScaledMappingTermsAndTheirErrors) {
  const std::string text = "x (gf),y,cmd\n10,2,0.5\n20,4,0.25\n";
  ImportOptions o;
  o.maps = {"cmd=eta1", "x*2 - x / 4=Fz"};
  ImportResult r;
  std::string err;
  ASSERT_TRUE(ImportStandExport(text, "s.csv", o, &r, &err)) << err;
  EXPECT_EQ(r.format, "generic");
  // The factor applies after the unit's conversion (gf -> N).
  EXPECT_DOUBLE_EQ(r.log.col("Fz")[1], 20 * 9.80665e-3 * 2 - 20 * 9.80665e-3 / 4);
  EXPECT_NE(AllComments(r).find("/ 4"), std::string::npos) << AllComments(r);
  // A factor that is not a positive number is not a factor: the term names no column.
  for (const char* bad : {"x/0=Fz", "x*-1=Fz", "x/abc=Fz"}) {
    o.maps = {"cmd=eta1", bad};
    EXPECT_FALSE(ImportStandExport(text, "s.csv", o, &r, &err)) << bad;
    EXPECT_NE(err.find("no column matches"), std::string::npos) << bad << ": " << err;
  }
}

// The committed data/crazyflie/model.json is what `import bitcraze` + `fit` make of the shared
// stand file, and what they make is a physically sensible rotor.
struct Fitted {
  ModelFile model;
  Polynomial fz;
  double eval(double eta) const {
    double x[kMaxVars] = {};
    x[kEta1] = eta;
    return fz.Eval(x);
  }
};

void ImportAndFit(const std::string& file, const test::TempDir& d, const std::string& tag, Fitted* out) {
  auto r = test::RunTool("float-ident", "import bitcraze '" + file + "' -o " + d.file(tag + ".csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = test::RunTool("float-ident", "fit " + d.file(tag + ".csv") + " -o " + d.file(tag + ".json") +
                                       " --z-upper 0 --z-lower 0");
  ASSERT_EQ(r.status, 0) << r.out;
  std::string err;
  ASSERT_TRUE(LoadModelFile(d.file(tag + ".json"), &out->model, &err)) << err;
  ASSERT_TRUE(out->model.components.count("Fz"));
  ASSERT_TRUE(BuildPolynomial(out->model.components.at("Fz"), out->model, &out->fz, &err)) << err;
}

TEST(ImportBitcraze, TheCommittedCrazyflieModelIsTheStandsFitAndFlies) {
  const std::string shared = test::SharedDir();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no Bitcraze stand data to import";
  const std::string dir = shared + "/realdata/crazyflie-bitcraze-stand/";
  test::TempDir d;
  Fitted prop, stock2, committed;
  ImportAndFit(dir + "cf2.1-stock-prop.csv", d, "prop", &prop);
  ImportAndFit(dir + "cf21_stock2.csv", d, "stock2", &stock2);
  std::string err;
  ASSERT_TRUE(LoadModelFile(std::string(FLOAT_SOURCE_DIR) + "/data/crazyflie/model.json", &committed.model, &err))
      << err;
  ASSERT_TRUE(BuildPolynomial(committed.model.components.at("Fz"), committed.model, &committed.fz, &err)) << err;
  // Rebuilt, not edited: same terms and coefficients (the fit is deterministic).
  const auto& a = committed.model.components.at("Fz").terms;
  const auto& b = prop.model.components.at("Fz").terms;
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a[i].monomial == b[i].monomial);
    EXPECT_NEAR(a[i].coef, b[i].coef, 1e-9 * (1 + std::abs(b[i].coef)));
  }
  EXPECT_NE(committed.model.provenance.value("data_origin", "").find("cf2.1-stock-prop.csv"), std::string::npos);
  EXPECT_NE(committed.model.provenance.value("command", "").find("float-ident fit"), std::string::npos);

  // Physics of a propeller on a brushed motor: rotor speed rises about linearly with the PWM
  // above the deadband and thrust ~ speed^2, so the thrust is convex and rising in the flight
  // range (a quadratic's second coefficient positive).
  const double g = 9.80665, hover = 0.027 * g / 4;  // the 27 g Crazyflie 2.1 on four rotors
  for (double e = 0.3; e <= 1.0; e += 0.05) {
    EXPECT_GT(prop.eval(e + 0.05), prop.eval(e)) << e;
    EXPECT_GT(prop.eval(e + 0.05) - prop.eval(e), prop.eval(e) - prop.eval(e - 0.05)) << e;
  }
  // It hovers below full throttle with a margin to manoeuvre: Bitcraze quote a thrust-to-weight
  // ratio of about 1.9 for the stock 2.1; the flight controller needs at least 1.5.
  EXPECT_GT(prop.eval(1.0) / hover, 1.5);
  double eta_hover = 0;
  for (double e = 0; e <= 1; e += 1e-4)
    if (prop.eval(e) < hover) eta_hover = e;
  std::printf("Crazyflie thrust map: hover (%.1f mN per rotor) at eta %.3f (PWM %.0f); full throttle %.1f mN "
              "(thrust/weight %.2f)\n",
              hover * 1e3, eta_hover, eta_hover * 65535, prop.eval(1.0) * 1e3, prop.eval(1.0) / hover);
  EXPECT_GT(eta_hover, 0.3);
  EXPECT_LT(eta_hover, 1 / std::sqrt(1.5));  // thrust ~ eta^2 at best: T/W >= 1.5 puts hover below 0.82

  // Two sessions on the stand agree where the vehicle flies. They differ in the battery state:
  // a brushed motor's speed ~ duty * V, thrust ~ speed^2, so the thrust at one PWM differs by
  // about 2 dV/V between them. dV: the two sessions' mean vbat around hover.
  auto mean_vbat_near = [&](const std::string& tag) {
    CsvTable t;
    std::string e;
    EXPECT_TRUE(ParseBenchLog(test::ReadFile(d.file(tag + ".csv")), tag, &t, &e)) << e;
    double s = 0;
    int n = 0;
    for (size_t i = 0; i < t.rows(); ++i)
      if (std::abs(t.col("eta1")[i] - eta_hover) < 0.05) s += t.col("vbat")[i], ++n;
    return s / std::max(n, 1);
  };
  const double v1 = mean_vbat_near("prop"), v2 = mean_vbat_near("stock2");
  // Plus one RMS residual of the fits (the load cell's lag on the ramps dominates it).
  const double tol = 2 * std::abs(v1 - v2) / std::min(v1, v2) +
                     std::max(prop.model.components.at("Fz").rmse, stock2.model.components.at("Fz").rmse) / hover;
  const double rel = std::abs(prop.eval(eta_hover) - stock2.eval(eta_hover)) / hover;
  std::printf("sessions at hover: vbat %.3f V vs %.3f V, thrust differs by %.2f %% (bound %.2f %%)\n", v1, v2,
              100 * rel, 100 * tol);
  EXPECT_LT(rel, tol);
}

}  // namespace
}  // namespace flt
