// Sweep plans: envelope, balance of the full grid, reversed pairs that the split pairs,
// centre points spread through the sweep, and budget designs against the full grid.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "ident/bench/doptimal.h"
#include "ident/bench/plan.h"
#include "ident/split.h"
#include "tests/test_util.h"

namespace flt {
namespace {

Plan Make(const PlanOptions& o) {
  Plan p;
  std::string err;
  EXPECT_TRUE(MakePlan(o, &p, &err)) << err;
  return p;
}

TEST(BenchPlan, VerticalFullGridIsBalancedInsideThePaperEnvelope) {
  PlanOptions o;
  const Plan p = Make(o);
  int design = 0;
  std::vector<std::map<double, int>> count(6);
  for (const auto& pt : p.points) {
    EXPECT_GE(pt.u[0], 0.40);
    EXPECT_LE(pt.u[0], 0.60);
    EXPECT_GE(pt.u[1], 0.40);
    EXPECT_LE(pt.u[1], 0.60);
    for (int i = 2; i < 6; ++i) EXPECT_LE(std::abs(pt.u[i]), 45.0);
    if (pt.centre) continue;
    ++design;
    for (int i = 0; i < 6; ++i) ++count[i][pt.u[i]];
  }
  EXPECT_EQ(design, 729);  // 3^6, every grid point once
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(count[i].size(), 3u) << "input " << i;
    for (const auto& [level, n] : count[i]) EXPECT_EQ(n, 243) << "input " << i << " level " << level;
  }
  // Pairwise balance (orthogonal array property of the full factorial): each level pair 81 times.
  std::map<std::pair<double, double>, int> pair01;
  for (const auto& pt : p.points)
    if (!pt.centre) ++pair01[{pt.u[0], pt.u[2]}];
  for (const auto& [k, n] : pair01) EXPECT_EQ(n, 81);
  // Distinct grid points: no accidental repeats.
  std::set<std::vector<double>> uniq;
  for (const auto& pt : p.points)
    if (!pt.centre) uniq.insert(std::vector<double>(pt.u, pt.u + 6));
  EXPECT_EQ(uniq.size(), 729u);
}

TEST(BenchPlan, OrderIsRandomisedAndCentrePointsAreSpread) {
  PlanOptions o;
  o.centre_every = 25;
  const Plan p = Make(o);
  std::vector<size_t> centre_at;
  for (size_t i = 0; i < p.points.size(); ++i)
    if (p.points[i].centre) centre_at.push_back(i);
  ASSERT_GE(centre_at.size(), 3u);
  EXPECT_EQ(centre_at.front(), 0u);
  EXPECT_EQ(centre_at.back(), p.points.size() - 1);
  for (size_t k = 1; k < centre_at.size(); ++k) EXPECT_LE(centre_at[k] - centre_at[k - 1], 26u);
  for (size_t i : centre_at) {
    EXPECT_EQ(p.points[i].u[0], 0.5);
    EXPECT_EQ(p.points[i].u[2], 0.0);
  }
  // Randomised: eta1 is not sorted and the first half is not all one level (a sorted grid
  // would run eta1 = 0.4 for its first 243 rows).
  std::map<double, int> first_half;
  for (size_t i = 0; i < p.points.size() / 2; ++i)
    if (!p.points[i].centre) ++first_half[p.points[i].u[0]];
  EXPECT_EQ(first_half.size(), 3u);
  for (const auto& [l, n] : first_half) EXPECT_GT(n, 243 / 2 - 40);  // about half of each level, loosely
  o.seed = 2;
  const Plan q = Make(o);
  int same = 0;
  for (size_t i = 0; i < std::min(p.points.size(), q.points.size()); ++i)
    same += std::equal(p.points[i].u, p.points[i].u + 6, q.points[i].u);
  EXPECT_LT(same, 60);  // another seed, another order (centre points coincide by design)
}

TEST(BenchPlan, LateralPairsAreBackToBackAndAllPairInTheSplit) {
  PlanOptions o;
  o.rig = Rig::kLateral;
  const Plan p = Make(o);
  std::map<int, std::vector<size_t>> rows_of_pair;
  int zero_rows = 0;
  for (size_t i = 0; i < p.points.size(); ++i) {
    const auto& pt = p.points[i];
    EXPECT_EQ(pt.u[4], 0.0);
    EXPECT_EQ(pt.u[5], 0.0);
    EXPECT_GE(pt.u[3], -45.0);
    EXPECT_LE(pt.u[3], 45.0);
    if (pt.pair >= 0) {
      rows_of_pair[pt.pair].push_back(i);
    } else {
      ++zero_rows;
      EXPECT_EQ(pt.u[2], 0.0);
    }
  }
  EXPECT_EQ(zero_rows, 63);  // one per setting: 3 x 3 throttles x 7 theta2 levels
  int plus_first = 0;
  for (const auto& [id, rows] : rows_of_pair) {
    ASSERT_EQ(rows.size(), 2u) << "pair " << id;
    EXPECT_EQ(rows[1], rows[0] + 1) << "pair " << id << " not back to back";
    const auto &a = p.points[rows[0]], &b = p.points[rows[1]];
    EXPECT_EQ(a.u[2], -b.u[2]);
    EXPECT_NE(a.u[2], 0.0);
    for (int k : {0, 1, 3, 4, 5}) EXPECT_EQ(a.u[k], b.u[k]);
    plus_first += a.u[2] > 0;
  }
  // Which sign comes first is random (binomial, ~200 pairs: 100 +- 7; allow 4 sigma).
  EXPECT_NEAR(plus_first, rows_of_pair.size() / 2.0, 4 * std::sqrt(rows_of_pair.size() / 4.0));
  // Balance over the full design: every (theta2, |theta1|) combination equally often.
  std::map<std::pair<double, double>, int> combo;
  for (const auto& pt : p.points)
    if (pt.pair >= 0 && !pt.centre) ++combo[{pt.u[3], std::abs(pt.u[2])}];
  EXPECT_EQ(combo.size(), 21u);  // 7 theta2 levels x 3 |theta1| levels
  for (const auto& [k, n] : combo) EXPECT_EQ(n, 18);  // 9 throttle settings x 2 rows
  // The split pairs every reversed row of the plan.
  CsvTable t;
  for (const char* n : {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx"}) t.add_column(n, {});
  for (size_t i = 0; i < p.points.size(); ++i) {
    for (int k = 0; k < 6; ++k) t.cols[k].push_back(p.points[i].u[k]);
    t.cols[6].push_back(0.01 * p.points[i].u[2] + 0.002 * p.points[i].u[3]);
    t.line_of_row.push_back(static_cast<int>(i) + 2);
  }
  SplitResult sr;
  std::string err;
  ASSERT_TRUE(SplitLateral(t, "Fx", 1e-6, &sr, &err)) << err;
  EXPECT_TRUE(sr.unpaired_rows.empty());
  EXPECT_EQ(sr.pairs.size(), rows_of_pair.size());
}

TEST(BenchPlan, BudgetDesignsBeatARandomSubsetAndReportTheFullGrid) {
  for (DesignKind kind : {DesignKind::kAOptimal, DesignKind::kDOptimal}) {
    PlanOptions o;
    o.design = kind;
    o.budget = 120;
    const Plan p = Make(o);
    ASSERT_EQ(p.variance.size(), 3u);
    const auto &mine = p.variance[0], &full = p.variance[1], &rnd = p.variance[2];
    EXPECT_EQ(full.label, "full grid");
    EXPECT_EQ(full.rows, 729);
    EXPECT_EQ(mine.rows, 120);
    EXPECT_EQ(mine.var.size(), 28u);  // 1 + 6 + 21 second-order terms in six inputs
    int design_rows = 0;
    for (const auto& pt : p.points) design_rows += !pt.centre;
    EXPECT_EQ(design_rows, 120);
    if (kind == DesignKind::kAOptimal) {
      // A-optimal minimises the mean variance: better than a random subset of the same size,
      // and per row at least as good as the full grid (n * mean var).
      EXPECT_LT(mine.mean_var, rnd.mean_var);
      EXPECT_LE(mine.mean_var * mine.rows, full.mean_var * full.rows);
    } else {
      // D-optimal maximises the determinant: per row above the full grid and the random subset.
      EXPECT_GT(mine.log_det - 28 * std::log(120.0), full.log_det - 28 * std::log(729.0));
      EXPECT_GT(mine.log_det, rnd.log_det);
    }
    // The full grid with 6x the rows has a smaller variance than any 120-row design.
    EXPECT_LT(full.mean_var, mine.mean_var);
  }
  // The lateral rig: pairs are the unit; the design stays paired.
  PlanOptions o;
  o.rig = Rig::kLateral;
  o.design = DesignKind::kDOptimal;
  o.budget = 60;
  const Plan p = Make(o);
  EXPECT_GT(p.variance[0].log_det, p.variance[2].log_det);
  std::map<int, int> n;
  for (const auto& pt : p.points) ++n[pt.pair];
  for (const auto& [id, c] : n) EXPECT_EQ(c, 2) << id;
}

TEST(BenchPlan, OptimalSelectFindsTheTextbookDesignForALine) {
  // y = a + b x on x in {-1, -0.5, 0, 0.5, 1}: both D- and A-optimal put half the points at
  // each end (var(b) = 1/n, the minimum possible for |x| <= 1).
  Eigen::MatrixXd f(5, 2);
  for (int i = 0; i < 5; ++i) f.row(i) << 1.0, -1.0 + 0.5 * i;
  for (Criterion c : {Criterion::kD, Criterion::kA}) {
    std::vector<int> rows;
    std::string err;
    ASSERT_TRUE(OptimalSelect({f}, 10, c, &rows, &err)) << err;
    int ends = 0, left = 0;
    for (int r : rows) {
      ends += r == 0 || r == 4;
      left += r == 0;
    }
    EXPECT_EQ(ends, 10);
    EXPECT_EQ(left, 5);
    std::vector<double> var;
    double ld;
    ASSERT_TRUE(DesignVariance({f}, rows, &var, &ld));
    EXPECT_NEAR(var[1], 0.1, 1e-12);
  }
  std::vector<int> rows;
  std::string err;
  EXPECT_FALSE(OptimalSelect({f}, 1, Criterion::kD, &rows, &err));
  EXPECT_NE(err.find("cannot determine"), std::string::npos);
}

TEST(BenchPlan, CsvRoundTripAndTheCommandLine) {
  PlanOptions o;
  o.rig = Rig::kLateral;
  const Plan p = Make(o);
  const std::string csv = FormatPlanCsv(p, o);
  Plan q;
  std::string err;
  ASSERT_TRUE(ParsePlanCsv(csv, "plan.csv", &q, &err)) << err;
  EXPECT_EQ(q.rig, Rig::kLateral);
  ASSERT_EQ(q.points.size(), p.points.size());
  for (size_t i = 0; i < p.points.size(); ++i) {
    for (int k = 0; k < 6; ++k) EXPECT_EQ(q.points[i].u[k], p.points[i].u[k]);
    EXPECT_EQ(q.points[i].pair, p.points[i].pair);
    EXPECT_EQ(q.points[i].centre, p.points[i].centre);
  }
  // A plan outside the physical range is rejected with the line.
  EXPECT_FALSE(ParsePlanCsv("step,eta1\n0,0.5\n1,1.5\n", "bad.csv", &q, &err));
  EXPECT_NE(err.find("bad.csv:3"), std::string::npos) << err;
  test::TempDir d;
  auto r = test::RunTool("float-ident", "plan --rig vertical --budget 60 --design a-optimal -o " + d.file("p.csv"));
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("full grid"), std::string::npos);
  EXPECT_NE(r.out.find("A-optimal"), std::string::npos);
  r = test::RunTool("float-ident", "plan --budget 10 --design d-optimal -o " + d.file("q.csv"));
  EXPECT_NE(r.status, 0);
  EXPECT_FALSE(test::FileExists(d.file("q.csv")));
}

}  // namespace
}  // namespace flt
