// The plant variants of the paper's own flights (docs/simulator.md, docs/validation.md):
// data/plant-suckdown.json, data/plant-payload-downwash.json, data/plant-pitch-inflow.json each
// fly their scenario (the short variant, as the other simulator tests) and give the paper's
// sign where the nominal plant does not; and the plant file key the payload variant needs
// ("payload_mount") parses with file:line:column errors and moves the flight the way its
// physics says.
#include <gtest/gtest.h>

#include <cmath>

#include "ident/identify.h"
#include "ident/io/bench_log.h"
#include "sim/bench/bench_simulator.h"
#include "sim/plant/plant_file.h"
#include "tests/sim_test_model.h"
#include "tests/test_util.h"

namespace flt::sim {
namespace {

const std::string kDir = FLOAT_SOURCE_DIR;

PlantFile Variant(const std::string& name) {
  PlantFile f;
  std::string err;
  EXPECT_TRUE(LoadPlantFile(kDir + "/data/" + name, &f, &err)) << err;
  EXPECT_FALSE(f.comment.empty()) << name << ": a variant says where it comes from";
  return f;
}

std::string ErrorOf(const std::string& text) {
  PlantFile f;
  std::string err;
  EXPECT_FALSE(ParsePlantFile(text, "p.json", &f, &err)) << text;
  return err;
}

class PlantVariants : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string err;
    ASSERT_TRUE(test::LoadSimTestInputs(&model_, &params_, &err)) << err;
  }
  FlightResult Fly(const std::string& scenario, const std::string& controller, const std::optional<PlantParams>& plant,
                   const ModelFile* model = nullptr, double pitch_deg = 12.0) {
    std::string err;
    ScenarioOptions so;
    so.short_run = true;
    so.pitch_deg = pitch_deg;
    Scenario sc;
    EXPECT_TRUE(MakeScenario(scenario, so, &sc, &err)) << err;
    ControllerKind kind;
    EXPECT_TRUE(ParseControllerKind(controller, &kind, &err)) << err;
    FlightOptions fo;
    fo.plant = plant;
    FlightResult r;
    EXPECT_TRUE(RunFlight(sc, kind, params_, model ? *model : model_, fo, &r, &err)) << err;
    return r;
  }
  ModelFile model_;
  VehicleParams params_;
};

TEST(PayloadMountKey, ParsesWritesBackAndNamesLineAndColumn) {
  const std::string head = "{\n  \"format\": \"float-plant\",\n  \"version\": 1,\n";
  PlantFile f;
  std::string err;
  ASSERT_TRUE(ParsePlantFile(head + "  \"payload_mount\": {\"offset_m\": [0.1, 0, -0.2], \"download_per_thrust\": 0.03}\n}",
                             "p.json", &f, &err))
      << err;
  EXPECT_TRUE(f.params.payload_mount.has_offset);
  EXPECT_EQ(f.params.payload_mount.offset_body, Vec3(0.1, 0, -0.2));
  EXPECT_EQ(f.params.payload_mount.download_per_thrust, 0.03);
  PlantFile g;
  ASSERT_TRUE(ParsePlantFile(PlantFileJson(f), "w.json", &g, &err)) << err;
  EXPECT_EQ(PlantFileJson(g), PlantFileJson(f));
  // Left out, the key is the nominal plant, and the writer leaves it out (diagnose-flight's files
  // stay as they were).
  EXPECT_EQ(PlantFileJson(PlantFile{}).find("payload_mount"), std::string::npos);
  ASSERT_TRUE(ParsePlantFile(head + "  \"payload_mount\": {\"download_per_thrust\": 0.02}\n}", "p.json", &f, &err)) << err;
  EXPECT_FALSE(f.params.payload_mount.has_offset);  // the scenario's point stays

  const std::string short_offset = head + "  \"payload_mount\": {\"offset_m\": [0.1, 0]}\n}";
  EXPECT_EQ(ErrorOf(short_offset).rfind("p.json:4:33: payload_mount.offset_m: must be an array of 3 numbers", 0), 0u)
      << ErrorOf(short_offset);
  const std::string negative = head + "  \"payload_mount\": {\"download_per_thrust\": -0.1}\n}";
  EXPECT_EQ(ErrorOf(negative).rfind("p.json:4:44: payload_mount.download_per_thrust: -0.1 is outside [0, 1]", 0), 0u)
      << ErrorOf(negative);
  const std::string unknown = head + "  \"payload_mount\": {\"mass_kg\": 0.2}\n}";
  EXPECT_EQ(ErrorOf(unknown).rfind("p.json:4:21: unknown key 'payload_mount.mass_kg'", 0), 0u) << ErrorOf(unknown);
  const std::string far = head + "  \"payload_mount\": {\"offset_m\": [0.1, 0, -0.7]}\n}";
  EXPECT_NE(ErrorOf(far).find("payload_mount.offset_m[2]: -0.7 is outside [-0.5, 0.5]"), std::string::npos) << ErrorOf(far);
}

// Without L1 (NLCA) the position loop a_d = kv (kp e_p - v) holds a constant extra force F with
// a steady sag F / (m kp kv); the download adds F = k T, T ~ the total weight / (1 - k). (100 g:
// with 200 g and this download NLCA leaves the scenario's safety box.)
TEST_F(PlantVariants, DownloadSagsByKTimesThrustOverTheLoopStiffness) {
  PlantParams p;
  const FlightResult a = Fly("payload-100g", "nlca", p);
  p.payload_mount.download_per_thrust = 0.04;
  const FlightResult b = Fly("payload-100g", "nlca", p);
  ASSERT_TRUE(a.success && b.success);
  auto late_z = [](const FlightResult& r) {  // mean z over the last 2 s (settled; noise averages out)
    const auto& t = r.log.col("t");
    const auto& z = r.log.col("z");
    double s = 0;
    int n = 0;
    for (size_t i = 0; i < t.size(); ++i)
      if (t[i] > t.back() - 2.0) {
        s += z[i];
        ++n;
      }
    return s / n;
  };
  const double m = params_.mass_kg + 0.1, g = params_.gravity;
  const double kpkv = params_.gains.kp.z() * params_.gains.kv.z();
  const double predicted = 0.04 * m * g / (1 - 0.04) / (m * kpkv);
  const double sag = late_z(a) - late_z(b);
  // 20%: the nonlinear model's Fz error (RMSE ~0.09 N, ~5 mm here) and the battery's sag under
  // the extra load.
  EXPECT_NEAR(sag, predicted, 0.2 * predicted) << "predicted " << predicted * 1000 << " mm";
}

// An off-axis payload is a torque m g d: the attitude error of a controller without L1 grows with
// the lever (0.12 m against the scenario's 18 mm: x6.7; at least x3 in the RMSE).
TEST_F(PlantVariants, MountOffsetIsATorque) {
  PlantParams p;
  const FlightResult a = Fly("payload-100g", "nlca", p);
  p.payload_mount.has_offset = true;
  p.payload_mount.offset_body = Vec3(0.12, 0, -0.15);
  const FlightResult b = Fly("payload-100g", "nlca", p);
  EXPECT_GT(b.metrics.at("att_rmse_deg"), 3 * a.metrics.at("att_rmse_deg"));
}

// Table II, 200 g: LCA and NLCA fail, L1-LCA and the proposed controller hold, and the proposed
// one sags less than L1-LCA (122 against 34.7 mm); 100 g: all four hold. The nominal plant: all
// four hold at 200 g and the proposed controller sags more than L1-LCA.
TEST_F(PlantVariants, PayloadDownwashGivesTableTwosSign) {
  const PlantParams v = Variant("plant-payload-downwash.json").params;
  std::map<std::string, FlightResult> r;
  for (const char* c : {"lca", "l1-lca", "nlca", "proposed"}) r[c] = Fly("payload-200g", c, v);
  EXPECT_FALSE(r["lca"].success);
  EXPECT_FALSE(r["nlca"].success);
  ASSERT_TRUE(r["l1-lca"].success) << r["l1-lca"].failure;
  ASSERT_TRUE(r["proposed"].success) << r["proposed"].failure;
  const double l1lca = r["l1-lca"].metrics.at("max_abs_ez_mm"), prop = r["proposed"].metrics.at("max_abs_ez_mm");
  // Over seeds 1-5 L1-LCA spreads 38-44 mm (sensor noise on its slower recovery), proposed
  // 32.7-32.9: a 10% margin is outside that spread.
  EXPECT_LT(prop, 0.9 * l1lca);
  EXPECT_GT(prop, 34.7 / 3);  // the paper's order of magnitude
  EXPECT_LT(prop, 34.7 * 3);
  for (const char* c : {"lca", "l1-lca", "nlca", "proposed"}) {
    const FlightResult light = Fly("payload-100g", c, v);
    EXPECT_TRUE(light.success) << c << ": " << light.failure;
  }
  // What the variant changes: on the nominal plant the controllers without L1 hold 200 g.
  EXPECT_TRUE(Fly("payload-200g", "lca", PlantParams{}).success);
  EXPECT_TRUE(Fly("payload-200g", "nlca", PlantParams{}).success);
}

// Table I, +-20 deg: every controller holds position, pos RMSE LCA > NLCA > proposed (180, 65,
// 11 mm). The allocators use the model identified on the variant's own bench (as the paper's
// are on its vehicle). The nominal plant cannot: it lacks the lateral force at 20 deg.
TEST_F(PlantVariants, PitchInflowHoldsTwentyDegrees) {
  const PlantParams v = Variant("plant-pitch-inflow.json").params;
  const CsvTable bench = SimulateSteadyBench(FloatAero(BuiltinAeroParams(v)), BenchOptions{});
  IdentifyResult id;
  std::string err;
  ASSERT_TRUE(Identify(bench, "", IdentifyOptions{}, &id, &err)) << err;
  std::map<std::string, FlightResult> r;
  for (const char* c : {"lca", "nlca", "proposed"}) {
    r[c] = Fly("pitch-transition", c, v, &id.model, 20.0);
    ASSERT_TRUE(r[c].success) << c << ": " << r[c].failure;
  }
  // Margins: LCA 47 mm, NLCA 11, proposed 2.4 over seeds 1-3 (each within 0.5 mm).
  EXPECT_GT(r["lca"].metrics.at("pos_rmse_mm"), 2 * r["nlca"].metrics.at("pos_rmse_mm"));
  EXPECT_GT(r["nlca"].metrics.at("pos_rmse_mm"), 2 * r["proposed"].metrics.at("pos_rmse_mm"));
  EXPECT_FALSE(Fly("pitch-transition", "proposed", PlantParams{}, nullptr, 20.0).success);
}

// Sec. VII-C: over the table the paper's vehicle sinks (NLCA steady e_z -23 mm); the nominal
// plant's classical ground effect lifts it.
TEST_F(PlantVariants, SuckdownSinksOverTheTable) {
  const FlightResult nominal = Fly("table-overflight", "nlca", PlantParams{});
  const FlightResult sinks = Fly("table-overflight", "nlca", Variant("plant-suckdown.json").params);
  ASSERT_TRUE(nominal.success && sinks.success);
  EXPECT_GT(nominal.metrics.at("steady_ez_mm"), 5.0);
  EXPECT_LT(sinks.metrics.at("steady_ez_mm"), -23.0 / 3);
  EXPECT_GT(sinks.metrics.at("steady_ez_mm"), -23.0 * 3);
}

// float-ident simulate-bench --plant: the bench of the variant's vehicle. surface_gain scales the
// surfaces' lift only, so the vertical rig (Fz) is the nominal one to the bit (same seed, same
// noise), and the lateral rig's force grows (upper x1.8, lower x1: between x1.2 and x1.8 overall).
TEST(SimulateBenchPlant, MeasuresTheVariantsVehicle) {
  if (!test::FileExists(std::string(FLOAT_BIN_DIR) + "/float-ident")) GTEST_SKIP() << "float-ident is not built";
  test::TempDir dir;
  const std::string small = " --vertical 30 --lateral 4 -o ";
  auto r = test::RunTool("float-ident", "simulate-bench" + small + dir.file("nominal.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = test::RunTool("float-ident", "simulate-bench --plant " + kDir + "/data/plant-pitch-inflow.json" + small + dir.file("inflow.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  CsvTable a, b;
  std::string err;
  ASSERT_TRUE(ReadBenchLog(dir.file("nominal.csv"), &a, &err)) << err;
  ASSERT_TRUE(ReadBenchLog(dir.file("inflow.csv"), &b, &err)) << err;
  ASSERT_EQ(a.rows(), b.rows());
  double fx_a = 0, fx_b = 0;
  for (size_t i = 0; i < a.rows(); ++i) {
    const double za = a.col("Fz")[i], zb = b.col("Fz")[i];
    if (!std::isnan(za)) {
      EXPECT_EQ(za, zb) << "row " << i;
    }
    if (!std::isnan(a.col("Fx")[i])) {
      fx_a += std::abs(a.col("Fx")[i]);
      fx_b += std::abs(b.col("Fx")[i]);
    }
  }
  EXPECT_GT(fx_b, 1.2 * fx_a);
  EXPECT_LT(fx_b, 1.8 * fx_a);
  // A plant whose aerodynamics are a model file has no bench to simulate.
  test::WriteFile(dir.file("m.json"), test::ReadFile(kDir + "/data/model.json"));
  test::WriteFile(dir.file("p.json"), R"({"format": "float-plant", "version": 1, "aero": {"source": "model", "file": "m.json"}})");
  r = test::RunTool("float-ident", "simulate-bench --plant " + dir.file("p.json") + small + dir.file("x.csv"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("built-in truth only"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(dir.file("x.csv")));
}

}  // namespace
}  // namespace flt::sim
