// `record` against a fake Net F/T and a fake actuator sink on loopback: packet loss,
// reordering, a disconnect, device-flagged samples; nothing received may be lost, the files
// must be consistent after every setpoint, resume must continue with the rest of the plan,
// and SIGINT must bring the rotors to zero.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <map>

#include "ident/bench/plan.h"
#include "ident/bench/recorder.h"
#include "ident/io/bench_log.h"
#include "ident/io/sha256.h"
#include "sim/aero/float_aero.h"
#include "tests/bench_fakes.h"
#include "tests/test_util.h"

extern char** environ;

namespace flt {
namespace {

using test::FakeActuatorSink;
using test::FakeNetFt;
using test::FakeNetFtConfig;

Plan SmallPlan(int n) {
  PlanOptions o;
  o.centre_every = 4;
  Plan full;
  std::string err;
  EXPECT_TRUE(MakePlan(o, &full, &err)) << err;
  Plan p = full;
  p.points.resize(n);
  return p;
}

// The true wrench for the sink's last command (rotors off when disarmed).
std::function<void(double*)> TruthFrom(FakeActuatorSink* sink) {
  return [sink](double* w) {
    static const FloatAero aero;
    const ActuatorFrame f = sink->last();
    double u[6];
    for (int i = 0; i < 6; ++i) u[i] = (f.flags & kActuatorArmed) ? f.u[i] : 0.0;
    aero.Wrench(u, w);
  };
}

struct RawData {
  CsvTable t;
  std::string text;
};
RawData ReadRaw(const std::string& path) {
  RawData r;
  r.text = test::ReadFile(path);
  std::string err;
  EXPECT_TRUE(ParseBenchLog(r.text, path, &r.t, &err)) << err;
  return r;
}

RecordOptions FastOptions(const test::TempDir& d) {
  RecordOptions o;
  o.raw_path = d.file("raw.csv");
  o.summary_path = d.file("summary.csv");
  o.settle_s = 0.05;  // >> loopback latency: every recorded sample follows the new command
  o.record_s = 0.1;
  o.disconnect_s = 0.08;
  o.give_up_s = 3;
  return o;
}

TEST(BenchRecord, LossReorderDisconnectAreCountedAndNothingReceivedIsLost) {
  FakeActuatorSink sink;
  FakeNetFtConfig c;
  c.drop_mod = 97;
  c.swap_mod = 61;
  c.flag_mod = 53;  // ~2 % of the records: several fall inside every recording window
  c.outage_at_s = 0.5;  // in the middle of the sweep
  c.outage_s = 0.3;
  c.wrench = TruthFrom(&sink);
  FakeNetFt dev(c);
  test::TempDir d;
  const Plan plan = SmallPlan(8);
  NetFtSensor sensor({"127.0.0.1", dev.port(), 1e6, 1e6, false});
  std::string err;
  auto act = OpenActuatorDriver("udp://127.0.0.1:" + std::to_string(sink.port()), &err);
  ASSERT_TRUE(act) << err;
  RecordOptions o = FastOptions(d);
  volatile std::sig_atomic_t stop = 0;
  RecordReport rep;
  ASSERT_TRUE(RecordPlan(plan, "h1", &sensor, act.get(), o, &stop, &rep, &err)) << err;
  EXPECT_TRUE(rep.complete);
  EXPECT_EQ(rep.steps_done, 8);
  EXPECT_TRUE(rep.zero_confirmed);
  EXPECT_GE(rep.disconnects, 1);
  EXPECT_GE(dev.starts(), 2);  // the recorder restarted the stream during the outage

  RawData raw = ReadRaw(o.raw_path);
  const auto& seq = raw.t.col("seq");
  std::set<uint32_t> got;
  for (double s : seq) EXPECT_TRUE(got.insert(static_cast<uint32_t>(s)).second) << "duplicate row for seq " << s;
  ASSERT_FALSE(got.empty());
  const uint32_t lo = *got.begin(), hi = *got.rbegin();
  // Records the device sent after the last one the recorder read were in flight when the
  // recording ended (the later half of a reordered pair whose first half ended it).
  std::set<uint32_t> in_flight;
  bool after_last = false;
  for (uint32_t s : dev.send_order()) {
    if (after_last) in_flight.insert(s);
    after_last |= s == static_cast<uint32_t>(seq.back());
  }
  uint64_t unread = 0;  // in flight, below the newest read: counted lost, not reordered
  for (uint32_t s : in_flight) unread += s > lo && s < hi;
  // Every record the device delivered inside the recorded span is in the raw file.
  const auto delivered = dev.delivered();
  for (uint32_t s : delivered)
    if (s >= lo && s <= hi && !in_flight.count(s)) {
      EXPECT_TRUE(got.count(s)) << "delivered seq " << s << " missing from the raw file";
    }
  for (uint32_t s : got) EXPECT_TRUE(delivered.count(s));
  // Reported loss and reordering equal what the fake injected in that span.
  uint64_t withheld = 0, swaps = 0;
  for (uint32_t s : dev.withheld()) withheld += s > lo && s < hi;
  for (uint32_t s : dev.swapped()) swaps += s > lo && s + 1 <= hi;
  EXPECT_GT(withheld, 200u);  // the outage is ~300 records at 1 kHz
  EXPECT_EQ(rep.link.lost, withheld + unread);
  EXPECT_EQ(rep.link.reordered, swaps - unread);
  EXPECT_GT(swaps, 0u);
  EXPECT_EQ(rep.link.duplicates, 0u);
  EXPECT_GT(rep.out_of_range, 0u);  // device-flagged samples (status != 0)
  EXPECT_NE(raw.text.find("# event"), std::string::npos);
  EXPECT_NE(raw.text.find("disconnect"), std::string::npos);
  EXPECT_NE(raw.text.find("# end: complete"), std::string::npos);

  // Summary: one row per step; per-step loss adds up; means match the truth.
  CsvTable sum;
  ASSERT_TRUE(ReadBenchLog(o.summary_path, &sum, &err)) << err;
  ASSERT_EQ(sum.rows(), 8u);
  double lost = 0, flagged = 0;
  const FloatAero aero;
  for (size_t r = 0; r < sum.rows(); ++r) {
    EXPECT_EQ(sum.col("step")[r], static_cast<double>(r));
    lost += sum.col("lost")[r];
    flagged += sum.col("flagged")[r];
    double w[6];
    aero.Wrench(plan.points[r].u, w);
    const double n = sum.col("samples")[r];
    // 0.1 s at 1 kHz gives ~100 samples; the step the 0.3 s outage overlaps keeps fewer.
    if (sum.col("lost")[r] == 0) {
      EXPECT_GT(n, 30) << "step " << r;
    } else {
      EXPECT_GT(n, 0) << "step " << r;
    }
    // Noise 0.05 N per sample, n samples: 5 standard errors.
    EXPECT_NEAR(sum.col("Fz")[r], w[2], 5 * c.noise_n / std::sqrt(n)) << "step " << r;
    EXPECT_NEAR(sum.col("Tz")[r], w[5], 5 * c.noise_n / std::sqrt(n)) << "step " << r;
    EXPECT_NEAR(sum.col("Fz_sd")[r], c.noise_n, 0.5 * c.noise_n);
  }
  EXPECT_EQ(lost, static_cast<double>(rep.link.lost));
  EXPECT_GT(flagged, 0);
  // The rotors were stopped at the end: the last frame the sink saw is disarmed and zero.
  const ActuatorFrame last = sink.last();
  EXPECT_EQ(last.flags & kActuatorArmed, 0);
  for (float v : last.u) EXPECT_EQ(v, 0.0f);
}

TEST(BenchRecord, ResumeContinuesWithTheRemainingPlan) {
  FakeActuatorSink sink;
  FakeNetFtConfig c;
  c.wrench = TruthFrom(&sink);
  FakeNetFt dev(c);
  test::TempDir d;
  const Plan plan = SmallPlan(7);
  std::string err;
  auto act = OpenActuatorDriver("udp://127.0.0.1:" + std::to_string(sink.port()), &err);
  ASSERT_TRUE(act) << err;
  RecordOptions o = FastOptions(d);
  volatile std::sig_atomic_t stop = 0;
  {
    NetFtSensor sensor({"127.0.0.1", dev.port(), 1e6, 1e6, false});
    RecordOptions first = o;
    first.max_steps = 3;
    RecordReport rep;
    ASSERT_TRUE(RecordPlan(plan, "hash", &sensor, act.get(), first, &stop, &rep, &err)) << err;
    EXPECT_TRUE(rep.interrupted);
    EXPECT_EQ(rep.steps_done, 3);
  }
  // An interruption in the middle of step 3 leaves raw rows of an unfinished step behind.
  {
    std::string raw = test::ReadFile(o.raw_path);
    raw += "9.5,3,1,0.5,0.5,0,0,0,0,0,0,1,0,0,0,1,0,0\n9.6,3,1,0.5,0.5,0,0,0,0,0,0,1,0,0,0,2,0,0\n9.7,3,0,0.5";
    test::WriteFile(o.raw_path, raw);
  }
  {
    NetFtSensor sensor({"127.0.0.1", dev.port(), 1e6, 1e6, false});
    RecordReport rep;
    RecordOptions again = o;
    EXPECT_FALSE(RecordPlan(plan, "hash", &sensor, act.get(), again, &stop, &rep, &err));  // no --resume
    EXPECT_NE(err.find("--resume"), std::string::npos);
    again.resume = true;
    EXPECT_FALSE(RecordPlan(plan, "other-plan", &sensor, act.get(), again, &stop, &rep, &err));
    EXPECT_NE(err.find("different plan"), std::string::npos);
    ASSERT_TRUE(RecordPlan(plan, "hash", &sensor, act.get(), again, &stop, &rep, &err)) << err;
    EXPECT_TRUE(rep.complete);
    EXPECT_EQ(rep.steps_done_before, 3);
    EXPECT_EQ(rep.steps_done, 4);
    EXPECT_EQ(rep.discarded_rows, 2u);  // the two complete rows of the interrupted step (the torn one is cut too)
  }
  CsvTable sum;
  ASSERT_TRUE(ReadBenchLog(o.summary_path, &sum, &err)) << err;
  ASSERT_EQ(sum.rows(), 7u);
  for (size_t r = 0; r < 7; ++r) EXPECT_EQ(sum.col("step")[r], static_cast<double>(r));
  RawData raw = ReadRaw(o.raw_path);
  const auto& t = raw.t.col("t");
  const auto& step = raw.t.col("step");
  for (size_t r = 1; r < raw.t.rows(); ++r) {
    EXPECT_GE(step[r], step[r - 1]) << "row " << r;
    EXPECT_GT(t[r], t[r - 1] - 0.05) << "time goes back at row " << r;  // reordered packets may arrive late
  }
  EXPECT_EQ(step.back(), 6);
  EXPECT_NE(raw.text.find("resumed: 3 of 7 steps done; 2 raw rows"), std::string::npos);
  EXPECT_EQ(raw.text.find("9.5,3,1"), std::string::npos);
}

TEST(BenchRecord, SigintStopsTheRotorsAndLeavesAResumableFile) {
  FakeActuatorSink sink;
  FakeNetFtConfig c;
  c.wrench = TruthFrom(&sink);
  FakeNetFt dev(c);
  test::TempDir d;
  PlanOptions po;
  Plan plan;
  std::string err;
  ASSERT_TRUE(MakePlan(po, &plan, &err)) << err;
  plan.points.resize(40);  // ~6 s at 0.15 s per setpoint: the signal arrives mid-sweep
  test::WriteFile(d.file("plan.csv"), FormatPlanCsv(plan, po));
  const std::string bin = std::string(FLOAT_BIN_DIR) + "/float-ident";
  const std::string sensor = "netft://127.0.0.1:" + std::to_string(dev.port());
  const std::string actu = "udp://127.0.0.1:" + std::to_string(sink.port());
  const std::string plan_path = d.file("plan.csv"), raw_path = d.file("raw.csv"), log_path = d.file("out.txt");
  std::vector<std::string> args = {bin,          "record",  "--plan",  plan_path, "--sensor",   sensor,
                                   "--actuators", actu,      "-o",      raw_path,  "--settle",   "0.05",
                                   "--record",    "0.1",     "--give-up", "3"};
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, bin.c_str(), &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  // Wait until a few setpoints are done (bounded), then interrupt.
  const std::string sum_path = raw_path + ".summary.csv";
  for (int i = 0; i < 100; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::string s = test::ReadFile(sum_path);
    if (std::count(s.begin(), s.end(), '\n') >= 9) break;  // 6 header lines + 3 rows
  }
  ASSERT_EQ(kill(pid, SIGINT), 0);
  int st = 0;
  ASSERT_EQ(waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFEXITED(st)) << test::ReadFile(log_path);
  EXPECT_EQ(WEXITSTATUS(st), 3) << test::ReadFile(log_path);
  // Rotors to zero: the last command the sink received is disarmed, all zero.
  const ActuatorFrame last = sink.last();
  EXPECT_EQ(last.flags & kActuatorArmed, 0);
  for (float v : last.u) EXPECT_EQ(v, 0.0f);
  EXPECT_NE(test::ReadFile(log_path).find("confirmed by the sink"), std::string::npos);
  // Both files parse; the raw file ends with the interrupted marker; the summary rows are whole.
  RawData raw = ReadRaw(raw_path);
  EXPECT_NE(raw.text.find("# end: interrupted at step"), std::string::npos);
  CsvTable sum;
  ASSERT_TRUE(ReadBenchLog(sum_path, &sum, &err)) << err;
  const size_t done = sum.rows();
  EXPECT_GE(done, 3u);
  EXPECT_LT(done, 40u);
  // Resume through the CLI finishes the rest (shorter plan keeps the test fast: same file).
  auto r = test::RunTool("float-ident", "record --plan " + plan_path + " --sensor " + sensor + " --actuators " + actu +
                                            " -o " + raw_path + " --settle 0.05 --record 0.1 --resume");
  EXPECT_EQ(r.status, 0) << r.out;
  ASSERT_TRUE(ReadBenchLog(sum_path, &sum, &err)) << err;
  ASSERT_EQ(sum.rows(), 40u);
  for (size_t i = 0; i < 40; ++i) EXPECT_EQ(sum.col("step")[i], static_cast<double>(i));
  // The summary is a steady log that `fit` reads.
  auto f = test::RunTool("float-ident", "fit " + sum_path + " -o " + d.file("m.json"));
  EXPECT_EQ(f.status, 0) << f.out;
}

TEST(BenchRecord, PlanRecordFitEndToEndOnTheSimulatedBench) {
  // plan (lateral, D-optimal 16 rows = 8 reversed pairs + centre pairs) -> record on the
  // simulated bench -> fit: the summary is a steady log that the split and the fit accept.
  test::TempDir d;
  auto r = test::RunTool("float-ident", "plan --rig lateral --budget 16 --design d-optimal --centre-every 8 -o " +
                                            d.file("plan.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = test::RunTool("float-ident", "record --plan " + d.file("plan.csv") + " --sensor sim --actuators sim -o " +
                                       d.file("raw.csv") + " --settle 0.15 --record 0.1");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("lost 0"), std::string::npos) << r.out;
  r = test::RunTool("float-ident", "fit " + d.file("raw.csv.summary.csv") + " -o " + d.file("m.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("Fx_upper"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Fx_lower"), std::string::npos) << r.out;
  // The raw file is a time series that `steady` segments back into the same setpoints.
  r = test::RunTool("float-ident", "steady " + d.file("raw.csv") + " --settle 0.15 --min-samples 10 -o " + d.file("s.csv"));
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(test::RunTool("float-ident", "record --plan " + d.file("plan.csv") + " --sensor sim --actuators udp://127.0.0.1:9 -o " +
                                               d.file("x.csv")).status != 0);
}

}  // namespace
}  // namespace flt
