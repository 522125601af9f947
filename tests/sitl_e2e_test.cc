// Software in the loop over DDS on loopback: `float-sim sitl` as PX4 + vehicle in one process,
// a runtime in another, a unique DDS domain per test. Position RMSE must be within 30 % (or
// 2 mm) of the in-process `float-sim run` of the same scenario, controller and seed: the
// extra error SITL may add is the transport and the unsynchronised loop phase (0..1 control
// period of extra delay), nothing else differs.
//   - Client*: the test-only loop of sitl_client.h (in this process) against float-sim sitl.
//   - Runtime*: the real float-runtime binary (skipped, with the reason, where it is not built).
#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <thread>

#include "runtime/control/vehicle_params.h"
#include "runtime/model/model_file.h"
#include "tests/sitl_client.h"
#include "tests/test_util.h"

namespace flt {
namespace {

int Domain(int offset) { return 20 + static_cast<int>(getpid() % 90) * 2 + offset; }  // <= 201

struct Inputs {
  ModelFile model;
  VehicleParams params;
};
Inputs Load() {
  Inputs in;
  std::string m = std::string(FLOAT_SOURCE_DIR) + "/data/model.json";
  std::string p = std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json";
  std::string error;
  EXPECT_TRUE(LoadModelFile(m, &in.model, &error)) << error;
  EXPECT_TRUE(LoadVehicleParams(p, &in.params, &error)) << error;
  return in;
}

double InProcessRmse(const std::string& name, double duration_s, const Inputs& in) {
  sim::ScenarioOptions so;
  so.short_run = true;
  sim::Scenario sc;
  std::string error;
  EXPECT_TRUE(sim::MakeScenario(name, so, &sc, &error)) << error;
  if (duration_s > 0) sc.duration_s = std::min(sc.duration_s, duration_s);
  ControllerKind kind;
  EXPECT_TRUE(ParseControllerKind("proposed", &kind, &error));
  sim::FlightOptions fo;
  fo.seed = 1;
  fo.log = false;
  sim::FlightResult r;
  EXPECT_TRUE(sim::RunFlight(sc, kind, in.params, in.model, fo, &r, &error)) << error;
  return r.metrics["pos_rmse_mm"];
}

nlohmann::json ReadJson(const std::string& path) {
  const std::string text = test::ReadFile(path);
  if (text.empty()) return nlohmann::json::object();
  return nlohmann::json::parse(text, nullptr, false);
}

// float-sim sitl in a background thread (its own --wait and the scenario bound its time).
struct SimProcess {
  test::RunResult result;
  std::thread thread;
  void Start(const std::string& args) {
    thread = std::thread([this, args] { result = test::RunTool("float-sim", args); });
  }
  void Join() {
    if (thread.joinable()) thread.join();
  }
};

void ExpectClose(double sitl, double run) {
  EXPECT_LE(std::abs(sitl - run), std::max(0.3 * run, 2.0)) << "sitl " << sitl << " mm, run " << run << " mm";
}

TEST(SitlE2e, ClientFliesLongHoverLikeTheInProcessRun) {
  const Inputs in = Load();
  test::TempDir dir;
  const double dur = 12.0;
  const int domain = Domain(0);
  SimProcess sim;
  sim.Start("sitl long-hover --short --domain " + std::to_string(domain) + " --duration " +
            std::to_string(dur) + " --wait 20 --json " + dir.file("sitl.json"));
  sim::ScenarioOptions so;
  so.short_run = true;
  sim::Scenario sc;
  std::string error;
  ASSERT_TRUE(sim::MakeScenario("long-hover", so, &sc, &error));
  ControllerKind kind;
  ASSERT_TRUE(ParseControllerKind("proposed", &kind, &error));
  const test::ClientResult c = test::FlySitlClient(sc, kind, in.params, in.model, domain, dur + 1.0);
  sim.Join();
  ASSERT_TRUE(c.ok) << c.error;
  ASSERT_EQ(sim.result.status, 0) << sim.result.out;
  const nlohmann::json j = ReadJson(dir.file("sitl.json"));
  ASSERT_TRUE(j.contains("pos_rmse_mm")) << sim.result.out;
  EXPECT_EQ(j["status"], "success");
  EXPECT_LT(j["max_tilt_deg"].get<double>(), 5.0);
  EXPECT_GT(j["odometry_to_actuator_ms"]["n"].get<int>(), 100);
  ExpectClose(j["pos_rmse_mm"].get<double>(), InProcessRmse("long-hover", dur, in));
}

TEST(SitlE2e, ClientFliesTheEightShapeLikeTheInProcessRun) {
  const Inputs in = Load();
  test::TempDir dir;
  const int domain = Domain(1);
  SimProcess sim;
  sim.Start("sitl 8-shape --short --domain " + std::to_string(domain) + " --wait 20 --json " + dir.file("sitl.json"));
  sim::ScenarioOptions so;
  so.short_run = true;
  sim::Scenario sc;
  std::string error;
  ASSERT_TRUE(sim::MakeScenario("8-shape", so, &sc, &error));
  ControllerKind kind;
  ASSERT_TRUE(ParseControllerKind("proposed", &kind, &error));
  const test::ClientResult c = test::FlySitlClient(sc, kind, in.params, in.model, domain, sc.duration_s + 1.0);
  sim.Join();
  ASSERT_TRUE(c.ok) << c.error;
  ASSERT_EQ(sim.result.status, 0) << sim.result.out;
  const nlohmann::json j = ReadJson(dir.file("sitl.json"));
  ASSERT_TRUE(j.contains("pos_rmse_mm")) << sim.result.out;
  ExpectClose(j["pos_rmse_mm"].get<double>(), InProcessRmse("8-shape", -1, in));
}

TEST(SitlE2e, SimulatorGivesUpWithoutARuntime) {
  test::TempDir dir;
  const test::RunResult r = test::RunTool(
      "float-sim", "sitl long-hover --short --domain " + std::to_string(Domain(2)) + " --wait 1 --json " + dir.file("x.json"));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no runtime armed the vehicle"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(dir.file("x.json")));
}

}  // namespace
}  // namespace flt
