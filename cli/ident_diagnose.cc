// float-ident diagnose: where and how a model is wrong on a log, the cause by name, the
// extension, and the gain on held-out data.
#include <cstdio>

#include "cli/commands.h"
#include "ident/diagnose/bench_adapter.h"
#include "ident/io/bench_log.h"
#include "ident/io/sha256.h"
#include "runtime/io/atomic_file.h"
#include "runtime/model/model_file.h"

namespace flt::cli {

static void AddDiagnoseCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("diagnose", "Find what a model gets wrong on a log, name the cause, extend the model");
  cmd->footer(
      "For every component the log measures (Fx_upper/Fx_lower through the differential split):\n"
      "  1. residual analysis: bias, RMSE, mean residual binned by every input and channel and along\n"
      "     the row order, lag-1 autocorrelation (whiteness), noise floor from repeated setpoints;\n"
      "  2. a dictionary of named hypotheses: higher-order input terms (stall), rotor-surface couplings,\n"
      "     every auxiliary column as an offset, a gain on the predicted force (battery sag) or an\n"
      "     interaction with an input, time (drift, warm-up), the command history (hysteresis);\n"
      "  3. greedy selection: nested F-tests with a Bonferroni correction over the dictionary, a minimum\n"
      "     effect size and a gain on held-out folds (runs of rows as long as the residual stays\n"
      "     correlated, dealt to the folds in turn: one row for a table of steady averages, so a fold\n"
      "     is not one range of a sweep's command); re-test after each acceptance.\n"
      "     Causes that fit about equally well are reported as ambiguous, with the experiment that\n"
      "     would separate them.\n"
      "Any numeric column of the log other than the inputs and the measured forces is a candidate.\n"
      "Channel roles (DESIGN.md): a condition (supply voltage, temperature, time) can be a cause and a model\n"
      "input; a response (current, power, rotor speed, efficiency) never is: when one explains the residual\n"
      "it is reported as the mechanism of a condition's finding. Roles come from the log's header comment\n"
      "'# roles: vbat=condition, current_a=response' (float-ident import writes it) and --role; an\n"
      "undeclared channel is a condition unless the commands and the measured response predict it far\n"
      "better than time order (the test and its outcome per channel are in the JSON's components.*.roles).\n"
      "A supply that scales the throttle (eta -> eta*vbat/v_ref in the model's own polynomial) is tested\n"
      "next to an offset and a gain; every form's held-out RMSE is reported. In flight the runtime reads\n"
      "only vbat, h_upper, h_lower: '# runtime: voltage_v=vbat' or --runtime-name says a column is one.\n"
      "Outputs: --json (findings, DESIGN.md contract) and -o (the extended model: a normal model file\n"
      "whose terms may use auxiliary variables; the runtime then needs their values). Both are\n"
      "written atomically, and nothing is written when the pair does not match.\n"
      "Example:  float-ident diagnose model.json bench.csv --json findings.json -o model.extended.json");
  struct Args {
    std::string model, log, json_out, model_out;
    std::vector<std::string> roles, runtime_names;
    diagnose::BenchOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("model", a->model, "model file (JSON) to diagnose")->required()->check(CLI::ExistingFile);
  cmd->add_option("log", a->log, "bench log (canonical CSV) the model is checked against")->required()->check(CLI::ExistingFile);
  cmd->add_option("--json", a->json_out, "write the findings here (JSON)");
  cmd->add_option("-o,--output", a->model_out, "write the extended model here (only components with findings change)");
  cmd->add_option("--alpha", a->opt.engine.alpha, "bound on the chance of any false finding in the log")->capture_default_str()->check(CLI::Range(1e-9, 0.5));
  cmd->add_option("--folds", a->opt.engine.folds, "held-out folds (runs of the residual's correlation length, dealt in turn)")->capture_default_str()->check(CLI::Range(2, 20));
  cmd->add_option("--min-effect", a->opt.engine.min_effect, "minimum effect RMS as a share of the noise")->capture_default_str();
  cmd->add_option("--max-findings", a->opt.engine.max_findings, "per component")->capture_default_str()->check(CLI::Range(0, 10));
  cmd->add_option("--time-column", a->opt.time_column, "time channel (s) for drift hypotheses")->capture_default_str();
  cmd->add_option("--component", a->opt.only, "diagnose only these components");
  cmd->add_option("--role", a->roles, "NAME=condition|response: a channel's role (repeatable; overrides the log)");
  cmd->add_option("--runtime-name", a->runtime_names, "COL=NAME: the column is the runtime channel NAME, e.g. voltage_v=vbat");
  cmd->add_flag("!--no-composed-fx", a->opt.composed_fx, "do not diagnose the raw Fx rows against Fx_upper + Fx_lower");
  cmd->callback([a, status]() {
    std::string err, text;
    ModelFile model;
    if (!LoadModelFile(a->model, &model, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    if (!ReadWholeFile(a->log, &text, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    CsvTable log;
    if (!ParseBenchLog(text, a->log, &log, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    // The log's roles (errors with file:line:column), then the command line's over them.
    diagnose::ChannelRoles from_log;
    if (!diagnose::ParseRoleComments(text, a->log, &from_log, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    for (const auto& r : a->roles)
      if (!diagnose::ParseRoleOption(r, &a->opt.roles, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
    for (const auto& r : a->runtime_names)
      if (!diagnose::ParseRuntimeNameOption(r, &a->opt.roles, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
    diagnose::MergeRoles(a->opt.roles, &from_log);
    a->opt.roles = from_log;
    diagnose::BenchDiagnosis d;
    if (!diagnose::DiagnoseBench(model, log, a->opt, &d, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    std::vector<std::string> notes;
    ModelFile extended;
    if (!a->model_out.empty() && !diagnose::ExtendModel(model, d, Sha256Hex(text), &extended, &notes, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    d.notes.insert(d.notes.end(), notes.begin(), notes.end());
    std::printf("%s on %s\n%s", a->model.c_str(), a->log.c_str(), diagnose::FormatDiagnosis(d).c_str());
    if (!a->json_out.empty()) {
      auto j = diagnose::FindingsJson(d, a->opt);
      j["model"] = a->model;
      j["data"] = a->log;
      if (!WriteFileAtomically(a->json_out, j.dump(2) + "\n", &err)) {
        *status = Fail("diagnose", err);
        return;
      }
      std::printf("wrote %s\n", a->json_out.c_str());
    }
    if (!a->model_out.empty()) {
      if (!SaveModelFile(a->model_out, extended, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
      std::printf("wrote %s\n", a->model_out.c_str());
    }
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddDiagnoseCommand);

}  // namespace flt::cli
