// float-ident record: run a sweep plan on the bench (F/T sensor + actuator sink).
#include <csignal>
#include <cstdio>

#include "cli/commands.h"
#include "ident/bench/plan.h"
#include "ident/bench/recorder.h"
#include "ident/bench/sim_bench.h"
#include "ident/io/sha256.h"
#include "runtime/io/actuator_link.h"
#include "ident/sensors/sensor_uri.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {

namespace {
volatile std::sig_atomic_t g_stop = 0;
extern "C" void OnStopSignal(int) { g_stop = 1; }
}  // namespace

static void AddRecordCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("record", "Run a sweep plan on the force bench and log everything durably");
  cmd->footer(
      "Sensors:   netft://HOST[:PORT]  ATI Net F/T, RDT over UDP (49152); give --counts-per-force/-torque\n"
      "                                from the device's calibration page (netftapi2.xml: cfgcpf, cfgcpt)\n"
      "           bota:/dev/ttyUSB0[@BAUD]  Bota-style binary serial frames (CRC-16/X-25)\n"
      "Actuators: udp://HOST:PORT or serial:/dev/ttyX[@BAUD], FLOAT actuator frames (see\n"
      "           runtime/io/actuator_link.h); the sink acknowledges every command.\n"
      "Per setpoint: command, settle --settle s from the sink's acknowledgement, record --record s of\n"
      "samples (a pause in the stream counts at most --disconnect/4), summarise. The raw samples go to\n"
      "-o (appended and flushed as they come), one summary row per setpoint to --summary (default\n"
      "<output>.summary.csv, a steady bench log for 'fit'). Packet loss, reordering, duplicates,\n"
      "disconnects and out-of-range samples are counted per setpoint and reported.\n"
      "Ctrl-C: rotors to zero, files closed consistently; continue later with --resume (the plan's\n"
      "sha256 must match). Exit status: 0 complete, 3 interrupted (resumable), 1 error.\n"
      "Progress on stderr: redrawn on a terminal; on a pipe or log file one line every few seconds.\n"
      "Dry run without hardware: --sensor sim --actuators sim (the sim/aero truth, --sim-rate Hz, noise),\n"
      "e.g. float-ident record --plan plan.csv --sensor sim --actuators sim --settle 0.1 --record 0.2");
  struct Args {
    std::string plan, sensor, actuators, out = "raw.csv", summary;
    SensorSettings ss;
    RecordOptions opt;
    SimBenchOptions sim;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--plan", a->plan, "plan from 'float-ident plan'")->required()->check(CLI::ExistingFile);
  cmd->add_option("--sensor", a->sensor, "force/torque sensor URI")->required();
  cmd->add_option("--actuators", a->actuators, "actuator sink URI")->required();
  cmd->add_option("-o,--output", a->out, "raw time series (appended)")->capture_default_str();
  cmd->add_option("--summary", a->summary, "per-setpoint summary (default: <output>.summary.csv)");
  cmd->add_option("--settle", a->opt.settle_s, "settling time per setpoint, s")->capture_default_str();
  cmd->add_option("--record", a->opt.record_s, "recording time per setpoint, s")->capture_default_str();
  cmd->add_option("--command-rate", a->opt.command_rate_hz, "command re-send rate, Hz")->capture_default_str();
  cmd->add_option("--disconnect", a->opt.disconnect_s, "no sample for this long is a disconnect, s")->capture_default_str();
  cmd->add_option("--give-up", a->opt.give_up_s, "stop (resumable) after this long without data, s")->capture_default_str();
  cmd->add_option("--max-force", a->opt.max_force_n, "|F| above this is out of range, N")->capture_default_str();
  cmd->add_option("--max-torque", a->opt.max_torque_nm, "|T| above this is out of range, N*m")->capture_default_str();
  cmd->add_option("--lateral-channel", a->opt.lateral_channel, "lateral rig: sensor channel 0..5 (Fx..Tz) along body x")
      ->capture_default_str();
  cmd->add_option("--counts-per-force", a->ss.counts_per_force, "Net F/T counts per N")->capture_default_str();
  cmd->add_option("--counts-per-torque", a->ss.counts_per_torque, "Net F/T counts per N*m")->capture_default_str();
  cmd->add_flag("--buffered", a->ss.netft_buffered, "Net F/T buffered streaming (several records per datagram)");
  cmd->add_option("--frame-period", a->ss.bota_period_s, "Bota: frame period, s, to count lost frames")->capture_default_str();
  cmd->add_flag("--bias", a->opt.bias, "bias (tare) the sensor with the rotors at zero before the sweep");
  cmd->add_flag("--resume", a->opt.resume, "continue an interrupted recording with the rest of the plan");
  cmd->add_option("--max-steps", a->opt.max_steps, "stop (resumable) after this many setpoints");
  cmd->add_option("--sim-rate", a->sim.rate_hz, "--sensor sim: sample rate, Hz (the sensor runs in real time)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 100000.0));
  cmd->callback([a, status]() {
    std::string text, err;
    Plan plan;
    if (!ReadWholeFile(a->plan, &text, &err) || !ParsePlanCsv(text, a->plan, &plan, &err)) {
      *status = Fail("record", err);
      return;
    }
    if ((a->sensor == "sim") != (a->actuators == "sim")) {
      *status = Fail("record", "the simulated bench is both sensor and actuators: pass --sensor sim --actuators sim");
      return;
    }
    std::unique_ptr<SimulatedBench> sim;
    std::unique_ptr<ForceTorqueSensor> sensor_owned;
    std::unique_ptr<ActuatorDriver> act_owned;
    ForceTorqueSensor* sensor = nullptr;
    ActuatorDriver* act = nullptr;
    if (a->sensor == "sim") {
      sim = std::make_unique<SimulatedBench>(a->sim);
      sensor = sim->sensor();
      act = sim->actuators();
    } else {
      sensor_owned = OpenSensor(a->sensor, a->ss, &err);
      if (!sensor_owned) {
        *status = Fail("record", err);
        return;
      }
      act_owned = OpenActuatorDriver(a->actuators, &err);
      if (!act_owned) {
        *status = Fail("record", err);
        return;
      }
      sensor = sensor_owned.get();
      act = act_owned.get();
    }
    a->opt.raw_path = a->out;
    a->opt.summary_path = a->summary.empty() ? a->out + ".summary.csv" : a->summary;
    a->opt.progress = stderr;
    struct sigaction sa {};
    sa.sa_handler = OnStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    RecordReport rep;
    const bool ok = RecordPlan(plan, Sha256Hex(text), sensor, act, a->opt, &g_stop, &rep, &err);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    std::printf("%s: %d of %d setpoints done (%d before this run, %d now), %llu raw rows\n", a->opt.summary_path.c_str(),
                rep.steps_done_before + rep.steps_done, rep.steps_total, rep.steps_done_before, rep.steps_done,
                static_cast<unsigned long long>(rep.raw_rows));
    std::printf("link: %llu samples, lost %llu, reordered %llu, duplicates %llu, malformed %llu, crc errors %llu, "
                "disconnects %d, out of range %llu\n",
                static_cast<unsigned long long>(rep.link.received), static_cast<unsigned long long>(rep.link.lost),
                static_cast<unsigned long long>(rep.link.reordered), static_cast<unsigned long long>(rep.link.duplicates),
                static_cast<unsigned long long>(rep.link.malformed), static_cast<unsigned long long>(rep.link.crc_errors),
                rep.disconnects, static_cast<unsigned long long>(rep.out_of_range));
    std::printf("rotors at zero: %s\n", rep.zero_confirmed ? "confirmed by the sink" : "NOT CONFIRMED (check the rig)");
    if (!ok) {
      *status = Fail("record", err);
      return;
    }
    if (rep.interrupted) {
      std::printf("interrupted: resume with the same command and --resume\n");
      *status = 3;
      return;
    }
    std::printf("complete: fit with 'float-ident fit %s'\n", a->opt.summary_path.c_str());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddRecordCommand);

}  // namespace flt::cli
