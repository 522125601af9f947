// float-ident diagnose: where and how a model is wrong on a log, the cause by name, the
// extension, and the gain on held-out data.
#include <cstdio>

#include "cli/commands.h"
#include "ident/diagnose/bench_adapter.h"
#include "ident/diagnose/bench_experiment.h"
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
      "Several LOGs of one rig are diagnosed jointly: one cause must explain all of them; each log is split\n"
      "alone, the command history (direction of approach, previous setpoint) starts again at each log's first\n"
      "row, and every log gives rows to every held-out fold. Where the logs together reach a surface from both\n"
      "sides, a 'joint verdict' names backlash or a change of shape (JSON: \"resolutions\").\n"
      "--experiment plan.csv: when backlash and a stall-like term in a surface cannot be told apart (a plan that\n"
      "reaches every +d from below), writes the sweep plan that separates them, in float-ident plan's format:\n"
      "the log's lateral settings, every setpoint reached from below and from above in seeded random order,\n"
      "as many settings as make the two alternatives' predictions on it at least the target apart (printed,\n"
      "and in the JSON's \"experiment_design\" with the separation on the diagnosed log). Record it on the same\n"
      "rig (float-ident record --plan plan.csv ...) and diagnose both logs together.\n"
      "Example:  float-ident diagnose model.json bench.csv --json findings.json -o model.extended.json\n"
      "          float-ident diagnose model.json bench.csv --experiment plan.csv\n"
      "          float-ident diagnose model.json bench.csv plan-run.csv.summary.csv --json joint.json");
  struct Args {
    std::string model, json_out, model_out, experiment_out;
    std::vector<std::string> logs;
    diagnose::BenchExperimentOptions exp;
    std::vector<std::string> roles, runtime_names;
    diagnose::BenchOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("model", a->model, "model file (JSON) to diagnose")->required()->check(CLI::ExistingFile);
  cmd->add_option("log", a->logs, "bench log(s) (canonical CSV) the model is checked against; several: one rig, diagnosed jointly")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--experiment", a->experiment_out, "write the sweep plan that separates an ambiguous finding's alternatives (plan CSV)");
  cmd->add_option("--experiment-seed", a->exp.seed, "seed of the experiment's random order")->capture_default_str();
  cmd->add_option("--experiment-target", a->exp.target_se, "separation to design for, in standard errors (0: from alpha and a power of 0.95, at least 3)")
      ->capture_default_str();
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
    std::string err;
    ModelFile model;
    if (!LoadModelFile(a->model, &model, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    std::vector<CsvTable> logs;
    std::string texts;  // every log's bytes, in order: the data the extension was made from
    diagnose::ChannelRoles from_log;
    for (const auto& path : a->logs) {
      std::string text;
      if (!ReadWholeFile(path, &text, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
      CsvTable log;
      if (!ParseBenchLog(text, path, &log, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
      // The log's roles (errors with file:line:column), then the command line's over them.
      if (!diagnose::ParseRoleComments(text, path, &from_log, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
      texts += text;
      logs.push_back(std::move(log));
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
    if (!diagnose::DiagnoseBench(model, logs, a->opt, &d, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    std::vector<std::string> notes;
    ModelFile extended;
    if (!a->model_out.empty() && !diagnose::ExtendModel(model, d, Sha256Hex(texts), &extended, &notes, &err)) {
      *status = Fail("diagnose", err);
      return;
    }
    d.notes.insert(d.notes.end(), notes.begin(), notes.end());
    std::string names;
    for (const auto& l : a->logs) names += (names.empty() ? "" : " + ") + l;
    std::printf("%s on %s\n%s", a->model.c_str(), names.c_str(), diagnose::FormatDiagnosis(d).c_str());
    diagnose::BenchExperiment exp;
    const bool want_exp = !a->experiment_out.empty();
    if (want_exp) {
      a->exp.alpha = a->opt.engine.alpha;
      if (!diagnose::DesignBenchExperiment(model, logs, d, a->exp, &exp, &err)) {
        *status = Fail("diagnose", err);
        return;
      }
      std::printf("%s", diagnose::FormatBenchExperiment(exp).c_str());
      if (exp.designed) {
        if (!WriteFileAtomically(a->experiment_out, diagnose::BenchExperimentCsv(exp), &err)) {
          *status = Fail("diagnose", err);
          return;
        }
        std::printf("wrote %s\n", a->experiment_out.c_str());
      } else {
        std::printf("no plan written (%s)\n", a->experiment_out.c_str());
      }
    }
    if (!a->json_out.empty()) {
      auto j = diagnose::FindingsJson(d, a->opt);
      j["model"] = a->model;
      if (a->logs.size() == 1) j["data"] = a->logs[0];
      else j["data"] = a->logs;
      if (want_exp) j["experiment_design"] = diagnose::BenchExperimentJson(exp, exp.designed ? a->experiment_out : "");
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
