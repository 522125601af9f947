// Another airframe in the flight simulator: the Crazyflie 2.1 of data/crazyflie/plant.json hovers
// and flies a circle with the underactuated geometric controller and the quad-X allocator; each
// plant key acts as its physics says (a weak rotor takes more command, a forward centre of mass
// loads the front rotors, drag and the rotors' H-force tilt the vehicle into a wind by their
// law); the IMU columns are the specific force; and the flight replay of such a log through the
// same plant predicts what it measures (from the IMU, not the velocity's difference).
#include <gtest/gtest.h>

#include <cmath>

#include "ident/diagnose/flight_replay.h"
#include "runtime/control/vehicle_params.h"
#include "sim/flight/flight_sim.h"
#include "sim/plant/plant_file.h"
#include "sim/scenarios/scenario.h"

namespace flt::sim {
namespace {

const std::string kDir = std::string(FLOAT_SOURCE_DIR) + "/data/crazyflie/";

struct Crazyflie {
  PlantFile plant;
  VehicleParams params;
  Crazyflie() {
    std::string err;
    EXPECT_TRUE(LoadPlantFile(kDir + "plant.json", &plant, &err)) << err;
    EXPECT_TRUE(LoadVehicleParams(kDir + "vehicle.json", &params, &err)) << err;
  }
  // Flies a scenario (short variant unless full) with the plant changed by `change`.
  FlightResult Fly(const std::string& scenario, const std::function<void(PlantParams*)>& change = {},
                   const std::string& controller = "lca") const {
    Scenario sc;
    std::string err;
    ScenarioOptions so;
    so.short_run = true;
    EXPECT_TRUE(MakeScenario(scenario, so, &sc, &err)) << err;
    ControllerKind kind;
    EXPECT_TRUE(ParseControllerKind(controller, &kind, &err));
    FlightOptions fo;
    fo.log_timing = false;
    fo.plant = plant.params;
    if (change) change(&*fo.plant);
    FlightResult r;
    EXPECT_TRUE(RunFlight(sc, kind, params, ModelFile{}, fo, &r, &err)) << err;
    return r;
  }
};

double MeanAfter(const CsvTable& log, const std::string& col, double t0) {
  const auto& t = log.col("t");
  const auto& v = log.col(col);
  double s = 0;
  int n = 0;
  for (size_t k = 0; k < t.size(); ++k)
    if (t[k] >= t0) s += v[k], ++n;
  return n ? s / n : std::nan("");
}

// Mean pitch (rotation about body y, positive nose down) after t0, rad.
double MeanPitchAfter(const CsvTable& log, double t0) {
  const auto& t = log.col("t");
  double s = 0;
  int n = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    if (t[k] < t0) continue;
    const Quat q(log.col("qw")[k], log.col("qx")[k], log.col("qy")[k], log.col("qz")[k]);
    const Vec3 z = q * Vec3::UnitZ();
    s += std::atan2(z.x(), z.z());
    ++n;
  }
  return s / n;
}

TEST(SimAirframe, CrazyflieHoversOnItsStandMapAndLogsItsActuators) {
  Crazyflie cf;
  const FlightResult r = cf.Fly("hover");
  ASSERT_TRUE(r.success) << r.failure;
  EXPECT_EQ(r.allocator, "quad-x");
  EXPECT_LT(r.metrics.at("pos_rmse_mm"), 2.0);
  for (const char* c : {"u_m1", "u_m2", "u_m3", "u_m4", "act_m1", "h_m1", "h_m4", "imu_ax", "imu_ay", "imu_az", "vbat"})
    EXPECT_TRUE(r.log.has(c)) << c;
  EXPECT_FALSE(r.log.has("u_eta1"));
  EXPECT_FALSE(r.log.has("h_upper"));
  // Hover: each rotor a quarter of 27 g through data/crazyflie/model.json's inverse.
  const Airframe& af = *cf.plant.params.airframe;
  const double t_rotor = 0.027 * 9.81 / 4;
  for (int i = 0; i < 4; ++i) {
    const double u = MeanAfter(r.log, "u_m" + std::to_string(i + 1), 2.0);
    EXPECT_NEAR(af.rotors[i].Thrust(u, 3.9), t_rotor, 0.002 * t_rotor) << i;
  }
  // The IMU at rest reads 1 g up, nothing sideways.
  EXPECT_NEAR(MeanAfter(r.log, "imu_az", 2.0), 9.81, 0.01);
  EXPECT_NEAR(MeanAfter(r.log, "imu_ax", 2.0), 0.0, 0.01);
  // The battery sags under the hover current (stand fit: 0.22 ohm, 6.8 W).
  EXPECT_LT(MeanAfter(r.log, "vbat", 2.0), 4.1 - 0.2 * 6.0 / 4.1);
}

TEST(SimAirframe, CrazyflieFliesTheCircle) {
  Crazyflie cf;
  const FlightResult r = cf.Fly("circle");
  ASSERT_TRUE(r.success) << r.failure;
  // 0.5 m/s on a 0.5 m circle: 0.5 m/s^2 centripetal, fed forward; the position loop (2.8 rad/s)
  // leaves centimetres at most.
  EXPECT_LT(r.metrics.at("pos_rmse_mm"), 30.0);
  EXPECT_GT(r.metrics.at("max_tilt_deg"), 2.0);  // it tilts to turn: atan(0.5 / 9.81) = 2.9 deg
  EXPECT_LT(r.metrics.at("max_tilt_deg"), 6.0);
}

TEST(SimAirframe, AWeakRotorTakesMoreCommandAndAForwardCentreOfMassLoadsTheFront) {
  Crazyflie cf;
  const FlightResult weak = cf.Fly("hover", [](PlantParams* p) { p->rotors[1].gain = 0.9; });
  ASSERT_TRUE(weak.success) << weak.failure;
  // T = g * map(u): the controller's integrators find the command that makes the thrust the
  // other rotors' is.
  const double u2 = MeanAfter(weak.log, "u_m2", 3.0), u1 = MeanAfter(weak.log, "u_m1", 3.0);
  EXPECT_GT(u2, u1 + 0.02);
  // 1.5 mm forward: 0.4 mN*m of pitch torque at hover, which the rate integrator takes over.
  const FlightResult fwd = cf.Fly("hover", [](PlantParams* p) { p->cg_offset = Vec3(0.0015, 0, 0); });
  ASSERT_TRUE(fwd.success) << fwd.failure;
  const double front = MeanAfter(fwd.log, "u_m1", 3.0) + MeanAfter(fwd.log, "u_m4", 3.0);
  const double back = MeanAfter(fwd.log, "u_m2", 3.0) + MeanAfter(fwd.log, "u_m3", 3.0);
  // The front rotors carry (l + c) / (2 l) of the weight: 0.5 + 0.0015 / (2 * 0.0325) = 0.523.
  EXPECT_GT(front, back + 0.02);
}

TEST(SimAirframe, TheFlappingMomentPitchesTheNoseUpAgainstTheAirspeed) {
  Crazyflie cf;
  // Hovering in a wind along +x the vehicle moves backwards through the air (v_x = -1 m/s): the
  // discs flap forward and pitch the nose down, T_y = -c v_x = +c, the same torque as a centre
  // of mass 1.5 mm forward of the hubs' centre (c = 0.0015 m * m g = 0.4 mN*m), so the front
  // rotors carry more; the wind from the front reverses it. No lateral force: no lean.
  const double c = 0.0015 * 0.027 * 9.81;
  for (double wind : {1.0, -1.0}) {
    const FlightResult r = cf.Fly("hover", [&](PlantParams* p) {
      p->wind = Vec3(wind, 0, 0);
      p->drag.flapping = c;
    });
    ASSERT_TRUE(r.success) << r.failure;
    const double front = MeanAfter(r.log, "u_m1", 3.0) + MeanAfter(r.log, "u_m4", 3.0);
    const double back = MeanAfter(r.log, "u_m2", 3.0) + MeanAfter(r.log, "u_m3", 3.0);
    if (wind > 0) EXPECT_GT(front, back + 0.02) << "front " << front << ", back " << back;
    else EXPECT_GT(back, front + 0.02) << "front " << front << ", back " << back;
  }
}

TEST(SimAirframe, DragAndHForceTiltTheHoverIntoTheWindByTheirLaw) {
  Crazyflie cf;
  const double v = 1.0, m = 0.027, g = 9.81;
  // Body drag c v against the weight: tan(tilt) = c v / (m g).
  const FlightResult lin = cf.Fly("hover", [&](PlantParams* p) {
    p->wind = Vec3(v, 0, 0);
    p->drag.linear = Vec3(0.01, 0.01, 0.0);
  });
  ASSERT_TRUE(lin.success) << lin.failure;
  // Leaning into the wind (the wind blows along +x: the thrust axis tilts towards -x).
  EXPECT_NEAR(MeanPitchAfter(lin.log, 3.0), -std::atan(0.01 * v / (m * g)), 0.02 * std::atan(0.01 * v / (m * g)));
  // H-force k v T (T the total thrust = m g): tan(tilt) = k v.
  const double k = 0.05;
  const FlightResult hf = cf.Fly("hover", [&](PlantParams* p) {
    p->wind = Vec3(v, 0, 0);
    p->drag.rotor = Vec3(k, k, 0.0);
  });
  ASSERT_TRUE(hf.success) << hf.failure;
  EXPECT_NEAR(MeanPitchAfter(hf.log, 3.0), -std::atan(k * v), 0.02 * std::atan(k * v));
}

TEST(SimAirframe, ReplayOfItsOwnLogPredictsTheImuMeasuredWrench) {
  Crazyflie cf;
  const FlightResult r = cf.Fly("circle");
  ASSERT_TRUE(r.success) << r.failure;
  diagnose::FlightReplay rp;
  std::string err;
  ASSERT_TRUE(diagnose::ReplayFlight(r.log, cf.plant.params, &rp, &err)) << err;
  EXPECT_EQ(rp.force_source, "imu");
  EXPECT_EQ(rp.rotors, 4);
  // The same plant: what the replay predicts is what was measured, to the IMU sample's timing
  // (end of step against the interval mean) and the state's one-step differences of the rates.
  const double weight = 0.027 * 9.81;
  for (int a = 0; a < 3; ++a) {
    const double rms = std::sqrt(rp.residual.col(a).squaredNorm() / rp.n);
    EXPECT_LT(rms, 0.01 * weight) << a;
  }
  // The predicted torques are the rotors' (about 1e-5 N*m in a gentle circle), matched to 20 %
  // of their own RMS.
  for (int a = 3; a < 6; ++a) {
    const double rms = std::sqrt(rp.residual.col(a).squaredNorm() / rp.n);
    const double size = std::sqrt(rp.measured.col(a).squaredNorm() / rp.n);
    EXPECT_LT(rms, 0.2 * size + 1e-7) << a;
  }
  // Without the IMU columns the force is differentiated from the velocity, and says so.
  CsvTable no_imu = r.log;
  for (const char* c : {"imu_ax", "imu_ay", "imu_az"}) {
    const int i = no_imu.find(c);
    no_imu.names.erase(no_imu.names.begin() + i);
    no_imu.cols.erase(no_imu.cols.begin() + i);
  }
  diagnose::FlightReplay rv;
  ASSERT_TRUE(diagnose::ReplayFlight(no_imu, cf.plant.params, &rv, &err)) << err;
  EXPECT_EQ(rv.force_source, "velocity");
  // A plant missing the rotor's H-force the vehicle had: the replay's residual shows it on Fx.
  const FlightResult hf = cf.Fly("circle", [](PlantParams* p) { p->drag.rotor = Vec3(0.05, 0.05, 0); });
  ASSERT_TRUE(hf.success) << hf.failure;
  diagnose::FlightReplay rh;
  ASSERT_TRUE(diagnose::ReplayFlight(hf.log, cf.plant.params, &rh, &err)) << err;
  const double fx_hf = std::sqrt(rh.residual.col(0).squaredNorm() / rh.n);
  // k v T at up to 0.5 m/s: 0.05 * 0.5 * 0.265 = 6.6 mN peak along the velocity.
  EXPECT_GT(fx_hf, 0.002);
}

}  // namespace
}  // namespace flt::sim
