// The 6-DoF wrench model: analytic Jacobian against automatic differentiation (ceres::Jet) of
// the templated evaluation, the allocator's flattened model (value, Jacobian and second
// derivatives) against the reference, and the refusals a user relies on.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "runtime/alloc/compiled_wrench.h"
#include "runtime/model/model_file.h"
#include "runtime/model/wrench_model.h"

namespace flt {
namespace {

using Jet6 = ceres::Jet<double, 6>;

ModelFile RepoModel() {
  ModelFile m;
  std::string err;
  EXPECT_TRUE(LoadModelFile(std::string(FLOAT_SOURCE_DIR) + "/data/model.json", &m, &err)) << err;
  return m;
}

// A model with cubic terms, mixed three-factor terms and an auxiliary channel (battery
// voltage), so that every code path of the evaluation is exercised, not only the fitted ones.
ModelFile RichModel() {
  const char* text = R"({
    "format": "float-wrench-model", "version": 1,
    "auxiliary": [{"name": "vbat", "unit": "V"}],
    "geometry": {"z_upper_m": 0.075, "z_lower_m": -0.105},
    "components": {
      "Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [
        {"monomial": "1", "coef": 0.3}, {"monomial": "eta1", "coef": 5.1}, {"monomial": "eta2^2", "coef": 29.0},
        {"monomial": "eta1*eta2*vbat", "coef": 0.4}, {"monomial": "theta1^2", "coef": -3e-4},
        {"monomial": "delta2^3", "coef": 1e-6}, {"monomial": "eta1*theta2*delta1", "coef": 2e-5}]},
      "Tz": {"r2": 1, "rmse": 0, "n": 1, "terms": [
        {"monomial": "eta1", "coef": 0.7}, {"monomial": "eta2", "coef": -0.6}, {"monomial": "eta1^2*theta1", "coef": 0.004},
        {"monomial": "delta1*delta2", "coef": 1e-6}, {"monomial": "vbat^2", "coef": 1e-4}]},
      "Fx_upper": {"r2": 1, "rmse": 0, "n": 1, "odd_in": "theta1", "terms": [
        {"monomial": "theta1", "coef": -0.01}, {"monomial": "eta1*theta1", "coef": 0.26},
        {"monomial": "theta1^2", "coef": -0.0014}, {"monomial": "eta2*theta1^3", "coef": 1e-7},
        {"monomial": "eta1*eta2*theta1", "coef": 0.02}]},
      "Fx_lower": {"r2": 1, "rmse": 0, "n": 1, "odd_in": "theta2", "terms": [
        {"monomial": "eta1*theta2", "coef": 0.085}, {"monomial": "eta2*theta2", "coef": 0.19},
        {"monomial": "theta2^2", "coef": -0.0016}]}
    }})";
  ModelFile m;
  std::string err;
  EXPECT_TRUE(ParseModelFile(text, "rich.json", &m, &err)) << err;
  return m;
}

Vec6 RandomU(std::mt19937& rng) {
  std::uniform_real_distribution<double> eta(0.35, 0.65), defl(-50, 50);
  Vec6 u;
  u << eta(rng), eta(rng), defl(rng), defl(rng), defl(rng), defl(rng);
  // Keep away from the odd symmetry's kink at 0, where second derivatives jump (the value
  // and first derivatives are continuous there; that case has its own test).
  for (int i = 2; i < 6; ++i)
    if (std::abs(u[i]) < 1) u[i] += u[i] < 0 ? -1 : 1;
  return u;
}

// Jacobian by forward-mode automatic differentiation of the templated Wrench<T>.
Mat6 AutodiffJacobian(const WrenchModel& model, const Vec6& u, const double* aux) {
  Jet6 x[6], w[6];
  for (int i = 0; i < 6; ++i) x[i] = Jet6(u[i], i);
  EXPECT_EQ(model.Wrench(x, aux, w), EvalStatus::kOk);
  Mat6 J;
  for (int k = 0; k < 6; ++k) J.row(k) = w[k].v.transpose();
  return J;
}

void CheckJacobian(const ModelFile& file, const double* aux) {
  WrenchModel model;
  std::string err;
  ASSERT_TRUE(model.Configure(file, &err)) << err;
  std::mt19937 rng(7);
  for (int t = 0; t < 300; ++t) {
    const Vec6 u = RandomU(rng);
    Vec6 w;
    Mat6 J;
    ASSERT_EQ(model.WrenchJacobian(u, aux, &w, &J), EvalStatus::kOk);
    const Mat6 Jad = AutodiffJacobian(model, u, aux);
    Vec6 w_plain;
    ASSERT_EQ(model.Wrench(u.data(), aux, w_plain.data()), EvalStatus::kOk);
    // Same arithmetic up to rounding: relative 1e-12 of the entry's scale.
    for (int k = 0; k < 6; ++k) {
      EXPECT_NEAR(w[k], w_plain[k], 1e-12 * (1 + std::abs(w_plain[k])));
      for (int j = 0; j < 6; ++j)
        EXPECT_NEAR(J(k, j), Jad(k, j), 1e-12 * (1 + Jad.row(k).cwiseAbs().maxCoeff())) << "d w" << k << " / d u" << j;
    }
  }
}

TEST(WrenchModel, JacobianMatchesAutodiffOnTheFittedModel) { CheckJacobian(RepoModel(), nullptr); }

TEST(WrenchModel, JacobianMatchesAutodiffWithCubicMixedAndAuxiliaryTerms) {
  const double vbat = 15.6;
  CheckJacobian(RichModel(), &vbat);
}

TEST(WrenchModel, ComposesTorquesFromTheSplitForcesAndArms) {
  const ModelFile file = RepoModel();
  WrenchModel model;
  std::string err;
  ASSERT_TRUE(model.Configure(file, &err)) << err;
  Vec6 u;
  u << 0.5, 0.52, 12, -7, 20, 9;
  Vec6 w;
  ASSERT_EQ(model.Wrench(u.data(), nullptr, w.data()), EvalStatus::kOk);
  double x[kMaxVars] = {u[0], u[1], u[2], u[3], u[4], u[5]};
  const double fxu = model.fx_upper().Eval(x), fxl = model.fx_lower().Eval(x);
  x[kTheta1] = u[kDelta1];
  x[kTheta2] = u[kDelta2];
  const double fyu = model.fx_upper().Eval(x), fyl = model.fx_lower().Eval(x);
  EXPECT_DOUBLE_EQ(w[0], fxu + fxl);
  EXPECT_DOUBLE_EQ(w[1], fyu + fyl);
  EXPECT_DOUBLE_EQ(w[3], -(file.z_upper_m * fyu + file.z_lower_m * fyl));
  EXPECT_DOUBLE_EQ(w[4], file.z_upper_m * fxu + file.z_lower_m * fxl);
  // Vehicle symmetry: the y axis is the x axis with delta in place of theta.
  Vec6 swapped = u;
  std::swap(swapped[kTheta1], swapped[kDelta1]);
  std::swap(swapped[kTheta2], swapped[kDelta2]);
  Vec6 ws;
  ASSERT_EQ(model.Wrench(swapped.data(), nullptr, ws.data()), EvalStatus::kOk);
  EXPECT_DOUBLE_EQ(ws[0], w[1]);
  EXPECT_DOUBLE_EQ(ws[4], -w[3]);
}

TEST(WrenchModel, SurfaceForcesAreOddInTheirDeflection) {
  WrenchModel model;
  std::string err;
  ASSERT_TRUE(model.Configure(RepoModel(), &err)) << err;
  Vec6 u, m;
  u << 0.5, 0.5, 20, 0, 0, 0;
  m << 0.5, 0.5, -20, 0, 0, 0;
  Vec6 wu, wm;
  model.Wrench(u.data(), nullptr, wu.data());
  model.Wrench(m.data(), nullptr, wm.data());
  EXPECT_NEAR(wu[0], -wm[0], 1e-12);
  EXPECT_GT(wu[0], 0.5);  // a positive deflection pushes along +x (DESIGN.md)
}

// The solver's flattened model must be the same function: value and Jacobian to rounding,
// and S = sum_k e_k d2w_k/du2 equal to central differences of the autodiff Jacobian. For a
// polynomial of degree <= 3 the central difference of its derivative is exact but for
// rounding, about eps * |J| / h = 1e-16 * 50 / 1e-4 ~ 5e-11, hence the 1e-7 tolerance.
void CheckCompiled(const ModelFile& file, const double* aux) {
  WrenchModel model;
  CompiledWrench cw;
  std::string err;
  ASSERT_TRUE(model.Configure(file, &err)) << err;
  ASSERT_TRUE(cw.Build(model, &err)) << err;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ue(-1, 1);
  for (int t = 0; t < 200; ++t) {
    const Vec6 u = RandomU(rng);
    Vec6 e;
    for (int i = 0; i < 6; ++i) e[i] = ue(rng);
    Vec6 w_ref, w;
    Mat6 J_ref, J, S;
    ASSERT_EQ(model.WrenchJacobian(u, aux, &w_ref, &J_ref), EvalStatus::kOk);
    ASSERT_TRUE(cw.Eval(u, aux, &w, &J, &e, &S));
    EXPECT_LT((w - w_ref).cwiseAbs().maxCoeff(), 1e-11);
    EXPECT_LT((J - J_ref).cwiseAbs().maxCoeff(), 1e-11);
    Mat6 fd;
    for (int j = 0; j < 6; ++j) {
      const double h = j < 2 ? 1e-6 : 1e-4;
      Vec6 up = u, um = u;
      up[j] += h;
      um[j] -= h;
      fd.col(j) = ((AutodiffJacobian(model, up, aux) - AutodiffJacobian(model, um, aux)) / (2 * h)).transpose() * e;
    }
    EXPECT_LT((S - fd).cwiseAbs().maxCoeff(), 1e-7 * (1 + S.cwiseAbs().maxCoeff())) << "at u = " << u.transpose();
    EXPECT_LT((S - S.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    Mat6 S_alone;
    ASSERT_TRUE(cw.Hessian(u, aux, e, &S_alone));
    EXPECT_LT((S_alone - S).cwiseAbs().maxCoeff(), 1e-12 * (1 + S.cwiseAbs().maxCoeff()));
  }
}

TEST(CompiledWrench, MatchesTheModelWithSecondDerivatives) { CheckCompiled(RepoModel(), nullptr); }

TEST(CompiledWrench, MatchesTheModelWithCubicMixedAndAuxiliaryTerms) {
  const double vbat = 15.1;
  CheckCompiled(RichModel(), &vbat);
}

TEST(WrenchModel, RefusesEvaluationWithoutTheAuxiliaryValuesItNeeds) {
  WrenchModel model;
  CompiledWrench cw;
  std::string err;
  ASSERT_TRUE(model.Configure(RichModel(), &err)) << err;
  ASSERT_TRUE(cw.Build(model, &err)) << err;
  EXPECT_EQ(model.num_auxiliary(), 1);
  Vec6 u = Vec6::Constant(0.5), w;
  Mat6 J;
  EXPECT_EQ(model.Wrench(u.data(), nullptr, w.data()), EvalStatus::kMissingAuxiliary);
  EXPECT_EQ(model.WrenchJacobian(u, nullptr, &w, &J), EvalStatus::kMissingAuxiliary);
  EXPECT_FALSE(cw.Eval(u, nullptr, &w, &J, nullptr, nullptr));
  WrenchModel unconfigured;
  EXPECT_EQ(unconfigured.Wrench(u.data(), nullptr, w.data()), EvalStatus::kNotConfigured);
}

TEST(WrenchModel, RefusesAModelWhoseSurfaceForceUsesTheOtherSurface) {
  ModelFile file = RepoModel();
  TermInfo t;
  std::string err;
  ASSERT_TRUE(ParseMonomial("theta2", [&](std::string_view n) { return file.index_of(n); }, &t.monomial, &err));
  t.coef = 0.01;
  file.components["Fx_upper"].odd_in.clear();
  file.components["Fx_upper"].terms.push_back(t);
  WrenchModel model;
  EXPECT_FALSE(model.Configure(file, &err));
  EXPECT_NE(err.find("Fx_upper"), std::string::npos) << err;
  EXPECT_NE(err.find("theta2"), std::string::npos) << err;
  file.components.erase("Tz");
  EXPECT_FALSE(model.Configure(file, &err));
  EXPECT_NE(err.find("Tz"), std::string::npos) << err;
}

}  // namespace
}  // namespace flt
