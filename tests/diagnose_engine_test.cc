// The diagnosis engine on its own: distribution tails against closed forms, and a table that
// has nothing to do with the FLOAT bench (other column names, another model), to show the
// engine is generic: the cause is found by the column's name, whatever it is.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "ident/diagnose/engine.h"
#include "ident/diagnose/stats.h"

namespace flt::diagnose {
namespace {

TEST(DiagnoseStats, FSurvivalMatchesClosedForms) {
  // d1 = 2: P(F > f) = (1 + 2 f / d2)^(-d2 / 2) exactly.
  for (double d2 : {3.0, 10.0, 57.0, 400.0})
    for (double f : {0.1, 1.0, 3.5, 12.0, 40.0})
      EXPECT_NEAR(FSurvival(f, 2, d2), std::pow(1 + 2 * f / d2, -d2 / 2), 1e-12 + 1e-9 * std::pow(1 + 2 * f / d2, -d2 / 2));
  // d1 = d2 = 1: F = T^2 with T Cauchy: P(F > f) = 1 - (2/pi) atan(sqrt(f)).
  for (double f : {0.01, 0.5, 1.0, 9.0, 1e4}) EXPECT_NEAR(FSurvival(f, 1, 1), 1 - 2 / M_PI * std::atan(std::sqrt(f)), 1e-12);
  // Large d2: F(1, d2) -> Z^2.
  EXPECT_NEAR(FSurvival(1.959964 * 1.959964, 1, 1e6), 0.05, 1e-4);
  EXPECT_DOUBLE_EQ(FSurvival(0, 1, 10), 1.0);
}

// A generic table: a pump's flow from its speed and valve opening, with channels the model
// does not use. Truth: flow = 1 + 2 speed - 0.5 valve^2, times (1 + k (supply - 24)) when
// `hidden` is set.
Problem PumpProblem(bool hidden, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> sp(0.5, 1.5), va(0, 2), sup(22, 26);
  std::normal_distribution<double> nz(0, 0.02);
  const int n = 300;
  Problem p;
  p.component = "flow";
  p.unit = "l/s";
  p.names = {"speed", "valve", "supply_V", "humidity", "clock"};
  p.units = {"1", "1", "V", "%", "s"};
  p.inputs = {0, 1};
  p.channels = {2, 3, 4};
  p.time = 4;
  p.x.resize(n, 5);
  p.y.resize(n);
  double supply = sup(rng);
  for (int i = 0; i < n; ++i) {
    if (i % 25 == 0) supply = sup(rng);
    const double s = sp(rng), v = va(rng);
    p.x.row(i) << s, v, supply + 0.01 * nz(rng), 40 + 10 * std::sin(i / 30.0) + nz(rng), 2.0 * i;
    const double clean = 1 + 2 * s - 0.5 * v * v;
    p.y[i] = clean * (hidden ? 1 + 0.004 * (supply - 24) : 1.0) + nz(rng);
  }
  p.model = {{{}, 1.0}, {{{0, 1}}, 2.0}, {{{1, 2}}, -0.5}};
  return p;
}

TEST(DiagnoseEngine, FindsAGainInAChannelOfAnyName) {
  int found = 0;
  for (int s = 1; s <= 10; ++s) {
    Diagnosis d;
    std::string err;
    ASSERT_TRUE(Diagnose(PumpProblem(true, s), Options{}, &d, &err)) << err;
    ASSERT_FALSE(d.findings.empty()) << "seed " << s;
    const Finding& f = d.findings[0];
    // The cause is named by the channel; the form may be the gain or its largest part (the
    // interaction with speed), which the noise can rank either way.
    const bool names_supply = std::find(f.variables.begin(), f.variables.end(), "supply_V") != f.variables.end();
    if (names_supply && !f.ambiguous) ++found;
    std::printf("[engine] seed %d: %s%s\n", s, f.hypothesis.id.c_str(), f.ambiguous ? " (ambiguous)" : "");
    EXPECT_LT(f.rmse_after, f.rmse_before);
    // The extension carries the gain as monomials in supply_V (one per model term).
    bool uses = false;
    for (const auto& t : d.refit_model)
      for (const auto& k : t.factors) uses |= d.problem.names[k.var] == "supply_V";
    EXPECT_TRUE(uses);
  }
  EXPECT_EQ(found, 10);
}

TEST(DiagnoseEngine, NothingWhenTheModelIsRight) {
  for (int s = 1; s <= 10; ++s) {
    Diagnosis d;
    std::string err;
    ASSERT_TRUE(Diagnose(PumpProblem(false, 100 + s), Options{}, &d, &err)) << err;
    EXPECT_TRUE(d.findings.empty()) << "seed " << s << ": " << d.findings[0].hypothesis.id;
    // White residuals of a right model: lag-1 autocorrelation within noise (|z| < 4).
    EXPECT_LT(std::abs(d.residuals.lag1) * std::sqrt(300.0), 4.0);
  }
}

// The dictionary is extensible: a hypothesis added by the caller (a derived column, here the
// square root of the humidity) competes with the built-in ones under the same guarantee.
TEST(DiagnoseEngine, UserHypothesesExtendTheDictionary) {
  Problem p = PumpProblem(false, 3);
  for (int i = 0; i < p.y.size(); ++i) p.y[i] += 0.02 * std::sqrt(p.x(i, 3));  // hidden: 0.02 sqrt(humidity)
  Options opt;
  opt.dictionary.extensions.push_back([](Problem* q, std::vector<Hypothesis>* hs, std::vector<DerivedColumn>* derived) {
    Eigen::MatrixXd x(q->x.rows(), q->x.cols() + 1);
    x << q->x, q->x.col(3).cwiseSqrt();
    q->x = x;
    q->names.push_back("sqrt_humidity");
    q->units.push_back("%^0.5");
    q->words.resize(q->names.size(), "");
    derived->push_back({"sqrt_humidity", "%^0.5", "sqrt(humidity)", 3});
    Hypothesis h;
    h.id = "custom:sqrt_humidity";
    h.family = Family::kCustom;
    h.cause = "humidity acts through its square root";
    h.form = "sqrt_humidity";
    h.vars = {3};
    h.terms = {{{{static_cast<int>(q->names.size()) - 1, 1}}, 1.0}};
    h.needs_control = true;
    hs->push_back(h);
  });
  Diagnosis d;
  std::string err;
  ASSERT_TRUE(Diagnose(p, opt, &d, &err)) << err;
  ASSERT_FALSE(d.findings.empty());
  // sqrt and the built-in linear offset in humidity are nearly collinear over 30..50 %: either
  // names the cause (humidity); the custom one must at least be in the running.
  EXPECT_NE(std::find(d.findings[0].variables.begin(), d.findings[0].variables.end(), "humidity"),
            d.findings[0].variables.end());
  ASSERT_EQ(d.derived.back().name, "sqrt_humidity");
}

TEST(DiagnoseEngine, RefusesTooFewRows) {
  Problem p = PumpProblem(false, 1);
  p.x.conservativeResize(5, Eigen::NoChange);
  p.y.conservativeResize(5);
  Diagnosis d;
  std::string err;
  EXPECT_FALSE(Diagnose(p, Options{}, &d, &err));
  EXPECT_NE(err.find("at least 10"), std::string::npos) << err;
}

}  // namespace
}  // namespace flt::diagnose
