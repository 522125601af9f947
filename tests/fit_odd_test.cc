// Components odd in a deflection, with data of both signs: the fit's design matrix, the model
// file and the runtime agree on sign(d) * P(|d|) (issue 11, part 1).
//  - random odd truths (including the even power that only makes sense as sign(d)*d^2), fitted
//    from a lateral log with every sign of theta1 and theta2 through the split, saved and
//    re-read as a model file and evaluated by the runtime, recover the truth within the noise;
//  - the runtime's evaluation of the fitted file reproduces the fit's own residuals to 1e-9;
//  - the split pairs rows with negative lower deflections and measures the lower symmetry;
//  - on the simulated bench (sim/aero truth, lower settings of both signs), every component
//    reaches the R^2 the truth itself reaches against the noisy data, within 10 %.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <random>

#include "ident/bench/plan.h"
#include "ident/identify.h"
#include "ident/split.h"
#include "runtime/model/model_file.h"
#include "runtime/model/wrench_model.h"
#include "sim/aero/float_aero.h"
#include "sim/bench/bench_simulator.h"

namespace flt {
namespace {

// An odd surface force written out as the physics has it (not through TermValue, so the test
// does not share the definition it checks): F(d) = g(d) for d >= 0 and -g(-d) for d < 0, with
// g(a) = a*(c1 + c2*eta1 + c3*eta2) + c4*a^2.
struct OddTruth {
  double c1, c2, c3, c4;
  double operator()(double eta1, double eta2, double d) const {
    const double a = std::abs(d);
    const double g = a * (c1 + c2 * eta1 + c3 * eta2) + c4 * a * a;
    return d < 0 ? -g : g;
  }
};

OddTruth RandomTruth(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> lin(0.02, 0.06), mix(0.02, 0.08), quad(3e-4, 8e-4);
  std::bernoulli_distribution coin(0.5);
  auto pm = [&](double v) { return coin(rng) ? v : -v; };
  // c4 * 45^2 is 0.6 .. 1.6 N against 0.05 N noise: a term the fit must keep.
  return {lin(rng), pm(mix(rng)), pm(mix(rng)), pm(quad(rng))};
}

constexpr double kSigma = 0.05;  // N, per row

// A lateral log: settings (eta1, eta2, theta2 in [-45, 45]) with a theta1 = 0 row and three
// reversed theta1 pairs each; Fx = upper + lower + noise.
CsvTable LateralLog(const OddTruth& up, const OddTruth& low, int settings, uint64_t seed, double sigma) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> eta(0.4, 0.6), th2(-45, 45), mag(5, 45);
  std::normal_distribution<double> noise(0, sigma);
  std::vector<std::vector<double>> c(7);
  auto row = [&](double e1, double e2, double t1, double t2) {
    const double v[7] = {e1, e2, t1, t2, 0, 0, up(e1, e2, t1) + low(e1, e2, t2) + noise(rng)};
    for (int k = 0; k < 7; ++k) c[k].push_back(v[k]);
  };
  for (int s = 0; s < settings; ++s) {
    const double e1 = std::round(eta(rng) * 1000) / 1000, e2 = std::round(eta(rng) * 1000) / 1000;
    const double t2 = std::round(th2(rng) * 10) / 10;
    row(e1, e2, 0, t2);
    for (int j = 0; j < 3; ++j) {
      const double d = std::round(mag(rng) * 10) / 10;
      row(e1, e2, d, t2);
      row(e1, e2, -d, t2);
    }
  }
  CsvTable t;
  t.source = "lateral-test";
  const char* names[7] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx"};
  for (int k = 0; k < 7; ++k) t.add_column(names[k], c[k]);
  for (size_t r = 0; r < c[0].size(); ++r) t.line_of_row.push_back(static_cast<int>(r) + 2);
  return t;
}

// Fit, save, re-read: the model as the runtime sees it.
void FitThroughFile(const CsvTable& log, IdentifyResult* res, ModelFile* file) {
  std::string err;
  ASSERT_TRUE(Identify(log, "sha", IdentifyOptions{}, res, &err)) << err;
  ASSERT_TRUE(ParseModelFile(SerializeModelFile(res->model), "round-trip", file, &err)) << err;
}

void PolyOf(const ModelFile& file, const char* name, Polynomial* p) {
  std::string err;
  ASSERT_TRUE(file.components.count(name)) << name;
  ASSERT_TRUE(BuildPolynomial(file.components.at(name), file, p, &err)) << err;
}

TEST(FitOdd, RandomOddTruthsOfEverySignAreRecoveredThroughTheModelFile) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(100 + seed);
    const OddTruth up = RandomTruth(rng), low = RandomTruth(rng);
    const int settings = 60;
    IdentifyResult res;
    ModelFile file;
    FitThroughFile(LateralLog(up, low, settings, seed, kSigma), &res, &file);
    if (HasFatalFailure()) return;
    WrenchModel wm;
    std::string err;
    // The wrench model needs Fz and Tz; give it trivial ones so Fx composes as in flight.
    for (const char* n : {"Fz", "Tz"}) {
      ComponentInfo c;
      c.terms.push_back({MakeMonomial({{kEta1, 1}}), 1.0});
      file.components[n] = c;
    }
    ASSERT_TRUE(wm.Configure(file, &err)) << err;
    // The even power of the odd variable is a true term: kept (before issue 11 it was pruned).
    bool kept = false;
    for (const auto& t : file.components.at("Fx_lower").terms) kept |= t.monomial == MakeMonomial({{kTheta2, 2}});
    EXPECT_TRUE(kept) << "theta2^2 pruned from Fx_lower";
    // The split estimates carry sigma/sqrt(2); a model of p terms from n pairs predicts with an
    // rms error of about that * sqrt(p/n). Allow 4x that over a grid of every sign.
    const int pairs = 3 * settings;
    const double pred_sd = kSigma / std::sqrt(2.0) * std::sqrt(4.0 / pairs);
    double ss_up = 0, ss_low = 0, ss_fx = 0;
    int m = 0;
    for (double e1 : {0.4, 0.5, 0.6})
      for (double e2 : {0.4, 0.5, 0.6})
        for (double d = -45; d <= 45; d += 7.5) {
          double x[kMaxVars] = {e1, e2, d, -d, 0, 0};
          ss_up += std::pow(wm.fx_upper().Eval(x) - up(e1, e2, d), 2);
          ss_low += std::pow(wm.fx_lower().Eval(x) - low(e1, e2, -d), 2);
          double w[6] = {};
          ASSERT_EQ(wm.Wrench(x, nullptr, w), EvalStatus::kOk);
          ss_fx += std::pow(w[0] - up(e1, e2, d) - low(e1, e2, -d), 2);
          ++m;
        }
    EXPECT_LT(std::sqrt(ss_up / m), 4 * pred_sd);
    EXPECT_LT(std::sqrt(ss_low / m), 4 * pred_sd);
    EXPECT_LT(std::sqrt(ss_fx / m), 4 * std::sqrt(2.0) * pred_sd);
    // And the fit itself is at the noise: RMSE of the split estimates ~ sigma/sqrt(2).
    for (const char* n : {"Fx_upper", "Fx_lower"}) {
      const double rmse = file.components.at(n).rmse;
      EXPECT_LT(rmse, 1.2 * kSigma / std::sqrt(2.0)) << n;
      EXPECT_GT(rmse, 0.8 * kSigma / std::sqrt(2.0)) << n;
    }
  }
}

TEST(FitOdd, RuntimeEvaluationReproducesTheFitsResiduals) {
  for (uint64_t seed = 11; seed <= 13; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const OddTruth up = RandomTruth(rng), low = RandomTruth(rng);
    IdentifyResult res;
    ModelFile file;
    FitThroughFile(LateralLog(up, low, 40, seed, kSigma), &res, &file);
    if (HasFatalFailure()) return;
    for (const char* name : {"Fx_upper", "Fx_lower"}) {
      const ComponentFit& fit = res.fits.at(name);
      Polynomial p;
      PolyOf(file, name, &p);
      ASSERT_EQ(fit.residuals.size(), static_cast<Eigen::Index>(res.split.pairs.size()));
      int negative = 0;
      for (size_t i = 0; i < res.split.pairs.size(); ++i) {
        const SplitPair& q = res.split.pairs[i];
        const double x[kMaxVars] = {q.eta1, q.eta2, q.theta1, q.theta2, 0, 0};
        const double y = std::string(name) == "Fx_upper" ? q.upper : q.lower;
        EXPECT_NEAR(y - p.Eval(x), fit.residuals[static_cast<Eigen::Index>(i)], 1e-9) << name << " pair " << i;
        negative += q.theta2 < 0;
      }
      EXPECT_GT(negative, 10);  // the check covers negative lower deflections
    }
  }
}

TEST(FitOdd, SplitPairsNegativeLowerDeflectionsAndChecksTheLowerSymmetry) {
  const OddTruth up{0.05, 0.03, -0.02, -5e-4}, low{0.04, -0.02, 0.05, 6e-4};
  // Noiseless: every pair is exact, whatever the sign of theta2.
  const CsvTable log = LateralLog(up, low, 30, 7, 0.0);
  SplitResult sp;
  std::string err;
  ASSERT_TRUE(SplitLateral(log, "Fx", 1e-6, &sp, &err)) << err;
  EXPECT_EQ(sp.pairs.size(), 90u);
  EXPECT_TRUE(sp.unpaired_rows.empty());
  int negative = 0;
  for (const auto& p : sp.pairs) {
    EXPECT_NEAR(p.upper, up(p.eta1, p.eta2, p.theta1), 1e-12);
    EXPECT_NEAR(p.lower, low(p.eta1, p.eta2, p.theta2), 1e-12);
    negative += p.theta2 < 0;
  }
  EXPECT_GT(negative, 5);

  // Mirrored lower settings: F_lower(-theta2) against -F_lower(theta2).
  auto mirrored = [&](const std::function<double(double, double, double)>& lower, double sigma) {
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0, sigma);
    std::vector<std::vector<double>> c(7);
    for (double e : {0.45, 0.55})
      for (double t2 : {15.0, -15.0, 30.0, -30.0, 45.0, -45.0})
        for (double t1 : {0.0, 20.0, -20.0}) {
          const double v[7] = {e, e, t1, t2, 0, 0, up(e, e, t1) + lower(e, e, t2) + noise(rng)};
          for (int k = 0; k < 7; ++k) c[k].push_back(v[k]);
        }
    CsvTable t;
    const char* names[7] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx"};
    for (int k = 0; k < 7; ++k) t.add_column(names[k], c[k]);
    t.line_of_row.assign(c[0].size(), 0);
    SplitResult s;
    EXPECT_TRUE(SplitLateral(t, "Fx", 1e-6, &s, &err)) << err;
    return s;
  };
  const SplitResult odd = mirrored(low, 0.0);
  EXPECT_EQ(odd.symmetry.size(), 6u);  // 2 throttles x 3 magnitudes
  EXPECT_LT(odd.sym_max, 1e-12);
  // A lower surface with an even part (camber): F(d) + 0.3 N. The check sees 2 * 0.3 N.
  const SplitResult camber = mirrored([&](double a, double b, double d) { return low(a, b, d) + 0.3; }, 0.0);
  ASSERT_EQ(camber.symmetry.size(), 6u);
  for (const auto& s : camber.symmetry) EXPECT_NEAR(s.lower_minus + s.lower_plus, 0.6, 1e-12);
  EXPECT_NEAR(camber.sym_rms, 0.6, 1e-12);
}

// R^2 of `fitted` predictions, and of the truth itself, against the measured values.
double R2(const std::vector<double>& y, const std::vector<double>& f) {
  double mean = 0;
  for (double v : y) mean += v;
  mean /= y.size();
  double rss = 0, tss = 0;
  for (size_t i = 0; i < y.size(); ++i) rss += (y[i] - f[i]) * (y[i] - f[i]), tss += (y[i] - mean) * (y[i] - mean);
  return 1 - rss / tss;
}

// Done-when of issue 11, part 1: `fit` on a log with lower deflections of both signs gives
// every component within 10 % of the R^2 the truth allows at that noise. Two ceilings:
//  - the truth itself against the noisy data (R^2 of sim/aero's values): the literal reading,
//    R^2 >= 0.9 x that (weak: the fit before issue 11 met it too, with Fx_lower at 0.985);
//  - what the fitted structure (second order) can reach at that noise: the unexplained share
//    of the truth's noise plus the share the second-order odd basis leaves of the noiseless
//    truth (sim/aero's lift is sin-shaped, not a polynomial). 1 - R^2 within 10 % of that, for the components
//    odd in a variable of both signs. The fit before issue 11 (plain monomials in the design
//    matrix) left 22x that in Fx_lower on the simulated bench and 17x on the plan sweep.
// The numbers are printed (the report of issue 11 quotes them).
void CheckAgainstCeiling(const CsvTable& log, const CsvTable& noiseless, const char* what) {
  FloatAero aero;
  IdentifyResult res, exact;
  std::string err;
  ASSERT_TRUE(Identify(log, "sha", IdentifyOptions{}, &res, &err)) << err;
  ASSERT_TRUE(Identify(noiseless, "sha", IdentifyOptions{}, &exact, &err)) << err;
  int neg = 0;
  for (const auto& p : res.split.pairs) neg += p.theta2 < 0;
  EXPECT_GT(neg, 20);
  EXPECT_GE(res.split.symmetry.size(), 10u);
  std::printf("%s: lower symmetry %.4f N rms (noise alone %.4f N) over %zu settings\n", what, res.split.sym_rms,
              res.split.sym_noise, res.split.symmetry.size());
  for (const char* name : {"Fz", "Tz", "Fx_upper", "Fx_lower"}) {
    const std::string n = name;
    if (!res.model.components.count(n)) continue;
    SCOPED_TRACE(n);
    Polynomial p;
    PolyOf(res.model, name, &p);
    std::vector<double> y, fit, truth;
    auto add = [&](const double u[6], double measured, double true_value) {
      double x[kMaxVars] = {u[0], u[1], u[2], u[3], u[4], u[5]};
      y.push_back(measured);
      fit.push_back(p.Eval(x));
      truth.push_back(true_value);
    };
    if (n == "Fz" || n == "Tz") {
      const int col = log.find(n);
      for (size_t r = 0; r < log.rows(); ++r) {
        if (std::isnan(log.cols[col][r])) continue;
        double u[6], w[6] = {};
        for (int i = 0; i < 6; ++i) u[i] = log.cols[log.find(kInputNames[i])][r];
        aero.Wrench(u, w);
        add(u, log.cols[col][r], n == "Fz" ? w[2] : w[5]);
      }
    } else {
      for (const auto& q : res.split.pairs) {
        const double u[6] = {q.eta1, q.eta2, q.theta1, q.theta2, 0, 0};
        std::array<UnitForces, 2> units;
        double w[6] = {};
        aero.Wrench(u, w, &units);
        add(u, n == "Fx_upper" ? q.upper : q.lower, n == "Fx_upper" ? units[0].lift_x : units[1].lift_x);
      }
    }
    const double r2 = R2(y, fit), ceiling = R2(y, truth);
    // What the second-order structure leaves of the noiseless truth. Split components: least
    // squares on the odd basis written out here (sign(d) * {|d|, eta1 |d|, eta2 |d|, d^2}), not
    // through the code under test; Fz, Tz: the fit of the noiseless log.
    double floor_rss = std::pow(exact.model.components.at(n).rmse, 2) * double(y.size());
    if (n == "Fx_upper" || n == "Fx_lower") {
      Eigen::MatrixXd B(y.size(), 4);
      Eigen::VectorXd t(y.size());
      size_t i = 0;
      for (const auto& q : res.split.pairs) {
        const double d = n == "Fx_upper" ? q.theta1 : q.theta2, a = std::abs(d), sg = d < 0 ? -1.0 : 1.0;
        B.row(i) << sg * a, sg * q.eta1 * a, sg * q.eta2 * a, sg * a * a;
        t[i] = truth[i];
        ++i;
      }
      floor_rss = (B * B.colPivHouseholderQr().solve(t) - t).squaredNorm();
    }
    double mean = 0, tss = 0;
    for (double v : y) mean += v / double(y.size());
    for (double v : y) tss += (v - mean) * (v - mean);
    const double allowed = ceiling - floor_rss / tss;
    std::printf("%s %-8s R2 %.5f  truth %.5f  second-order ceiling %.5f  (1-R2)/(1-ceiling) %.2f  n %zu\n", what,
                name, r2, ceiling, allowed, (1 - r2) / (1 - allowed), y.size());
    EXPECT_GE(r2, 0.9 * ceiling);  // the literal 10 %, every component
    // The stricter reading where the odd rule decides the fit: a component odd in a variable
    // the data take with both signs (Fx_lower here; the split's theta1 is |d|). The others are
    // printed: on the shipped log Fx_upper is at 1.11 (pruning drops eta2*theta1 at that noise,
    // the same before and after issue 11).
    const ComponentInfo& ci = res.model.components.at(n);
    bool both_signs = false;
    if (!ci.odd_in.empty()) {
      const int v = res.model.index_of(ci.odd_in);
      double lo = 0, hi = 0;
      for (const auto& q : res.split.pairs) {
        const double x = v == kTheta1 ? q.theta1 : q.theta2;
        lo = std::min(lo, x), hi = std::max(hi, x);
      }
      both_signs = lo < 0 && hi > 0;
    }
    if (both_signs) {
      EXPECT_LE(1 - r2, 1.1 * (1 - allowed));
    }
  }
}

TEST(FitOdd, SimulatedBenchOfBothSignsReachesTheNoiseCeiling) {
  // The generator of the shipped log (data/bench_log.csv), with its defaults.
  BenchOptions exact;
  exact.force_noise_n = exact.torque_noise_nm = 0;  // the same rows (the draws are still made)
  CheckAgainstCeiling(SimulateSteadyBench(FloatAero{}, BenchOptions{}), SimulateSteadyBench(FloatAero{}, exact),
                      "simulate-bench");
}

TEST(FitOdd, LateralPlanSweepReachesTheNoiseCeiling) {
  // `float-ident plan --rig lateral` (defaults: theta2 at 7 levels in -45..45), measured on the
  // sim/aero truth with the bench's steady noise.
  PlanOptions o;
  o.rig = Rig::kLateral;
  Plan plan;
  std::string err;
  ASSERT_TRUE(MakePlan(o, &plan, &err)) << err;
  FloatAero aero;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, BenchOptions{}.force_noise_n);
  std::vector<std::vector<double>> c(8);
  for (const auto& pt : plan.points) {
    double w[6] = {};
    aero.Wrench(pt.u, w);
    for (int k = 0; k < 6; ++k) c[k].push_back(pt.u[k]);
    c[6].push_back(w[0] + noise(rng));
    c[7].push_back(w[0]);
  }
  CsvTable log, exact;
  const char* names[7] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx"};
  for (int k = 0; k < 7; ++k) {
    log.add_column(names[k], c[k]);
    exact.add_column(names[k], c[k == 6 ? 7 : k]);
  }
  log.line_of_row.assign(c[0].size(), 0);
  exact.line_of_row.assign(c[0].size(), 0);
  CheckAgainstCeiling(log, exact, "plan --rig lateral");
}

}  // namespace
}  // namespace flt
