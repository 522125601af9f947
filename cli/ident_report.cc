// float-ident report: the model validation report as one self-contained HTML file.
#include <cstdio>

#include "cli/commands.h"
#include "ident/io/bench_log.h"
#include "ident/io/sha256.h"
#include "ident/report/findings.h"
#include "ident/report/model_report.h"
#include "runtime/io/atomic_file.h"
#include "runtime/model/model_file.h"

namespace flt::cli {

static void AddReportCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("report", "Write an HTML validation report of a model against a bench log");
  cmd->footer(
      "The report is ONE self-contained HTML file (no network needed to view it; printable):\n"
      "  summary table (terms kept/total, R^2, CV R^2, RMSE, n from the fit and on this log, warnings),\n"
      "  measured vs predicted per component with the identity line and R^2 (the paper's Fig. R2),\n"
      "  residual histograms, residual against every input, auxiliary channel and row order,\n"
      "  kept terms with coefficients and standard errors, pruned terms, the attainable wrench\n"
      "  envelope over the fitted input box, and provenance.\n"
      "The log may be the one the model was fitted on (an in-sample check) or a new one (validation).\n"
      "--findings adds each finding of `float-ident diagnose --json` with its held-out gain and an\n"
      "evidence plot (residual against the named variable before and after the extension).\n"
      "Plots are drawn by gnuplot (Debian package gnuplot-nox). Example:\n"
      "  float-ident report data/model.json data/bench_log.csv -o report.html");
  struct Args {
    std::string model, log, out = "report.html", findings;
    report::ModelReportOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("model", a->model, "model file (JSON, from float-ident fit)")->required()->check(CLI::ExistingFile);
  cmd->add_option("log", a->log, "bench log to check the model against (canonical CSV)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "HTML file to write")->capture_default_str();
  cmd->add_option("--findings", a->findings, "findings of float-ident diagnose --json")->check(CLI::ExistingFile);
  cmd->add_option("--hover-thrust", a->opt.envelope.hover_fz_n, "thrust at which the lateral force region is shown, N")
      ->capture_default_str();
  cmd->add_option("--grid-levels", a->opt.envelope.levels,
                  "grid points per input of the envelope (levels^6 evaluations)")
      ->capture_default_str()
      ->check(CLI::Range(2, 15));
  cmd->add_option("--r2-accept", a->opt.r2_accept, "R^2 below which a component is flagged")->capture_default_str();
  cmd->add_option("--gnuplot", a->opt.gnuplot.executable, "gnuplot executable (name on PATH or a path)")
      ->capture_default_str();
  cmd->callback([a, status]() {
    std::string err, model_text, log_text;
    ModelFile model;
    if (!ReadWholeFile(a->model, &model_text, &err) || !ParseModelFile(model_text, a->model, &model, &err)) {
      *status = Fail("report", err);
      return;
    }
    CsvTable log;
    if (!ReadWholeFile(a->log, &log_text, &err) || !ParseBenchLog(log_text, a->log, &log, &err)) {
      *status = Fail("report", err);
      return;
    }
    std::vector<report::Finding> findings;
    report::FindingsExtras extras;
    if (!a->findings.empty() && !report::LoadFindings(a->findings, &findings, &err, &extras)) {
      *status = Fail("report", err);
      return;
    }
    a->opt.model_path = a->model;
    a->opt.data_path = a->log;
    a->opt.findings_path = a->findings;
    a->opt.model_sha256 = Sha256Hex(model_text);
    a->opt.data_sha256 = Sha256Hex(log_text);
    std::string html;
    report::ModelReportSummary sum;
    if (!report::BuildModelReport(model, log, a->findings.empty() ? nullptr : &findings, a->opt, &html, &sum, &err,
                                  a->findings.empty() ? nullptr : &extras) ||
        !WriteFileAtomically(a->out, html, &err)) {
      *status = Fail("report", err);
      return;
    }
    for (const auto& n : sum.notes) std::printf("note: %s\n", n.c_str());
    for (const auto& s : sum.samples.components)
      std::printf("%-14s R^2 %.4f  RMSE %.4g %s  n %zu\n", s.name.c_str(), s.r2(), s.rmse(), s.unit.c_str(), s.n());
    std::printf("wrote %s (%d figures, %.1f MB)\n", a->out.c_str(), sum.figures, html.size() / 1e6);
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddReportCommand);

}  // namespace flt::cli
