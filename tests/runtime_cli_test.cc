// float-runtime end to end against the in-process simulator: the contract's JSON, the log in
// the simulator's columns, exit statuses for refusal / failsafe, and the dds hook's message.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "runtime/io/csv_table.h"
#include "runtime/io/flight_log_schema.h"
#include "tests/test_util.h"

namespace flt {
namespace {

const std::string kData = std::string(FLOAT_SOURCE_DIR) + "/data/";

std::string Args(const std::string& extra) {
  return "--model " + kData + "model.json --params " + kData + "vehicle.json --link sim --short " + extra;
}

TEST(FloatRuntimeCli, FliesAScenarioAndWritesTheContract) {
  test::TempDir d;
  const test::RunResult r =
      test::RunTool("float-runtime", Args("--reference long-hover --log " + d.file("f.csv") +
                                          " --json " + d.file("s.json")));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(test::ReadFile(d.file("s.json")));
  EXPECT_EQ(j["status"], "success");
  for (const char* k : {"cycles", "deadline_misses", "cycle_us", "alloc_share", "failsafes"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_LT(j["sim"]["pos_rmse_mm"].get<double>(), 5.0);
  CsvTable t;
  std::string err;
  ASSERT_TRUE(ReadCsvFile(d.file("f.csv"), [](std::string_view) { return ColumnSpec{}; }, &t, &err)) << err;
  for (const std::string& c : FlightLogBaseColumns(true)) EXPECT_TRUE(t.has(c)) << c;
  for (const std::string& c : FlightLogRuntimeColumns()) EXPECT_TRUE(t.has(c)) << c;
  EXPECT_EQ(static_cast<double>(t.rows()), j["log_rows"].get<double>());
  EXPECT_TRUE(std::isnan(t.col("wt_Fz")[10]));  // truth-only: empty
  EXPECT_DOUBLE_EQ(t.col("t")[0], 0.0);
}

TEST(FloatRuntimeCli, FliesATrajectoryCsv) {
  test::TempDir d;
  test::WriteFile(d.file("traj.csv"),
                  "t,x,y,z,vx,vy,vz,ax,ay,az,yaw_deg\n0,0,0,1,0,0,0,0,0,0,0\n2,0.2,0,1,0.1,0,0,0,0,0,0\n");
  const test::RunResult r = test::RunTool("float-runtime", Args("--reference " + d.file("traj.csv") + " --json " + d.file("s.json")));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(test::ReadFile(d.file("s.json")))["status"], "success");
}

TEST(FloatRuntimeCli, AFaultEndsInAFailsafeWithItsStatus) {
  test::TempDir d;
  const test::RunResult r =
      test::RunTool("float-runtime", Args("--reference long-hover --fault odometry-nan@1 --json " + d.file("s.json")));
  EXPECT_EQ(r.status, 3) << r.out;
  const auto j = nlohmann::json::parse(test::ReadFile(d.file("s.json")));
  EXPECT_EQ(j["status"], "failsafe");
  ASSERT_GE(j["failsafes"].size(), 1u);
  EXPECT_EQ(j["failsafes"][0]["kind"], "state-invalid");
  EXPECT_EQ(j["failsafes"][0]["action"], "blind-descent");
  EXPECT_NEAR(j["failsafes"][0]["t_detect_s"].get<double>(), 1.0, 0.011);
}

TEST(FloatRuntimeCli, RefusesBadParametersAndSaysWhere) {
  test::TempDir d;
  test::WriteFile(d.file("v.json"), "{\n  \"failsafe\": {\"geofence\": 3}\n}\n");
  const test::RunResult r = test::RunTool(
      "float-runtime", "--model " + kData + "model.json --params " + d.file("v.json") + " --link sim --reference long-hover");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("v.json:2:16: unknown key 'failsafe.geofence'"), std::string::npos) << r.out;
}

TEST(FloatRuntimeCli, UnknownReferenceAndMissingDdsLinkAreClearErrors) {
  test::RunResult r = test::RunTool("float-runtime", Args("--reference nowhere"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("nowhere"), std::string::npos) << r.out;
  // --link dds without a PX4 peer: refused after the start-up timeout (link not up), or, in a
  // build without the DDS link library, refused at once saying so.
  test::TempDir d;
  test::WriteFile(d.file("v.json"), "{\"failsafe\": {\"startup_timeout_s\": 1}}");
  r = test::RunTool("float-runtime", "--model " + kData + "model.json --params " + d.file("v.json") +
                                         " --reference long-hover --link dds --domain 77");
  EXPECT_TRUE((r.status == 2 && r.out.find("link not up") != std::string::npos) ||
              (r.status == 1 && r.out.find("no PX4 DDS link") != std::string::npos))
      << r.status << ": " << r.out;
  r = test::RunTool("float-runtime", "--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("failsafes"), std::string::npos);
}

}  // namespace
}  // namespace flt
