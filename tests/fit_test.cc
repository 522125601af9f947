// Identification: coefficient recovery with calibrated standard errors, pruning rates, the
// differential split, robust loss, single-rotor logs.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ident/fit/component_fit.h"
#include "ident/identify.h"
#include "ident/io/bench_log.h"
#include "ident/split.h"
#include "sim/bench/bench_simulator.h"

namespace flt {
namespace {

const std::vector<std::string> kNames(kInputNames.begin(), kInputNames.end());

// A known polynomial truth for Fz over the six inputs (deg and fraction units, N).
struct Truth {
  std::vector<std::pair<Monomial, double>> terms;
  double operator()(const Eigen::RowVectorXd& x) const {
    double v = 0;
    for (auto& [m, c] : terms) {
      double p = c;
      for (int i = 0; i < m.num_factors; ++i) p *= std::pow(x[m.var[i]], m.pow[i]);
      v += p;
    }
    return v;
  }
};

Truth PolyTruth() {
  Truth t;
  t.terms = {{MakeMonomial({}), -1.0},
             {MakeMonomial({{kEta1, 1}}), 8.0},
             {MakeMonomial({{kEta2, 1}}), 7.0},
             {MakeMonomial({{kEta1, 2}}), 30.0},
             {MakeMonomial({{kEta2, 2}}), 26.0},
             {MakeMonomial({{kTheta1, 2}}), -4e-4},
             {MakeMonomial({{kTheta2, 2}}), -3.5e-4},
             {MakeMonomial({{kDelta1, 2}}), -4e-4},
             {MakeMonomial({{kDelta2, 2}}), -3.5e-4}};
  return t;
}

ComponentData MakeData(const Truth& truth, int n, double sigma, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> eta(0.4, 0.6), defl(-45, 45);
  std::normal_distribution<double> noise(0, sigma);
  ComponentData d;
  d.name = "Fz";
  d.unit = "N";
  d.inputs = {0, 1, 2, 3, 4, 5};
  d.x.resize(n, kNumInputs);
  d.y.resize(n);
  for (int r = 0; r < n; ++r) {
    d.x.row(r) << eta(rng), eta(rng), defl(rng), defl(rng), defl(rng), defl(rng);
    d.y[r] = truth(d.x.row(r)) + noise(rng);
  }
  return d;
}

double TrueCoef(const Truth& t, const Monomial& m) {
  for (auto& [tm, c] : t.terms)
    if (tm == m) return c;
  return 0.0;
}

// The standard errors are calibrated: over many data sets, about 68 % of the coefficients lie
// within 1 SE of the truth and 95 % within 2 SE (binomial limits: +-3.3 sigma of the count).
TEST(Fit, CoefficientsRecoveredWithinCalibratedStandardErrors) {
  const Truth truth = PolyTruth();
  FitSettings s;
  s.prune = false;
  int within1 = 0, within2 = 0, total = 0;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    ComponentData d = MakeData(truth, 600, 0.05, seed);
    ComponentFit fit;
    std::string err;
    ASSERT_TRUE(FitComponent(d, kNames, s, &fit, &err)) << err;
    ASSERT_EQ(fit.info.terms.size(), 28u);
    for (const auto& t : fit.info.terms) {
      const double z = std::abs(t.coef - TrueCoef(truth, t.monomial)) / t.se;
      ASSERT_TRUE(std::isfinite(z));
      within1 += z <= 1.0;
      within2 += z <= 2.0;
      ++total;
    }
  }
  const double f1 = double(within1) / total, f2 = double(within2) / total;
  const double sd1 = std::sqrt(0.683 * 0.317 / total), sd2 = std::sqrt(0.954 * 0.046 / total);
  std::printf("coverage: %.3f within 1 SE, %.3f within 2 SE (%d coefficients)\n", f1, f2, total);
  EXPECT_NEAR(f1, 0.683, 3.3 * sd1);
  EXPECT_NEAR(f2, 0.954, 3.3 * sd2);
}

// Pruning keeps every true term (each is many SEs from zero) and drops the zero ones. BIC
// removes a zero term unless |t| > sqrt(ln n) ~ 2.5 (p ~ 1.2 % per term), so with 18 zero
// terms most, not all, seeds drop every one.
TEST(Fit, PruningKeepsTrueTermsAndDropsZeroTerms) {
  const Truth truth = PolyTruth();
  FitSettings s;
  int seeds = 40, kept_all_true = 0, dropped_all_zero = 0, zero_total = 0, zero_dropped = 0;
  for (int seed = 100; seed < 100 + seeds; ++seed) {
    ComponentData d = MakeData(truth, 600, 0.05, seed);
    ComponentFit fit;
    std::string err;
    ASSERT_TRUE(FitComponent(d, kNames, s, &fit, &err)) << err;
    int true_kept = 0, zero_kept = 0;
    for (const auto& t : fit.info.terms) {
      if (TrueCoef(truth, t.monomial) != 0.0)
        ++true_kept;
      else
        ++zero_kept;
    }
    kept_all_true += true_kept == static_cast<int>(truth.terms.size());
    dropped_all_zero += zero_kept == 0;
    zero_total += 28 - static_cast<int>(truth.terms.size());
    zero_dropped += 28 - static_cast<int>(truth.terms.size()) - zero_kept;
  }
  std::printf("pruning over %d seeds: all true terms kept %d, all zero terms dropped %d, zero terms dropped %.1f %%\n",
              seeds, kept_all_true, dropped_all_zero, 100.0 * zero_dropped / zero_total);
  EXPECT_EQ(kept_all_true, seeds);
  EXPECT_GE(dropped_all_zero, seeds * 6 / 10);
  EXPECT_GE(double(zero_dropped) / zero_total, 0.95);
}

TEST(Fit, PruningIsReportedWithItsCostInR2) {
  ComponentData d = MakeData(PolyTruth(), 600, 0.05, 7);
  ComponentFit fit;
  std::string err;
  ASSERT_TRUE(FitComponent(d, kNames, FitSettings{}, &fit, &err)) << err;
  ASSERT_FALSE(fit.pruned.empty());
  EXPECT_EQ(fit.info.pruned.size(), fit.pruned.size());
  EXPECT_LE(fit.info.r2, fit.r2_full);  // removing terms never raises the in-sample R^2
  EXPECT_GT(fit.info.r2, fit.r2_full - 1e-3);
  EXPECT_EQ(static_cast<int>(fit.info.terms.size() + fit.info.pruned.size()), fit.info.basis_size);
}

// Outlier rows (3 % of the rows offset by 100 sigma) pull an ordinary fit; the Huber fit
// stays within a few SEs of the truth, and the model records that it was robust.
TEST(Fit, RobustLossResistsOutliers) {
  const Truth truth = PolyTruth();
  ComponentData d = MakeData(truth, 600, 0.05, 11);
  for (int r = 0; r < 600; r += 33) d.y[r] += 5.0;
  FitSettings plain, robust;
  plain.prune = robust.prune = false;
  robust.robust = true;
  ComponentFit fp, fr;
  std::string err;
  ASSERT_TRUE(FitComponent(d, kNames, plain, &fp, &err)) << err;
  ASSERT_TRUE(FitComponent(d, kNames, robust, &fr, &err)) << err;
  auto worst_z = [&](const ComponentFit& f, double se_scale) {
    double w = 0;
    for (size_t k = 0; k < f.info.terms.size(); ++k)
      w = std::max(w, std::abs(f.info.terms[k].coef - TrueCoef(truth, f.info.terms[k].monomial)) /
                          (fr.info.terms[k].se * se_scale));
    return w;
  };
  EXPECT_LT(worst_z(fr, 1.0), 4.5);
  EXPECT_GT(worst_z(fp, 1.0), 2.0 * worst_z(fr, 1.0));
  EXPECT_TRUE(fr.info.robust);
  EXPECT_TRUE(fr.info.extra.contains("robust_loss"));
  EXPECT_GE(fr.downweighted, 18);  // the 19 outlier rows at least
}

CsvTable NoiselessBench(uint64_t seed) {
  BenchOptions o;
  o.force_noise_n = 0;
  o.torque_noise_nm = 0;
  o.seed = seed;
  return SimulateSteadyBench(FloatAero{}, o);
}

TEST(Split, ExactOnNoiselessOddData) {
  FloatAero aero;
  CsvTable log = NoiselessBench(3);
  SplitResult sp;
  std::string err;
  ASSERT_TRUE(SplitLateral(log, "Fx", 1e-6, &sp, &err)) << err;
  ASSERT_EQ(sp.pairs.size(), 120u);
  EXPECT_TRUE(sp.unpaired_rows.empty());
  for (const auto& p : sp.pairs) {
    double u[6] = {p.eta1, p.eta2, p.theta1, p.theta2, 0, 0}, w[6];
    std::array<UnitForces, 2> f;
    aero.Wrench(u, w, &f);
    EXPECT_NEAR(p.upper, f[0].lift_x, 1e-12);
    EXPECT_NEAR(p.lower, f[1].lift_x, 1e-12);
  }
  EXPECT_LT(sp.odd_rms, 1e-12);
}

// An upper-surface force with an even part e(d) = c d^2 breaks the split: the lower estimate
// becomes F_lower + c d^2, which differs between |d| of one lower setting: it is reported.
TEST(Split, ErrorIsReportedWhenTheTruthIsNotOdd) {
  CsvTable log = NoiselessBench(3);
  const double c = 2e-4;  // N/deg^2: 0.4 N at 45 deg
  auto& fx = log.cols[log.find("Fx")];
  const auto& th1 = log.col("theta1");
  for (size_t r = 0; r < log.rows(); ++r)
    if (!std::isnan(fx[r])) fx[r] += c * th1[r] * th1[r];
  SplitResult sp;
  std::string err;
  ASSERT_TRUE(SplitLateral(log, "Fx", 1e-6, &sp, &err)) << err;
  // |d| in [5, 45] and the d = 0 row: the even part spreads over [0, 0.4] N in each setting.
  EXPECT_GT(sp.odd_rms, 0.05);
  EXPECT_LT(sp.odd_rms, 0.4);
  EXPECT_GT(sp.odd_max, 0.1);
}

TEST(Split, UnpairedRowsAreReported) {
  CsvTable log;
  log.source = "x.csv";
  log.add_column("eta1", {0.5, 0.5, 0.5});
  log.add_column("theta1", {10, -10, 20});
  log.add_column("Fx", {1.0, -0.8, 2.0});
  log.line_of_row = {2, 3, 4};
  SplitResult sp;
  std::string err;
  ASSERT_TRUE(SplitLateral(log, "Fx", 1e-6, &sp, &err)) << err;
  ASSERT_EQ(sp.pairs.size(), 1u);
  EXPECT_DOUBLE_EQ(sp.pairs[0].upper, 0.9);
  EXPECT_DOUBLE_EQ(sp.pairs[0].lower, 0.1);
  EXPECT_EQ(sp.unpaired_rows, std::vector<int>{2});
}

// The shipped-style log (physical truth, sensor noise) reaches the paper's R^2 > 0.93 on every
// component, and the odd components evaluate odd.
TEST(Identify, SimulatedBenchMeetsThePapersR2) {
  CsvTable log = SimulateSteadyBench(FloatAero{}, BenchOptions{});
  IdentifyResult res;
  std::string err;
  ASSERT_TRUE(Identify(log, "sha", IdentifyOptions{}, &res, &err)) << err;
  for (const char* c : {"Fz", "Tz", "Fx_upper", "Fx_lower"}) {
    ASSERT_TRUE(res.model.components.count(c)) << c;
    EXPECT_GT(res.model.components[c].r2, 0.93) << c;
    EXPECT_GT(res.model.components[c].r2_cv, 0.93) << c;
  }
  EXPECT_EQ(res.model.components["Fz"].n, 600);
  EXPECT_EQ(res.model.components["Fx_upper"].odd_in, "theta1");
  Polynomial p;
  ASSERT_TRUE(BuildPolynomial(res.model.components["Fx_upper"], res.model, &p, &err));
  double x[kMaxVars] = {0.5, 0.5, 30, 0, 0, 0}, xm[kMaxVars] = {0.5, 0.5, -30, 0, 0, 0};
  EXPECT_DOUBLE_EQ(p.Eval(x), -p.Eval(xm));
}

TEST(Identify, SingleRotorLogFitsFzOnly) {
  CsvTable log;
  log.source = "rotor.csv";
  std::vector<double> eta, fz;
  for (int i = 0; i <= 20; ++i) {
    eta.push_back(0.3 + 0.02 * i);
    fz.push_back(4 * eta.back() + 30 * eta.back() * eta.back() + 0.01 * std::sin(7.0 * i));
  }
  log.add_column("eta1", eta);
  log.add_column("Fz", fz);
  log.line_of_row.assign(eta.size(), 0);
  IdentifyResult res;
  std::string err;
  ASSERT_TRUE(Identify(log, "sha", IdentifyOptions{}, &res, &err)) << err;
  ASSERT_EQ(res.model.components.size(), 1u);
  const auto& c = res.model.components["Fz"];
  EXPECT_EQ(c.basis_size, 3);
  EXPECT_GT(c.r2, 0.999);
}

TEST(Identify, ConstantInputIsExcludedAndSaid) {
  CsvTable log = SimulateSteadyBench(FloatAero{}, BenchOptions{});
  auto& d2 = log.cols[log.find("delta2")];
  std::fill(d2.begin(), d2.end(), 0.0);
  IdentifyResult res;
  std::string err;
  ASSERT_TRUE(Identify(log, "sha", IdentifyOptions{}, &res, &err)) << err;
  EXPECT_EQ(res.model.components["Fz"].basis_size, 21);  // second order in 5 inputs
  bool said = false;
  for (const auto& n : res.notes) said |= n.find("delta2 (constant") != std::string::npos;
  EXPECT_TRUE(said);
}

}  // namespace
}  // namespace flt
