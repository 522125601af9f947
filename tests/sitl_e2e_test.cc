// Software in the loop over DDS on loopback: `float-sim sitl` as PX4 + vehicle in one process,
// a runtime in another, a unique DDS domain per test. Position RMSE must be within 30 % (or
// 2 mm) of the in-process `float-sim run` of the same scenario, controller and seed: the
// extra error SITL may add is the transport and the unsynchronised loop phase (0..1 control
// period of extra delay), nothing else differs.
//   - Client*: the test-only loop of sitl_client.h (in this process) against float-sim sitl
//     (the link and the simulator without float-runtime).
//   - Runtime*: the real float-runtime binary (skipped, with the reason, where it is not built).
#include <gtest/gtest.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include <nlohmann/json.hpp>
#include <thread>

#include "runtime/control/vehicle_params.h"
#include "runtime/model/model_file.h"
#include "tests/sitl_client.h"
#include "tests/test_util.h"

namespace flt {
namespace {

// A DDS domain of its own: from a start that differs per process, the first domain on which no
// participant of this host is up (Fast-DDS's first participant binds 127.0.0.1:7410 + 250 d, its
// metatraffic unicast port). Another test on the same domain (two suites run side by side) would
// make one flight's runtime see the other's simulator: a link-loss when it leaves.
bool DomainFree(int d) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(7410 + 250 * d));
  const bool free = fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  if (fd >= 0) ::close(fd);
  return free;
}
int Domain(int offset) {
  const int start = 20 + static_cast<int>(getpid() % 90) * 2 + offset;
  for (int k = 0; k < 200; ++k) {
    const int d = 20 + (start - 20 + 11 * k) % 212;  // 20..231 (DDS's port mapping ends at 232)
    if (DomainFree(d)) return d;
  }
  return start;
}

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

// Both real-time processes of a SITL flight (and this one, for the client test) run at a raised
// priority where the test may raise it (nice -10 as root; the children inherit it), so that a
// parallel build or test on the same cores cannot starve them; elsewhere at the normal one.
void RaisePriorityWherePermitted() {
  errno = 0;
  const int now = getpriority(PRIO_PROCESS, 0);
  if (errno == 0 && now > -10) setpriority(PRIO_PROCESS, 0, -10);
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

// The issue's criterion: within 30 % (or 2 mm) of the in-process run. It holds for the real-time
// behaviour of an optimised build (Release: 8-shape 8.0-8.1 mm against 7.20). Under ASan the
// simulator's plant and the runtime run several times slower, the two real-time processes fall
// behind the wall clock by amounts the messages' timestamps do not show: the 8-shape came out
// 1.21, 1.30 and 1.38 times the in-process error (and 1.1-1.45 times an in-process run flown with
// the measured delay, 7 runs). There the comparison is printed, not asserted; everything else of
// the flight still is.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kRealTimeComparable = false;
#else
constexpr bool kRealTimeComparable = true;
#endif

void ExpectClose(double sitl, double run) {
  std::printf("position RMSE: sitl %.2f mm, in-process %.2f mm (%s)\n", sitl, run,
              kRealTimeComparable ? "asserted within 30 % or 2 mm" : "sanitizer build: not asserted");
  if (kRealTimeComparable) {
    EXPECT_LE(std::abs(sitl - run), std::max(0.3 * run, 2.0)) << "sitl " << sitl << " mm, run " << run << " mm";
  }
}

TEST(SitlE2e, ClientFliesLongHoverLikeTheInProcessRun) {
  const Inputs in = Load();
  test::TempDir dir;
  const double dur = 12.0;
  const int domain = Domain(0);
  RaisePriorityWherePermitted();
  SimProcess sim;
  sim::ScenarioOptions so;
  so.short_run = true;
  sim::Scenario sc;
  std::string error;
  ASSERT_TRUE(sim::MakeScenario("long-hover", so, &sc, &error));
  // The test client flies PX4's local frame as it is (float-runtime puts its origin where the
  // vehicle armed): PX4's local origin at the scenario's world origin, i.e. -ref(0) from the
  // vehicle's start.
  ControlReference r0;
  sc.reference(0.0, &r0);
  char origin[96];
  std::snprintf(origin, sizeof origin, "%.6f,%.6f,%.6f", -r0.p.x(), -r0.p.y(), -r0.p.z());
  sim.Start("sitl long-hover --short --domain " + std::to_string(domain) + " --duration " + std::to_string(dur) +
            " --wait 20 --local-origin " + origin + " --runtime-cycle clock --json " + dir.file("sitl.json"));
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

TEST(SitlE2e, SimulatorRefusesAnUnknownFault) {
  const test::RunResult r = test::RunTool("float-sim", "sitl long-hover --domain 5 --fault wind@3");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("expected KIND@T"), std::string::npos) << r.out;
  const test::RunResult r2 = test::RunTool("float-sim", "sitl long-hover --domain 5 --fault link-loss@soon");
  EXPECT_EQ(r2.status, 1) << r2.out;
  EXPECT_NE(r2.out.find("number of seconds"), std::string::npos) << r2.out;
}

TEST(SitlE2e, SimulatorGivesUpWithoutARuntime) {
  test::TempDir dir;
  const test::RunResult r = test::RunTool(
      "float-sim", "sitl long-hover --short --domain " + std::to_string(Domain(2)) + " --wait 1 --json " + dir.file("x.json"));
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("no runtime armed the vehicle"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(dir.file("x.json")));
}


// ---- The real float-runtime ---------------------------------------------------------------

struct Pair {
  test::RunResult sim, runtime;
  nlohmann::json sim_json, rt_json;
};

// float-sim sitl and float-runtime side by side on one fresh domain; both bound their own time
// (the simulator's --wait and the scenario, the runtime's start-up timeout and the reference).
Pair FlyPair(const std::string& scenario, const std::string& sim_extra, const std::string& rt_extra,
             int domain, const test::TempDir& dir) {
  const std::string model = std::string(FLOAT_SOURCE_DIR) + "/data/model.json";
  const std::string params = std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json";
  const std::string d = std::to_string(domain);
  RaisePriorityWherePermitted();
  Pair p;
  std::thread sim([&] {
    p.sim = test::RunTool("float-sim", "sitl " + scenario + " --short --domain " + d + " --wait 25 --landing-s 15 --model " + model +
                                           " --params " + params + " --json " + dir.file("sitl.json") + " " + sim_extra);
  });
  std::thread rt([&] {
    p.runtime = test::RunTool("float-runtime", "--model " + model + " --params " + params + " --reference " + scenario +
                                                   " --short --link dds --domain " + d + " --json " + dir.file("rt.json") +
                                                   " --log " + dir.file("rt.csv") + " " + rt_extra);
  });
  sim.join();
  rt.join();
  p.sim_json = ReadJson(dir.file("sitl.json"));
  p.rt_json = ReadJson(dir.file("rt.json"));
  return p;
}
// A float-runtime built without the float_px4 library refuses --link dds with this message.
#define SKIP_IF_RUNTIME_HAS_NO_DDS(p)                                                        \
  if ((p).runtime.out.find("no PX4 DDS link") != std::string::npos)                          \
  GTEST_SKIP() << "float-runtime was built without the PX4 DDS link: " << (p).runtime.out

// Skips (with the reason) where float-runtime is not built or has no DDS link in this build.
bool RuntimeMissing(std::string* why) {
  if (!test::FileExists(std::string(FLOAT_BIN_DIR) + "/float-runtime")) {
    *why = "float-runtime is not built in this tree (it comes from the runtime-loop branch)";
    return true;
  }
  const test::RunResult r = test::RunTool("float-runtime", "--help");
  if (r.out.find("--link") == std::string::npos) {
    *why = "float-runtime has no --link option";
    return true;
  }
  return false;
}

void PrintTiming(const Pair& p) {
  if (p.rt_json.contains("cycle_us"))
    std::printf("runtime cycle_us %s jitter_us %s latency_us %s alloc_share %s\n", p.rt_json["cycle_us"].dump().c_str(),
                p.rt_json.value("jitter_us", nlohmann::json()).dump().c_str(),
                p.rt_json.value("latency_us", nlohmann::json()).dump().c_str(),
                p.rt_json.value("alloc_share", nlohmann::json()).dump().c_str());
  if (p.sim_json.contains("odometry_to_actuator_ms"))
    std::printf("sitl odometry_to_actuator_ms %s\n", p.sim_json["odometry_to_actuator_ms"].dump().c_str());
}

// A normal flight: float-sim sitl plays on past the scenario's end (--landing-s), so the runtime
// lands on odometry and disarms; no failsafe fires, and the simulator saw the disarm.
void ExpectLandedWithoutFailsafe(const Pair& p) {
  ASSERT_TRUE(p.rt_json.contains("failsafes")) << p.runtime.out;
  EXPECT_EQ(p.rt_json["status"], "success") << p.runtime.out;
  EXPECT_TRUE(p.rt_json["failsafes"].empty()) << p.rt_json["failsafes"].dump();
  bool disarmed = false;
  for (const auto& e : p.sim_json["events"]) disarmed |= e["kind"] == "disarmed";
  EXPECT_TRUE(disarmed) << p.sim.out;
}

TEST(SitlE2e, RuntimeFliesLongHoverLikeTheInProcessRun) {
  std::string why;
  if (RuntimeMissing(&why)) GTEST_SKIP() << why;
  const Inputs in = Load();
  test::TempDir dir;
  const Pair p = FlyPair("long-hover", "--duration 15", "--duration 15", Domain(3), dir);
  SKIP_IF_RUNTIME_HAS_NO_DDS(p);
  ASSERT_TRUE(p.sim_json.contains("pos_rmse_mm")) << p.sim.out << "\n---\n" << p.runtime.out;
  PrintTiming(p);
  EXPECT_EQ(p.sim_json["status"], "success") << p.sim.out;
  EXPECT_LT(p.sim_json["max_tilt_deg"].get<double>(), 5.0);
  ExpectClose(p.sim_json["pos_rmse_mm"].get<double>(), InProcessRmse("long-hover", 15, in));
  ExpectLandedWithoutFailsafe(p);
}

TEST(SitlE2e, RuntimeFliesTheEightShapeLikeTheInProcessRun) {
  std::string why;
  if (RuntimeMissing(&why)) GTEST_SKIP() << why;
  const Inputs in = Load();
  test::TempDir dir;
  const Pair p = FlyPair("8-shape", "", "", Domain(4), dir);
  SKIP_IF_RUNTIME_HAS_NO_DDS(p);
  ASSERT_TRUE(p.sim_json.contains("pos_rmse_mm")) << p.sim.out << "\n---\n" << p.runtime.out;
  PrintTiming(p);
  EXPECT_EQ(p.sim_json["status"], "success") << p.sim.out;
  ExpectClose(p.sim_json["pos_rmse_mm"].get<double>(), InProcessRmse("8-shape", -1, in));
  ExpectLandedWithoutFailsafe(p);
}

// Each fault through float-sim sitl --fault at T = 3 s of a hover: the runtime must detect it
// within its stated detection time (vehicle.json "failsafe", docs/runtime.md table) plus one
// odometry period and the link's worst odometry-to-command delay in the same flight (the
// transport both ways and the wait for the runtime's cycle, measured by float-sim sitl; at
// least 50 ms), take
// the table's action, and the vehicle must stay upright. Before the fault the flight must be
// clean: a failsafe there (odometry that really stopped arriving for 0.1 s when the host
// starves both real-time processes) is reported as such, with the link's measured delays.
struct FaultCase {
  const char* fault;
  const char* detected_as;
  const char* action;
  double detect_s;  // stated detection time (link loss: the loop's timeout + the link's silence)
  int domain_offset;
};

class SitlFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(SitlFault, RuntimeDetectsAndActs) {
  std::string why;
  if (RuntimeMissing(&why)) GTEST_SKIP() << why;
  const FaultCase& c = GetParam();
  test::TempDir dir;
  const double t_fault = 3.0;
  const Pair p = FlyPair("long-hover", std::string("--duration 8 --fault ") + c.fault + "@" + std::to_string(t_fault),
                         "--duration 8", Domain(5 + c.domain_offset), dir);
  SKIP_IF_RUNTIME_HAS_NO_DDS(p);
  ASSERT_TRUE(p.rt_json.contains("failsafes")) << p.runtime.out << "\n---\n" << p.sim.out;
  ASSERT_TRUE(p.sim_json.contains("faults")) << p.sim.out;
  ASSERT_EQ(p.sim_json["faults"].size(), 1u);
  EXPECT_EQ(p.sim_json["faults"][0]["kind"], c.fault);
  const nlohmann::json o2a = p.sim_json.value("odometry_to_actuator_ms", nlohmann::json::object());
  const double link_worst_s = 1e-3 * o2a.value("max", 0.0), odom_period_s = 1.0 / p.sim_json.value("odometry_hz", 200.0);
  for (const auto& f : p.rt_json["failsafes"])
    ASSERT_GE(f["t_detect_s"].get<double>(), t_fault - 0.02)
        << "a failsafe before the fault: the flight was not clean (odometry-to-command delay p99 / max "
        << o2a.value("p99", 0.0) << " / " << o2a.value("max", 0.0) << " ms, simulator loop overruns "
        << p.sim_json.value("overruns", 0) << ")\n" << p.rt_json.dump(2);
  bool found = false;
  for (const auto& f : p.rt_json["failsafes"]) {
    if (f["kind"] != c.detected_as) continue;
    found = true;
    const double dt = f["t_detect_s"].get<double>() - t_fault;
    const double allowed = c.detect_s + odom_period_s + std::max(0.05, link_worst_s);
    std::printf("%s detected %.1f ms after the fault (allowed %.1f ms: stated %.0f + odometry period %.0f + "
                "link worst %.1f, at least 50)\n",
                c.fault, 1e3 * dt, 1e3 * allowed, 1e3 * c.detect_s, 1e3 * odom_period_s, 1e3 * link_worst_s);
    EXPECT_GE(dt, -0.02) << f.dump();
    EXPECT_LE(dt, allowed) << f.dump() << " " << o2a.dump();
    EXPECT_EQ(f["action"], c.action) << f.dump();
    break;
  }
  EXPECT_TRUE(found) << p.rt_json.dump(2);
  EXPECT_LT(p.sim_json["max_tilt_deg"].get<double>(), 30.0) << p.sim_json.dump(2);
  EXPECT_NE(p.rt_json["status"], "success");
  if (std::string(c.fault).rfind("px4-", 0) == 0) {
    // PX4 took over: at most the commands already on the wire arrive after it (one cycle and
    // the transport, < 50 ms), then nothing.
    EXPECT_LE(p.sim_json["actuator_msgs_after_takeover"].get<int>(), 3) << p.sim_json.dump(2);
    if (p.sim_json.contains("last_actuator_after_takeover_ms")) {
      EXPECT_LT(p.sim_json["last_actuator_after_takeover_ms"].get<double>(), 50.0);
    }
    bool disarmed_by_runtime = false;
    for (const auto& e : p.sim_json["events"]) disarmed_by_runtime |= e["kind"] == "disarmed";
    EXPECT_FALSE(disarmed_by_runtime) << "the runtime sent a disarm after PX4 had taken over";
  }
}

INSTANTIATE_TEST_SUITE_P(
    Faults, SitlFault,
    ::testing::Values(FaultCase{"odometry-loss", "odometry-stale", "blind-descent", 0.1, 0},
                      FaultCase{"odometry-stale", "odometry-stale", "blind-descent", 0.1, 1},
                      FaultCase{"odometry-nan", "state-invalid", "blind-descent", 0.02, 2},
                      FaultCase{"link-loss", "link-loss", "motors-off", 0.3 + px4::Px4LinkOptions().peer_silence_s, 3},
                      // PX4's own decisions, seen on the status sent on change: at once.
                      FaultCase{"px4-hold", "flight-stack-mode", "hand-over", 0.03, 4},
                      FaultCase{"px4-disarm", "flight-stack-disarmed", "motors-off", 0.03, 5}),
    [](const ::testing::TestParamInfo<FaultCase>& i) {
      std::string n = i.param.fault;
      for (char& ch : n)
        if (ch == '-') ch = '_';
      return n;
    });

// PX4's time sync steps the odometry's source clock mid-flight (forward: seen on the real
// SITL as "time jump detected"; back: an NTP correction on the companion): no sample may be
// discarded, so no stale-odometry failsafe, and the flight lands normally.
class SitlClockStep : public ::testing::TestWithParam<const char*> {};

TEST_P(SitlClockStep, RuntimeKeepsFlying) {
  std::string why;
  if (RuntimeMissing(&why)) GTEST_SKIP() << why;
  test::TempDir dir;
  const std::string fault = GetParam();
  const Pair p = FlyPair("long-hover", "--duration 8 --fault " + fault + "@4", "--duration 8",
                         Domain(fault == "clock-step-back" ? 12 : 13), dir);
  SKIP_IF_RUNTIME_HAS_NO_DDS(p);
  ASSERT_TRUE(p.rt_json.contains("failsafes")) << p.runtime.out << "\n---\n" << p.sim.out;
  ExpectLandedWithoutFailsafe(p);
  EXPECT_GE(p.rt_json["odometry_time_steps"].get<int>(), 1) << p.rt_json.dump(2);
  EXPECT_GT(p.rt_json["odometry_rate_hz"].get<double>(), 80.0) << p.rt_json.dump(2);
}

INSTANTIATE_TEST_SUITE_P(Directions, SitlClockStep, ::testing::Values("clock-step-forward", "clock-step-back"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                           return std::string(i.param) == "clock-step-back" ? std::string("Back") : std::string("Forward");
                         });

// As the real PX4: armed, but no take-off within COM_DISARM_PRFLT (10 s) -> it disarms by itself
// with reason auto_disarm_preflight (7), and says so on vehicle_status.
TEST(SitlE2e, SimulatorDisarmsByItselfWhenArmedWithoutMotorCommands) {
  const int domain = Domain(14);
  test::TempDir dir;
  SimProcess sim;
  sim.Start("sitl long-hover --short --domain " + std::to_string(domain) + " --wait 13 --json " + dir.file("x.json"));
  px4::Px4LinkOptions lo;
  lo.domain_id = domain;
  lo.participant_name = "sitl-preflight-client";
  std::string error;
  std::unique_ptr<VehicleLink> link = px4::OpenPx4DdsLink(lo, &error);
  ASSERT_NE(link, nullptr) << error;
  LinkStatus st;
  bool armed = false, disarmed = false;
  uint64_t armed_us = 0, disarmed_us = 0;
  uint8_t reason = 0;
  const uint64_t t0 = px4::MonotonicUs();
  int n = 0;
  while (px4::MonotonicUs() - t0 < 13000000 && !disarmed) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const uint64_t now = px4::MonotonicUs();
    if (!link->Connected()) continue;
    link->PublishOffboardHeartbeat(now);
    if (++n % 20 == 0 && !armed) link->SendCommand(n < 150 ? LinkCommand::kSetOffboard : LinkCommand::kArm, now);
    while (link->PollStatus(&st)) {
      if (st.armed && !armed) armed = true, armed_us = now;
      if (armed && !st.armed) disarmed = true, disarmed_us = now, reason = st.disarm_reason;
    }
  }
  sim.Join();
  ASSERT_TRUE(armed) << sim.result.out;
  ASSERT_TRUE(disarmed) << sim.result.out;
  EXPECT_EQ(reason, px4::kDisarmReasonAutoDisarmPreflight);
  EXPECT_NEAR((disarmed_us - armed_us) * 1e-6, 10.0, 0.2);  // + the status on change, 10 ms polls
}

}  // namespace
}  // namespace flt
