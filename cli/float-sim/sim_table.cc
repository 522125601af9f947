// float-sim table: every scenario x every controller, our metrics next to the paper's (Tables
// I and II and the numbers of Section VII), then the paper's qualitative claims checked.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/float-sim/sim_common.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {
namespace {

struct TableArgs {
  FlightSetupArgs setup;
  std::string json;
  std::vector<std::string> scenarios;
};

std::string Cell(double v) {
  char b[32];
  if (!std::isfinite(v)) return "--";
  if (std::abs(v) >= 100) std::snprintf(b, sizeof b, "%.1f", v);
  else if (std::abs(v) >= 10) std::snprintf(b, sizeof b, "%.2f", v);
  else std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

struct Check {
  std::string claim;
  bool holds;
  std::string detail;
};

int Table(const TableArgs& a) {
  const std::string cmd = "table";
  FlightSetup su;
  std::string error;
  if (!LoadFlightSetup(a.setup, &su, &error)) return Fail(cmd, error);
  const ModelFile& model = su.model;
  std::vector<std::string> names = a.scenarios.empty() ? sim::ScenarioNames() : a.scenarios;
  nlohmann::ordered_json all = nlohmann::ordered_json::array();
  std::map<std::string, std::map<std::string, sim::FlightResult>> res;
  std::printf("float-sim table: model %s, vehicle %s, seed %llu%s\n", su.model_path.c_str(),
              su.params_path.c_str(), static_cast<unsigned long long>(a.setup.seed),
              a.setup.short_run ? ", short variants" : "");
  std::printf("each cell: simulation / paper (-- where the paper reports none)\n");
  if (!model.extra.contains("linear_baseline"))
    std::printf("note: the model has no \"linear_baseline\", so lca and l1-lca fly the stand-in linear "
                "mixer (the identified model linearised at hover), not the paper's baseline; refit with "
                "float-ident fit to get it\n");
  for (const auto& name : names) {
    sim::Scenario sc;
    if (!sim::MakeScenario(name, su.scenario, &sc, &error)) return Fail(cmd, error);
    if (a.scenarios.empty() && sc.paper.empty()) continue;  // not one of the paper's experiments
    std::printf("\n%s: %s\n", sc.name.c_str(), sc.summary.c_str());
    std::printf("  %-9s %-8s %-8s", "controller", "status", "(paper)");
    for (const auto& m : sc.table_metrics) std::printf(" %22s", m.c_str());
    std::printf("\n");
    for (const char* cname : kControllerNames) {
      ControllerKind kind;
      ParseControllerKind(cname, &kind, &error);
      sim::FlightResult r;
      if (!sim::RunFlight(sc, kind, su.params, model, su.flight, &r, &error)) return Fail(cmd, name + ": " + error);
      const auto pit = sc.paper.find(cname);
      const std::string pstatus = pit == sc.paper.end() ? "--" : pit->second.status;
      std::printf("  %-10s %-8s %-8s", cname, r.success ? "success" : "FAILURE", pstatus.c_str());
      for (const auto& m : sc.table_metrics) {
        const double ours = r.metrics.count(m) ? r.metrics.at(m) : NAN;
        double theirs = NAN;
        if (pit != sc.paper.end() && pit->second.metrics.count(m)) theirs = pit->second.metrics.at(m);
        const std::string cell = Cell(ours) + " / " + Cell(theirs);
        std::printf(" %22s", cell.c_str());
      }
      std::printf("\n");
      nlohmann::ordered_json j = nlohmann::ordered_json::parse(sim::FlightResultJson(r, sc));
      all.push_back(j);
      res[name][cname] = std::move(r);
    }
    if (!sc.note.empty()) std::printf("  note: %s\n", sc.note.c_str());
  }

  // The paper's qualitative results, checked on this run.
  std::vector<Check> checks;
  auto m = [&](const std::string& s, const std::string& c, const std::string& k) {
    const auto& r = res[s][c];
    return r.metrics.count(k) ? r.metrics.at(k) : NAN;
  };
  auto have = [&](const std::string& s) { return res.count(s) > 0; };
  if (have("8-shape")) {
    const double p = m("8-shape", "proposed", "pos_rmse_mm");
    bool lowest = true;
    for (const char* c : {"lca", "l1-lca", "nlca"}) lowest = lowest && p < m("8-shape", c, "pos_rmse_mm");
    checks.push_back({"8-shape: proposed has the lowest position RMSE", lowest, Cell(p) + " mm"});
  }
  if (have("pitch-transition")) {
    const double l = m("pitch-transition", "lca", "max_abs_ez_mm"), n = m("pitch-transition", "nlca", "max_abs_ez_mm");
    const bool lf = !res["pitch-transition"]["lca"].success;
    checks.push_back({"pitch-transition: NLCA cuts the altitude deviation of LCA", lf || n < l,
                      "max|e_z| " + Cell(l) + (lf ? " (LCA failed)" : "") + " -> " + Cell(n) + " mm"});
  }
  if (have("table-overflight")) {
    const double e0 = m("table-overflight", "nlca", "max_abs_ez_table_mm"), e1 = m("table-overflight", "proposed", "max_abs_ez_table_mm");
    const double s0 = m("table-overflight", "nlca", "steady_ez_mm"), s1 = m("table-overflight", "proposed", "steady_ez_mm");
    checks.push_back({"table-overflight: L1 cuts the ground-effect error", e1 < e0 && std::abs(s1) < std::abs(s0),
                      "max " + Cell(e0) + " -> " + Cell(e1) + " mm, steady " + Cell(s0) + " -> " + Cell(s1) + " mm"});
    const double r0 = m("table-overflight", "nlca", "recovery_s"), r1 = m("table-overflight", "proposed", "recovery_s");
    checks.push_back({"table-overflight: L1 shortens the recovery time", r1 < r0, Cell(r0) + " -> " + Cell(r1) + " s"});
  }
  if (have("payload-200g")) {
    auto& p = res["payload-200g"];
    const bool ok = !p["lca"].success && !p["nlca"].success && p["l1-lca"].success && p["proposed"].success;
    checks.push_back({"payload-200g: LCA and NLCA fail, L1-LCA and proposed hold", ok,
                      std::string("lca ") + (p["lca"].success ? "success" : "failure") + ", nlca " +
                          (p["nlca"].success ? "success" : "failure") + ", l1-lca " +
                          (p["l1-lca"].success ? "success" : "failure") + ", proposed " +
                          (p["proposed"].success ? "success" : "failure")});
  }
  if (have("long-hover")) {
    const double n = m("long-hover", "nlca", "mean_ez_mm"), p = m("long-hover", "proposed", "mean_ez_mm");
    checks.push_back({"long-hover: L1 removes the mean altitude error", std::abs(p) < 0.2 * std::abs(n),
                      Cell(n) + " -> " + Cell(p) + " mm"});
  }
  if (have("tether")) {
    const double f = m("tether", "proposed", "max_tether_level_N");
    checks.push_back({"tether: over 5 N with roll and pitch under 2.5 deg (proposed)", f > 5.0, Cell(f) + " N"});
  }
  std::printf("\nthe paper's qualitative results in this simulation:\n");
  for (const auto& c : checks)
    std::printf("  [%s] %s: %s\n", c.holds ? "holds" : "DIFFERS", c.claim.c_str(), c.detail.c_str());
  if (!a.json.empty()) {
    nlohmann::ordered_json doc;
    doc["runs"] = all;
    nlohmann::ordered_json cj = nlohmann::ordered_json::array();
    for (const auto& c : checks) cj.push_back({{"claim", c.claim}, {"holds", c.holds}, {"detail", c.detail}});
    doc["checks"] = cj;
    if (!WriteFileAtomically(a.json, doc.dump(2) + "\n", &error)) return Fail(cmd, error);
  }
  return 0;
}

void AddTable(CLI::App& app, int* status) {
  auto a = std::make_shared<TableArgs>();
  CLI::App* c = app.add_subcommand(
      "table",
      "Fly every scenario with every controller; print the paper's metrics next to the paper's\n"
      "numbers (Tables I and II, Section VII) and check the paper's qualitative claims.\n"
      "  float-sim table --model data/model.json\n"
      "  float-sim table --scenario 8-shape --scenario payload-200g --json table.json");
  AddFlightSetupOptions(c, &a->setup);
  c->add_option("--scenario,-s", a->scenarios, "only these scenarios (repeatable)");
  c->add_option("--json", a->json, "write every run and the checks as JSON");
  c->callback([a, status] { *status = Table(*a); });
}
FLT_REGISTER_COMMAND(AddTable);

}  // namespace
}  // namespace flt::cli
