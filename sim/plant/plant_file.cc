#include "sim/plant/plant_file.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_fields.h"
#include "runtime/io/json_text.h"

namespace flt::sim {
namespace {

using nlohmann::json;

using Reader = JsonFieldReader;

bool ParseDoc(const json& doc, Reader& r, PlantFile* out) {
  PlantParams& p = out->params;
  r.Keys(doc, {}, {"format", "version", "comment", "provenance", "aero", "mass_kg", "inertia_kgm2", "cg_offset_m",
                   "rotor_gain", "motor_tau_s", "servo_tau_s", "servo_rate_dps", "drag", "ground_effect", "wind_mps",
                   "battery", "gravity_mps2", "surface_gain", "payload_mount", "airframe"});
  if (!r.ok()) return false;
  if (doc.contains("airframe")) {
    auto af = std::make_shared<Airframe>();
    if (!ParseAirframe(doc["airframe"], {"airframe"}, r, af.get())) return false;
    // Kept in the file's key order where the text gives the same object (duplicate keys aside).
    const auto ordered = nlohmann::ordered_json::parse(r.text(), nullptr, false);
    if (ordered.is_object() && ordered.contains("airframe") &&
        json::parse(ordered["airframe"].dump(), nullptr, false) == doc["airframe"])
      af->json = ordered["airframe"];
    p.rotors.assign(af->rotors.size(), RotorTruth{});
    p.airframe = af;
    // The FLOAT's own keys have no meaning for another airframe: refused, not ignored.
    for (const char* k : {"surface_gain", "servo_tau_s", "servo_rate_dps"})
      if (doc.contains(k)) r.Fail({k}, "applies to the FLOAT only (this plant has an \"airframe\")");
    if (r.ok() && doc.contains("aero"))
      r.Fail({"aero"}, "applies to the FLOAT only: an airframe's rotors carry their own maps (airframe.rotors[].thrust)");
    if (!r.ok()) return false;
  }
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
  r.Number(doc, {}, "mass_kg", 0.005, 100.0, &p.body.mass);
  Vec3 inertia = p.body.inertia.diagonal();
  r.Array(doc, {}, "inertia_kgm2", 3, 1e-6, 10.0, &inertia);
  p.body.inertia = inertia.asDiagonal();
  r.Array(doc, {}, "cg_offset_m", 3, -0.5, 0.5, &p.cg_offset);
  if (p.airframe) {
    const size_t n = p.rotors.size();
    std::vector<double> gain(n, 1.0), tau(n, p.motor_tau_s[0]);
    r.Array(doc, {}, "rotor_gain", n, 0.0, 5.0, &gain);
    r.Array(doc, {}, "motor_tau_s", n, 1e-4, 2.0, &tau);
    for (size_t i = 0; i < n; ++i) p.rotors[i].gain = gain[i], p.rotors[i].tau_s = tau[i];
  } else {
    r.Array(doc, {}, "rotor_gain", 2, 0.0, 5.0, &p.aero.rotor_gain);
    r.Array(doc, {}, "motor_tau_s", 2, 1e-4, 2.0, &p.motor_tau_s);
  }
  r.Array(doc, {}, "surface_gain", 2, 0.0, 5.0, &p.surface_gain);
  r.Array(doc, {}, "servo_tau_s", 4, 1e-4, 2.0, &p.servo_tau_s);
  r.Number(doc, {}, "servo_rate_dps", 1.0, 1e5, &p.servo_rate_dps);
  r.Number(doc, {}, "gravity_mps2", 0.0, 30.0, &p.gravity);
  if (r.ok() && doc.contains("drag")) {
    const json& d = doc["drag"];
    r.Keys(d, {"drag"}, {"linear", "quadratic", "angular", "rotor", "flapping", "comment"});
    r.Number(d, {"drag"}, "flapping", -10.0, 10.0, &p.drag.flapping);
    r.Array(d, {"drag"}, "rotor", 3, 0.0, 10.0, &p.drag.rotor);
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
      const size_t n_rotors = p.airframe ? p.rotors.size() : 2;
      const bool per_rotor = gj.is_array() && gj.size() == n_rotors && gj[0].is_array();
      for (size_t k = 0; r.ok() && k < n_rotors; ++k) {
        std::vector<std::string> path = {"ground_effect", "gain"};
        if (per_rotor) path.push_back(std::to_string(k));
        std::vector<double>& dst = p.airframe ? p.rotors[k].ge_table : ge.gain[k];
        r.List(per_rotor ? gj[k] : gj, path, 0.0, 10.0, &dst);
        if (r.ok() && dst.size() != ge.h_over_r.size())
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
  namespace fs = std::filesystem;
  if (out->params.airframe) {
    auto af = std::make_shared<Airframe>(*out->params.airframe);
    if (!LoadAirframeMaps(fs::path(path).parent_path().string(), af.get(), error)) {
      *error = path + ": " + *error;
      return false;
    }
    out->params.airframe = af;
  }
  if (out->aero_file.empty()) return true;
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
  const bool af = p.airframe != nullptr;
  if (af) j["airframe"] = p.airframe->json;
  else if (f.aero_file.empty()) j["aero"] = {{"source", "builtin"}};
  else j["aero"] = {{"source", "model"}, {"file", f.aero_file}};
  j["mass_kg"] = p.body.mass;
  const Vec3 in = p.body.inertia.diagonal();
  j["inertia_kgm2"] = Arr(in.data(), 3);
  j["cg_offset_m"] = Arr(p.cg_offset.data(), 3);
  if (af) {
    std::vector<double> gain, tau;
    for (const RotorTruth& r : p.rotors) gain.push_back(r.gain), tau.push_back(r.tau_s);
    j["rotor_gain"] = Arr(gain);
    j["motor_tau_s"] = Arr(tau);
  } else {
    j["rotor_gain"] = Arr(p.aero.rotor_gain.data(), 2);
    j["surface_gain"] = Arr(p.surface_gain.data(), 2);
    j["motor_tau_s"] = Arr(p.motor_tau_s.data(), 2);
    j["servo_tau_s"] = Arr(p.servo_tau_s.data(), 4);
    j["servo_rate_dps"] = p.servo_rate_dps;
  }
  j["drag"] = {{"linear", Arr(p.drag.linear.data(), 3)}, {"quadratic", Arr(p.drag.quadratic.data(), 3)},
               {"angular", Arr(p.drag.angular.data(), 3)}};
  if (!p.drag.rotor.isZero(0.0)) j["drag"]["rotor"] = Arr(p.drag.rotor.data(), 3);
  if (p.drag.flapping != 0.0) j["drag"]["flapping"] = p.drag.flapping;
  const GroundEffectParams& ge = p.ground_effect;
  nlohmann::ordered_json g;
  g["law"] = ge.law == GroundEffectLaw::kNone ? "none" : ge.law == GroundEffectLaw::kTable ? "table" : "cheeseman-bennett";
  g["rotor_radius_m"] = ge.rotor_radius_m;
  if (ge.law == GroundEffectLaw::kTable) {
    g["h_over_r"] = Arr(ge.h_over_r);
    std::vector<std::vector<double>> tables;
    if (af)
      for (const RotorTruth& r : p.rotors) tables.push_back(r.ge_table);
    else
      tables = {ge.gain[0], ge.gain[1]};
    bool same = true;
    for (const auto& t : tables) same = same && t == tables[0];
    if (same) {
      g["gain"] = Arr(tables[0]);
    } else {
      json per = json::array();
      for (const auto& t : tables) per.push_back(Arr(t));
      g["gain"] = per;
    }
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

void RebaseAirframeFiles(PlantFile* f, const std::string& from_plant_path, const std::string& to_plant_path) {
  if (!f->params.airframe) return;
  namespace fs = std::filesystem;
  const fs::path from = fs::absolute(fs::path(from_plant_path)).parent_path();
  const fs::path to = fs::absolute(fs::path(to_plant_path)).parent_path();
  if (from.lexically_normal() == to.lexically_normal()) return;
  auto af = std::make_shared<Airframe>(*f->params.airframe);
  auto rebase = [&](nlohmann::ordered_json& m) {
    if (!m.is_object() || !m.contains("file") || !m["file"].is_string()) return;
    const fs::path p(m["file"].get<std::string>());
    if (p.is_absolute()) return;
    m["file"] = (from / p).lexically_normal().lexically_relative(to).string();
  };
  auto maps = [&](nlohmann::ordered_json& o) {
    if (!o.is_object()) return;
    for (const char* k : {"thrust", "torque", "force"})
      if (o.contains(k)) rebase(o[k]);
  };
  nlohmann::ordered_json& j = af->json;
  if (j.contains("rotor_defaults")) maps(j["rotor_defaults"]);
  for (const char* list : {"rotors", "surfaces"})
    if (j.contains(list) && j[list].is_array())
      for (auto& o : j[list]) maps(o);
  f->params.airframe = af;
}

}  // namespace flt::sim
