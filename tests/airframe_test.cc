// The airframe as data (runtime/airframe): the plant file's "airframe" key parsed with errors at
// file:line:column, maps loaded from model files and checked, the effectiveness of a quadrotor-X
// as its geometry says, and the multirotor allocator: exact when attainable, priority-ordered
// saturation, commands through the inverse thrust map at the measured voltage, never allocating.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/airframe/airframe.h"
#include "runtime/airframe/multirotor_allocator.h"
#include "runtime/control/geometric.h"
#include "runtime/io/json_text.h"
#include "sim/plant/plant_file.h"
#include "tests/test_util.h"

namespace flt {
namespace {

// One rotor's thrust T = k eta^2 (vbat / 3.7)^2, k = 0.15 N (a Crazyflie-sized motor), and its
// drag torque Q = 0.006 T (the Tz component).
constexpr double kK = 0.15, kV0 = 3.7, kKq = 0.006;
std::string Num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string ModelJson() {
  const double c = kK / (kV0 * kV0);
  return std::string(R"({"format": "float-wrench-model", "version": 1,
  "inputs": [{"name": "eta1", "unit": "1", "min": 0, "max": 1, "seen_min": 0.05, "seen_max": 1}],
  "auxiliary": [{"name": "vbat", "unit": "V", "seen_min": 3.0, "seen_max": 4.2}],
  "components": {
    "Fz": {"r2": 0.99, "rmse": 0.001, "n": 100, "terms": [{"monomial": "eta1^2*vbat^2", "coef": )") +
         Num(c) + R"(}]},
    "Tz": {"r2": 0.99, "rmse": 1e-5, "n": 100, "terms": [{"monomial": "eta1^2*vbat^2", "coef": )" +
         Num(-kKq * c) + R"(}]}}})";
}

// A quadrotor-X, 92 mm motor to motor, M1 front-right, numbered clockwise seen from above, the
// spins alternating (the test pins the sign convention, not a particular vehicle).
std::string PlantJson(const std::string& torque = R"({"file": "rotor.json", "component": "Tz"})") {
  const double a = 0.046 / std::sqrt(2.0);
  auto pos = [&](double x, double y) {
    return "[" + Num(x * a) + ", " + Num(y * a) + ", 0]";
  };
  return R"({"format": "float-plant", "version": 1, "mass_kg": 0.027,
 "airframe": {
  "name": "test quad-x",
  "rotor_defaults": {"thrust": {"file": "rotor.json"}, "torque": )" + torque + R"(},
  "rotors": [
   {"name": "m1", "position_m": )" + pos(1, -1) + R"(, "spin": "cw"},
   {"name": "m2", "position_m": )" + pos(-1, -1) + R"(, "spin": "ccw"},
   {"name": "m3", "position_m": )" + pos(-1, 1) + R"(, "spin": "cw"},
   {"name": "m4", "position_m": )" + pos(1, 1) + R"(, "spin": "ccw"}
  ]}})";
}

struct Loaded {
  test::TempDir dir;
  Airframe af;
};

std::unique_ptr<Loaded> Load(const std::string& plant = PlantJson()) {
  auto l = std::make_unique<Loaded>();
  test::WriteFile(l->dir.file("rotor.json"), ModelJson());
  test::WriteFile(l->dir.file("plant.json"), plant);
  bool has = false;
  std::string err;
  EXPECT_TRUE(LoadAirframeOfPlantFile(l->dir.file("plant.json"), &l->af, &has, &err)) << err;
  EXPECT_TRUE(has);
  return l;
}

std::string ParseError(const std::string& airframe) {
  const std::string text = "{\"airframe\": " + airframe + "}";
  nlohmann::json doc;
  std::string err;
  EXPECT_TRUE(ParseJsonText(text, "p.json", &doc, &err)) << err;
  JsonFieldReader r(text, "p.json", &err);
  Airframe af;
  EXPECT_FALSE(ParseAirframe(doc["airframe"], {"airframe"}, r, &af)) << airframe;
  return err;
}

TEST(Airframe, ParsesRotorsCommandsAndDefaults) {
  auto l = Load();
  const Airframe& af = l->af;
  ASSERT_EQ(af.rotors.size(), 4u);
  EXPECT_EQ(af.actuators, (std::vector<std::string>{"m1", "m2", "m3", "m4"}));
  EXPECT_EQ(af.rotors[0].spin, Spin::kCw);
  EXPECT_EQ(af.rotors[1].spin, Spin::kCcw);
  EXPECT_NEAR(af.rotors[0].position_m.x(), 0.0325, 1e-4);
  EXPECT_NEAR(af.rotors[0].position_m.y(), -0.0325, 1e-4);
  EXPECT_EQ(af.rotors[2].axis, Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(af.uses_vbat());
  EXPECT_NEAR(af.nominal_vbat(), 3.6, 1e-12);
  // The map as written: T = k eta^2 (V/V0)^2; Q = kq T.
  EXPECT_NEAR(af.rotors[3].Thrust(0.5, kV0), kK * 0.25, 1e-12);
  EXPECT_NEAR(af.rotors[3].Thrust(0.5, 3.0), kK * 0.25 * 9.0 / (kV0 * kV0), 1e-12);
  EXPECT_NEAR(af.rotors[3].DragTorque(0.5, kV0, kK * 0.25), kKq * kK * 0.25, 1e-12);
  EXPECT_NEAR(InverseThrust(af.rotors[0], kK * 0.36, kV0), 0.6, 1e-8);
  // Outside what the rotor can give: the bounds.
  EXPECT_EQ(InverseThrust(af.rotors[0], 10.0, kV0), 1.0);
  EXPECT_EQ(InverseThrust(af.rotors[0], -1.0, kV0), af.rotors[0].thrust.eta_floor);
}

TEST(Airframe, ErrorsNameLineColumnAndRefuseUnknownKeys) {
  EXPECT_EQ(ParseError("{\"rotors\": [{\"name\": \"m1\", \"position_m\": [0,0,0], \"spin\": \"cw\", \"thrust\": "
                       "{\"file\": \"a.json\"}, \"torque\": {\"file\": \"a.json\"}, \"tilt\": 3}]}")
                .rfind("p.json:1:", 0),
            0u);
  EXPECT_NE(ParseError("{\"rotors\": [{\"name\": \"m1\", \"position_m\": [0,0,0], \"spin\": \"cw\", \"thrust\": "
                       "{\"file\": \"a.json\"}, \"torque\": {\"file\": \"a.json\"}, \"tilt\": 3}]}")
                .find("unknown key 'airframe.rotors[0].tilt'"),
            std::string::npos);
  const std::string bad_spin = ParseError(
      "{\"rotors\": [{\"name\": \"m1\", \"position_m\": [0,0,0], \"spin\": \"left\", \"thrust\": {\"file\": \"a\"}, "
      "\"torque\": {\"file\": \"a\"}}]}");
  EXPECT_EQ(bad_spin.rfind("p.json:1:72: airframe.rotors[0].spin: \"spin\" must be \"ccw\" or \"cw\"", 0), 0u) << bad_spin;
  const std::string no_source = ParseError(
      "{\"rotors\": [{\"name\": \"m1\", \"position_m\": [0,0,0], \"spin\": \"cw\", \"thrust\": {\"file\": \"a\"}, "
      "\"torque\": {\"per_thrust_m\": 0.006}}]}");
  EXPECT_NE(no_source.find("needs its \"source\""), std::string::npos) << no_source;
  EXPECT_NE(ParseError("{\"rotors\": []}").find("non-empty array"), std::string::npos);
  EXPECT_NE(ParseError("{\"rotors\": [{\"name\": \"m1\", \"spin\": \"cw\"}]}").find("needs \"position_m\""),
            std::string::npos);
}

TEST(Airframe, MapsUsingOtherVariablesOrNotRisingAreRefused) {
  test::TempDir dir;
  std::string m = ModelJson();
  m.replace(m.find("eta1^2*vbat^2"), 13, "eta2^2*vbat^2");
  test::WriteFile(dir.file("rotor.json"), m);
  test::WriteFile(dir.file("plant.json"), PlantJson());
  Airframe af;
  bool has = false;
  std::string err;
  EXPECT_FALSE(LoadAirframeOfPlantFile(dir.file("plant.json"), &af, &has, &err));
  EXPECT_NE(err.find("uses 'eta2'"), std::string::npos) << err;
  m = ModelJson();
  m.replace(m.find("\"coef\": "), 8, "\"coef\": -");  // thrust falling with the command
  test::WriteFile(dir.file("rotor.json"), m);
  EXPECT_FALSE(LoadAirframeOfPlantFile(dir.file("plant.json"), &af, &has, &err));
  EXPECT_NE(err.find("does not rise with eta1"), std::string::npos) << err;
  test::WriteFile(dir.file("plant.json"), "{\"format\": \"float-plant\", \"version\": 1}");
  EXPECT_TRUE(LoadAirframeOfPlantFile(dir.file("plant.json"), &af, &has, &err)) << err;
  EXPECT_FALSE(has);  // the FLOAT
}

TEST(Airframe, QuadXEffectivenessFollowsGeometryAndSpin) {
  auto l = Load();
  const double hover = 0.027 * 9.81 / 4;
  const auto B = RotorEffectiveness(l->af, Eigen::Vector3d::Zero(), hover, kV0);
  const double a = 0.046 / std::sqrt(2.0);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(B(2, i), 1.0, 1e-12);
    EXPECT_NEAR(B(0, i), 0.0, 1e-12);
    // r x z = (y, -x, 0): a rotor on the right (y < 0) rolls the body right-side up... Tx = y.
    EXPECT_NEAR(B(3, i), l->af.rotors[i].position_m.y(), 1e-12);
    EXPECT_NEAR(B(4, i), -l->af.rotors[i].position_m.x(), 1e-12);
    // cw rotors (m1, m3) push the body ccw: +kq; ccw ones -kq.
    EXPECT_NEAR(B(5, i), (i % 2 == 0 ? 1 : -1) * kKq, 1e-9);
  }
  EXPECT_NEAR(B(3, 0), -a, 1e-4);
  // About an offset centre of mass the torque arm changes by -c x a.
  const Eigen::Vector3d c(0.005, 0, 0);
  const auto Bc = RotorEffectiveness(l->af, c, hover, kV0);
  EXPECT_NEAR(Bc(4, 0) - B(4, 0), 0.005, 1e-12);
}

struct AllocFixture {
  std::unique_ptr<Loaded> l = Load();
  std::unique_ptr<Allocator> alloc;
  double vbat = kV0;
  AllocFixture() {
    MultirotorAllocatorConfig cfg;
    cfg.hover_thrust_n = 0.027 * 9.81;
    std::string err;
    alloc = MakeMultirotorAllocator(l->af, cfg, &err);
    EXPECT_TRUE(alloc) << err;
    if (alloc) {
      EXPECT_EQ(alloc->SetAuxiliary(&vbat, 1), AllocStatus::kOk);
    }
  }
};

Vec6 Wrench(double fz, double tx, double ty, double tz) { return (Vec6() << 0, 0, fz, tx, ty, tz).finished(); }

TEST(MultirotorAllocator, HoverAndAttainableTorquesAreExact) {
  AllocFixture f;
  ASSERT_TRUE(f.alloc);
  EXPECT_STREQ(f.alloc->name(), "quad-x");
  AllocationResult r;
  const double mg = 0.027 * 9.81;
  EXPECT_EQ(f.alloc->Allocate(Wrench(mg, 0, 0, 0), 0.01, &r), AllocStatus::kOk);
  const double eta_h = std::sqrt(mg / 4 / kK);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.u[i], eta_h, 1e-7);
  const Vec6 w = Wrench(mg, 2e-4, -1.5e-4, 3e-5);
  EXPECT_EQ(f.alloc->Allocate(w, 0.01, &r), AllocStatus::kOk);
  for (int k = 2; k < 6; ++k) EXPECT_NEAR(r.achieved[k], w[k], 1e-7) << k;
  // The rotors' thrusts (through the map at the commands) make the requested wrench.
  const auto B = RotorEffectiveness(f.l->af, Eigen::Vector3d::Zero(), mg / 4, kV0);
  Eigen::Vector4d t;
  for (int i = 0; i < 4; ++i) t[i] = f.l->af.rotors[i].Thrust(r.u[i], kV0);
  const Vec6 made = B * t;
  for (int k = 2; k < 6; ++k) EXPECT_NEAR(made[k], w[k], 1e-7) << k;
  // A positive roll torque: the left rotors (m3, m4, y > 0) push harder.
  EXPECT_EQ(f.alloc->Allocate(Wrench(mg, 2e-4, 0, 0), 0.01, &r), AllocStatus::kOk);
  EXPECT_GT(r.u[2], r.u[1]);
  EXPECT_GT(r.u[3], r.u[0]);
}

TEST(MultirotorAllocator, LowerVoltageNeedsMoreCommandForTheSameThrust) {
  AllocFixture f;
  ASSERT_TRUE(f.alloc);
  AllocationResult a, b;
  const double mg = 0.027 * 9.81;
  f.vbat = 4.0;
  f.alloc->Allocate(Wrench(mg, 0, 0, 0), 0.01, &a);
  f.vbat = 3.2;
  f.alloc->Allocate(Wrench(mg, 0, 0, 0), 0.01, &b);
  // T ~ eta^2 V^2: the command scales as 1/V.
  EXPECT_NEAR(b.u[0] / a.u[0], 4.0 / 3.2, 1e-6);
}

TEST(MultirotorAllocator, SaturationKeepsRollPitchThenYawGivesWay) {
  AllocFixture f;
  ASSERT_TRUE(f.alloc);
  AllocationResult r;
  const double mg = 0.027 * 9.81;
  // Full collective wanted with a roll torque: the collective gives way, roll is kept.
  const Vec6 w = Wrench(4 * kK, 1e-3, 0, 0);
  EXPECT_EQ(f.alloc->Allocate(w, 0.01, &r), AllocStatus::kSaturated);
  EXPECT_NEAR(r.achieved[3], 1e-3, 1e-8);
  EXPECT_LT(r.achieved[2], w[2]);
  bool any_top = false;
  for (int i = 0; i < 4; ++i) {
    EXPECT_GE(r.u[i], 0.0);
    EXPECT_LE(r.u[i], 1.0);
    any_top = any_top || r.saturated[i] == 1;
  }
  EXPECT_TRUE(any_top);
  // Hover with a yaw torque beyond reach: thrust and roll exact, yaw reduced.
  const Vec6 wy = Wrench(mg, 1e-4, 0, 5e-3);
  EXPECT_EQ(f.alloc->Allocate(wy, 0.01, &r), AllocStatus::kSaturated);
  EXPECT_NEAR(r.achieved[2], mg, 1e-7);
  EXPECT_NEAR(r.achieved[3], 1e-4, 1e-9);
  EXPECT_GT(r.achieved[5], 0.0);
  EXPECT_LT(r.achieved[5], 5e-3);
  // A roll beyond what any collective allows: scaled down, still the requested sign.
  EXPECT_EQ(f.alloc->Allocate(Wrench(mg, 1.0, 0, 0), 0.01, &r), AllocStatus::kSaturated);
  EXPECT_GT(r.achieved[3], 0.0);
  EXPECT_EQ(r.saturated[2], 1);  // left rotors at full command, right ones at the floor
  EXPECT_EQ(r.saturated[3], 1);
  EXPECT_EQ(r.saturated[0], -1);
  EXPECT_EQ(r.saturated[1], -1);
}

TEST(MultirotorAllocator, RefusesBadInputsAndHoldsTheLastCommand) {
  AllocFixture f;
  ASSERT_TRUE(f.alloc);
  AllocationResult r;
  const double mg = 0.027 * 9.81;
  f.alloc->Allocate(Wrench(mg, 0, 0, 0), 0.01, &r);
  const Vec6 u = r.u;
  Vec6 bad = Wrench(mg, 0, 0, 0);
  bad[3] = std::nan("");
  EXPECT_EQ(f.alloc->Allocate(bad, 0.01, &r), AllocStatus::kInvalidCommand);
  EXPECT_EQ(r.u, u);
  EXPECT_EQ(f.alloc->SetAuxiliary(nullptr, 0), AllocStatus::kMissingAuxiliary);
}

TEST(MultirotorAllocator, NeverAllocates) {
  AllocFixture f;
  ASSERT_TRUE(f.alloc);
  AllocationResult r;
  const double mg = 0.027 * 9.81;
  test::AllocationGuard g;
  for (int k = 0; k < 200; ++k) {
    f.vbat = 3.3 + 0.004 * k;
    f.alloc->SetAuxiliary(&f.vbat, 1);
    f.alloc->Allocate(Wrench(mg * (0.5 + 0.01 * k), 1e-4 * std::sin(k), 1e-3 * std::cos(k), 1e-4), 0.01, &r);
  }
  f.alloc->SetFault(2, ActuatorFault::kFailed, 0);
  f.alloc->Allocate(Wrench(mg, 0, 0, 0), 0.01, &r);
  f.alloc->SetFault(2, ActuatorFault::kNone, 0);
  f.alloc->Reset(Vec6::Zero());
  EXPECT_EQ(g.count(), 0u);
}

TEST(MultirotorAllocator, RefusesAirframesItCannotAllocate) {
  auto l = Load();
  Airframe af = l->af;
  af.rotors.pop_back();
  af.actuators.pop_back();
  std::string err;
  EXPECT_FALSE(MakeMultirotorAllocator(af, {}, &err));
  EXPECT_NE(err.find("4 to 6 rotors"), std::string::npos) << err;
  af = l->af;
  for (auto& r : af.rotors) r.position_m.setZero();  // no torque arm: rank 2
  EXPECT_FALSE(MakeMultirotorAllocator(af, {}, &err));
  EXPECT_NE(err.find("rank"), std::string::npos) << err;
}

TEST(UnderactuatedGeometric, DesiredForceSetsTheAttitude) {
  VehicleParams p;
  p.mass_kg = 0.027;
  p.gains.underactuated = true;
  GeometricController c;
  c.Configure(p);
  ControlState x;  // level hover at the origin
  ControlReference ref;
  ref.a = Vec3(2.0, 0, 0);  // accelerate forward
  Eigen::Matrix<double, 6, 1> w;
  ASSERT_EQ(c.Step(x, ref, {}, &w), ControlStatus::kOk);
  EXPECT_EQ(w[0], 0.0);
  EXPECT_EQ(w[1], 0.0);
  EXPECT_GT(w[2], 0.0);
  // Forward: pitch nose down, a positive rotation about body y.
  EXPECT_GT(w[4], 0.0);
  EXPECT_NEAR(w[3], 0.0, 1e-12);
  EXPECT_LT(c.last_attitude_error().y(), 0.0);
  // The error is the tilt of the desired force: atan(a / (g + 0)).
  EXPECT_NEAR(-std::asin(c.last_attitude_error().y()), std::atan2(2.0, 9.81), 1e-9);
}

}  // namespace
}  // namespace flt

namespace flt::sim {
namespace {
using flt::ModelJson;
using flt::PlantJson;

TEST(AirframePlantFile, PerRotorKeysReadAndWriteBackAndFloatKeysAreRefused) {
  test::TempDir dir;
  test::WriteFile(dir.file("rotor.json"), ModelJson());
  std::string text = PlantJson();
  text.insert(text.rfind('}'), ", \"rotor_gain\": [1, 0.9, 1, 1], \"motor_tau_s\": [0.03, 0.03, 0.05, 0.03],"
                               " \"drag\": {\"linear\": [0, 0, 0], \"rotor\": [0.02, 0.02, 0]}");
  test::WriteFile(dir.file("plant.json"), text);
  PlantFile f;
  std::string err;
  ASSERT_TRUE(LoadPlantFile(dir.file("plant.json"), &f, &err)) << err;
  ASSERT_TRUE(f.params.airframe);
  ASSERT_EQ(f.params.rotors.size(), 4u);
  EXPECT_EQ(f.params.rotors[1].gain, 0.9);
  EXPECT_EQ(f.params.rotors[2].tau_s, 0.05);
  EXPECT_EQ(f.params.drag.rotor.x(), 0.02);
  EXPECT_TRUE(f.params.airframe->rotors[0].thrust.loaded());
  // Written back (the airframe verbatim, in its key order) and read again: the same file.
  const std::string out = PlantFileJson(f);
  EXPECT_NE(out.find("\"airframe\": {\n    \"name\": \"test quad-x\",\n    \"rotor_defaults\""), std::string::npos) << out;
  test::WriteFile(dir.file("again.json"), out);
  PlantFile g;
  ASSERT_TRUE(LoadPlantFile(dir.file("again.json"), &g, &err)) << err;
  EXPECT_EQ(PlantFileJson(g), out);
  // The FLOAT's keys mean nothing here; the wrong count of rotor gains is an error.
  std::string bad = PlantJson();
  bad.insert(bad.rfind('}'), ", \"servo_tau_s\": [0.02, 0.02, 0.02, 0.02]");
  EXPECT_FALSE(ParsePlantFile(bad, "p.json", &g, &err));
  EXPECT_NE(err.find("servo_tau_s: applies to the FLOAT only"), std::string::npos) << err;
  bad = PlantJson();
  bad.insert(bad.rfind('}'), ", \"rotor_gain\": [1, 1]");
  EXPECT_FALSE(ParsePlantFile(bad, "p.json", &g, &err));
  EXPECT_NE(err.find("rotor_gain: must be an array of 4 numbers"), std::string::npos) << err;
}

}  // namespace
}  // namespace flt::sim
