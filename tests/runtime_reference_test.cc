// The loop's reference: trajectory CSV parsing (file:line:column errors), interpolation, and a
// scenario sampled at the control rate equal to the scenario itself at the samples.
#include <gtest/gtest.h>

#include "runtime/loop/reference.h"
#include "sim/link/sim_vehicle_link.h"
#include "tests/test_util.h"

namespace flt {
namespace {

const char* kHeader = "t,x,y,z,vx,vy,vz,ax,ay,az,yaw_deg\n";

TEST(TrajectoryCsv, ParsesAndInterpolates) {
  TrajectoryReference r;
  std::string err;
  const std::string text = std::string("# a comment\n") + kHeader +
                           "0,0,0,1,0,0,0,0,0,0,0\n"
                           "2,2,0,1,1,0,0,0,0,0,90\n";
  ASSERT_TRUE(ParseTrajectoryCsv(text, "traj.csv", &r, &err)) << err;
  EXPECT_DOUBLE_EQ(r.duration(), 2.0);
  ControlReference c;
  r.Sample(1.0, &c);
  EXPECT_NEAR(c.p.x(), 1.0, 1e-12);
  EXPECT_NEAR(c.v.x(), 0.5, 1e-12);
  // Halfway between yaw 0 and 90 deg: 45 deg about world z, level.
  EXPECT_NEAR(std::atan2(c.R(1, 0), c.R(0, 0)) * 180 / M_PI, 45.0, 1e-9);
  EXPECT_NEAR(c.R(2, 2), 1.0, 1e-12);
  r.Sample(5.0, &c);  // held at the end
  EXPECT_NEAR(c.p.x(), 2.0, 1e-12);
  r.Sample(-1.0, &c);  // and at the start
  EXPECT_NEAR(c.p.x(), 0.0, 1e-12);
}

TEST(TrajectoryCsv, RefusesWithFileLineColumn) {
  TrajectoryReference r;
  std::string err;
  EXPECT_FALSE(ParseTrajectoryCsv("t,x,y,z\n0,0,0,1\n", "traj.csv", &r, &err));
  EXPECT_NE(err.find("traj.csv:1:1: the trajectory needs a column 'vx'"), std::string::npos) << err;
  EXPECT_FALSE(ParseTrajectoryCsv(std::string(kHeader) + "0,0,0,1,0,0,0,0,0,0,0\n1,0,0,abc,0,0,0,0,0,0,0\n", "traj.csv", &r, &err));
  EXPECT_NE(err.find("traj.csv:3:"), std::string::npos) << err;
  EXPECT_FALSE(ParseTrajectoryCsv(std::string(kHeader) + "0,0,0,1,0,0,0,0,0,0,0\n0,0,0,1,0,0,0,0,0,0,0\n", "traj.csv", &r, &err));
  EXPECT_NE(err.find("traj.csv:3:1: t must increase strictly"), std::string::npos) << err;
  EXPECT_FALSE(ParseTrajectoryCsv(std::string(kHeader) + "0.5,0,0,1,0,0,0,0,0,0,0\n", "traj.csv", &r, &err));
  EXPECT_NE(err.find("traj.csv:2:1: the trajectory must start at t = 0"), std::string::npos) << err;
  EXPECT_FALSE(ParseTrajectoryCsv(kHeader, "traj.csv", &r, &err));
  EXPECT_NE(err.find("no data rows"), std::string::npos) << err;
}

TEST(TrajectoryCsv, LoadsAFile) {
  test::TempDir d;
  test::WriteFile(d.file("t.csv"), std::string(kHeader) + "0,0,0,1,0,0,0,0,0,0,0\n1,0,0,1.5,0,0,0.5,0,0,0,0\n");
  TrajectoryReference r;
  std::string err;
  ASSERT_TRUE(LoadTrajectoryCsv(d.file("t.csv"), &r, &err)) << err;
  EXPECT_EQ(r.samples().size(), 2u);
  EXPECT_FALSE(LoadTrajectoryCsv(d.file("missing.csv"), &r, &err));
}

TEST(ScenarioTrajectory, EqualsTheScenarioAtEverySample) {
  sim::Scenario sc;
  std::string err;
  sim::ScenarioOptions so;
  so.short_run = true;
  ASSERT_TRUE(sim::MakeScenario("8-shape", so, &sc, &err)) << err;
  TrajectoryReference r;
  ASSERT_TRUE(sim::ScenarioTrajectory(sc, 100, &r, &err)) << err;
  EXPECT_NEAR(r.duration(), sc.duration_s, 0.01);
  for (double t = 0; t < sc.duration_s; t += 0.37) {
    const double ts = std::round(t * 100) / 100;
    ControlReference a, b;
    r.Sample(ts, &a);
    sc.reference(ts, &b);
    EXPECT_LT((a.p - b.p).norm(), 1e-9) << ts;
    EXPECT_LT((a.v - b.v).norm(), 1e-9) << ts;
    EXPECT_LT((a.R - b.R).norm(), 1e-9) << ts;
  }
}

TEST(SimFault, ParsesKindAtTime) {
  sim::SimFault f;
  std::string err;
  ASSERT_TRUE(sim::ParseSimFault("odometry-nan@2.5", &f, &err)) << err;
  EXPECT_EQ(f.kind, "odometry-nan");
  EXPECT_EQ(f.t_s, 2.5);
  EXPECT_FALSE(sim::ParseSimFault("gps-loss@1", &f, &err));
  EXPECT_FALSE(sim::ParseSimFault("link-loss", &f, &err));
  EXPECT_FALSE(sim::ParseSimFault("link-loss@x", &f, &err));
}

}  // namespace
}  // namespace flt
