#include "runtime/model/model_file.h"

#include <algorithm>
#include <cmath>

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_text.h"

namespace flt {

using nlohmann::json;

int ModelFile::index_of(std::string_view name) const {
  for (int i = 0; i < kNumInputs; ++i)
    if (name == kInputNames[i]) return i;
  for (size_t i = 0; i < auxiliary.size(); ++i)
    if (name == auxiliary[i].name) return kNumInputs + static_cast<int>(i);
  return -1;
}

std::vector<std::string> ModelFile::variable_names() const {
  std::vector<std::string> names(kInputNames.begin(), kInputNames.end());
  for (const auto& a : auxiliary) names.push_back(a.name);
  return names;
}

int ModelFile::add_auxiliary(const VariableInfo& info) {
  int i = index_of(info.name);
  if (i >= 0) return i;
  auxiliary.push_back(info);
  return kNumInputs + static_cast<int>(auxiliary.size()) - 1;
}

namespace {

// Numbers that may be absent are written as null (JSON has no NaN).
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json VarToJson(const VariableInfo& v) {
  return json{{"name", v.name}, {"unit", v.unit}, {"min", Num(v.min)}, {"max", Num(v.max)},
              {"seen_min", Num(v.seen_min)}, {"seen_max", Num(v.seen_max)}};
}

struct Reader {
  std::string source;
  std::string* error;
  bool Fail(const std::string& where, const std::string& what) {
    *error = source + ": " + where + ": " + what;
    return false;
  }
  bool Number(const json& obj, const char* key, const std::string& where, double* out, bool required) {
    auto it = obj.find(key);
    if (it == obj.end() || it->is_null()) {
      if (required) return Fail(where, std::string("missing number '") + key + "'");
      return true;
    }
    if (!it->is_number()) return Fail(where, std::string("'") + key + "' must be a number");
    double v = it->get<double>();
    if (!std::isfinite(v)) return Fail(where, std::string("'") + key + "' is not finite");
    *out = v;
    return true;
  }
  bool Var(const json& j, const std::string& where, VariableInfo* v) {
    if (!j.is_object() || !j.contains("name") || !j["name"].is_string())
      return Fail(where, "a variable needs a string 'name'");
    v->name = j["name"].get<std::string>();
    if (j.contains("unit") && j["unit"].is_string()) v->unit = j["unit"].get<std::string>();
    return Number(j, "min", where, &v->min, false) && Number(j, "max", where, &v->max, false) &&
           Number(j, "seen_min", where, &v->seen_min, false) && Number(j, "seen_max", where, &v->seen_max, false);
  }
};

}  // namespace

namespace {
bool ParseModelDocument(json& doc, const std::string& source, ModelFile* out, std::string* error);
}

bool ParseModelFile(std::string_view text, const std::string& source, ModelFile* out, std::string* error) {
  *out = ModelFile{};
  json doc;
  if (!ParseJsonText(text, source, &doc, error)) return false;
  try {
    return ParseModelDocument(doc, source, out, error);
  } catch (const json::exception& e) {  // a value of an unexpected type deep inside
    *error = source + ": malformed model file: " + e.what();
    return false;
  }
}

namespace {
bool ParseModelDocument(json& doc, const std::string& source, ModelFile* out, std::string* error) {
  Reader rd{source, error};
  if (!doc.is_object()) return rd.Fail("top level", "must be an object");
  if (!doc.contains("format") || doc["format"] != kModelFormat)
    return rd.Fail("format", std::string("not a model file (expected \"format\": \"") + kModelFormat + "\")");
  if (!doc.contains("version") || !doc["version"].is_number_integer() || doc["version"].get<int>() != kModelVersion)
    return rd.Fail("version", "unsupported version " + (doc.contains("version") ? doc["version"].dump() : std::string("(none)")) +
                                  "; this tool reads version " + std::to_string(kModelVersion));
  if (doc.contains("inputs")) {
    if (!doc["inputs"].is_array()) return rd.Fail("inputs", "must be an array");
    for (size_t i = 0; i < doc["inputs"].size(); ++i) {
      VariableInfo v;
      if (!rd.Var(doc["inputs"][i], "inputs[" + std::to_string(i) + "]", &v)) return false;
      bool known = false;
      for (auto n : kInputNames) known |= v.name == n;
      if (!known) return rd.Fail("inputs[" + std::to_string(i) + "]", "unknown input '" + v.name + "'");
      out->inputs.push_back(v);
    }
  }
  if (doc.contains("auxiliary")) {
    if (!doc["auxiliary"].is_array()) return rd.Fail("auxiliary", "must be an array");
    for (size_t i = 0; i < doc["auxiliary"].size(); ++i) {
      VariableInfo v;
      std::string where = "auxiliary[" + std::to_string(i) + "]";
      if (!rd.Var(doc["auxiliary"][i], where, &v)) return false;
      if (out->index_of(v.name) >= 0) return rd.Fail(where, "variable '" + v.name + "' declared twice");
      if (kNumInputs + out->auxiliary.size() >= static_cast<size_t>(kMaxVars))
        return rd.Fail(where, "more than " + std::to_string(kMaxVars - kNumInputs) + " auxiliary variables");
      out->auxiliary.push_back(v);
    }
  }
  if (doc.contains("geometry")) {
    const json& g = doc["geometry"];
    if (!g.is_object()) return rd.Fail("geometry", "must be an object");
    if (!rd.Number(g, "z_upper_m", "geometry", &out->z_upper_m, true) ||
        !rd.Number(g, "z_lower_m", "geometry", &out->z_lower_m, true))
      return false;
  }
  if (!doc.contains("components") || !doc["components"].is_object() || doc["components"].empty())
    return rd.Fail("components", "missing or empty: a model needs at least one component");
  auto index_of = [&](std::string_view n) { return out->index_of(n); };
  for (auto& [name, cj] : doc["components"].items()) {
    std::string where = "components." + name;
    if (!cj.is_object()) return rd.Fail(where, "must be an object");
    ComponentInfo c;
    if (!rd.Number(cj, "r2", where, &c.r2, true) || !rd.Number(cj, "rmse", where, &c.rmse, true)) return false;
    double n = 0;
    if (!rd.Number(cj, "n", where, &n, true)) return false;
    c.n = static_cast<int>(n);
    if (!rd.Number(cj, "r2_adj", where, &c.r2_adj, false) || !rd.Number(cj, "r2_cv", where, &c.r2_cv, false) ||
        !rd.Number(cj, "rmse_cv", where, &c.rmse_cv, false))
      return false;
    double basis = 0;
    if (!rd.Number(cj, "basis_size", where, &basis, false)) return false;
    c.basis_size = static_cast<int>(basis);
    if (cj.contains("unit") && cj["unit"].is_string()) c.unit = cj["unit"].get<std::string>();
    if (cj.contains("robust") && cj["robust"].is_boolean()) c.robust = cj["robust"].get<bool>();
    if (cj.contains("odd_in") && cj["odd_in"].is_string()) {
      c.odd_in = cj["odd_in"].get<std::string>();
      if (out->index_of(c.odd_in) < 0) return rd.Fail(where + ".odd_in", "unknown variable '" + c.odd_in + "'");
    }
    for (const char* key : {"inputs", "pruned", "warnings"}) {
      if (!cj.contains(key)) continue;
      if (!cj[key].is_array()) return rd.Fail(where + "." + key, "must be an array of strings");
      std::vector<std::string>* dst = std::string(key) == "inputs" ? &c.inputs : std::string(key) == "pruned" ? &c.pruned : &c.warnings;
      for (const auto& s : cj[key]) {
        if (!s.is_string()) return rd.Fail(where + "." + key, "must be an array of strings");
        dst->push_back(s.get<std::string>());
      }
    }
    if (!cj.contains("terms") || !cj["terms"].is_array()) return rd.Fail(where + ".terms", "missing array");
    for (size_t k = 0; k < cj["terms"].size(); ++k) {
      const json& tj = cj["terms"][k];
      std::string tw = where + ".terms[" + std::to_string(k) + "]";
      if (!tj.is_object() || !tj.contains("monomial") || !tj["monomial"].is_string())
        return rd.Fail(tw, "a term needs a string 'monomial'");
      TermInfo t;
      std::string why;
      if (!ParseMonomial(tj["monomial"].get<std::string>(), index_of, &t.monomial, &why)) return rd.Fail(tw, why);
      if (!rd.Number(tj, "coef", tw, &t.coef, true) || !rd.Number(tj, "se", tw, &t.se, false)) return false;
      if (!c.odd_in.empty() && t.monomial.power_of(out->index_of(c.odd_in)) == 0)
        return rd.Fail(tw, "term '" + tj["monomial"].get<std::string>() + "' does not contain '" + c.odd_in +
                               "', but the component is declared odd in it");
      c.terms.push_back(t);
    }
    if (c.terms.size() > static_cast<size_t>(kMaxTerms))
      return rd.Fail(where, "more than " + std::to_string(kMaxTerms) + " terms");
    static const std::vector<std::string> known = {"unit", "odd_in", "inputs", "terms", "pruned", "basis_size", "n",
                                                   "r2", "r2_adj", "r2_cv", "rmse", "rmse_cv", "robust", "warnings"};
    for (auto& [k, v] : cj.items())
      if (std::find(known.begin(), known.end(), k) == known.end()) c.extra[k] = v;
    out->components[name] = std::move(c);
  }
  if (doc.contains("provenance")) out->provenance = doc["provenance"];
  static const std::vector<std::string> top = {"format", "version", "inputs", "auxiliary", "geometry", "components", "provenance"};
  for (auto& [k, v] : doc.items())
    if (std::find(top.begin(), top.end(), k) == top.end()) out->extra[k] = v;
  return true;
}

}  // namespace

bool LoadModelFile(const std::string& path, ModelFile* out, std::string* error) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  return ParseModelFile(text, path, out, error);
}

std::string SerializeModelFile(const ModelFile& model) {
  json doc;
  doc["format"] = kModelFormat;
  doc["version"] = kModelVersion;
  json inputs = json::array();
  for (const auto& v : model.inputs) inputs.push_back(VarToJson(v));
  doc["inputs"] = inputs;
  json aux = json::array();
  for (const auto& v : model.auxiliary) aux.push_back(VarToJson(v));
  doc["auxiliary"] = aux;
  doc["geometry"] = {{"z_upper_m", model.z_upper_m}, {"z_lower_m", model.z_lower_m}};
  const std::vector<std::string> names = model.variable_names();
  json comps = json::object();
  for (const auto& [name, c] : model.components) {
    json cj = c.extra.is_object() ? c.extra : json::object();
    cj["unit"] = c.unit;
    if (!c.odd_in.empty()) cj["odd_in"] = c.odd_in;
    cj["inputs"] = c.inputs;
    cj["n"] = c.n;
    cj["r2"] = Num(c.r2);
    cj["r2_adj"] = Num(c.r2_adj);
    cj["r2_cv"] = Num(c.r2_cv);
    cj["rmse"] = Num(c.rmse);
    cj["rmse_cv"] = Num(c.rmse_cv);
    cj["robust"] = c.robust;
    cj["basis_size"] = c.basis_size;
    json terms = json::array();
    for (const auto& t : c.terms) {
      json tj = {{"monomial", FormatMonomial(t.monomial, names)}, {"coef", t.coef}};
      if (std::isfinite(t.se)) tj["se"] = t.se;
      terms.push_back(tj);
    }
    cj["terms"] = terms;
    cj["pruned"] = c.pruned;
    cj["warnings"] = c.warnings;
    comps[name] = cj;
  }
  doc["components"] = comps;
  doc["provenance"] = model.provenance;
  for (auto& [k, v] : model.extra.items()) doc[k] = v;
  return doc.dump(2) + "\n";
}

bool SaveModelFile(const std::string& path, const ModelFile& model, std::string* error) {
  return WriteFileAtomically(path, SerializeModelFile(model), error);
}

bool BuildPolynomial(const ComponentInfo& c, const ModelFile& model, Polynomial* out, std::string* error) {
  *out = Polynomial{};
  for (const auto& t : c.terms) {
    if (!out->Add(t.monomial, t.coef)) {
      *error = "more than " + std::to_string(kMaxTerms) + " terms";
      return false;
    }
  }
  out->odd_var = c.odd_in.empty() ? -1 : model.index_of(c.odd_in);
  return true;
}

}  // namespace flt
