// The linear baseline (ident/fit/linear_baseline.h) and the lca allocator that inverts it
// (runtime/alloc/lca.h): the fit recovers a linear truth, is stored in the model file, and the
// closed form inverts its own model; a model without it is refused by name.
#include <gtest/gtest.h>

#include <random>

#include "ident/fit/linear_baseline.h"
#include "runtime/alloc/lca.h"
#include "tests/alloc_test_util.h"

namespace flt {
namespace {

using test::DefaultConfig;
using test::RepoModel;

// Noise-free data from known linear coefficients: the least-squares fit must return them to
// rounding (relative 1e-9: the columns are scaled to unit magnitude, well conditioned).
TEST(LinearBaseline, FitRecoversALinearTruth) {
  const double fz[3] = {-13.0, 30.3, 30.6}, tz[3] = {-0.05, 0.77, -0.62};
  const double cu[3] = {-0.05, 0.25, 0.01}, cl[3] = {-0.03, 0.08, 0.16};
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> eta(0.4, 0.6), defl(-45, 45);
  std::vector<ComponentData> data(4);
  const char* names[4] = {"Fz", "Tz", "Fx_upper", "Fx_lower"};
  for (int c = 0; c < 4; ++c) {
    ComponentData& d = data[c];
    d.name = names[c];
    const int n = 80;
    d.x = Eigen::MatrixXd::Zero(n, kNumInputs);
    d.y.resize(n);
    for (int r = 0; r < n; ++r) {
      for (int v = 0; v < kNumInputs; ++v) d.x(r, v) = v < 2 ? eta(rng) : defl(rng);
      const double e1 = d.x(r, 0), e2 = d.x(r, 1);
      const double* k = c == 0 ? fz : c == 1 ? tz : c == 2 ? cu : cl;
      const double mult = c == 2 ? d.x(r, kTheta1) : c == 3 ? d.x(r, kTheta2) : 1.0;
      d.y[r] = mult * (k[0] + k[1] * e1 + k[2] * e2);
    }
  }
  nlohmann::json out;
  std::string err;
  ASSERT_TRUE(FitLinearBaseline(data, &out, &err)) << err;
  EXPECT_EQ(out["format"], kLinearBaselineFormat);
  const double* truth[4] = {fz, tz, cu, cl};
  for (int c = 0; c < 4; ++c) {
    const auto& comp = out["components"][names[c]];
    EXPECT_NEAR(comp["r2"].get<double>(), 1.0, 1e-12);
    ASSERT_EQ(comp["terms"].size(), 3u);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(comp["terms"][k]["coef"].get<double>(), truth[c][k], 1e-9 * (1 + std::abs(truth[c][k])))
          << names[c] << " " << comp["terms"][k]["monomial"];
  }
  // A model file carrying it parses into the runtime form, which reproduces the truth.
  ModelFile m = RepoModel();
  m.extra[kLinearBaselineKey] = out;
  LinearBaseline lin;
  ASSERT_TRUE(lin.Parse(m, &err)) << err;
  Vec6 u;
  u << 0.45, 0.55, 10, -20, 30, 5;
  const Vec6 w = lin.Wrench(u);
  const double gu = cu[0] + cu[1] * u[0] + cu[2] * u[1], gl = cl[0] + cl[1] * u[0] + cl[2] * u[1];
  EXPECT_NEAR(w[2], fz[0] + fz[1] * u[0] + fz[2] * u[1], 1e-8);
  EXPECT_NEAR(w[0], gu * u[2] + gl * u[3], 1e-8);
  EXPECT_NEAR(w[3], -(m.z_upper_m * gu * u[4] + m.z_lower_m * gl * u[5]), 1e-8);
}

TEST(LinearBaseline, FitNamesWhatIsMissing) {
  std::vector<ComponentData> data(1);
  data[0].name = "Fz";
  data[0].x = Eigen::MatrixXd::Constant(10, kNumInputs, 0.5);
  data[0].y = Eigen::VectorXd::Constant(10, 18.0);
  nlohmann::json out;
  std::string err;
  EXPECT_FALSE(FitLinearBaseline(data, &out, &err));
  EXPECT_NE(err.find("separate the throttles"), std::string::npos) << err;
  data[0].x.col(0).setLinSpaced(0.4, 0.6);
  for (int r = 0; r < 10; ++r) data[0].x(r, 1) = 0.4 + 0.02 * ((r * 7) % 10);
  EXPECT_FALSE(FitLinearBaseline(data, &out, &err));
  EXPECT_NE(err.find("Tz"), std::string::npos) << err;
}

// The repository's model file carries the fit of the same bench data; lca inverts that linear
// model exactly (to rounding) for any setting inside the limits.
TEST(Lca, InvertsItsOwnLinearModelInsideTheLimits) {
  const ModelFile m = RepoModel();
  ASSERT_TRUE(m.extra.contains(kLinearBaselineKey)) << "data/model.json should carry the linear baseline";
  LinearBaseline lin;
  std::string err;
  ASSERT_TRUE(lin.Parse(m, &err)) << err;
  const ActuatorLimits L = DefaultLimits(m);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> s(0.1, 0.9);
  for (int k = 0; k < 200; ++k) {
    Vec6 u;
    for (int i = 0; i < 6; ++i) u[i] = L.min[i] + s(rng) * (L.max[i] - L.min[i]);
    Vec6 back;
    lin.Solve(lin.Wrench(u), L.min, L.max, &back);
    EXPECT_LT((back - u).cwiseAbs().maxCoeff(), 1e-9) << u.transpose();
  }
}

TEST(Lca, ClipsToTheBoundsAndKeepsAFixedActuator) {
  const ModelFile m = RepoModel();
  LinearBaseline lin;
  std::string err;
  ASSERT_TRUE(lin.Parse(m, &err)) << err;
  ActuatorLimits L = DefaultLimits(m);
  Vec6 u;
  lin.Solve((Vec6() << 50, -50, 100, 0, 0, 1).finished(), L.min, L.max, &u);
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(u[i] >= L.min[i] && u[i] <= L.max[i]) << "u" << i << " = " << u[i];
  EXPECT_EQ(u[kEta1], L.max[kEta1]) << "100 N needs more than full throttle";
  EXPECT_EQ(u[kEta2], L.max[kEta2]);
  EXPECT_EQ(u[kTheta1], L.max[kTheta1]) << "50 N along x needs more than full deflection";
  L.min[kTheta1] = L.max[kTheta1] = 7.0;
  lin.Solve((Vec6() << 1, 0, 18, 0, 0.05, 0).finished(), L.min, L.max, &u);
  EXPECT_EQ(u[kTheta1], 7.0);
}

TEST(Lca, RefusesAModelWithoutTheLinearBaseline) {
  ModelFile m = RepoModel();
  m.extra.erase(kLinearBaselineKey);
  std::string err;
  EXPECT_EQ(MakeAllocator("lca", m, DefaultConfig(m), &err), nullptr);
  EXPECT_NE(err.find("linear_baseline"), std::string::npos) << err;
  // The fast backend does not need it (it restarts from the box centre instead).
  auto fast = MakeAllocator("fast", m, DefaultConfig(m), &err);
  ASSERT_TRUE(fast) << err;
  AllocationResult r;
  EXPECT_EQ(fast->Allocate((Vec6() << 0, 0, 18.15, 0, 0, 0).finished(), INFINITY, &r), AllocStatus::kOk);
  m.extra[kLinearBaselineKey] = {{"format", kLinearBaselineFormat}, {"version", 1}, {"components", {{"Fz", 1}}}};
  EXPECT_EQ(MakeAllocator("lca", m, DefaultConfig(m), &err), nullptr);
  EXPECT_NE(err.find("Fz"), std::string::npos) << err;
}

}  // namespace
}  // namespace flt
