// float-ident bench-to-flight: does the stand's thrust map predict the thrust imported flights need?
#include <cstdio>

#include "cli/commands.h"
#include "ident/flightlog/bench_to_flight.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {

static void AddBenchToFlightCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("bench-to-flight", "Check a rotor's thrust map from the stand against the thrust flights need");
  cmd->footer(
      "For each flight log (import-flight's contract: u_* rotor commands, imu_az, vbat): the rows in the\n"
      "air (every rotor above --min-command and, where the log has z, 0.1 m above the start), the thrust\n"
      "needed T = mass * imu_az (the IMU's specific force along body z) against the map's prediction\n"
      "P = sum over rotors of Fz(u_i[, vbat]) (the model's Fz is ONE rotor's thrust). The ratio is the\n"
      "slope of T on P, with a Newey-West standard error (the residual is autocorrelated); 1 = the map\n"
      "is right in flight. The battery: over the hover rows, the slope of ln(command) on ln(vbat):\n"
      "-1 if the logged command is the motors' duty cycle (a brushed motor holds duty * vbat at one\n"
      "thrust), 0 if the firmware scales its output with the battery after the logged command.\n"
      "Example:\n"
      "  float-ident bench-to-flight --model data/crazyflie/model.json --mass-kg 0.027 flight*.csv --json b2f.json");
  struct Args {
    std::string model, json;
    std::vector<std::string> logs;
    flightlog::BenchToFlightOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("logs", a->logs, "flight logs (import-flight's output)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--model", a->model, "model file with Fz = one rotor's thrust map")->required()->check(CLI::ExistingFile);
  cmd->add_option("--mass-kg", a->opt.mass_kg, "take-off mass, kg")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--min-command", a->opt.min_command, "a rotor below this command is not flying")->capture_default_str();
  cmd->add_option("--rotor", a->opt.rotors, "command column of one rotor (repeatable; default: every u_* column)");
  cmd->add_option("--json", a->json, "write the result here (JSON)");
  cmd->callback([a, status]() {
    const std::string c = "bench-to-flight";
    std::string err;
    ModelFile model;
    if (!LoadModelFile(a->model, &model, &err)) {
      *status = Fail(c, err);
      return;
    }
    std::vector<CsvTable> logs;
    for (const auto& path : a->logs) {
      CsvTable t;
      ColumnSpec any;
      if (!ReadCsvFile(path, [&](std::string_view) { return any; }, &t, &err)) {
        *status = Fail(c, err);
        return;
      }
      t.source = path;
      logs.push_back(std::move(t));
    }
    flightlog::BenchToFlight r;
    if (!flightlog::CheckBenchToFlight(model, logs, a->opt, &r, &err)) {
      *status = Fail(c, err);
      return;
    }
    std::printf("%s", flightlog::BenchToFlightTable(r).c_str());
    if (!a->json.empty() && !WriteFileAtomically(a->json, flightlog::BenchToFlightJson(r, a->model, a->opt), &err)) {
      *status = Fail(c, err);
      return;
    }
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddBenchToFlightCommand);

}  // namespace flt::cli
