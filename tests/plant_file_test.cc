// The plant file (sim/plant/plant_file.h) and the truth plant keys it sets: the shipped
// data/plant.json is the nominal plant and flies byte for byte as without it; errors name
// file:line:column; every key changes the plant as its physics says.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/io/atomic_file.h"
#include "sim/plant/plant_file.h"
#include "tests/sim_test_model.h"

namespace flt::sim {
namespace {

const std::string kDir = FLOAT_SOURCE_DIR;

PlantFile Shipped() {
  PlantFile f;
  std::string err;
  EXPECT_TRUE(LoadPlantFile(kDir + "/data/plant.json", &f, &err)) << err;
  return f;
}

std::string ErrorOf(const std::string& text) {
  PlantFile f;
  std::string err;
  EXPECT_FALSE(ParsePlantFile(text, "p.json", &f, &err)) << text;
  return err;
}

TEST(PlantFile, ShippedFileIsTheNominalPlant) {
  PlantFile shipped = Shipped(), nominal;
  shipped.comment.clear();
  EXPECT_EQ(PlantFileJson(shipped), PlantFileJson(nominal));
}

TEST(PlantFile, WritesAndReadsBackEveryKey) {
  PlantFile f;
  PlantParams& p = f.params;
  p.body.mass = 2.1;
  p.cg_offset = Vec3(0.004, -0.003, 0.01);
  p.aero.rotor_gain = {0.93, 1.02};
  p.motor_tau_s = {0.05, 0.03};
  p.servo_tau_s = {0.02, 0.03, 0.04, 0.05};
  p.drag.quadratic = Vec3(0.1, 0.2, 0.3);
  p.drag.flapping = 0.004;
  p.wind = Vec3(1, -0.5, 0);
  p.ground_effect.law = GroundEffectLaw::kTable;
  p.ground_effect.h_over_r = {0.5, 1, 2, 4};
  p.ground_effect.gain = {std::vector<double>{1.2, 1.1, 1.02, 1}, std::vector<double>{0.9, 0.95, 1, 1}};
  p.battery_sag = false;
  p.payload_mount.has_offset = true;
  p.payload_mount.offset_body = Vec3(0.12, 0, -0.15);
  p.payload_mount.download_per_thrust = 0.04;
  f.comment = "test";
  f.aero_file = "model.json";
  const std::string text = PlantFileJson(f);
  PlantFile g;
  std::string err;
  ASSERT_TRUE(ParsePlantFile(text, "w.json", &g, &err)) << err;
  EXPECT_EQ(PlantFileJson(g), text);
  EXPECT_EQ(g.params.ground_effect.gain[1][0], 0.9);
  EXPECT_EQ(g.params.drag.flapping, 0.004);
  EXPECT_EQ(g.aero_file, "model.json");
  EXPECT_EQ(g.params.payload_mount.offset_body, Vec3(0.12, 0, -0.15));
}

TEST(PlantFile, ErrorsNameLineAndColumnAndRefuseUnknownKeys) {
  const std::string head = "{\n  \"format\": \"float-plant\",\n  \"version\": 1,\n";
  EXPECT_EQ(ErrorOf(head + "  \"rotor_gains\": [1, 1]\n}").rfind("p.json:4:3: unknown key 'rotor_gains'", 0), 0u)
      << ErrorOf(head + "  \"rotor_gains\": [1, 1]\n}");
  EXPECT_EQ(ErrorOf(head + "  \"drag\": {\"linear\": [0.1, -1, 0]}\n}").rfind("p.json:4:28: drag.linear[1]: -1 is outside", 0), 0u)
      << ErrorOf(head + "  \"drag\": {\"linear\": [0.1, -1, 0]}\n}");
  EXPECT_EQ(ErrorOf(head + "  \"drag\": {\"lineer\": [0, 0, 0]}\n}").rfind("p.json:4:12: unknown key 'drag.lineer'", 0), 0u)
      << ErrorOf(head + "  \"drag\": {\"lineer\": [0, 0, 0]}\n}");
  EXPECT_NE(ErrorOf(head + "  \"ground_effect\": {\"law\": \"table\", \"h_over_r\": [1, 2], \"gain\": [1]}\n}")
                .find("p.json:4:65: ground_effect.gain: needs one gain per h_over_r node"),
            std::string::npos)
      << ErrorOf(head + "  \"ground_effect\": {\"law\": \"table\", \"h_over_r\": [1, 2], \"gain\": [1]}\n}");
  EXPECT_NE(ErrorOf(head + "  \"ground_effect\": {\"law\": \"ceeseman\"}\n}").find("p.json:4:28: ground_effect.law: must be"),
            std::string::npos);
  EXPECT_NE(ErrorOf("{\"format\": \"float-model\", \"version\": 1}").find("p.json:1:12: format: not a plant file"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + "  \"mass_kg\": 1.8,\n}").find("p.json:5:1: JSON syntax error"), std::string::npos);
  EXPECT_NE(ErrorOf(head + "  \"aero\": {\"source\": \"model\"}\n}").find("needs \"file\""), std::string::npos);
}

TEST(PlantFile, ModelAeroFileIsLoadedBesideThePlantFile) {
  const std::string dir = ::testing::TempDir();
  std::string err, model_text;
  ASSERT_TRUE(ReadWholeFile(kDir + "/data/model.json", &model_text, &err)) << err;
  ASSERT_TRUE(WriteFileAtomically(dir + "/m.json", model_text, &err)) << err;
  ASSERT_TRUE(WriteFileAtomically(dir + "/p.json",
                                  "{\"format\": \"float-plant\", \"version\": 1, \"aero\": {\"source\": \"model\", \"file\": \"m.json\"}}",
                                  &err));
  PlantFile f;
  ASSERT_TRUE(LoadPlantFile(dir + "/p.json", &f, &err)) << err;
  ASSERT_TRUE(f.params.aero_model);
  // The model aero gives about the hover thrust the model file predicts.
  TruthPlant plant(f.params);
  ASSERT_TRUE(plant.ok(&err)) << err;
  Vec6 u;
  u << 0.5, 0.5, 0, 0, 0, 0;
  BodyState s;
  s.p = Vec3(0, 0, 5);
  plant.Reset(s, u);
  plant.Step(u, 0, 1e-3);
  WrenchModel wm;
  ASSERT_TRUE(wm.Configure(*f.params.aero_model, &err));
  double w[6];
  wm.Wrench(u.data(), nullptr, w);
  EXPECT_NEAR(plant.wrench()[2], w[2], 1e-9 + 0.002 * std::abs(w[2]));  // battery gain ~1 at the start
  ASSERT_TRUE(WriteFileAtomically(dir + "/bad.json",
                                  "{\"format\": \"float-plant\", \"version\": 1, \"aero\": {\"source\": \"model\", \"file\": \"none.json\"}}",
                                  &err));
  EXPECT_FALSE(LoadPlantFile(dir + "/bad.json", &f, &err));
  EXPECT_NE(err.find("aero.file"), std::string::npos) << err;
}

// One step of a plant with everything that moves the wrench switched off but the key under test.
PlantParams Quiet() {
  PlantParams p;
  p.battery_sag = false;
  p.ground_effect.law = GroundEffectLaw::kNone;
  return p;
}
Vec6 Hover() {
  Vec6 u;
  u << 0.5, 0.5, 10, -5, 4, 3;
  return u;
}
TruthPlant StepOnce(const PlantParams& p, const BodyState& s, const Vec6& u, int steps = 1) {
  TruthPlant plant(p);
  plant.Reset(s, u);
  for (int k = 0; k < steps; ++k) plant.Step(u, k * 1e-3, 1e-3);
  return plant;
}

TEST(TruthPlantKeys, CgOffsetAddsMinusCCrossF) {
  PlantParams p = Quiet();
  BodyState s;
  s.p = Vec3(0, 0, 5);
  const TruthPlant a = StepOnce(p, s, Hover());
  p.cg_offset = Vec3(0.01, -0.005, 0.002);
  const TruthPlant b = StepOnce(p, s, Hover());
  const Vec3 F = a.wrench().head<3>();
  EXPECT_LT((b.wrench().tail<3>() - (a.wrench().tail<3>() - p.cg_offset.cross(F))).norm(), 1e-12);
  EXPECT_GT(std::abs(b.wrench()[4] - a.wrench()[4]), 0.1);  // 1 cm x ~18 N
}

TEST(TruthPlantKeys, RotorGainScalesEachRotor) {
  PlantParams p = Quiet();
  BodyState s;
  s.p = Vec3(0, 0, 5);
  const TruthPlant a = StepOnce(p, s, Hover());
  p.aero.rotor_gain = {0.9, 1.0};
  const TruthPlant b = StepOnce(p, s, Hover());
  std::array<UnitForces, 2> ua;
  FloatAero aero;
  double w[6];
  aero.Wrench(a.actuators().data(), w, &ua);
  // The upper rotor loses 10% of its thrust; the lower gains a little (less upper wake loss).
  EXPECT_LT(b.wrench()[2] - a.wrench()[2], -0.09 * ua[0].thrust + 0.01);
  EXPECT_GT(b.wrench()[2] - a.wrench()[2], -0.10 * ua[0].thrust);
}

TEST(TruthPlantKeys, EachActuatorHasItsOwnLag) {
  PlantParams p = Quiet();
  p.motor_tau_s = {0.02, 0.08};
  p.servo_tau_s = {0.01, 0.02, 0.04, 0.08};
  p.servo_rate_dps = 1e5;
  BodyState s;
  s.p = Vec3(0, 0, 5);
  TruthPlant plant(p);
  Vec6 u0 = Vec6::Zero(), u1;
  u1 << 1, 1, 10, 10, 10, 10;
  plant.Reset(s, u0);
  for (int k = 0; k < 20; ++k) plant.Step(u1, k * 1e-3, 1e-3);  // 20 ms
  const double tau[6] = {0.02, 0.08, 0.01, 0.02, 0.04, 0.08};
  for (int i = 0; i < 6; ++i)
    EXPECT_NEAR(plant.actuators()[i] / u1[i], 1 - std::exp(-0.02 / tau[i]), 1e-9) << i;
}

TEST(TruthPlantKeys, QuadraticDragAndWindActOnTheAirspeed) {
  PlantParams p = Quiet();
  p.drag.linear.setZero();
  p.drag.angular.setZero();
  p.drag.quadratic = Vec3(0.2, 0.4, 0);
  p.gravity = 0;
  BodyState s;
  s.p = Vec3(0, 0, 5);
  s.v = Vec3(2, 0, 0);
  const Vec6 off = Vec6::Zero();
  TruthPlant still(p);
  still.Reset(s, off);
  still.Step(off, 0, 1e-3);
  // dv = -k |v| v / m dt = -0.2 * 4 / 1.85 * 1e-3
  EXPECT_NEAR(still.state().v.x() - 2, -0.2 * 4 / 1.85 * 1e-3, 2e-7);  // speed falls 2e-4 within the step
  p.wind = Vec3(0, 1, 0);  // air from +y to -y: airspeed (2, -1, 0)
  TruthPlant windy(p);
  windy.Reset(s, off);
  windy.Step(off, 0, 1e-3);
  EXPECT_NEAR(windy.state().v.y(), 0.4 * 1 / 1.85 * 1e-3, 2e-7);
}

TEST(TruthPlantKeys, TableGroundEffectPerRotor) {
  GroundEffectParams g;
  g.law = GroundEffectLaw::kTable;
  g.rotor_radius_m = 0.1;
  g.h_over_r = {1, 2, 4};
  g.gain = {std::vector<double>{0.9, 0.95, 1.0}, std::vector<double>{1.2, 1.1, 1.0}};
  EXPECT_DOUBLE_EQ(g.Gain(0, 0.05), 0.9);      // below the first node: its gain
  EXPECT_DOUBLE_EQ(g.Gain(0, 0.15), 0.925);    // linear between nodes
  EXPECT_DOUBLE_EQ(g.Gain(1, 0.3), 1.05);
  EXPECT_DOUBLE_EQ(g.Gain(1, 0.5), 1.0);       // 1 above the last
  g.law = GroundEffectLaw::kCheesemanBennett;
  EXPECT_NEAR(g.Gain(0, 0.1), 1 / (1 - 1.0 / 16), 1e-12);
}

TEST(PlantFile, ShippedPlantFliesByteForByteAsTheBuiltInOne) {
  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(test::LoadSimTestInputs(&model, &params, &err)) << err;
  FlightOptions fo;
  fo.log_timing = false;
  const FlightResult a = test::FlyShort("table-overflight", "proposed", model, params, fo);
  fo.plant = Shipped().params;
  const FlightResult b = test::FlyShort("table-overflight", "proposed", model, params, fo);
  EXPECT_TRUE(FormatCsv(a.log) == FormatCsv(b.log));
  EXPECT_EQ(a.metrics, b.metrics);
  // And a plant file that differs does fly differently (the file reaches the truth).
  fo.plant->drag.quadratic = Vec3(0.3, 0.3, 0.3);
  const FlightResult c = test::FlyShort("table-overflight", "proposed", model, params, fo);
  EXPECT_NE(a.metrics.at("pos_rmse_mm"), c.metrics.at("pos_rmse_mm"));
}

}  // namespace
}  // namespace flt::sim
