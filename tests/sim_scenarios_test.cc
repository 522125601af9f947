// Closed loop: the paper's qualitative results (Section VII) on the short scenario variants.
// Margins: each ordering is asserted with a factor well outside the seed-to-seed spread of
// the metric (estimator noise moves these metrics by a few percent; we ask for 15-50%), so a
// pass means the effect, not the noise.
#include <gtest/gtest.h>

#include "sim/flight/flight_sim.h"
#include "tests/sim_test_model.h"

namespace flt::sim {
namespace {

class Scenarios : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::string err;
    ok_ = test::LoadSimTestInputs(&model_, &params_, &err);
    err_ = err;
  }
  FlightResult Fly(const std::string& scenario, const std::string& controller) {
    EXPECT_TRUE(ok_) << err_;
    FlightOptions fo;
    fo.log = false;
    return test::FlyShort(scenario, controller, model_, params_, fo);
  }
  static ModelFile model_;
  static VehicleParams params_;
  static bool ok_;
  static std::string err_;
};
ModelFile Scenarios::model_;
VehicleParams Scenarios::params_;
bool Scenarios::ok_ = false;
std::string Scenarios::err_;

TEST_F(Scenarios, EightShapeProposedHasTheLowestPositionRmse) {
  const double p = Fly("8-shape", "proposed").metrics.at("pos_rmse_mm");
  for (const char* c : {"lca", "l1-lca", "nlca"}) {
    const FlightResult r = Fly("8-shape", c);
    ASSERT_TRUE(r.success) << c << ": " << r.failure;
    EXPECT_LT(p, 0.85 * r.metrics.at("pos_rmse_mm")) << c;
  }
}

TEST_F(Scenarios, PitchTransitionNonlinearAllocationCutsAltitudeDeviation) {
  const FlightResult lca = Fly("pitch-transition", "lca"), nlca = Fly("pitch-transition", "nlca");
  ASSERT_TRUE(nlca.success) << nlca.failure;
  // The linear allocator ignores the deflection-induced thrust loss; either it fails outright
  // or its altitude deviation is at least twice the nonlinear one.
  if (lca.success) {
    EXPECT_LT(2 * nlca.metrics.at("max_abs_ez_mm"), lca.metrics.at("max_abs_ez_mm"));
  }
  const FlightResult prop = Fly("pitch-transition", "proposed");
  EXPECT_LT(prop.metrics.at("max_abs_ez_mm"), nlca.metrics.at("max_abs_ez_mm"));
}

TEST_F(Scenarios, TableOverflightL1CutsTheGroundEffectError) {
  const FlightResult n = Fly("table-overflight", "nlca"), p = Fly("table-overflight", "proposed");
  ASSERT_TRUE(n.metrics.count("max_abs_ez_table_mm")) << "never over the table";
  EXPECT_LT(p.metrics.at("max_abs_ez_table_mm"), 0.5 * n.metrics.at("max_abs_ez_table_mm"));
  EXPECT_LT(std::abs(p.metrics.at("steady_ez_mm")), 0.25 * std::abs(n.metrics.at("steady_ez_mm")));
}

TEST_F(Scenarios, Payload200gL1ControllersHoldWithAFractionOfTheSag) {
  for (const char* l1 : {"l1-lca", "proposed"}) {
    const FlightResult r = Fly("payload-200g", l1);
    EXPECT_TRUE(r.success) << l1 << ": " << r.failure;
    for (const char* plain : {"lca", "nlca"}) {
      const FlightResult q = Fly("payload-200g", plain);
      // Without L1 the position loop (no integrator) sags by dm g / (m kp kv) ~ 120 mm.
      EXPECT_LT(3 * r.metrics.at("max_abs_ez_mm"), q.metrics.at("max_abs_ez_mm")) << l1 << " vs " << plain;
    }
  }
}

TEST_F(Scenarios, LongHoverL1RemovesTheMeanAltitudeError) {
  const FlightResult n = Fly("long-hover", "nlca"), p = Fly("long-hover", "proposed");
  EXPECT_LT(std::abs(p.metrics.at("mean_ez_mm")), 0.2 * std::abs(n.metrics.at("mean_ez_mm")));
}

TEST_F(Scenarios, TetherReachesOver5NLevel) {
  const FlightResult r = Fly("tether", "proposed");
  EXPECT_GT(r.metrics.at("max_tether_level_N"), 5.0);  // while |roll|, |pitch| < 2.5 deg
}

TEST_F(Scenarios, DrawerProposedOpensAndClosesWithinTheClearance) {
  const FlightResult r = Fly("drawer", "proposed");
  EXPECT_TRUE(r.success) << r.failure;
  EXPECT_LT(r.metrics.at("max_off_axis_mm"), 10.0);  // half the 2 cm clearance
}

}  // namespace
}  // namespace flt::sim
