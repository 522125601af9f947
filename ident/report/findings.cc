#include "ident/report/findings.h"

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_text.h"

namespace flt::report {

namespace {

bool Strings(const nlohmann::json& j, const char* key, std::vector<std::string>* out, std::string* why) {
  if (!j.contains(key)) return true;
  const auto& v = j.at(key);
  if (v.is_string()) {
    out->push_back(v.get<std::string>());
    return true;
  }
  if (!v.is_array()) {
    *why = std::string("\"") + key + "\" must be an array of strings";
    return false;
  }
  for (const auto& e : v) {
    if (e.is_string())
      out->push_back(e.get<std::string>());
    else if (e.is_object() && e.contains("monomial") && e["monomial"].is_string())
      out->push_back(e["monomial"].get<std::string>());
    else
      out->push_back(e.dump());
  }
  return true;
}

bool Numbers(const nlohmann::json& j, const char* key, std::vector<double>* out, std::string* why) {
  if (!j.contains(key)) return true;
  if (!j.at(key).is_array()) {
    *why = std::string("evidence \"") + key + "\" must be an array of numbers";
    return false;
  }
  for (const auto& e : j.at(key)) out->push_back(e.is_number() ? e.get<double>() : std::nan(""));
  return true;
}

double Number(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j.at(key).is_number() ? j.at(key).get<double>() : std::nan("");
}

}  // namespace

bool ParseFindings(const std::string& text, const std::string& source, std::vector<Finding>* out, std::string* error,
                   FindingsExtras* extras) {
  out->clear();
  nlohmann::json j;
  if (!ParseJsonText(text, source, &j, error)) return false;
  if (!j.is_object() || !j.contains("findings") || !j["findings"].is_array()) {
    *error = source + ": expected an object with a \"findings\" array (float-ident diagnose --json)";
    return false;
  }
  if (extras) {
    *extras = FindingsExtras{};
    if (j.contains("experiment_design") && j["experiment_design"].is_object()) extras->experiment_design = j["experiment_design"];
    if (j.contains("resolutions") && j["resolutions"].is_array()) extras->resolutions = j["resolutions"];
  }
  int k = 0;
  for (const auto& f : j["findings"]) {
    ++k;
    const std::string where = source + ": finding " + std::to_string(k) + ": ";
    if (!f.is_object()) {
      *error = where + "must be an object";
      return false;
    }
    Finding g;
    g.raw = f;
    if (f.contains("component") && f["component"].is_string()) g.component = f["component"];
    if (f.contains("cause") && f["cause"].is_string()) g.cause = f["cause"];
    std::string why;
    if (!Strings(f, "variables", &g.variables, &why) || !Strings(f, "terms", &g.terms, &why)) {
      *error = where + why;
      return false;
    }
    if (f.contains("heldout") && f["heldout"].is_object()) {
      const auto& h = f["heldout"];
      g.rmse_before = Number(h, "rmse_before");
      g.rmse_after = Number(h, "rmse_after");
      g.r2_before = Number(h, "r2_before");
      g.r2_after = Number(h, "r2_after");
    }
    if (f.contains("evidence") && f["evidence"].is_object()) {
      const auto& e = f["evidence"];
      if (e.contains("variable") && e["variable"].is_string()) g.evidence_variable = e["variable"];
      if (!Numbers(e, "x", &g.evidence_x, &why) || !Numbers(e, "before", &g.evidence_before, &why) ||
          !Numbers(e, "after", &g.evidence_after, &why)) {
        *error = where + why;
        return false;
      }
      if (g.evidence_before.size() != g.evidence_x.size() ||
          (!g.evidence_after.empty() && g.evidence_after.size() != g.evidence_x.size())) {
        *error = where + "evidence arrays \"x\", \"before\" and \"after\" must have the same length";
        return false;
      }
    }
    out->push_back(std::move(g));
  }
  return true;
}

bool LoadFindings(const std::string& path, std::vector<Finding>* out, std::string* error, FindingsExtras* extras) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  return ParseFindings(text, path, out, error, extras);
}

}  // namespace flt::report
