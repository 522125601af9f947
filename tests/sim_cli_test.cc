// float-sim as a user drives it: the run JSON contract of DESIGN.md, the flight log's columns,
// and failures that name their cause and leave no output file behind.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/test_util.h"

namespace flt {
namespace {

const std::string kModel = std::string(FLOAT_SOURCE_DIR) + "/data/model.json";
const std::string kParams = std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json";

std::string Inputs() { return " --model " + kModel + " --params " + kParams; }

TEST(FloatSimCli, RunWritesTheJsonContractAndAFlightLog) {
  test::TempDir d;
  const auto r = test::RunTool("float-sim", "run tether --short --controller proposed --no-timing" + Inputs() +
                                                " --json " + d.file("out.json") + " --log " + d.file("flight.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(test::ReadFile(d.file("out.json")));
  EXPECT_EQ(j.at("scenario"), "tether");
  EXPECT_EQ(j.at("controller"), "proposed");
  ASSERT_TRUE(j.at("status") == "success" || j.at("status") == "failure") << j.at("status");
  for (const char* k : {"pos_rmse_mm", "att_rmse_deg", "max_abs_ez_mm", "z_rmse_mm"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    const double v = j.at(k).get<double>();
    EXPECT_TRUE(std::isfinite(v) && v >= 0) << k << " = " << v;
  }
  // The paper's own numbers ride along, so a user sees both side by side.
  EXPECT_TRUE(j.at("paper").contains("max_tether_level_N"));

  // The log: comment lines, then a header naming every channel the issue lists.
  std::istringstream log(test::ReadFile(d.file("flight.csv")));
  std::string line, header;
  int rows = 0;
  while (std::getline(log, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) header = line;
    else ++rows;
  }
  for (const char* col : {"t,", "x,", "vx,", "qw,", "wx,", "x_ref,", "wd_Fx,", "sigma_Fx,", "wc_Fx,", "wa_Fx,",
                          "u_eta1,", "alloc_status,", "vbat,", "h_lower,"})
    EXPECT_NE(header.find(col), std::string::npos) << "missing column " << col << " in " << header;
  // 100 Hz control steps over the simulated time reported in the JSON.
  EXPECT_NEAR(rows, j.at("sim_s").get<double>() * 100, 2);
}

TEST(FloatSimCli, UnknownScenarioIsNamedAndNothingIsWritten) {
  test::TempDir d;
  const auto r = test::RunTool("float-sim", "run 9-shape" + Inputs() + " --json " + d.file("out.json") + " --log " +
                                                d.file("flight.csv"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("9-shape"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("8-shape"), std::string::npos) << "the error should list the scenarios: " << r.out;
  EXPECT_FALSE(test::FileExists(d.file("out.json")));
  EXPECT_FALSE(test::FileExists(d.file("flight.csv")));
}

TEST(FloatSimCli, BrokenModelFileIsReportedWithItsPositionAndNothingIsWritten) {
  test::TempDir d;
  test::WriteFile(d.file("model.json"), "{\n  \"format\": \"float-wrench-model\",\n  \"version\": 1,\n  oops\n}\n");
  const auto r = test::RunTool("float-sim", "run tether --short --model " + d.file("model.json") + " --params " +
                                                kParams + " --json " + d.file("out.json"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find(d.file("model.json") + ":4:"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(d.file("out.json")));
}

TEST(FloatSimCli, UnknownControllerIsRefusedWithTheChoices) {
  const auto r = test::RunTool("float-sim", "run tether --short --controller pid" + Inputs());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("pid"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("proposed"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace flt
