// float-runtime against the real PX4: PX4 v1.15.4 SITL (SIH quadrotor) and the Micro-XRCE-DDS
// Agent v2.4.2, built by scripts/px4-sitl.sh from ../shared/px4, run with float-runtime inside a
// network namespace that has only loopback. Skipped, saying why, where the PX4 build is absent
// (scripts/px4-sitl.sh build makes it) or namespaces are not permitted.
//   - Handshake: arm by external command, offboard (nav_state 14), actuator_motors/servos
//     received by PX4, disarm at the end, summary success; once per cycle trigger (clock and
//     odometry), with the odometry rate and the odometry-to-command latency of both printed;
//     --px4 1.16 against this v1.15 is refused naming the topic it lacks.
//   - Failsafe round: PX4 leaves offboard (Hold), PX4 disarms (its commander, forced: what a
//     ground station's or an operator's disarm is), the runtime stops sending (frozen for 2 s:
//     PX4's offboard-loss failsafe acts after COM_OF_LOSS_T); each time the runtime stops
//     commanding and names it. (PX4's auto preflight disarm, 10 s armed on the ground, no longer
//     comes: the runtime reports its throttle on vehicle_thrust_setpoint, so PX4's land detector
//     sees 60 % and "Takeoff detected"; float-sim sitl's tests keep that case.)
// The FLOAT's own vehicle parameters drive two of the SIH quadrotor's motors: not enough thrust
// to lift it, so it stays on the ground (0.84 m below PX4's local origin, as PX4 SIH puts it),
// which is what these checks need; flying the SIH quadrotor is sitl_px4_fly_test.cc.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/px4_sitl_util.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using Shell = test::RunResult;
Shell Sh(const std::string& cmd) { return test::RunShell(cmd); }

const std::string& kScript = test::Px4SitlScript();

std::string Px4Unavailable() { return test::Px4SitlUnavailable(); }

nlohmann::json ReadJson(const std::string& path) {
  const std::string text = test::ReadFile(path);
  if (text.empty()) return nlohmann::json::object();
  return nlohmann::json::parse(text, nullptr, false);
}

// data/vehicle.json for PX4 SITL on a shared host: PX4 SITL's odometry (its clock, in fact:
// SIH's time advances per loop it gets to run) pauses for ~110 ms a few times in 20 s when the
// 2 cores are busy (measured: 3 to 6 pauses of 105-112 ms per 20 s with the agent and PX4 at
// SCHED_FIFO, load 10), so the stale-odometry timeout is 0.3 s here instead of 0.1 s; the
// printed maximum gap shows what the run had. Optionally a shorter start-up timeout (the
// version refusal need not wait 30 s).
std::string SitlParams(const test::TempDir& dir, double startup_timeout_s = -1) {
  nlohmann::json p = ReadJson(std::string(FLOAT_SOURCE_DIR) + "/data/vehicle.json");
  p["failsafe"]["odometry_timeout_s"] = 0.3;
  p["failsafe"]["link_timeout_s"] = 0.5;
  if (startup_timeout_s > 0) p["failsafe"]["startup_timeout_s"] = startup_timeout_s;
  const std::string path = dir.file("vehicle-sitl" + std::to_string(static_cast<int>(startup_timeout_s)) + ".json");
  test::WriteFile(path, p.dump(2));
  return path;
}

// The longest time between two new odometry samples in flight, from the log's odom_age_ms, ms.
double MaxOdometryGapMs(const std::string& csv) {
  const std::string text = test::ReadFile(csv);
  size_t header = text.find("\nt,");
  if (text.rfind("t,", 0) == 0) header = 0;
  else if (header == std::string::npos) return -1;
  else ++header;
  const size_t eol = text.find('\n', header);
  int col = -1, k = 0;
  for (size_t b = header; b < eol;) {
    const size_t e = std::min(text.find(',', b), eol);
    if (text.substr(b, e - b) == "odom_age_ms") col = k;
    ++k;
    b = e + 1;
  }
  if (col < 0) return -1;
  double worst = 0;
  for (size_t b = eol + 1; b < text.size();) {
    size_t e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    size_t f = b;
    for (int i = 0; i < col && f < e; ++i) f = text.find(',', f) + 1;
    worst = std::max(worst, std::atof(text.c_str() + f));
    b = e + 1;
  }
  return worst;
}

// --realtime: PX4 SITL's threads and the agent run SCHED_FIFO (scripts/px4-sitl.sh); a runtime
// left SCHED_OTHER on a busy 2-core host misses odometry for 100 ms (its stale failsafe).
std::string Runtime(const std::string& params, const std::string& extra) {
  return std::string(FLOAT_BIN_DIR) + "/float-runtime --model " + FLOAT_SOURCE_DIR + "/data/model.json --params " +
         params + " --reference long-hover --link dds --realtime " + extra;
}

// Runs `body` (bash) with PX4 SIH and the agent up, on DDS domain `domain`.
Shell WithPx4(const test::TempDir& dir, int domain, const std::string& body) {
  const std::string script = dir.file("inside.sh");
  test::WriteFile(script, "set -u\ncd " + dir.path() + "\n" + body);
  return Sh("bash " + kScript + " run --domain " + std::to_string(domain) + " --log " + dir.file("px4") +
            " --timeout 90" + test::kSihEkfParams + " -- bash " + script);
}

// What each runtime printed and its summary, for a failure message.
std::string RuntimeOutputs(const test::TempDir& dir, std::initializer_list<const char*> names) {
  std::string s;
  for (const char* n : names) {
    s += std::string("\n--- runtime ") + n + ":\n" + test::ReadFile(dir.file(std::string(n) + ".out"));
    s += test::ReadFile(dir.file(std::string(n) + ".json"));
  }
  return s;
}

bool Contains(const std::string& hay, const std::string& needle) { return hay.find(needle) != std::string::npos; }

int Domain() { return 3 + static_cast<int>(getpid() % 200); }

TEST(Px4SitlE2e, HandshakeInBothCycleModesAndTheVersionRefusal) {
  const std::string why = Px4Unavailable();
  if (!why.empty()) GTEST_SKIP() << why;
  test::TempDir dir;
  const int d = Domain();
  const std::string dom = " --domain " + std::to_string(d);
  const std::string params = SitlParams(dir);
  const std::string quick = SitlParams(dir, 4);
  // 4 s of reference (PX4 disarms an armed vehicle that has not taken off after 10 s), once on
  // the fixed clock, once odometry-driven; PX4's view of the motors while the second one flies.
  const std::string body =
      Runtime(quick, dom + " --px4 1.16 --json v116.json") + " > v116.out 2>&1; echo \"v116 exit $?\"\n" +
      Runtime(params, dom + " --cycle clock --duration 4 --json clock.json --log clock.csv") + " > clock.out 2>&1\n" +
      Runtime(params, dom + " --cycle odometry --duration 4 --json odom.json --log odom.csv") + " > odom.out 2>&1 &\n" +
      "rt=$!\nsleep 3.5\n"
      "\"$PX4_SITL_BIN/px4-listener\" actuator_motors > motors.txt 2>&1\n"
      "\"$PX4_SITL_BIN/px4-listener\" vehicle_status > status.txt 2>&1\n"
      "wait $rt\n";
  const Shell r = WithPx4(dir, d, body);
  const std::string px4 = test::ReadFile(dir.file("px4/px4.log"));
  ASSERT_EQ(r.status, 0) << r.out << RuntimeOutputs(dir, {"v116", "clock", "odom"}) << "\n--- PX4:\n" << px4;
  // The release is named, and so is the topic a v1.16 runtime lacks.
  EXPECT_TRUE(Contains(r.out, "v116 exit 2")) << r.out;
  const nlohmann::json v116 = ReadJson(dir.file("v116.json"));
  EXPECT_EQ(v116["status"], "refused");
  EXPECT_TRUE(Contains(v116.value("reason", ""), "rt/fmu/out/vehicle_status_v1")) << v116.dump(2);
  for (const char* mode : {"clock", "odom"}) {
    const nlohmann::json j = ReadJson(dir.file(std::string(mode) + ".json"));
    SCOPED_TRACE(mode);
    ASSERT_TRUE(j.contains("status")) << test::ReadFile(dir.file(std::string(mode) + ".out"));
    EXPECT_EQ(j["status"], "success") << j.dump(2);
    EXPECT_TRUE(j["failsafes"].empty()) << j.dump(2);
    EXPECT_GT(j["flight_cycles"].get<int>(), 350);
    EXPECT_TRUE(Contains(j.value("link", ""), "PX4 v1.15")) << j.dump(2);
    // PX4 SIH rests on the ground below its local origin: the flight is relative to where it armed.
    EXPECT_EQ(j["origin"]["armed"], "on the ground") << j.dump(2);
    std::printf("PX4 SITL, --cycle %s: odometry %.1f Hz (%d new samples of %d delivered, %d lost, max gap %.0f ms, "
                "%d source clock steps), latency p50/p99/max %.0f/%.0f/%.0f us, watchdog cycles %d, origin z %.2f m, "
                "cycle p99 %.0f us\n",
                mode, j["odometry_rate_hz"].get<double>(), j["odometry_samples"].get<int>(),
                j["odometry_delivered"].get<int>(), j["odometry_lost"].get<int>(),
                MaxOdometryGapMs(dir.file(std::string(mode) + ".csv")), j["odometry_time_steps"].get<int>(),
                j["latency_us"]["p50"].get<double>(), j["latency_us"]["p99"].get<double>(),
                j["latency_us"]["max"].get<double>(), j["watchdog_cycles"].get<int>(),
                j["origin"]["m"][2].get<double>(), j["cycle_us"]["p99"].get<double>());
    // PX4 sends odometry at most 100 Hz over DDS (fewer when the machine is loaded: 50-85 Hz
    // measured; its rate is PX4's, not the runtime's). What the runtime answers for: the link
    // loses (nearly) nothing PX4 sent, at most one sample in 20.
    EXPECT_LE(j["odometry_rate_hz"].get<double>(), 105.0);
    const double delivered = j["odometry_delivered"].get<double>();
    EXPECT_GT(delivered, 100.0);
    EXPECT_LE(j["odometry_lost"].get<double>(), 0.05 * delivered);
  }
  const nlohmann::json c = ReadJson(dir.file("clock.json")), o = ReadJson(dir.file("odom.json"));
  // Odometry-driven cycles use the samples as they arrive; the fixed clock lets one replace
  // another between two ticks (measured: 702 of 702 against 597 of 703), on the same machine.
  auto used = [](const nlohmann::json& j) { return j["odometry_samples"].get<double>() / j["odometry_delivered"].get<double>(); };
  EXPECT_GE(used(o), used(c)) << "odometry-driven " << used(o) << ", clock " << used(c);
  // On the clock a sample waits for the next tick (half a period on average, 5 ms); odometry-
  // driven, only for the cycle itself.
  EXPECT_LT(o["latency_us"]["p50"].get<double>(), c["latency_us"]["p50"].get<double>());
  EXPECT_EQ(o["cycle_trigger"], "odometry");
  // PX4's side: armed by external command, in offboard, the motors commanded, disarmed at the end.
  EXPECT_TRUE(Contains(px4, "Armed by external command")) << px4;
  EXPECT_TRUE(Contains(px4, "Disarmed by external command")) << px4;
  const std::string st = test::ReadFile(dir.file("status.txt"));
  EXPECT_TRUE(Contains(st, "nav_state: 14")) << st;
  const std::string motors = test::ReadFile(dir.file("motors.txt"));
  EXPECT_TRUE(Contains(motors, "control:")) << motors;
  EXPECT_FALSE(Contains(motors, "never published")) << motors;
}

TEST(Px4SitlE2e, FailsafeRound) {
  const std::string why = Px4Unavailable();
  if (!why.empty()) GTEST_SKIP() << why;
  test::TempDir dir;
  const int d = Domain();
  const std::string dom = " --domain " + std::to_string(d);
  const std::string params = SitlParams(dir);
  const std::string body =
      // 1. PX4 leaves offboard (Hold) 3 s into the flight; then disarm it for the next round.
      Runtime(params, dom + " --duration 30 --json hold.json") + " > hold.out 2>&1 &\nrt=$!\n" +
      "for i in $(seq 100); do grep -q 'Armed by external' \"$PX4_SITL_LOG\" && break; sleep 0.1; done\n"
      "sleep 3; \"$PX4_SITL_BIN/px4-commander\" mode auto:loiter; wait $rt\n"
      "sleep 1; \"$PX4_SITL_BIN/px4-commander\" disarm -f; sleep 1\n" +
      // 2. PX4 disarms 3 s into the flight (its commander, forced).
      Runtime(params, dom + " --duration 30 --json auto.json") + " > auto.out 2>&1 &\nrt=$!\n" +
      "for i in $(seq 100); do [ \"$(grep -c 'Armed by external' \"$PX4_SITL_LOG\")\" -gt 1 ] && break; sleep 0.1; done\n"
      "sleep 3; \"$PX4_SITL_BIN/px4-commander\" disarm -f; wait $rt\nsleep 1\n" +
      // 3. The runtime stops sending for 2 s (> COM_OF_LOSS_T = 1 s): PX4's offboard-loss failsafe.
      Runtime(params, dom + " --duration 30 --json loss.json") + " > loss.out 2>&1 &\nrt=$!\n" +
      "for i in $(seq 100); do [ \"$(grep -c 'Armed by external' \"$PX4_SITL_LOG\")\" -gt 2 ] && break; sleep 0.1; done\n"
      "sleep 2; kill -STOP $rt; sleep 2; \"$PX4_SITL_BIN/px4-listener\" vehicle_status > frozen.txt 2>&1\n"
      "kill -CONT $rt; wait $rt\n"
      "sleep 0.5; \"$PX4_SITL_BIN/px4-listener\" vehicle_status > after.txt 2>&1\n"
      "exit 0\n";  // each runtime's status is in its JSON
  const Shell r = WithPx4(dir, d, body);
  const std::string px4 = test::ReadFile(dir.file("px4/px4.log"));
  ASSERT_EQ(r.status, 0) << r.out << "\n--- PX4:\n" << px4;
  auto first_failsafe = [&](const char* name) {
    const nlohmann::json j = ReadJson(dir.file(std::string(name) + ".json"));
    EXPECT_TRUE(j.contains("failsafes")) << name << ": " << test::ReadFile(dir.file(std::string(name) + ".out"));
    return j.contains("failsafes") && !j["failsafes"].empty() ? j["failsafes"][0] : nlohmann::json::object();
  };
  const nlohmann::json hold = first_failsafe("hold");
  EXPECT_EQ(hold.value("kind", ""), "flight-stack-mode") << hold.dump();
  EXPECT_EQ(hold.value("action", ""), "hand-over");
  EXPECT_EQ(hold.value("nav_state", -1), 4);  // AUTO_LOITER: Hold
  EXPECT_NEAR(hold.value("t_detect_s", 0.0), 3.0, 1.0);
  const nlohmann::json autod = first_failsafe("auto");
  EXPECT_EQ(autod.value("kind", ""), "flight-stack-disarmed") << autod.dump();
  EXPECT_EQ(autod.value("disarm_reason", -1), 3);  // command_internal
  EXPECT_NEAR(autod.value("t_detect_s", 0.0), 3.0, 1.0);
  size_t internal = 0;  // round 1 ends with one too
  for (size_t at = px4.find("Disarmed by internal command"); at != std::string::npos; at = px4.find("Disarmed by internal command", at + 1))
    ++internal;
  EXPECT_GE(internal, 2u) << px4;
  // Frozen 2 s: PX4's offboard-loss failsafe took over (Position mode, failsafe flag; the
  // user's intention still offboard). The resumed runtime sees the link as lost first (its last
  // status is 2 s old) or PX4's mode; either way it stops, and it does not disarm PX4.
  const nlohmann::json loss = first_failsafe("loss");
  const std::string kind = loss.value("kind", "");
  EXPECT_TRUE(kind == "link-loss" || kind == "flight-stack-mode" || kind == "flight-stack-disarmed") << loss.dump();
  EXPECT_TRUE(Contains(px4, "Failsafe activated")) << px4;
  const std::string frozen = test::ReadFile(dir.file("frozen.txt")), after = test::ReadFile(dir.file("after.txt"));
  EXPECT_FALSE(Contains(frozen, " nav_state: 14")) << frozen;
  EXPECT_TRUE(Contains(frozen, "failsafe: True")) << frozen;
  EXPECT_TRUE(Contains(after, "arming_state: 2")) << "the runtime disarmed PX4 during its failsafe:\n" << after;
  for (const char* name : {"hold", "auto", "loss"}) {
    const nlohmann::json j = ReadJson(dir.file(std::string(name) + ".json"));
    EXPECT_EQ(j.value("status", ""), "failsafe") << name;
  }
  std::printf("PX4 failsafe round: hold -> %s at %.2f s; PX4's disarm -> %s at %.2f s; offboard loss -> %s (%s)\n",
              hold.value("kind", "?").c_str(), hold.value("t_detect_s", 0.0), autod.value("kind", "?").c_str(),
              autod.value("t_detect_s", 0.0), kind.c_str(), loss.value("detail", "?").c_str());
}

}  // namespace
}  // namespace flt
