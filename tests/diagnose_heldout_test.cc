// The held-out folds of the bench diagnosis (engine.h, Options::heldout_blocks_by_correlation).
// A stand sweep is ordered by its command: contiguous folds make each held-out fold a range of
// the command, so the top steps, where a current-limited supply sags, are predicted from steps
// where it did not (an extrapolation). Runs of the residual's correlation length dealt to the
// folds in turn test the prediction of rows not fitted; for independent rows that is one row.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "ident/diagnose/engine.h"
#include "ident/diagnose/stats.h"
#include "ident/io/bench_log.h"
#include "tests/test_util.h"

namespace flt::diagnose {
namespace {

// An 11-step 3S sweep like the RCbenchmark runs: thrust = 4.5 s^2 + 1.5 s with s = eta * V / 11.1
// (the rotor sees its command times the supply); the supply holds 11.1 V, then sags over the
// top two steps to 10.1 and 8.8 V. Noise: independent, 0.03 N. The model, fitted on the sweep
// as `fit` prunes it: 1 + eta (eta^2 pruned).
Problem SagSweep(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nz(0, 0.03);
  const int n = 11;
  Problem p;
  p.component = "Fz";
  p.unit = "N";
  p.names = {"eta1", "voltage_v", "t"};
  p.units = {"1", "V", "s"};
  p.inputs = {0};
  p.channels = {1, 2};
  p.time = 2;
  p.scalable = {0};
  p.x.resize(n, 3);
  p.y.resize(n);
  for (int i = 0; i < n; ++i) {
    const double eta = 0.1 * i, v = i == 10 ? 8.8 : i == 9 ? 10.1 : 11.1 - 0.01 * i, s = eta * v / 11.1;
    p.x.row(i) << eta, v, 1.9 * i;
    p.y[i] = 4.5 * s * s + 1.5 * s + nz(rng);
  }
  p.model = {{{}, -0.2}, {{{0, 1}}, 4.3}};
  p.pruned = {{{0, 2}}};
  return p;
}

// Leave-one-out RMSE of y on the columns 1, eta*V/Vref, (eta*V/Vref)^2: the plain refit.
double LooRefit(const Eigen::VectorXd& eta, const Eigen::VectorXd& v, const Eigen::VectorXd& y) {
  const int n = static_cast<int>(y.size());
  const double vref = v.maxCoeff();
  Eigen::MatrixXd D(n, 3);
  for (int i = 0; i < n; ++i) {
    const double s = eta[i] * v[i] / vref;
    D.row(i) << 1, s, s * s;
  }
  double sse = 0;
  for (int k = 0; k < n; ++k) {
    Eigen::MatrixXd Dt(n - 1, 3);
    Eigen::VectorXd yt(n - 1);
    for (int i = 0, j = 0; i < n; ++i)
      if (i != k) Dt.row(j) = D.row(i), yt[j++] = y[i];
    const double e = y[k] - D.row(k).dot(SolveLeastSquares(Dt, yt));
    sse += e * e;
  }
  return std::sqrt(sse / n);
}

TEST(DiagnoseHeldout, ASweepsFoldsAreNotRangesOfItsCommand) {
  double ratio_runs = 0, ratio_contiguous = 0;
  const int seeds = 10;
  for (int s = 0; s < seeds; ++s) {
    const Problem p = SagSweep(100 + s);
    Options o;
    o.heldout_blocks_by_correlation = true;
    Diagnosis d;
    std::string err;
    ASSERT_TRUE(Diagnose(p, o, &d, &err)) << err;
    ASSERT_FALSE(d.findings.empty()) << "seed " << s;
    EXPECT_EQ(d.findings[0].hypothesis.family, Family::kSupply) << d.findings[0].hypothesis.id;
    EXPECT_EQ(d.heldout_block_rows, 1) << "independent rows: runs of one row";
    const double loo = LooRefit(p.x.col(0), p.x.col(1), p.y);
    ratio_runs += std::log(d.findings[0].rmse_after / loo);
    Options c;  // contiguous folds, as the flight diagnosis keeps them
    Diagnosis dc;
    ASSERT_TRUE(Diagnose(p, c, &dc, &err)) << err;
    EXPECT_EQ(dc.heldout_block_rows, 0);
    if (!dc.findings.empty()) ratio_contiguous += std::log(dc.findings[0].rmse_after / loo);
  }
  ratio_runs = std::exp(ratio_runs / seeds);
  ratio_contiguous = std::exp(ratio_contiguous / seeds);
  std::printf("[heldout] supply form's held-out RMSE over the plain refit's leave-one-out RMSE (geometric mean of %d): "
              "runs of the correlation length %.2f, contiguous folds %.2f\n",
              seeds, ratio_runs, ratio_contiguous);
  // 5 folds of ~2 rows fit on 9 rows where leave-one-out fits on 10: the held-out error is the
  // same within the spread of a 3-parameter fit's prediction error (sqrt(1 + p/n) changes by a
  // few %), allowed 25 %.
  EXPECT_LT(ratio_runs, 1.25);
  EXPECT_GT(ratio_runs, 0.8);
}

TEST(DiagnoseHeldout, CorrelatedNoiseKeepsLongRuns) {
  // A raw log: 2000 rows whose noise is an AR(1) with a correlation time of ~50 rows. A fold
  // of single rows would be predicted from its correlated neighbours: the runs must be long.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nz(0, 0.02);
  const int n = 2000;
  Problem p;
  p.component = "Fz";
  p.names = {"eta1", "vbat"};
  p.inputs = {0};
  p.channels = {1};
  p.x.resize(n, 2);
  p.y.resize(n);
  double ar = 0;
  for (int i = 0; i < n; ++i) {
    const double eta = 0.5 + 0.4 * std::sin(i * 0.01);
    ar = 0.98 * ar + nz(rng);
    p.x.row(i) << eta, 12.0 + 0.01 * nz(rng);
    p.y[i] = 3 * eta * eta + ar;
  }
  p.model = {{{{0, 2}}, 3.0}};
  Options o;
  o.heldout_blocks_by_correlation = true;
  Diagnosis d;
  std::string err;
  ASSERT_TRUE(Diagnose(p, o, &d, &err)) << err;
  std::printf("[heldout] AR(1) noise, phi 0.98: runs of %d rows\n", d.heldout_block_rows);
  // phi^L < 2/sqrt(n) at L ~ ln(0.045)/ln(0.98) ~ 150 rows, from a noisy estimate: at least 30.
  EXPECT_GE(d.heldout_block_rows, 30);
  EXPECT_TRUE(d.findings.empty()) << d.findings[0].hypothesis.id;
}

// The shared RCbenchmark 3S runs (realdata/rcbenchmark-1520): the supply form the diagnosis
// reports predicts held-out rows as well as a plain refit of the thrust on eta * V / V_ref does
// with leave-one-out (the same columns; the folds are the only difference).
TEST(DiagnoseHeldout, RealThreeCellRunsMatchThePlainRefitsLeaveOneOut) {
  const std::string shared = test::SharedDir();
  const std::string dir = shared + "/realdata/rcbenchmark-1520";
  if (shared.empty() || !std::filesystem::exists(dir)) GTEST_SKIP() << "../shared is absent: no RCbenchmark exports";
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().string().size() > 7 && e.path().string().rfind("_11.csv") == e.path().string().size() - 7)
      files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 16u);
  test::TempDir d;
  double log_ratio = 0;
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    auto r = test::RunTool("float-ident", "import rcbenchmark '" + f + "' -o " + d.file("b.csv"));
    ASSERT_EQ(r.status, 0) << r.out;
    r = test::RunTool("float-ident", "fit " + d.file("b.csv") + " -o " + d.file("m.json"));
    ASSERT_EQ(r.status, 0) << r.out;
    r = test::RunTool("float-ident", "diagnose " + d.file("m.json") + " " + d.file("b.csv") + " --json " + d.file("f.json"));
    ASSERT_EQ(r.status, 0) << r.out;
    const auto j = nlohmann::json::parse(test::ReadFile(d.file("f.json")));
    double supply = -1;
    for (const auto& fi : j["findings"])
      if (fi["family"] == "supply_scaling") supply = fi["heldout"]["rmse_after"];
    ASSERT_GT(supply, 0) << "the supply form is found on every 3S run";
    CsvTable b;
    std::string err;
    ASSERT_TRUE(ParseBenchLog(test::ReadFile(d.file("b.csv")), "b.csv", &b, &err)) << err;
    const int n = static_cast<int>(b.rows());
    const Eigen::VectorXd eta = Eigen::Map<const Eigen::VectorXd>(b.col("eta1").data(), n);
    const Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(b.col("voltage_v").data(), n);
    const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(b.col("Fz").data(), n);
    const double loo = LooRefit(eta, v, y);
    std::printf("[heldout] %-10s supply form held out %.3f N, plain refit on eta*V/V_ref leave-one-out %.3f N (%s)\n",
                std::filesystem::path(f).filename().c_str(), supply, loo,
                j["components"]["Fz"]["heldout_scheme"].get<std::string>().c_str());
    EXPECT_LT(supply, 1.3 * loo);
    log_ratio += std::log(supply / loo);
  }
  const double g = std::exp(log_ratio / files.size());
  std::printf("[heldout] 3S: supply form over plain refit (leave-one-out), geometric mean %.2f\n", g);
  EXPECT_LT(g, 1.15);
}

}  // namespace
}  // namespace flt::diagnose
