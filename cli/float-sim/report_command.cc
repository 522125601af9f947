// float-sim report: the flight report of a flight log as one self-contained HTML file.
#include <cstdio>

#include "cli/commands.h"
#include "cli/float-sim/sim_common.h"
#include "ident/io/sha256.h"
#include "ident/report/flight_report.h"
#include "runtime/alloc/allocator.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {

static void AddReportCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("report", "Write an HTML flight report of a flight log (float-sim run --log)");
  cmd->footer(
      "The report is ONE self-contained HTML file (no network needed to view it; printable): summary\n"
      "metrics, top view of the trajectory against the reference, position and altitude error over\n"
      "time, attitude, actuator commands against the allocator's limits, allocator solve time and\n"
      "status, sigma_hat (the L1 estimate), requested against achieved wrench, auxiliary channels.\n"
      "Actuator limits are the allocator's defaults for --model (the ranges the model was fitted on).\n"
      "Plots are drawn by gnuplot (Debian package gnuplot-nox). Example:\n"
      "  float-sim run 8-shape --controller proposed --log flight.csv\n"
      "  float-sim report flight.csv -o flight.html");
  struct Args {
    std::string log, out = "flight.html", model;
    report::FlightReportOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("log", a->log, "flight log (CSV from float-sim run --log)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "HTML file to write")->capture_default_str();
  cmd->add_option("--model", a->model, "model file whose allocator limits are drawn (default: data/model.json)");
  cmd->add_option("--gnuplot", a->opt.gnuplot.executable, "gnuplot executable (name on PATH or a path)")
      ->capture_default_str();
  cmd->callback([a, status]() {
    std::string err, text;
    CsvTable log;
    if (!ReadWholeFile(a->log, &text, &err) || !ParseCsv(text, a->log, report::FlightColumnSpec, &log, &err)) {
      *status = Fail("report", err);
      return;
    }
    a->opt.log_path = a->log;
    a->opt.log_sha256 = Sha256Hex(text);
    const std::string model_path = a->model.empty() ? DefaultDataFile("model.json") : a->model;
    ModelFile model;
    if (!model_path.empty()) {
      if (!LoadModelFile(model_path, &model, &err)) {
        *status = Fail("report", err);
        return;
      }
      const ActuatorLimits lim = DefaultLimits(model);
      for (int k = 0; k < 6; ++k) {
        a->opt.u_min[k] = lim.min[k];
        a->opt.u_max[k] = lim.max[k];
      }
      a->opt.limits_source = "allocator defaults for " + model_path;
    }
    std::string html;
    report::FlightReportSummary sum;
    if (!report::BuildFlightReport(log, a->opt, &html, &sum, &err) || !WriteFileAtomically(a->out, html, &err)) {
      *status = Fail("report", err);
      return;
    }
    for (const auto& n : sum.notes) std::printf("note: %s\n", n.c_str());
    for (const auto& [k, v] : sum.metrics) std::printf("  %-22s %10.3f\n", k.c_str(), v);
    std::printf("wrote %s (%d figures, %.1f MB)\n", a->out.c_str(), sum.figures, html.size() / 1e6);
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddReportCommand);

}  // namespace flt::cli
