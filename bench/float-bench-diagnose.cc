// float-bench-diagnose: detection rate against effect size for every hidden-effect kind, and
// false discoveries in logs that hide nothing, for `float-ident diagnose` and, in the same
// run, for a baseline without its guards (forward stepwise OLS at p < 0.05 per test: no
// correction for the number of hypotheses, no input control, no held-out or effect-size
// requirement), which is what a plain stepwise regression does.
//   float-bench-diagnose [--seeds N]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <set>

#include "ident/diagnose/bench_adapter.h"
#include "ident/identify.h"
#include "runtime/model/model_file.h"
#include "runtime/model/wrench_model.h"
#include "sim/bench/effects.h"

using namespace flt;

namespace {

struct Expect {
  std::string component;
  std::set<std::string> families, vars;
};

Expect ExpectFor(HiddenEffect e) {
  switch (e) {
    case HiddenEffect::kBatterySag: return {"Fz", {"aux_gain", "aux_interaction", "aux_offset", "supply_scaling"}, {"vbat"}};
    case HiddenEffect::kSupplyLimited:
      return {"Fz", {"supply_scaling", "aux_gain", "aux_interaction", "aux_offset"}, {"vbat"}};
    case HiddenEffect::kBacklashTheta1: return {"Fx", {"order"}, {"theta1"}};
    case HiddenEffect::kBacklashTheta2: return {"Fx", {"order"}, {"theta2"}};
    case HiddenEffect::kStall: return {"Fx_upper", {"higher_order"}, {"theta1"}};
    case HiddenEffect::kCoupling: return {"Fz", {"coupling"}, {"eta1", "delta1"}};
    case HiddenEffect::kTempDrift: return {"Fz", {"aux_offset", "aux_gain", "aux_interaction"}, {"temp"}};
    case HiddenEffect::kTimeDrift: return {"Fz", {"drift"}, {"t"}};
    case HiddenEffect::kHysteresis: return {"Fz", {"order"}, {"eta1"}};
    default: return {};
  }
}

bool Channel(diagnose::Family f) {
  return f != diagnose::Family::kHigherOrder && f != diagnose::Family::kCoupling;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Detection and false-discovery rates of float-ident diagnose against a stepwise baseline"};
  int seeds = 50;
  std::string truth_path = "data/model.json";
  app.add_option("--seeds", seeds, "logs per cell")->capture_default_str();
  app.add_option("--truth", truth_path, "model file used as the polynomial truth")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  ModelFile truth_file;
  std::string err;
  if (!LoadModelFile(truth_path, &truth_file, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  WrenchModel truth;
  if (!truth.Configure(truth_file, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  diagnose::BenchOptions ours;
  diagnose::BenchOptions naive;
  naive.engine.alpha = 0.05;
  naive.engine.bonferroni = false;
  naive.engine.control_degree = 0;
  naive.engine.min_effect = 0;
  naive.engine.min_heldout_gain = -1e9;

  auto run = [&](const CsvTable& log, diagnose::BenchOptions opt, const std::vector<std::string>& only,
                 diagnose::BenchDiagnosis* d) {
    IdentifyResult fit;
    std::string e;
    if (!Identify(log, "bench", IdentifyOptions{}, &fit, &e)) return false;
    opt.only = only;
    return diagnose::DiagnoseBench(fit.model, log, opt, d, &e);
  };

  std::printf("named cleanly = a finding on the component with the right cause, and no other finding there\n");
  std::printf("%-12s %6s | %-22s | %-22s\n", "effect", "size", "diagnose: found/clean", "stepwise: found/clean");
  for (auto e : {HiddenEffect::kBatterySag, HiddenEffect::kStall, HiddenEffect::kCoupling, HiddenEffect::kTempDrift,
                 HiddenEffect::kTimeDrift, HiddenEffect::kHysteresis, HiddenEffect::kSupplyLimited,
                 HiddenEffect::kBacklashTheta1, HiddenEffect::kBacklashTheta2}) {
    const Expect x = ExpectFor(e);
    for (double size : {0.25, 0.5, 1.0, 2.0}) {
      int found[2] = {0, 0}, clean[2] = {0, 0};
      for (int s = 1; s <= seeds; ++s) {
        EffectLogOptions o;
        o.effect = e;
        o.size = size;
        o.seed = 50000 + s;
        const CsvTable log = SimulateEffectBench(ModelTruth(truth), o, nullptr);
        for (int k = 0; k < 2; ++k) {
          diagnose::BenchDiagnosis d;
          if (!run(log, k == 0 ? ours : naive, {x.component}, &d)) continue;
          for (const auto& c : d.components) {
            bool hit = false;
            for (const auto& f : c.findings) {
              std::set<std::string> v(f.variables.begin(), f.variables.end());
              bool ok = x.families.count(diagnose::FamilyName(f.hypothesis.family)) && !f.ambiguous;
              for (const auto& need : x.vars) ok &= v.count(need) > 0;
              hit |= ok;
            }
            found[k] += hit;
            clean[k] += hit && c.findings.size() == 1;
          }
        }
      }
      std::printf("%-12s %6.2f | %9.0f%% / %5.0f%%   | %9.0f%% / %5.0f%%\n", HiddenEffectName(e), size, 100.0 * found[0] / seeds,
                  100.0 * clean[0] / seeds, 100.0 * found[1] / seeds, 100.0 * clean[1] / seeds);
    }
  }
  // Null twins of issue 11: the supply-limited stand's channels (responses logged, thrust not
  // following the voltage) and the both-sides lateral plan, nothing hidden; and whether any
  // finding names a response (current_a, power_w, speed_rpm, efficiency_gf_w) as a cause.
  for (int twin = 0; twin < 2; ++twin) {
    int any[2] = {0, 0}, response[2] = {0, 0};
    for (int s = 1; s <= seeds; ++s) {
      EffectLogOptions o;
      o.seed = 70000 + s;
      o.supply_stand = twin == 0;
      o.approach_both = twin == 1;
      const CsvTable log = SimulateEffectBench(ModelTruth(truth), o, nullptr);
      for (int k = 0; k < 2; ++k) {
        diagnose::BenchDiagnosis d;
        if (!run(log, k == 0 ? ours : naive, {}, &d)) continue;
        bool a = false, r = false;
        for (const auto& comp : d.components)
          for (const auto& f : comp.findings) {
            a = true;
            for (const auto& v : f.variables) r |= v == "current_a" || v == "power_w" || v == "speed_rpm" || v == "efficiency_gf_w";
          }
        any[k] += a;
        response[k] += r;
      }
    }
    std::printf("null twin, %-14s: logs with any finding: diagnose %3.0f%%, stepwise %3.0f%%; naming a response: "
                "diagnose %3.0f%%, stepwise %3.0f%%\n", twin == 0 ? "supply stand" : "both-sides plan",
                100.0 * any[0] / seeds, 100.0 * any[1] / seeds, 100.0 * response[0] / seeds, 100.0 * response[1] / seeds);
  }
  // Null logs: polynomial truth (the model family is right) and physical truth (it is not).
  for (int physical = 0; physical < 2; ++physical) {
    int any[2] = {0, 0}, channel[2] = {0, 0};
    for (int s = 1; s <= seeds; ++s) {
      EffectLogOptions o;
      o.seed = 60000 + s;
      const CsvTable log = SimulateEffectBench(physical ? AeroTruth(FloatAero()) : ModelTruth(truth), o, nullptr);
      for (int k = 0; k < 2; ++k) {
        diagnose::BenchDiagnosis d;
        if (!run(log, k == 0 ? ours : naive, {}, &d)) continue;
        bool a = false, c = false;
        for (const auto& comp : d.components)
          for (const auto& f : comp.findings) {
            a = true;
            c |= Channel(f.hypothesis.family);
          }
        any[k] += a;
        channel[k] += c;
      }
    }
    std::printf("null, %-16s: logs with any finding: diagnose %3.0f%%, stepwise %3.0f%%; "
                "blaming t/vbat/temp/order: diagnose %3.0f%%, stepwise %3.0f%%\n",
                physical ? "physical truth" : "polynomial truth", 100.0 * any[0] / seeds, 100.0 * any[1] / seeds,
                100.0 * channel[0] / seeds, 100.0 * channel[1] / seeds);
  }
  return 0;
}
