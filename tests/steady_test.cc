// Steady-state extraction from raw time series.
#include <gtest/gtest.h>

#include <cmath>

#include "ident/steady.h"
#include "runtime/model/polynomial.h"
#include "sim/bench/bench_simulator.h"

namespace flt {
namespace {

BenchOptions SmallRaw() {
  BenchOptions o;
  o.vertical_samples = 30;
  o.lateral_settings = 3;
  o.unsettled_every = 7;
  o.seed = 5;
  return o;
}

TEST(Steady, KeepsSettledSetpointsAtTheTruthAndDropsTheOthers) {
  const BenchOptions o = SmallRaw();
  FloatAero aero;
  CsvTable raw = SimulateRawBench(aero, o);
  CsvTable steady;
  SteadyReport rep;
  std::string err;
  ASSERT_TRUE(ExtractSteady(raw, SteadyOptions{}, &steady, &rep, &err)) << err;
  const int setpoints = o.vertical_samples + 7 * o.lateral_settings;
  EXPECT_EQ(rep.segments, setpoints);
  EXPECT_EQ(static_cast<int>(rep.dropped.size()), setpoints / o.unsettled_every);
  for (const auto& d : rep.dropped) EXPECT_NE(d.reason.find("not settled"), std::string::npos) << d.reason;
  EXPECT_EQ(rep.kept, setpoints - setpoints / o.unsettled_every);
  ASSERT_EQ(static_cast<int>(steady.rows()), rep.kept);
  // Each kept mean is the truth within 5 standard errors of the window mean plus the settling
  // residue: a step of at most ~12 N decays as exp(-t/tau); after settle_s its mean over the
  // record window is below 12 * tau/record * exp(-settle/tau) ~ 0.03 N.
  const double tau = o.tau_s;
  const double residue_n = 12.0 * tau / o.record_s * std::exp(-0.5 / tau);
  const auto& fz = steady.col("Fz");
  const auto& fx = steady.col("Fx");
  const auto& n = steady.col("samples");
  for (size_t r = 0; r < steady.rows(); ++r) {
    double u[6], w[6];
    for (int i = 0; i < 6; ++i) u[i] = steady.col(kInputNames[i])[r];
    aero.Wrench(u, w);
    const double se = o.force_noise_n * o.raw_noise_scale / std::sqrt(n[r]);
    if (!std::isnan(fz[r])) {
      EXPECT_NEAR(fz[r], w[2], 5 * se + residue_n) << "row " << r;
    }
    if (!std::isnan(fx[r])) {
      EXPECT_NEAR(fx[r], w[0], 5 * se + residue_n) << "row " << r;
    }
    EXPECT_GT(steady.col(std::isnan(fz[r]) ? "Fx_sd" : "Fz_sd")[r], 0.0);
  }
}

TEST(Steady, TooShortSegmentsAreDroppedWithTheReason) {
  BenchOptions o = SmallRaw();
  o.unsettled_every = 0;
  o.record_s = 0.01;  // 0.6 s + 10 ms per setpoint: 5 samples after a 0.6 s settle
  CsvTable raw = SimulateRawBench(FloatAero{}, o);
  CsvTable steady;
  SteadyReport rep;
  std::string err;
  SteadyOptions so;
  so.settle_s = 0.6;
  EXPECT_FALSE(ExtractSteady(raw, so, &steady, &rep, &err));
  EXPECT_NE(err.find("too short"), std::string::npos) << err;
}

TEST(Steady, NeedsATimeColumn) {
  CsvTable raw;
  raw.source = "r.csv";
  raw.add_column("eta1", {0.5});
  raw.add_column("Fz", {1});
  raw.line_of_row = {2};
  CsvTable steady;
  SteadyReport rep;
  std::string err;
  EXPECT_FALSE(ExtractSteady(raw, SteadyOptions{}, &steady, &rep, &err));
  EXPECT_NE(err.find("time column 't'"), std::string::npos);
}

}  // namespace
}  // namespace flt
