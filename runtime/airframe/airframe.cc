#include "runtime/airframe/airframe.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_text.h"

namespace flt {
namespace {

using nlohmann::json;
using Path = JsonFieldReader::Path;

// A rotor key from the rotor itself, else from "rotor_defaults"; *at is where it was found.
const json* Pick(const json& rotor, const Path& rotor_path, const json* defaults, const Path& defaults_path,
                 const char* key, Path* at) {
  if (rotor.contains(key)) {
    *at = JsonFieldReader::Child(rotor_path, key);
    return &rotor[key];
  }
  if (defaults && defaults->contains(key)) {
    *at = JsonFieldReader::Child(defaults_path, key);
    return &(*defaults)[key];
  }
  return nullptr;
}

void ParseVector(const json& v, const Path& p, JsonFieldReader& r, double lo, double hi, Eigen::Vector3d* out) {
  if (!r.ok()) return;
  if (!v.is_array() || v.size() != 3) return r.Fail(p, "must be an array of 3 numbers");
  for (int i = 0; i < 3; ++i) r.Value(v[i], JsonFieldReader::Child(p, i), lo, hi, &(*out)[i]);
}

void ParseAxis(const json& v, const Path& p, JsonFieldReader& r, Eigen::Vector3d* out) {
  ParseVector(v, p, r, -1.0, 1.0, out);
  if (!r.ok()) return;
  const double n = out->norm();
  if (!(n > 0.5)) return r.Fail(p, "must be a direction (a unit vector, body frame)");
  *out /= n;
}

void ParseMap(const json& v, const Path& p, JsonFieldReader& r, const char* default_component, ActuatorMap* m) {
  if (!r.ok()) return;
  r.Keys(v, p, {"file", "component", "comment"});
  m->file = r.String(v, p, "file");
  if (r.ok() && m->file.empty()) return r.Fail(p, "needs \"file\": the identified model file's path");
  m->component = v.contains("component") ? r.String(v, p, "component") : default_component;
}

}  // namespace

double ActuatorMap::Eval(double eta, double vbat, double theta) const noexcept {
  double x[kMaxVars] = {};
  x[kEta1] = eta;
  x[kTheta1] = theta;
  if (vbat_var >= 0) x[vbat_var] = vbat;
  return poly.Eval(x);
}

double ActuatorMap::EvalGrad(double eta, double vbat, double* d_eta) const noexcept {
  double x[kMaxVars] = {}, g[kMaxVars];
  x[kEta1] = eta;
  if (vbat_var >= 0) x[vbat_var] = vbat;
  const double v = poly.EvalGrad(x, g);
  *d_eta = g[kEta1];
  return v;
}

double AirframeRotor::Thrust(double eta, double vbat) const noexcept {
  return std::max(0.0, thrust.Eval(eta, vbat));
}

double AirframeRotor::DragTorque(double eta, double vbat, double t) const noexcept {
  if (std::isfinite(torque_per_thrust_m)) return torque_per_thrust_m * t;
  return std::abs(torque.Eval(eta, vbat));
}

int Airframe::actuator_index(const std::string& command) const {
  for (size_t i = 0; i < actuators.size(); ++i)
    if (actuators[i] == command) return static_cast<int>(i);
  return -1;
}

bool Airframe::uses_vbat() const {
  for (const auto& r : rotors)
    if (r.thrust.vbat_var >= 0 || (!std::isfinite(r.torque_per_thrust_m) && r.torque.vbat_var >= 0)) return true;
  for (const auto& s : surfaces)
    if (s.force.vbat_var >= 0) return true;
  return false;
}

double Airframe::nominal_vbat() const {
  for (const auto& r : rotors)
    if (r.thrust.vbat_var >= 0) return r.thrust.vbat_mid;
  for (const auto& s : surfaces)
    if (s.force.vbat_var >= 0) return s.force.vbat_mid;
  return std::numeric_limits<double>::quiet_NaN();
}

bool ParseAirframe(const json& obj, const Path& where, JsonFieldReader& r, Airframe* out) {
  *out = Airframe{};
  r.Keys(obj, where, {"name", "comment", "rotors", "rotor_defaults", "surfaces"});
  if (!r.ok()) return false;
  out->json = nlohmann::ordered_json::parse(obj.dump());
  out->name = r.String(obj, where, "name");
  out->comment = r.String(obj, where, "comment");
  auto use_command = [&](const std::string& c) {
    int i = out->actuator_index(c);
    if (i < 0) {
      out->actuators.push_back(c);
      i = static_cast<int>(out->actuators.size()) - 1;
    }
    return i;
  };
  const Path dpath = JsonFieldReader::Child(where, "rotor_defaults");
  const json* defaults = obj.contains("rotor_defaults") ? &obj["rotor_defaults"] : nullptr;
  if (defaults) r.Keys(*defaults, dpath, {"axis", "thrust", "torque", "radius_m", "comment"});
  const Path rpath = JsonFieldReader::Child(where, "rotors");
  if (!r.ok()) return false;
  if (!obj.contains("rotors") || !obj["rotors"].is_array() || obj["rotors"].empty()) {
    r.Fail(obj.contains("rotors") ? rpath : where, "\"rotors\" must be a non-empty array (an airframe has at least one rotor)");
    return false;
  }
  const json& rotors = obj["rotors"];
  for (size_t i = 0; r.ok() && i < rotors.size(); ++i) {
    const json& rj = rotors[i];
    const Path p = JsonFieldReader::Child(rpath, i);
    r.Keys(rj, p, {"name", "command", "position_m", "axis", "spin", "thrust", "torque", "radius_m", "comment"});
    if (!r.ok()) break;
    AirframeRotor ro;
    ro.name = r.String(rj, p, "name");
    if (r.ok() && ro.name.empty()) r.Fail(p, "needs a \"name\"");
    for (const auto& other : out->rotors)
      if (r.ok() && other.name == ro.name) r.Fail(JsonFieldReader::Child(p, "name"), "rotor '" + ro.name + "' named twice");
    ro.command = rj.contains("command") ? r.String(rj, p, "command") : ro.name;
    if (r.ok() && ro.command.empty()) r.Fail(JsonFieldReader::Child(p, "command"), "must not be empty");
    if (r.ok() && !rj.contains("position_m")) r.Fail(p, "needs \"position_m\": [x, y, z] in m, body frame (x forward, y left, z up)");
    if (r.ok()) ParseVector(rj["position_m"], JsonFieldReader::Child(p, "position_m"), r, -10.0, 10.0, &ro.position_m);
    Path at;
    if (const json* v = Pick(rj, p, defaults, dpath, "axis", &at)) ParseAxis(*v, at, r, &ro.axis);
    const std::string spin = r.String(rj, p, "spin");
    if (r.ok()) {
      if (spin == "ccw") ro.spin = Spin::kCcw;
      else if (spin == "cw") ro.spin = Spin::kCw;
      else r.Fail(rj.contains("spin") ? JsonFieldReader::Child(p, "spin") : p,
                  "\"spin\" must be \"ccw\" or \"cw\" (seen from the tip of the thrust axis)");
    }
    if (const json* v = Pick(rj, p, defaults, dpath, "thrust", &at)) ParseMap(*v, at, r, "Fz", &ro.thrust);
    else if (r.ok()) r.Fail(p, "needs \"thrust\": {\"file\": model.json} (the rotor's thrust map, component Fz)");
    if (const json* v = Pick(rj, p, defaults, dpath, "torque", &at)) {
      if (r.ok() && v->is_object() && v->contains("per_thrust_m")) {
        r.Keys(*v, at, {"per_thrust_m", "source", "comment"});
        r.Number(*v, at, "per_thrust_m", 0.0, 1.0, &ro.torque_per_thrust_m);
        ro.torque_source = r.String(*v, at, "source");
        if (r.ok() && ro.torque_source.empty())
          r.Fail(at, "a torque-per-thrust coefficient needs its \"source\" (a measurement, a paper)");
      } else {
        ParseMap(*v, at, r, "Tz", &ro.torque);
      }
    } else if (r.ok()) {
      r.Fail(p, "needs \"torque\": {\"file\": model.json, \"component\": \"Tz\"} or {\"per_thrust_m\": k, \"source\": ...}");
    }
    if (const json* v = Pick(rj, p, defaults, dpath, "radius_m", &at)) r.Value(*v, at, 0.001, 5.0, &ro.radius_m);
    if (!r.ok()) break;
    ro.actuator = use_command(ro.command);
    out->rotors.push_back(std::move(ro));
  }
  if (r.ok() && obj.contains("surfaces")) {
    const Path spath = JsonFieldReader::Child(where, "surfaces");
    const json& ss = obj["surfaces"];
    if (!ss.is_array()) r.Fail(spath, "must be an array");
    for (size_t i = 0; r.ok() && i < ss.size(); ++i) {
      const json& sj = ss[i];
      const Path p = JsonFieldReader::Child(spath, i);
      r.Keys(sj, p, {"name", "command", "rotor", "position_m", "force_axis", "force", "comment"});
      AirframeSurface s;
      s.name = r.String(sj, p, "name");
      if (r.ok() && s.name.empty()) r.Fail(p, "needs a \"name\"");
      s.command = sj.contains("command") ? r.String(sj, p, "command") : s.name;
      s.rotor = r.String(sj, p, "rotor");
      for (size_t k = 0; r.ok() && k < out->rotors.size(); ++k)
        if (out->rotors[k].name == s.rotor) s.rotor_index = static_cast<int>(k);
      if (r.ok() && s.rotor_index < 0)
        r.Fail(sj.contains("rotor") ? JsonFieldReader::Child(p, "rotor") : p,
               "\"rotor\" must name the rotor whose wake the surface sits in");
      for (const auto& ro : out->rotors)
        if (r.ok() && ro.command == s.command)
          r.Fail(JsonFieldReader::Child(p, "command"), "'" + s.command + "' is a rotor's command");
      if (r.ok() && !sj.contains("position_m")) r.Fail(p, "needs \"position_m\"");
      if (r.ok()) ParseVector(sj["position_m"], JsonFieldReader::Child(p, "position_m"), r, -10.0, 10.0, &s.position_m);
      if (r.ok() && !sj.contains("force_axis")) r.Fail(p, "needs \"force_axis\" (the direction a positive deflection pushes)");
      if (r.ok()) ParseAxis(sj["force_axis"], JsonFieldReader::Child(p, "force_axis"), r, &s.force_axis);
      if (r.ok() && !sj.contains("force")) r.Fail(p, "needs \"force\": {\"file\": model.json, \"component\": ...}");
      if (r.ok()) ParseMap(sj["force"], JsonFieldReader::Child(p, "force"), r, "Fx_upper", &s.force);
      if (!r.ok()) break;
      s.actuator = use_command(s.command);
      out->surfaces.push_back(std::move(s));
    }
  }
  if (r.ok() && out->num_actuators() > kMaxAirframeActuators)
    r.Fail(where, std::to_string(out->num_actuators()) + " actuator commands; at most " +
                      std::to_string(kMaxAirframeActuators) + " are supported (the allocator's command vector)");
  return r.ok();
}

namespace {

// Resolves and checks one map against its model file: the component exists and uses only the
// variables this kind of actuator supplies.
bool ResolveMap(const std::string& what, const std::string& base_dir,
                std::map<std::string, std::shared_ptr<const ModelFile>>* cache, bool surface, ActuatorMap* m,
                std::string* error) {
  namespace fs = std::filesystem;
  fs::path path(m->file);
  if (path.is_relative() && !base_dir.empty()) path = fs::path(base_dir) / path;
  const std::string key = path.lexically_normal().string();
  auto it = cache->find(key);
  if (it == cache->end()) {
    auto model = std::make_shared<ModelFile>();
    std::string e;
    if (!LoadModelFile(key, model.get(), &e)) {
      *error = what + ": " + e;
      return false;
    }
    it = cache->emplace(key, model).first;
  }
  m->model = it->second;
  const ModelFile& mf = *m->model;
  auto c = mf.components.find(m->component);
  if (c == mf.components.end()) {
    std::string have;
    for (const auto& [n, unused] : mf.components) have += (have.empty() ? "" : ", ") + n;
    *error = what + ": " + key + " has no component '" + m->component + "' (it has " + have + ")";
    return false;
  }
  std::string e;
  if (!BuildPolynomial(c->second, mf, &m->poly, &e)) {
    *error = what + ": " + key + ": " + m->component + ": " + e;
    return false;
  }
  const std::vector<std::string> names = mf.variable_names();
  for (int v = 0; v < kMaxVars && v < static_cast<int>(names.size()); ++v) {
    if (!m->poly.Uses(v)) continue;
    if (v == kEta1 || (surface && v == kTheta1)) continue;
    if (names[v] == "vbat") {
      m->vbat_var = v;
      const VariableInfo& vi = mf.auxiliary[v - kNumInputs];
      m->vbat_mid = std::isfinite(vi.seen_min) && std::isfinite(vi.seen_max) ? 0.5 * (vi.seen_min + vi.seen_max)
                    : std::isfinite(vi.min) && std::isfinite(vi.max)         ? 0.5 * (vi.min + vi.max)
                                                                             : std::numeric_limits<double>::quiet_NaN();
      if (!std::isfinite(m->vbat_mid)) {
        *error = what + ": " + key + ": " + m->component + " uses vbat but the file gives no vbat range";
        return false;
      }
      continue;
    }
    *error = what + ": " + key + ": component " + m->component + " uses '" + names[v] + "'; " +
             (surface ? "a surface's map may use only eta1 (its rotor's command), theta1 (its deflection, deg) and vbat"
                      : "a rotor's map may use only eta1 (the rotor's command, 0..1) and vbat (V)");
    return false;
  }
  return true;
}

}  // namespace

bool LoadAirframeMaps(const std::string& base_dir, Airframe* af, std::string* error) {
  std::map<std::string, std::shared_ptr<const ModelFile>> cache;
  for (auto& r : af->rotors) {
    const std::string what = "airframe rotor '" + r.name + "'";
    if (!ResolveMap(what + " thrust", base_dir, &cache, false, &r.thrust, error)) return false;
    if (!std::isfinite(r.torque_per_thrust_m) && !ResolveMap(what + " torque", base_dir, &cache, false, &r.torque, error))
      return false;
    // The thrust must rise with the command above some floor: find the map's minimum on [0, 1]
    // at the middle of its voltage range, then require it to increase from there to 1.
    const double vb = r.thrust.vbat_var >= 0 ? r.thrust.vbat_mid : 0.0;
    constexpr int kGrid = 200;
    int jmin = 0;
    double tmin = r.thrust.Eval(0.0, vb);
    for (int j = 1; j <= kGrid; ++j) {
      const double t = r.thrust.Eval(static_cast<double>(j) / kGrid, vb);
      if (t < tmin) tmin = t, jmin = j;
    }
    r.thrust.eta_floor = static_cast<double>(jmin) / kGrid;
    bool rises = jmin <= kGrid / 2;
    for (int j = jmin + 1; rises && j <= kGrid; ++j)
      rises = r.thrust.Eval(static_cast<double>(j) / kGrid, vb) > r.thrust.Eval(static_cast<double>(j - 1) / kGrid, vb);
    if (!rises) {
      char b[200];
      std::snprintf(b, sizeof b, "%s thrust: %s component %s does not rise with eta1 between %.3f and 1 (at vbat %.2f V)",
                    what.c_str(), r.thrust.file.c_str(), r.thrust.component.c_str(), r.thrust.eta_floor, vb);
      *error = b;
      return false;
    }
  }
  for (auto& s : af->surfaces)
    if (!ResolveMap("airframe surface '" + s.name + "' force", base_dir, &cache, true, &s.force, error)) return false;
  return true;
}

bool LoadAirframeOfPlantFile(const std::string& plant_path, Airframe* out, bool* has_airframe, std::string* error) {
  *out = Airframe{};
  *has_airframe = false;
  std::string text;
  if (!ReadWholeFile(plant_path, &text, error)) return false;
  json doc;
  if (!ParseJsonText(text, plant_path, &doc, error)) return false;
  if (!doc.is_object() || !doc.contains("airframe")) return true;
  JsonFieldReader r(text, plant_path, error);
  try {
    if (!ParseAirframe(doc["airframe"], {"airframe"}, r, out)) return false;
  } catch (const json::exception& e) {
    *error = plant_path + ": malformed airframe: " + e.what();
    return false;
  }
  *has_airframe = true;
  return LoadAirframeMaps(std::filesystem::path(plant_path).parent_path().string(), out, error);
}

double InverseThrust(const AirframeRotor& r, double t, double vbat) noexcept {
  double lo = r.thrust.eta_floor, hi = 1.0;
  if (!(t > r.thrust.Eval(lo, vbat))) return lo;
  if (!(t < r.thrust.Eval(hi, vbat))) return hi;
  for (int k = 0; k < 40; ++k) {
    const double mid = 0.5 * (lo + hi);
    (r.thrust.Eval(mid, vbat) < t ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Eigen::Matrix<double, 6, Eigen::Dynamic> RotorEffectiveness(const Airframe& af, const Eigen::Vector3d& com,
                                                            double thrust_per_rotor_n, double vbat) {
  const int n = static_cast<int>(af.rotors.size());
  Eigen::Matrix<double, 6, Eigen::Dynamic> B(6, n);
  for (int i = 0; i < n; ++i) {
    const AirframeRotor& r = af.rotors[i];
    double k = r.torque_per_thrust_m;
    if (!std::isfinite(k)) {
      const double eta = InverseThrust(r, thrust_per_rotor_n, vbat);
      const double t = r.Thrust(eta, vbat);
      k = t > 0 ? r.DragTorque(eta, vbat, t) / t : 0.0;
    }
    B.block<3, 1>(0, i) = r.axis;
    B.block<3, 1>(3, i) = (r.position_m - com).cross(r.axis) + r.reaction_sign() * k * r.axis;
  }
  return B;
}

}  // namespace flt
