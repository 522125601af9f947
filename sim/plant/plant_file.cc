#include "sim/plant/plant_file.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_locate.h"
#include "runtime/io/json_text.h"

namespace flt::sim {
namespace {

using nlohmann::json;

class Reader {
 public:
  Reader(std::string_view text, const std::string& source, std::string* error)
      : text_(text), source_(source), error_(error) {}
  bool ok() const { return ok_; }

  void Fail(const std::vector<std::string>& path, const std::string& msg) {
    if (!ok_) return;
    ok_ = false;
    *error_ = JsonPosition(text_, source_, JsonValueOffset(text_, path)) + ": " + Name(path) + ": " + msg;
  }
  static std::string Name(const std::vector<std::string>& path) {
    std::string s;
    for (const auto& k : path) {
      if (!k.empty() && std::isdigit(static_cast<unsigned char>(k[0]))) s += "[" + k + "]";
      else s += (s.empty() ? "" : ".") + k;
    }
    return s.empty() ? "top level" : s;
  }
  void Keys(const json& obj, const std::vector<std::string>& where, const std::set<std::string>& known) {
    if (!ok_) return;
    if (!obj.is_object()) return Fail(where, "must be an object");
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!known.count(it.key())) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        std::vector<std::string> p = where;
        p.push_back(it.key());
        // Point at the key itself: the value's offset is past it, so back up to the quote.
        size_t at = JsonValueOffset(text_, p);
        const size_t q = text_.rfind('"' + it.key() + '"', at);
        if (q != std::string_view::npos) at = q;
        ok_ = false;
        *error_ = JsonPosition(text_, source_, at) + ": unknown key '" + Name(p) + "' (known: " + list + ")";
        return;
      }
  }
  void Number(const json& obj, const std::vector<std::string>& where, const char* key, double lo, double hi, double* out) {
    if (!ok_ || !obj.contains(key)) return;
    std::vector<std::string> p = where;
    p.push_back(key);
    Value(obj.at(key), p, lo, hi, out);
  }
  template <class Vec>
  void Array(const json& obj, const std::vector<std::string>& where, const char* key, size_t n, double lo, double hi, Vec* out) {
    if (!ok_ || !obj.contains(key)) return;
    std::vector<std::string> p = where;
    p.push_back(key);
    const json& v = obj.at(key);
    if (!v.is_array() || v.size() != n) return Fail(p, "must be an array of " + std::to_string(n) + " numbers");
    for (size_t i = 0; i < n; ++i) {
      std::vector<std::string> pi = p;
      pi.push_back(std::to_string(i));
      double x = 0;
      Value(v[i], pi, lo, hi, &x);
      if (!ok_) return;
      (*out)[static_cast<int>(i)] = x;
    }
  }
  void List(const json& v, const std::vector<std::string>& p, double lo, double hi, std::vector<double>* out) {
    if (!ok_) return;
    if (!v.is_array() || v.empty() || v.size() > 1000) return Fail(p, "must be an array of 1 to 1000 numbers");
    out->clear();
    for (size_t i = 0; i < v.size(); ++i) {
      std::vector<std::string> pi = p;
      pi.push_back(std::to_string(i));
      double x = 0;
      Value(v[i], pi, lo, hi, &x);
      if (!ok_) return;
      out->push_back(x);
    }
  }
  void Value(const json& v, const std::vector<std::string>& p, double lo, double hi, double* out) {
    if (!ok_) return;
    if (!v.is_number()) return Fail(p, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi) {
      char b[160];
      std::snprintf(b, sizeof b, "%g is outside [%g, %g]", x, lo, hi);
      return Fail(p, b);
    }
    *out = x;
  }
  std::string String(const json& obj, const std::vector<std::string>& where, const char* key) {
    if (!ok_ || !obj.contains(key)) return "";
    std::vector<std::string> p = where;
    p.push_back(key);
    if (!obj.at(key).is_string()) {
      Fail(p, "must be a string");
      return "";
    }
    return obj.at(key).get<std::string>();
  }

 private:
  std::string_view text_;
  std::string source_;
  std::string* error_;
  bool ok_ = true;
};

bool ParseDoc(const json& doc, Reader& r, PlantFile* out) {
  PlantParams& p = out->params;
  r.Keys(doc, {}, {"format", "version", "comment", "provenance", "aero", "mass_kg", "inertia_kgm2", "cg_offset_m",
                   "rotor_gain", "motor_tau_s", "servo_tau_s", "servo_rate_dps", "drag", "ground_effect", "wind_mps",
                   "battery", "gravity_mps2", "surface_gain", "payload_mount"});
  if (!r.ok()) return false;
  if (!doc.contains("format") || doc["format"] != kPlantFormat)
    r.Fail({"format"}, std::string("not a plant file (expected \"format\": \"") + kPlantFormat + "\")");
  if (r.ok() && (!doc.contains("version") || !doc["version"].is_number_integer() || doc["version"].get<int>() != kPlantVersion))
    r.Fail({"version"}, "unsupported version (this tool reads version " + std::to_string(kPlantVersion) + ")");
  out->comment = r.String(doc, {}, "comment");
  if (doc.contains("provenance")) out->provenance = doc["provenance"];
  if (r.ok() && doc.contains("aero")) {
    const json& a = doc["aero"];
    r.Keys(a, {"aero"}, {"source", "file", "comment"});
    const std::string src = r.String(a, {"aero"}, "source");
    if (r.ok() && src == "model") {
      out->aero_file = r.String(a, {"aero"}, "file");
      if (r.ok() && out->aero_file.empty()) r.Fail({"aero"}, "\"source\": \"model\" needs \"file\": the model file's path");
    } else if (r.ok() && src != "builtin") {
      r.Fail({"aero", "source"}, "must be \"builtin\" or \"model\"");
    } else if (r.ok() && a.contains("file")) {
      r.Fail({"aero", "file"}, "only \"source\": \"model\" takes a file");
    }
  }
  r.Number(doc, {}, "mass_kg", 0.05, 100.0, &p.body.mass);
  Vec3 inertia = p.body.inertia.diagonal();
  r.Array(doc, {}, "inertia_kgm2", 3, 1e-6, 10.0, &inertia);
  p.body.inertia = inertia.asDiagonal();
  r.Array(doc, {}, "cg_offset_m", 3, -0.5, 0.5, &p.cg_offset);
  r.Array(doc, {}, "rotor_gain", 2, 0.0, 5.0, &p.aero.rotor_gain);
  r.Array(doc, {}, "surface_gain", 2, 0.0, 5.0, &p.surface_gain);
  r.Array(doc, {}, "motor_tau_s", 2, 1e-4, 2.0, &p.motor_tau_s);
  r.Array(doc, {}, "servo_tau_s", 4, 1e-4, 2.0, &p.servo_tau_s);
  r.Number(doc, {}, "servo_rate_dps", 1.0, 1e5, &p.servo_rate_dps);
  r.Number(doc, {}, "gravity_mps2", 0.0, 30.0, &p.gravity);
  if (r.ok() && doc.contains("drag")) {
    const json& d = doc["drag"];
    r.Keys(d, {"drag"}, {"linear", "quadratic", "angular", "comment"});
    r.Array(d, {"drag"}, "linear", 3, 0.0, 100.0, &p.drag.linear);
    r.Array(d, {"drag"}, "quadratic", 3, 0.0, 100.0, &p.drag.quadratic);
    r.Array(d, {"drag"}, "angular", 3, 0.0, 10.0, &p.drag.angular);
  }
  if (r.ok() && doc.contains("ground_effect")) {
    const json& g = doc["ground_effect"];
    GroundEffectParams& ge = p.ground_effect;
    r.Keys(g, {"ground_effect"}, {"law", "h_over_r", "gain", "rotor_radius_m", "comment"});
    r.Number(g, {"ground_effect"}, "rotor_radius_m", 0.01, 2.0, &ge.rotor_radius_m);
    const std::string law = r.String(g, {"ground_effect"}, "law");
    if (!r.ok()) return false;
    if (law == "none") ge.law = GroundEffectLaw::kNone;
    else if (law == "cheeseman-bennett") ge.law = GroundEffectLaw::kCheesemanBennett;
    else if (law == "table") ge.law = GroundEffectLaw::kTable;
    else if (g.contains("law")) r.Fail({"ground_effect", "law"}, "must be \"none\", \"cheeseman-bennett\" or \"table\"");
    const bool has_table = g.contains("h_over_r") || g.contains("gain");
    if (r.ok() && ge.law != GroundEffectLaw::kTable && has_table)
      r.Fail({"ground_effect", g.contains("h_over_r") ? "h_over_r" : "gain"}, "only \"law\": \"table\" takes h_over_r and gain");
    if (r.ok() && ge.law == GroundEffectLaw::kTable) {
      if (!g.contains("h_over_r") || !g.contains("gain")) {
        r.Fail({"ground_effect"}, "\"law\": \"table\" needs \"h_over_r\" and \"gain\"");
        return false;
      }
      r.List(g["h_over_r"], {"ground_effect", "h_over_r"}, 0.0, 1e3, &ge.h_over_r);
      for (size_t i = 1; r.ok() && i < ge.h_over_r.size(); ++i)
        if (!(ge.h_over_r[i] > ge.h_over_r[i - 1]))
          r.Fail({"ground_effect", "h_over_r", std::to_string(i)}, "must increase");
      const json& gj = g["gain"];
      const bool per_rotor = gj.is_array() && gj.size() == 2 && gj[0].is_array();
      for (int k = 0; r.ok() && k < 2; ++k) {
        std::vector<std::string> path = {"ground_effect", "gain"};
        if (per_rotor) path.push_back(std::to_string(k));
        r.List(per_rotor ? gj[k] : gj, path, 0.0, 10.0, &ge.gain[k]);
        if (r.ok() && ge.gain[k].size() != ge.h_over_r.size())
          r.Fail(path, "needs one gain per h_over_r node (" + std::to_string(ge.h_over_r.size()) + ")");
      }
    }
  }
  r.Array(doc, {}, "wind_mps", 3, -50.0, 50.0, &p.wind);
  if (r.ok() && doc.contains("payload_mount")) {
    const json& m = doc["payload_mount"];
    PayloadMount& pm = p.payload_mount;
    r.Keys(m, {"payload_mount"}, {"offset_m", "download_per_thrust", "comment"});
    if (r.ok() && m.contains("offset_m")) {
      r.Array(m, {"payload_mount"}, "offset_m", 3, -0.5, 0.5, &pm.offset_body);
      pm.has_offset = r.ok();
    }
    r.Number(m, {"payload_mount"}, "download_per_thrust", 0.0, 1.0, &pm.download_per_thrust);
  }
  if (r.ok() && doc.contains("battery")) {
    const json& b = doc["battery"];
    BatteryParams& bp = p.battery;
    r.Keys(b, {"battery"}, {"v_full_v", "v_drop_per_ah", "r_internal_ohm", "power_w_per_n15", "power_base_w",
                            "thrust_exponent", "sag", "comment"});
    r.Number(b, {"battery"}, "v_full_v", 1.0, 100.0, &bp.v_full);
    r.Number(b, {"battery"}, "v_drop_per_ah", 0.0, 100.0, &bp.v_per_ah);
    r.Number(b, {"battery"}, "r_internal_ohm", 0.0, 10.0, &bp.r_internal);
    r.Number(b, {"battery"}, "power_w_per_n15", 0.0, 1000.0, &bp.power_per_n15);
    r.Number(b, {"battery"}, "power_base_w", 0.0, 1e4, &bp.power_base_w);
    r.Number(b, {"battery"}, "thrust_exponent", 0.0, 5.0, &bp.thrust_exponent);
    if (r.ok() && b.contains("sag")) {
      if (!b["sag"].is_boolean()) r.Fail({"battery", "sag"}, "must be true or false");
      else p.battery_sag = b["sag"].get<bool>();
    }
  }
  return r.ok();
}

json Arr(const double* v, int n) {
  json a = json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}
json Arr(const std::vector<double>& v) { return Arr(v.data(), static_cast<int>(v.size())); }

}  // namespace

bool ParsePlantFile(std::string_view text, const std::string& source, PlantFile* out, std::string* error) {
  *out = PlantFile{};
  json doc;
  if (!ParseJsonText(text, source, &doc, error)) return false;
  Reader r(text, source, error);
  if (!doc.is_object()) {
    r.Fail({}, "must be an object");
    return false;
  }
  try {
    return ParseDoc(doc, r, out);
  } catch (const json::exception& e) {
    *error = source + ": malformed plant file: " + e.what();
    return false;
  }
}

bool LoadPlantFile(const std::string& path, PlantFile* out, std::string* error) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  if (!ParsePlantFile(text, path, out, error)) return false;
  if (out->aero_file.empty()) return true;
  namespace fs = std::filesystem;
  fs::path m(out->aero_file);
  if (m.is_relative()) m = fs::path(path).parent_path() / m;
  auto model = std::make_shared<ModelFile>();
  std::string e;
  if (!LoadModelFile(m.string(), model.get(), &e)) {
    *error = path + ": aero.file: " + e;
    return false;
  }
  out->params.aero_model = model;
  return true;
}

std::string PlantFileJson(const PlantFile& f) {
  const PlantParams& p = f.params;
  nlohmann::ordered_json j;
  j["format"] = kPlantFormat;
  j["version"] = kPlantVersion;
  if (!f.comment.empty()) j["comment"] = f.comment;
  if (!f.provenance.is_null()) j["provenance"] = f.provenance;
  if (f.aero_file.empty()) j["aero"] = {{"source", "builtin"}};
  else j["aero"] = {{"source", "model"}, {"file", f.aero_file}};
  j["mass_kg"] = p.body.mass;
  const Vec3 in = p.body.inertia.diagonal();
  j["inertia_kgm2"] = Arr(in.data(), 3);
  j["cg_offset_m"] = Arr(p.cg_offset.data(), 3);
  j["rotor_gain"] = Arr(p.aero.rotor_gain.data(), 2);
  j["surface_gain"] = Arr(p.surface_gain.data(), 2);
  j["motor_tau_s"] = Arr(p.motor_tau_s.data(), 2);
  j["servo_tau_s"] = Arr(p.servo_tau_s.data(), 4);
  j["servo_rate_dps"] = p.servo_rate_dps;
  j["drag"] = {{"linear", Arr(p.drag.linear.data(), 3)}, {"quadratic", Arr(p.drag.quadratic.data(), 3)},
               {"angular", Arr(p.drag.angular.data(), 3)}};
  const GroundEffectParams& ge = p.ground_effect;
  nlohmann::ordered_json g;
  g["law"] = ge.law == GroundEffectLaw::kNone ? "none" : ge.law == GroundEffectLaw::kTable ? "table" : "cheeseman-bennett";
  g["rotor_radius_m"] = ge.rotor_radius_m;
  if (ge.law == GroundEffectLaw::kTable) {
    g["h_over_r"] = Arr(ge.h_over_r);
    if (ge.gain[0] == ge.gain[1]) g["gain"] = Arr(ge.gain[0]);
    else g["gain"] = {Arr(ge.gain[0]), Arr(ge.gain[1])};
  }
  j["ground_effect"] = g;
  j["wind_mps"] = Arr(p.wind.data(), 3);
  const BatteryParams& b = p.battery;
  j["battery"] = {{"v_full_v", b.v_full},         {"v_drop_per_ah", b.v_per_ah},
                  {"r_internal_ohm", b.r_internal}, {"power_w_per_n15", b.power_per_n15},
                  {"power_base_w", b.power_base_w}, {"thrust_exponent", b.thrust_exponent},
                  {"sag", p.battery_sag}};
  j["gravity_mps2"] = p.gravity;
  // Only when it differs from the nominal plant: the files written before the key existed stay
  // the same.
  const PayloadMount& pm = p.payload_mount;
  if (pm.has_offset || pm.download_per_thrust != 0.0) {
    nlohmann::ordered_json m;
    if (pm.has_offset) m["offset_m"] = Arr(pm.offset_body.data(), 3);
    m["download_per_thrust"] = pm.download_per_thrust;
    j["payload_mount"] = m;
  }
  return j.dump(2) + "\n";
}

}  // namespace flt::sim
