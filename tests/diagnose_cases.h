#pragma once
// Shared by the diagnose_*_test.cc files: generate a bench log that hides one effect (over a
// polynomial truth: the shipped model, so that a log without an effect is one the model family
// describes exactly and any finding is a false discovery), fit it with the real pipeline
// (Identify), diagnose it, and classify what was found.
#include <gtest/gtest.h>

#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "ident/diagnose/bench_adapter.h"
#include "ident/identify.h"
#include "runtime/model/model_file.h"
#include "runtime/model/wrench_model.h"
#include "sim/bench/effects.h"

namespace flt::test {

inline const WrenchModel& TruthModel() {
  static WrenchModel wm = [] {
    ModelFile m;
    std::string err;
    if (!LoadModelFile(std::string(FLOAT_SOURCE_DIR) + "/data/model.json", &m, &err)) ADD_FAILURE() << err;
    WrenchModel w;
    if (!w.Configure(m, &err)) ADD_FAILURE() << err;
    return w;
  }();
  return wm;
}

// What the hidden effect should be named as.
struct Expected {
  std::string component;
  std::set<std::string> families;
  std::set<std::string> variables;  // the finding's variables must include these...
  std::set<std::string> forbidden;  // ...and none of these
};

inline Expected ExpectedFor(HiddenEffect e) {
  switch (e) {
    case HiddenEffect::kBatterySag:
      return {"Fz", {"aux_gain", "aux_interaction", "aux_offset", "supply_scaling"}, {"vbat"}, {"t", "temp"}};
    case HiddenEffect::kStall: return {"Fx_upper", {"higher_order"}, {"theta1"}, {"t", "temp", "vbat"}};
    case HiddenEffect::kCoupling: return {"Fz", {"coupling"}, {"eta1", "delta1"}, {"t", "temp", "vbat"}};
    case HiddenEffect::kTempDrift: return {"Fz", {"aux_offset", "aux_gain", "aux_interaction"}, {"temp"}, {"t", "vbat"}};
    case HiddenEffect::kTimeDrift: return {"Fz", {"drift"}, {"t"}, {"temp", "vbat"}};
    case HiddenEffect::kHysteresis: return {"Fz", {"order"}, {"eta1"}, {"t", "temp", "vbat"}};
    case HiddenEffect::kSupplyLimited:
      return {"Fz", {"supply_scaling", "aux_gain", "aux_interaction", "aux_offset"}, {"vbat"},
              {"t", "temp", "current_a", "power_w", "speed_rpm", "efficiency_gf_w"}};
    case HiddenEffect::kBacklashTheta1: return {"Fx", {"order"}, {"theta1"}, {"t", "temp", "vbat"}};
    case HiddenEffect::kBacklashTheta2: return {"Fx", {"order"}, {"theta2"}, {"t", "temp", "vbat"}};
    case HiddenEffect::kNone: break;
  }
  return {};
}

struct CaseResult {
  int findings = 0;           // over all diagnosed components
  bool detected = false;      // a confident finding on the component with the expected cause
  bool clean = false;         // detected, and it is the component's only finding
  bool ambiguous = false;     // the first finding on the component is marked ambiguous
  bool confident_wrong = false;  // a non-ambiguous finding on the component with a wrong cause
  bool response_named = false;   // a finding (any component) names a response channel
  bool detected_any = false;     // a confident finding with the expected cause on any component
  std::string summary;
};

inline bool Matches(const diagnose::Finding& f, const Expected& x) {
  if (!x.families.count(diagnose::FamilyName(f.hypothesis.family))) return false;
  std::set<std::string> v(f.variables.begin(), f.variables.end());
  for (const auto& need : x.variables)
    if (!v.count(need)) return false;
  for (const auto& bad : x.forbidden)
    if (v.count(bad)) return false;
  return true;
}

// Responses a finding must never name as its cause (the supply-limited stand logs them).
inline bool NamesResponse(const diagnose::Finding& f) {
  for (const auto& v : f.variables)
    if (v == "current_a" || v == "power_w" || v == "speed_rpm" || v == "efficiency_gf_w") return true;
  return false;
}

// `expect`: the effect whose cause is checked (o.effect, or the effect a null twin hides not).
inline CaseResult RunCaseWith(const EffectLogOptions& o, HiddenEffect expect, const std::vector<std::string>& only = {});

inline CaseResult RunCase(HiddenEffect effect, double size, uint64_t seed, bool one_battery = false,
                          const std::vector<std::string>& only = {}) {
  EffectLogOptions o;
  o.effect = effect;
  o.size = size;
  o.seed = seed;
  o.one_battery = one_battery;
  return RunCaseWith(o, effect, only);
}

inline CaseResult RunCaseWith(const EffectLogOptions& o, HiddenEffect effect, const std::vector<std::string>& only) {
  EffectLogInfo info;
  CsvTable log = SimulateEffectBench(ModelTruth(TruthModel()), o, &info);
  IdentifyResult fit;
  std::string err;
  CaseResult res;
  if (!Identify(log, "test", IdentifyOptions{}, &fit, &err)) {
    ADD_FAILURE() << err;
    return res;
  }
  diagnose::BenchOptions bo;
  bo.only = only;
  diagnose::BenchDiagnosis d;
  if (!diagnose::DiagnoseBench(fit.model, log, bo, &d, &err)) {
    ADD_FAILURE() << err;
    return res;
  }
  const Expected x = ExpectedFor(effect);
  for (const auto& c : d.components) {
    res.findings += static_cast<int>(c.findings.size());
    for (const auto& f : c.findings) {
      res.response_named |= NamesResponse(f);
      res.detected_any |= Matches(f, x) && !f.ambiguous;
    }
    for (const auto& f : c.findings) res.summary += " " + c.component + ":" + f.hypothesis.id + (f.ambiguous ? "(ambiguous)" : "");
    if (c.component != x.component || c.findings.empty()) continue;
    res.ambiguous = c.findings[0].ambiguous;
    bool wrong = false;
    for (const auto& f : c.findings) {
      if (Matches(f, x) && !f.ambiguous) res.detected = true;
      if (!Matches(f, x) && !f.ambiguous) wrong = true;
    }
    res.confident_wrong = wrong;
    res.clean = res.detected && c.findings.size() == 1;
  }
  return res;
}

}  // namespace flt::test
