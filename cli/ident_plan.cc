// float-ident plan: sweep plans for the static force bench.
#include <cstdio>

#include "cli/commands.h"
#include "ident/bench/plan.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {

static void AddPlanCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("plan", "Design a bench sweep: setpoints in measurement order (CSV)");
  cmd->footer(
      "Envelope (paper defaults): throttle 0.40..0.60 on both rotors, |deflection| <= 45 deg.\n"
      "vertical: full grid over the six inputs (--eta-levels x --deflection-levels, signed deflections),\n"
      "  randomised; measures Fz and Tz.\n"
      "lateral:  settings (eta1, eta2, theta2 in 0..max) with one theta1 = 0 row and, per |theta1| level,\n"
      "  the reversed pair +d/-d back to back, for the differential split; measures Fx.\n"
      "Centre points (envelope centre; lateral: a centre pair) at the start, the end and every\n"
      "--centre-every setpoints: drift, hysteresis and the noise floor become visible.\n"
      "--budget N --design d-optimal picks N grid rows that maximise det(X^T X) for the pruned\n"
      "second-order basis (lateral: the Fx_upper and Fx_lower bases of the split); a-optimal\n"
      "minimises the mean coefficient variance trace((X^T X)^-1) instead (D favours the corners).\n"
      "Both print the expected coefficient variance var(c)/sigma^2 against the full grid and a\n"
      "random subset of the same size; 'grid rows' is how many rows the full grid's proportions\n"
      "need for the same mean variance. --budget without --design uses a-optimal.\n"
      "Example: float-ident plan --rig vertical --budget 120 --design d-optimal -o plan.csv");
  struct Args {
    std::string out = "plan.csv", rig = "vertical", design = "full";
    PlanOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--rig", a->rig, "vertical (Fz, Tz) or lateral (Fx, reversed theta1 pairs)")
      ->check(CLI::IsMember({"vertical", "lateral"}))
      ->capture_default_str();
  cmd->add_option("-o,--output", a->out, "plan to write (CSV)")->capture_default_str();
  cmd->add_option("--eta-min", a->opt.eta_min, "lowest throttle, fraction")->capture_default_str();
  cmd->add_option("--eta-max", a->opt.eta_max, "highest throttle, fraction")->capture_default_str();
  cmd->add_option("--deflection-max", a->opt.deflection_max_deg, "largest |deflection|, deg")->capture_default_str();
  cmd->add_option("--eta-levels", a->opt.eta_levels, "grid levels per throttle")->capture_default_str()->check(CLI::Range(1, 21));
  cmd->add_option("--deflection-levels", a->opt.deflection_levels, "vertical: levels per signed deflection")
      ->capture_default_str()
      ->check(CLI::Range(1, 11));
  cmd->add_option("--theta2-levels", a->opt.lateral_theta2_levels, "lateral: lower-deflection levels in -max..max (symmetric, both signs)")
      ->capture_default_str()
      ->check(CLI::Range(1, 21));
  cmd->add_option("--theta1-levels", a->opt.lateral_theta1_levels, "lateral: |theta1| levels in (0, max]")
      ->capture_default_str()
      ->check(CLI::Range(1, 21));
  cmd->add_option("--centre-every", a->opt.centre_every, "setpoints between centre points (0: none)")->capture_default_str();
  cmd->add_option("--design", a->design, "full, d-optimal, a-optimal or random (with --budget)")
      ->check(CLI::IsMember({"full", "d-optimal", "a-optimal", "random"}))
      ->capture_default_str();
  cmd->add_option("--budget", a->opt.budget, "rows of a budget design (centre points not counted)");
  cmd->add_option("--seed", a->opt.seed, "random seed (order, signs)")->capture_default_str();
  cmd->callback([a, status]() {
    a->opt.rig = a->rig == "lateral" ? Rig::kLateral : Rig::kVertical;
    a->opt.design = a->design == "full"        ? DesignKind::kFull
                    : a->design == "random"    ? DesignKind::kRandom
                    : a->design == "a-optimal" ? DesignKind::kAOptimal
                                               : DesignKind::kDOptimal;
    // --budget alone: A-optimal, the design with the smallest mean coefficient variance.
    if (a->opt.budget > 0 && a->opt.design == DesignKind::kFull) a->opt.design = DesignKind::kAOptimal;
    Plan plan;
    std::string err;
    if (!MakePlan(a->opt, &plan, &err)) {
      *status = Fail("plan", err);
      return;
    }
    int centre = 0, pairs = 0;
    for (const auto& p : plan.points) {
      centre += p.centre;
      pairs = std::max(pairs, p.pair + 1);
    }
    std::printf("%s rig: %zu setpoints (%d centre points", RigName(plan.rig), plan.points.size(), centre);
    if (plan.rig == Rig::kLateral) std::printf(", %d reversed pairs", pairs);
    std::printf(")\n");
    for (const auto& l : FormatVarianceReport(plan)) std::printf("%s\n", l.c_str());
    for (const auto& n : plan.notes) std::printf("note: %s\n", n.c_str());
    if (!WriteFileAtomically(a->out, FormatPlanCsv(plan, a->opt), &err)) {
      *status = Fail("plan", err);
      return;
    }
    std::printf("wrote %s\n", a->out.c_str());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddPlanCommand);

}  // namespace flt::cli
