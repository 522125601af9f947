// float-ident steady / simulate-bench.
#include <cstdio>

#include "cli/commands.h"
#include "ident/io/bench_log.h"
#include "ident/io/progress.h"
#include "ident/steady.h"
#include "runtime/io/atomic_file.h"
#include "sim/bench/bench_simulator.h"
#include "sim/plant/plant_file.h"

namespace flt::cli {

static void AddSteadyCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("steady", "Extract steady-state samples from a raw bench time series");
  cmd->footer(
      "Segments the log by commanded setpoint (and by the recorder's 'step' column when present),\n"
      "drops the settling rows of each (the rows the recorder marks in its 'settling' column, else\n"
      "the first --settle seconds; an explicit --settle always wins), averages the rest per measured\n"
      "channel (with <channel>_sd and samples), and rejects segments that are too short or never\n"
      "settle. A '# rig: vertical|lateral' comment (the recorder's) keeps that rig's channels (Fz, Tz\n"
      "or Fx) and travels into the output. The output is a bench log that 'fit' reads.\n"
      "The log is read in one streaming pass (memory: the longest setpoint, not the log), plain or\n"
      "compressed (.csv.gz, .csv.zst). Progress goes to stderr: redrawn on a terminal, a line every\n"
      "few seconds on a pipe or file.");
  struct Args {
    std::string in, out = "steady.csv";
    SteadyOptions opt;
    int threads = 2;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("raw", a->in, "raw time series (canonical columns plus t in s)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "steady log to write")->capture_default_str();
  cmd->add_option("--settle", a->opt.settle_s,
                  "settling time dropped at the start of each setpoint, s (when not given and the log has a "
                  "'settling' column, its marked rows)")->capture_default_str();
  cmd->add_option("--window", a->opt.window_s, "average only the last this many seconds (0: all after settling)")->capture_default_str();
  cmd->add_option("--min-samples", a->opt.min_samples, "fewest samples a kept setpoint averages")->capture_default_str();
  cmd->add_option("--drift-sigma", a->opt.drift_sigma, "settledness limit, in standard errors")->capture_default_str();
  cmd->add_option("--threads", a->threads, "parse threads (1: parse and extract on one thread)")
      ->capture_default_str()
      ->check(CLI::Range(1, 16));
  cmd->callback([a, status, cmd]() {
    CsvTable steady;
    std::string err;
    if (cmd->count("--settle") > 0) a->opt.settle_from_log = false;
    SteadyReport rep;
    Progress progress(stderr);
    const double t0 = ProgressSeconds();
    auto show = [&](uint64_t rows, uint64_t bytes, uint64_t size) {
      if (progress.due() && ProgressSeconds() - t0 > 1.0)
        progress.Show("steady: " + ReadProgressLine(rows, bytes, size, ProgressSeconds() - t0));
    };
    const bool ok = ExtractSteadyFromFile(a->in, a->opt, a->threads, show, &steady, &rep, &err);
    progress.Finish();
    if (!ok) {
      *status = Fail("steady", err);
      return;
    }
    std::printf("%s: %llu rows, %d setpoints: %d kept, %zu dropped\n", a->in.c_str(),
                static_cast<unsigned long long>(rep.rows), rep.segments, rep.kept, rep.dropped.size());
    if (!rep.rig.empty()) std::printf("rig: %s (its channels only; the rig line is carried into the output)\n", rep.rig.c_str());
    for (const auto& d : rep.dropped) std::printf("  dropped setpoint at line %d: %s\n", d.first_line, d.reason.c_str());
    std::vector<std::string> comments = {"steady samples from " + a->in};
    comments.insert(comments.end(), steady.comments.begin(), steady.comments.end());
    if (!WriteFileAtomically(a->out, FormatCsv(steady, comments), &err)) {
      *status = Fail("steady", err);
      return;
    }
    std::printf("wrote %s\n", a->out.c_str());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddSteadyCommand);

static void AddSimulateBenchCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("simulate-bench", "Write a bench log from the documented physical truth (sim/aero)");
  cmd->footer(
      "The truth: rotor thrust quadratic in throttle with coaxial loss, surface lift peaking at 40 deg\n"
      "in the local downwash, thrust loss growing with deflection, rotor and surface yaw torque\n"
      "(see sim/aero/float_aero.h). Vertical rig rows carry Fz and Tz, lateral rig rows carry Fx\n"
      "with the upper deflection reversed in pairs. --raw writes the sensor time series instead.\n"
      "--plant FILE: the bench of that plant's vehicle (its rotor_gain and surface_gain on the\n"
      "built-in truth), so that a plant variant comes with the model its own bench identifies:\n"
      "  float-ident simulate-bench --plant data/plant-pitch-inflow.json -o bench.csv\n"
      "  float-ident fit bench.csv -o model.json");
  struct Args {
    std::string out = "bench.csv";
    BenchOptions opt;
    bool raw = false;
    std::string plant;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("-o,--output", a->out, "log to write")->capture_default_str();
  cmd->add_option("--seed", a->opt.seed, "random seed")->capture_default_str();
  cmd->add_option("--vertical", a->opt.vertical_samples, "vertical-rig setpoints")->capture_default_str();
  cmd->add_option("--lateral", a->opt.lateral_settings, "lateral-rig lower settings (7 rows each)")->capture_default_str();
  cmd->add_option("--force-noise", a->opt.force_noise_n, "steady force noise, N (1 sigma)")->capture_default_str();
  cmd->add_option("--torque-noise", a->opt.torque_noise_nm, "steady torque noise, N*m (1 sigma)")->capture_default_str();
  cmd->add_flag("--raw", a->raw, "write the raw time series (for 'steady')");
  cmd->add_option("--plant", a->plant, "plant file (float-plant JSON) whose vehicle the bench measures (default: the nominal truth)");
  cmd->add_option("--rate", a->opt.rate_hz, "raw: sample rate, Hz")->capture_default_str();
  cmd->add_option("--record", a->opt.record_s, "raw: recording time per setpoint, s")->capture_default_str();
  cmd->add_option("--unsettled-every", a->opt.unsettled_every, "raw: every k-th setpoint never settles (0: none)")->capture_default_str();
  cmd->callback([a, status]() {
    FloatAero aero;
    std::string what_plant;  // empty: the nominal truth (the header as before --plant existed)
    if (!a->plant.empty()) {
      sim::PlantFile pf;
      std::string e;
      if (!sim::LoadPlantFile(a->plant, &pf, &e)) {
        *status = Fail("simulate-bench", e);
        return;
      }
      if (pf.params.aero_model) {
        *status = Fail("simulate-bench", a->plant + ": its aerodynamics are a model file (aero.source \"model\"); a bench "
                                         "simulation measures the built-in truth only");
        return;
      }
      aero = FloatAero(sim::BuiltinAeroParams(pf.params));
      what_plant = ", plant " + a->plant;
    }
    CsvTable t = a->raw ? SimulateRawBench(aero, a->opt) : SimulateSteadyBench(aero, a->opt);
    std::string err;
    const std::string what = a->raw ? "raw" : "steady";
    if (!WriteFileAtomically(a->out, FormatCsv(t, {"FLOAT bench log, simulated (" + what + ") by float-ident simulate-bench, seed " +
                                                       std::to_string(a->opt.seed) + what_plant,
                                                   "units: eta fraction, deflections deg, F N, T N*m, t s, vbat V, temp degC"}),
                             &err)) {
      *status = Fail("simulate-bench", err);
      return;
    }
    std::printf("wrote %s (%zu rows)\n", a->out.c_str(), t.rows());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddSimulateBenchCommand);

}  // namespace flt::cli
