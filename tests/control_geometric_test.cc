// The geometric controller and rate PID by hand-derived cases, the parameter file, and the
// no-allocation contract of the whole controller step.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/control/flight_controller.h"
#include "sim/flight/flight_sim.h"
#include "tests/test_util.h"

namespace flt {
namespace {

Mat3 Rx(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 Ry(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }

TEST(AttitudeError, ZeroAtReferenceAndSinOfAngleAboutTheAxis) {
  EXPECT_LT(AttitudeError(Ry(0.3), Ry(0.3)).norm(), 1e-15);
  // R_r = I, R = Rx(a): R - R^T = 2 sin(a) [e_x]^, so R_e = sin(a) e_x exactly.
  for (double a : {0.01, 0.4, 1.2}) {
    const Vec3 e = AttitudeError(Mat3::Identity(), Rx(a));
    EXPECT_NEAR(e.x(), std::sin(a), 1e-14);
    EXPECT_NEAR(e.y(), 0, 1e-14);
    EXPECT_NEAR(e.z(), 0, 1e-14);
  }
  // Relative: R = R_r Rx(a) gives the same error whatever R_r is.
  const Mat3 Rr = Ry(0.7) * Rx(-0.2);
  EXPECT_NEAR(AttitudeError(Rr, Rr * Rx(0.25)).x(), std::sin(0.25), 1e-14);
}

VehicleParams Params() {
  VehicleParams p;
  p.gains.rate_d.setZero();  // hand cases below: P and I only
  return p;
}

TEST(GeometricController, HoverEquilibriumIsWeightAlongBodyZ) {
  VehicleParams p = Params();
  GeometricController g;
  g.Configure(p);
  ControlState x;
  x.p = Vec3(1, 2, 3);
  ControlReference r;
  r.p = x.p;
  Vec6 w;
  ASSERT_EQ(g.Step(x, r, {}, &w), ControlStatus::kOk);
  // T_d = m R^T (0 - g) = [0, 0, m g]; no attitude or rate error -> no torque.
  EXPECT_NEAR(w[2], p.mass_kg * p.gravity, 1e-12);
  EXPECT_NEAR(w.head<2>().norm() + w.tail<3>().norm(), 0, 1e-12);
}

TEST(GeometricController, TiltedHoverHoldsPositionWithBodyForce) {
  VehicleParams p = Params();
  GeometricController g;
  g.Configure(p);
  const double th = 0.3;
  ControlState x;
  x.R = Ry(th);
  ControlReference r;
  r.R = Ry(th);
  Vec6 w;
  ASSERT_EQ(g.Step(x, r, {}, &w), ControlStatus::kOk);
  // R^T e_z = (-sin th, 0, cos th) for a rotation th about y.
  const double mg = p.mass_kg * p.gravity;
  EXPECT_NEAR(w[0], -mg * std::sin(th), 1e-12);
  EXPECT_NEAR(w[1], 0, 1e-12);
  EXPECT_NEAR(w[2], mg * std::cos(th), 1e-12);
}

TEST(GeometricController, RollErrorGivesRestoringTorque) {
  VehicleParams p = Params();
  GeometricController g;
  g.Configure(p);
  const double a = 0.1, dt = 1.0 / p.control_rate_hz;
  ControlState x;
  x.R = Rx(a);
  Vec6 w;
  ASSERT_EQ(g.Step(x, ControlReference{}, {}, &w), ControlStatus::kOk);
  // w_e = -k_R sin(a); tau = K_P w_e + K_I w_e dt (first step, derivative off).
  const double we = -p.gains.kr.x() * std::sin(a);
  EXPECT_NEAR(w[3], p.gains.rate_p.x() * we + p.gains.rate_i.x() * we * dt, 1e-12);
  EXPECT_LT(w[3], 0);
}

TEST(RatePid, HoldsTheIntegralOfASaturatedChannel) {
  GeometricGains gg;
  gg.rate_p.setZero();
  gg.rate_d.setZero();
  gg.rate_i = Vec3(1, 1, 1);
  RatePid pid;
  pid.Configure(gg, 0.01);
  const Vec3 e(1, 1, -1);
  for (int k = 0; k < 10; ++k) pid.Step(e, {1, -1, -1});
  // x: saturated high, positive error -> held; y: saturated low, positive error -> integrates
  // (it unwinds the saturation); z: saturated low, negative error -> held.
  EXPECT_EQ(pid.integral_term().x(), 0.0);
  EXPECT_NEAR(pid.integral_term().y(), 0.1, 1e-12);
  EXPECT_EQ(pid.integral_term().z(), 0.0);
  for (int k = 0; k < 1000; ++k) pid.Step(e, {0, 0, 0});
  EXPECT_NEAR(pid.integral_term().x(), gg.rate_i_limit.x(), 1e-12);  // bounded
}

TEST(GeometricController, RefusesNonFiniteInput) {
  GeometricController g;
  g.Configure(Params());
  ControlState x;
  x.v.x() = NAN;
  Vec6 w = Vec6::Constant(7);
  EXPECT_EQ(g.Step(x, ControlReference{}, {}, &w), ControlStatus::kInvalidInput);
  EXPECT_EQ(w[0], 7);  // untouched
}

TEST(VehicleParams, ShippedFileLoadsAndErrorsNameTheFile) {
  VehicleParams p;
  std::string err;
  ASSERT_TRUE(LoadVehicleParams(std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json", &p, &err)) << err;
  EXPECT_NEAR(p.mass_kg, 1.85, 1e-12);
  EXPECT_FALSE(ParseVehicleParams("{\"mass_kg\": 1.8, \"geometric\": {\"kpp\": [1,1,1]}}", "v.json", &p, &err));
  EXPECT_NE(err.find("v.json"), std::string::npos);
  EXPECT_NE(err.find("geometric.kpp"), std::string::npos);
  EXPECT_FALSE(ParseVehicleParams("{\n  \"mass_kg\": 1.8,\n  oops\n}", "v.json", &p, &err));
  EXPECT_NE(err.find("v.json:3:"), std::string::npos) << err;
  EXPECT_FALSE(ParseVehicleParams("{\"l1\": {\"cutoff_hz\": [60,1,1,1,1,1]}}", "v.json", &p, &err));
  EXPECT_NE(err.find("Nyquist"), std::string::npos) << err;
}

TEST(ControllerKind, FourNamesAndAClearError) {
  ControllerKind k;
  std::string err;
  ASSERT_TRUE(ParseControllerKind("proposed", &k, &err));
  EXPECT_TRUE(k.l1 && k.nonlinear);
  ASSERT_TRUE(ParseControllerKind("l1-lca", &k, &err));
  EXPECT_TRUE(k.l1 && !k.nonlinear);
  EXPECT_FALSE(ParseControllerKind("pid", &k, &err));
  EXPECT_NE(err.find("proposed"), std::string::npos);
}

// The whole real-time step (geometric + L1 + allocator) never allocates, for every
// configuration, including steps with saturation and a refused (NaN) state.
TEST(FlightController, StepNeverAllocates) {
  ModelFile model;
  std::string err;
  ASSERT_TRUE(LoadModelFile(std::string(FLOAT_SOURCE_DIR) + "/data/model.json", &model, &err)) << err;
  VehicleParams params;
  ASSERT_TRUE(LoadVehicleParams(std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json", &params, &err)) << err;
  AllocatorConfig cfg;
  cfg.limits = DefaultLimits(model);
  for (const char* name : kControllerNames) {
    ControllerKind kind;
    ASSERT_TRUE(ParseControllerKind(name, &kind, &err));
    auto alloc = sim::DefaultAllocatorFactory("fast")(kind.nonlinear, model, cfg, &err);
    ASSERT_TRUE(alloc) << err;
    FlightController c;
    ASSERT_TRUE(c.Configure(kind, params, std::move(alloc), &err)) << err;
    ControlState x;
    x.p = Vec3(0, 0, 1);
    Vec6 u0;
    u0 << 0.5, 0.5, 0, 0, 0, 0;
    c.Reset(x, u0);
    ControlReference r;
    r.p = x.p;
    ControlOutput out;
    size_t count = 0;
    {
      test::AllocationGuard guard;
      for (int k = 0; k < 200; ++k) {
        x.p.x() = 0.002 * k;         // a growing error, saturating near the end
        x.v.z() = 0.01 * std::sin(k);
        x.w = Vec3(0.01, -0.02, 0.005) * std::cos(0.3 * k);
        c.Step(x, r, &out);
      }
      x.v.x() = NAN;
      EXPECT_EQ(c.Step(x, r, &out), ControlStatus::kInvalidInput);
      count = guard.count();
    }
    EXPECT_EQ(count, 0u) << name;
  }
}

}  // namespace
}  // namespace flt
