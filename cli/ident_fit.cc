// float-ident fit / show.
#include <cstdio>
#include <iostream>

#include "cli/commands.h"
#include "ident/identify.h"
#include "ident/io/bench_log.h"
#include "ident/io/sha256.h"
#include "runtime/io/atomic_file.h"
#include "runtime/model/model_file.h"

namespace flt::cli {

static void AddFitCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("fit", "Fit a pruned second-order wrench model to a bench log");
  cmd->footer(
      "Components: Fz and Tz from the vertical rig (all six inputs); Fx_upper and Fx_lower from the\n"
      "lateral rig by the differential split of reversed theta1 pairs (odd in their deflection);\n"
      "a log with fewer inputs or outputs fits what it has (a single-rotor eta1/Fz log fits Fz).\n"
      "Pruning: backward elimination by |t| stopped by BIC; --no-prune keeps the full basis.\n"
      "The model file is written atomically; nothing is written when the fit fails.");
  struct Args {
    std::string log, out = "model.json";
    IdentifyOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("log", a->log, "bench log (canonical CSV, see DESIGN.md)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "model file to write")->capture_default_str();
  cmd->add_option("--degree", a->opt.fit.max_degree, "polynomial degree of the basis")->capture_default_str()->check(CLI::Range(1, 4));
  cmd->add_flag("!--no-prune", a->opt.fit.prune, "keep every basis term");
  cmd->add_flag("--robust", a->opt.fit.robust, "Huber loss against outlier rows (reported in the file)");
  cmd->add_option("--huber-k", a->opt.fit.huber_k, "Huber width in residual standard deviations")->capture_default_str();
  cmd->add_option("--cv-folds", a->opt.fit.cv_folds, "folds of the cross-validation")->capture_default_str()->check(CLI::Range(2, 50));
  cmd->add_option("--z-upper", a->opt.z_upper_m, "height of the upper unit above the centre of mass, m")->capture_default_str();
  cmd->add_option("--z-lower", a->opt.z_lower_m, "height of the lower unit (negative: below), m")->capture_default_str();
  cmd->add_option("--r2-warn", a->opt.fit.r2_warn, "warn when a component's R^2 is below this")->capture_default_str();
  cmd->callback([a, status]() {
    std::string text, err;
    if (!ReadWholeFile(a->log, &text, &err)) {
      *status = Fail("fit", err);
      return;
    }
    CsvTable log;
    if (!ParseBenchLog(text, a->log, &log, &err)) {
      *status = Fail("fit", err);
      return;
    }
    IdentifyResult res;
    if (!Identify(log, Sha256Hex(text), a->opt, &res, &err)) {
      *status = Fail("fit", err);
      return;
    }
    // Where the log came from (an importer's first comment, "imported from X by float-ident
    // import ...") and the command that made this file, so the model says how to rebuild it.
    auto shortest = [](double v) {
      std::string s;
      AppendNumber(&s, v);
      return s;
    };
    for (const auto& c : log.comments)
      if (c.rfind("imported from ", 0) == 0) {
        res.model.provenance["data_origin"] = c;
        break;
      }
    res.model.provenance["command"] = "float-ident fit " + a->log + " -o " + a->out +
                                      (a->opt.fit.max_degree != IdentifyOptions{}.fit.max_degree
                                           ? " --degree " + std::to_string(a->opt.fit.max_degree)
                                           : "") +
                                      (a->opt.fit.prune ? "" : " --no-prune") + (a->opt.fit.robust ? " --robust" : "") +
                                      (a->opt.z_upper_m != IdentifyOptions{}.z_upper_m ||
                                               a->opt.z_lower_m != IdentifyOptions{}.z_lower_m
                                           ? " --z-upper " + shortest(a->opt.z_upper_m) + " --z-lower " +
                                                 shortest(a->opt.z_lower_m)
                                           : "");
    std::printf("%s: %zu rows", a->log.c_str(), log.rows());
    if (!log.dropped_text_columns.empty()) {
      std::printf(" (text columns ignored:");
      for (const auto& c : log.dropped_text_columns) std::printf(" %s", c.c_str());
      std::printf(")");
    }
    std::printf("\n");
    for (const auto& n : res.notes) std::printf("note: %s\n", n.c_str());
    for (const auto& [name, fit] : res.fits) {
      if (fit.pruned.empty()) continue;
      std::printf("pruned %s (R^2 %.5f -> %.5f):", name.c_str(), fit.r2_full, fit.info.r2);
      for (const auto& p : fit.pruned) std::printf(" %s", p.monomial.c_str());
      std::printf("\n");
    }
    std::printf("\n%s", FormatFitTable(res.model).c_str());
    if (!SaveModelFile(a->out, res.model, &err)) {
      *status = Fail("fit", err);
      return;
    }
    std::printf("\nwrote %s\n", a->out.c_str());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddFitCommand);

static void AddShowCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("show", "Print a model file: components, terms, quality, provenance");
  auto path = std::make_shared<std::string>();
  cmd->add_option("model", *path, "model file (JSON)")->required()->check(CLI::ExistingFile);
  cmd->callback([path, status]() {
    ModelFile m;
    std::string err;
    if (!LoadModelFile(*path, &m, &err)) {
      *status = Fail("show", err);
      return;
    }
    std::printf("%s\n", path->c_str());
    std::printf("geometry: z_upper %.4g m, z_lower %.4g m\n", m.z_upper_m, m.z_lower_m);
    std::printf("inputs:");
    for (const auto& v : m.inputs) std::printf(" %s [%s, seen %.4g..%.4g]", v.name.c_str(), v.unit.c_str(), v.seen_min, v.seen_max);
    std::printf("\n");
    if (!m.auxiliary.empty()) {
      std::printf("auxiliary:");
      for (const auto& v : m.auxiliary) std::printf(" %s [%s]", v.name.c_str(), v.unit.c_str());
      std::printf("\n");
    }
    std::printf("\n%s\n", FormatFitTable(m).c_str());
    const auto names = m.variable_names();
    for (const auto& [name, c] : m.components) {
      std::printf("%s [%s]%s\n", name.c_str(), c.unit.c_str(), c.odd_in.empty() ? "" : (", odd in " + c.odd_in).c_str());
      for (const auto& t : c.terms)
        std::printf("  %+14.6g  %-20s  (se %.3g)\n", t.coef, FormatMonomial(t.monomial, names).c_str(), t.se);
      if (!c.pruned.empty()) {
        std::printf("  pruned:");
        for (const auto& p : c.pruned) std::printf(" %s", p.c_str());
        std::printf("\n");
      }
    }
    std::printf("\nprovenance: %s\n", m.provenance.dump().c_str());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddShowCommand);

}  // namespace flt::cli
