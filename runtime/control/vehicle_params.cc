#include "runtime/control/vehicle_params.h"

#include <cmath>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_text.h"

namespace flt {
namespace {

using nlohmann::json;

class Reader {
 public:
  Reader(const std::string& source, std::string_view text, std::string* error)
      : source_(source), text_(text), error_(error) {}
  bool ok() const { return ok_; }

  // Rejects keys a section does not know: a misspelt gain must not silently fall back.
  void Keys(const json& obj, const std::string& where, const std::set<std::string>& known) {
    if (!ok_) return;
    if (!obj.is_object()) return Fail(where + " must be an object");
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!known.count(it.key())) return Fail("unknown key '" + where + "." + it.key() + "'");
  }
  void Number(const json& obj, const char* key, const std::string& where, double lo, double hi,
              double* out) {
    if (!ok_ || !obj.contains(key)) return;
    const json& v = obj.at(key);
    if (!v.is_number()) return Fail(where + "." + key + " must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)
      return Fail(where + "." + key + " = " + std::to_string(x) + " is outside [" +
                  std::to_string(lo) + ", " + std::to_string(hi) + "]");
    *out = x;
  }
  template <int N>
  void Vector(const json& obj, const char* key, const std::string& where, double lo, double hi,
              Eigen::Matrix<double, N, 1>* out) {
    if (!ok_ || !obj.contains(key)) return;
    const json& v = obj.at(key);
    if (!v.is_array() || static_cast<int>(v.size()) != N)
      return Fail(where + "." + key + " must be an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> r;
    for (int i = 0; i < N; ++i) {
      if (!v[i].is_number()) return Fail(where + "." + key + "[" + std::to_string(i) + "] must be a number");
      r[i] = v[i].get<double>();
      if (!std::isfinite(r[i]) || r[i] < lo || r[i] > hi)
        return Fail(where + "." + key + "[" + std::to_string(i) + "] = " + std::to_string(r[i]) +
                    " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    *out = r;
  }
  // The message starts with the dotted path of the offending key (or "unknown key 'path'"):
  // the error names the line and column of that key in the text, found by walking the path.
  void Fail(const std::string& msg) {
    if (!ok_) return;
    ok_ = false;
    std::string path = msg.substr(0, msg.find(' '));
    if (msg.rfind("unknown key '", 0) == 0) path = msg.substr(13, msg.find('\'', 13) - 13);
    size_t at = std::string::npos, from = 0;
    for (size_t b = 0; b <= path.size();) {
      size_t e = path.find('.', b);
      if (e == std::string::npos) e = path.size();
      std::string part = path.substr(b, e - b);
      part = part.substr(0, part.find('['));
      b = e + 1;
      if (part.empty() || (part == "vehicle" && at == std::string::npos)) continue;
      const size_t f = text_.find("\"" + part + "\"", from);
      if (f == std::string::npos) break;
      at = f;
      from = f + part.size() + 2;
    }
    *error_ = (at == std::string::npos ? source_ : JsonPosition(text_, source_, at)) + ": " + msg;
  }

 private:
  std::string source_;
  std::string_view text_;
  std::string* error_;
  bool ok_ = true;
};

constexpr const char* kActionNames[] = {"none", "fallback-linear", "descend", "blind-descent",
                                       "motors-off", "hand-over"};
constexpr int kConfigurableActions = 5;  // hand-over is the flight stack's, never configured
constexpr const char* kKindNames[] = {"odometry-stale", "state-invalid", "state-out-of-range",
                                     "allocator", "link-loss", "geofence", "operator-stop",
                                     "flight-stack-disarmed", "flight-stack-mode"};
// The kinds vehicle.json "failsafe.actions" may set (the flight stack's decisions are fixed).
constexpr int kConfigurableKinds = static_cast<int>(FailsafeKind::kOperatorStop) + 1;
static_assert(std::size(kKindNames) == static_cast<size_t>(FailsafeKind::kCount));

bool ParseAction(const json& v, FailsafeAction* out) {
  if (!v.is_string()) return false;
  for (int i = 0; i < kConfigurableActions; ++i)
    if (v == kActionNames[i]) {
      *out = static_cast<FailsafeAction>(i);
      return true;
    }
  return false;
}

void ParseFailsafe(const json& f, Reader* r, FailsafeParams* fs) {
  r->Keys(f, "failsafe", {"comment", "odometry_timeout_s", "odometry_rate_min_hz", "link_timeout_s",
                          "startup_timeout_s", "heartbeat_s", "state_max_speed_mps",
                          "state_max_rate_dps", "state_max_tilt_deg", "state_detect_cycles",
                          "geofence_min_m", "geofence_max_m", "alloc_max_failures",
                          "alloc_overrun_share", "descent_rate_mps", "land_z_m", "descent_max_s",
                          "touchdown_s", "blind_thrust_scale", "blind_descent_s", "end_action", "actions"});
  r->Number(f, "odometry_timeout_s", "failsafe", 1e-3, 10.0, &fs->odometry_timeout_s);
  r->Number(f, "odometry_rate_min_hz", "failsafe", 1.0, 1000.0, &fs->odometry_rate_min_hz);
  r->Number(f, "link_timeout_s", "failsafe", 1e-3, 10.0, &fs->link_timeout_s);
  r->Number(f, "startup_timeout_s", "failsafe", 0.1, 600.0, &fs->startup_timeout_s);
  // PX4 switches to offboard only after a second of setpoints (issue 12).
  r->Number(f, "heartbeat_s", "failsafe", 1.0, 10.0, &fs->heartbeat_s);
  r->Number(f, "state_max_speed_mps", "failsafe", 0.1, 100.0, &fs->state_max_speed_mps);
  r->Number(f, "state_max_rate_dps", "failsafe", 1.0, 5000.0, &fs->state_max_rate_dps);
  r->Number(f, "state_max_tilt_deg", "failsafe", 1.0, 180.0, &fs->state_max_tilt_deg);
  double cycles = fs->state_detect_cycles, fails = fs->alloc_max_failures;
  r->Number(f, "state_detect_cycles", "failsafe", 1, 1000, &cycles);
  r->Number(f, "alloc_max_failures", "failsafe", 1, 1000, &fails);
  if (r->ok() && (cycles != std::floor(cycles) || fails != std::floor(fails)))
    r->Fail("failsafe.state_detect_cycles and alloc_max_failures must be whole numbers");
  fs->state_detect_cycles = static_cast<int>(cycles);
  fs->alloc_max_failures = static_cast<int>(fails);
  r->Vector<3>(f, "geofence_min_m", "failsafe", -1e4, 1e4, &fs->geofence_min_m);
  r->Vector<3>(f, "geofence_max_m", "failsafe", -1e4, 1e4, &fs->geofence_max_m);
  r->Number(f, "alloc_overrun_share", "failsafe", 1e-6, 1.0, &fs->alloc_overrun_share);
  r->Number(f, "descent_rate_mps", "failsafe", 0.05, 3.0, &fs->descent_rate_mps);
  r->Number(f, "land_z_m", "failsafe", -1e4, 1e4, &fs->land_z_m);
  r->Number(f, "descent_max_s", "failsafe", 0.1, 600.0, &fs->descent_max_s);
  r->Number(f, "touchdown_s", "failsafe", 0.1, 60.0, &fs->touchdown_s);
  r->Number(f, "blind_thrust_scale", "failsafe", 0.0, 1.0, &fs->blind_thrust_scale);
  r->Number(f, "blind_descent_s", "failsafe", 0.0, 60.0, &fs->blind_descent_s);
  if (r->ok() && f.contains("end_action")) {
    if (!ParseAction(f["end_action"], &fs->end_action) ||
        (fs->end_action != FailsafeAction::kDescend && fs->end_action != FailsafeAction::kMotorsOff))
      r->Fail("failsafe.end_action must be \"descend\" or \"motors-off\"");
  }
  if (r->ok() && f.contains("actions")) {
    const json& a = f["actions"];
    r->Keys(a, "failsafe.actions", std::set<std::string>(std::begin(kKindNames), std::begin(kKindNames) + kConfigurableKinds));
    for (int k = 0; r->ok() && k < kConfigurableKinds; ++k) {
      if (!a.contains(kKindNames[k])) continue;
      FailsafeAction act;
      if (!ParseAction(a[kKindNames[k]], &act) || act == FailsafeAction::kNone)
        return r->Fail(std::string("failsafe.actions.") + kKindNames[k] +
                       " must be one of \"fallback-linear\", \"descend\", \"blind-descent\", \"motors-off\"");
      // Without a trusted state there is nothing to descend on, and only the allocator
      // condition has a linear allocator to fall back to.
      const bool no_state = k == static_cast<int>(FailsafeKind::kOdometryStale) ||
                            k == static_cast<int>(FailsafeKind::kStateInvalid) ||
                            k == static_cast<int>(FailsafeKind::kLinkLoss);
      if ((no_state && (act == FailsafeAction::kDescend || act == FailsafeAction::kFallbackLinear)) ||
          (act == FailsafeAction::kFallbackLinear && k != static_cast<int>(FailsafeKind::kAllocator)))
        return r->Fail(std::string("failsafe.actions.") + kKindNames[k] + " cannot be \"" +
                       kActionNames[static_cast<int>(act)] + "\"" +
                       (no_state ? " (no trusted state: use blind-descent or motors-off)" : ""));
      fs->action[k] = act;
    }
  }
}

void ParsePx4Outputs(const json& o, Reader* r, Px4OutputMap* m) {
  r->Keys(o, "px4_outputs", {"comment", "motor_index", "servo_index", "servo_full_scale_deg",
                             "servo_sign", "motor_min"});
  Eigen::Vector2d mi(m->motor_index[0], m->motor_index[1]);
  Eigen::Vector4d si, fs, sg;
  for (int i = 0; i < 4; ++i) {
    si[i] = m->servo_index[i];
    fs[i] = m->servo_full_scale_deg[i];
    sg[i] = m->servo_sign[i];
  }
  // actuator_motors carries 12 slots, actuator_servos 8.
  r->Vector<2>(o, "motor_index", "px4_outputs", 0, 11, &mi);
  r->Vector<4>(o, "servo_index", "px4_outputs", 0, 7, &si);
  r->Vector<4>(o, "servo_full_scale_deg", "px4_outputs", 1.0, 180.0, &fs);
  r->Vector<4>(o, "servo_sign", "px4_outputs", -1.0, 1.0, &sg);
  r->Number(o, "motor_min", "px4_outputs", 0.0, 0.5, &m->motor_min);
  if (!r->ok()) return;
  for (int i = 0; i < 2; ++i) {
    if (mi[i] != std::floor(mi[i])) return r->Fail("px4_outputs.motor_index must hold whole numbers");
    m->motor_index[i] = static_cast<int>(mi[i]);
  }
  if (m->motor_index[0] == m->motor_index[1]) return r->Fail("px4_outputs.motor_index entries must differ");
  for (int i = 0; i < 4; ++i) {
    if (si[i] != std::floor(si[i])) return r->Fail("px4_outputs.servo_index must hold whole numbers");
    if (sg[i] != 1.0 && sg[i] != -1.0) return r->Fail("px4_outputs.servo_sign entries must be 1 or -1");
    m->servo_index[i] = static_cast<int>(si[i]);
    m->servo_full_scale_deg[i] = fs[i];
    m->servo_sign[i] = sg[i];
    for (int j = 0; j < i; ++j)
      if (m->servo_index[j] == m->servo_index[i]) return r->Fail("px4_outputs.servo_index entries must differ");
  }
}

}  // namespace

const char* ToString(FailsafeAction a) {
  const int i = static_cast<int>(a);
  return i >= 0 && i < static_cast<int>(std::size(kActionNames)) ? kActionNames[i] : "?";
}
const char* ToString(FailsafeKind k) {
  const int i = static_cast<int>(k);
  return i >= 0 && i < static_cast<int>(FailsafeKind::kCount) ? kKindNames[i] : "?";
}

bool ParseVehicleParams(const std::string& text, const std::string& source, VehicleParams* out,
                        std::string* error) {
  json doc;
  if (!ParseJsonText(text, source, &doc, error)) return false;
  VehicleParams p;
  Reader r(source, text, error);
  r.Keys(doc, "vehicle", {"format", "version", "comment", "mass_kg", "inertia_kgm2", "gravity",
                          "control_rate_hz", "geometric", "l1", "failsafe", "px4_outputs"});
  if (r.ok() && doc.contains("format") && doc["format"] != "float-vehicle")
    r.Fail("format must be \"float-vehicle\"");
  r.Number(doc, "mass_kg", "vehicle", 0.005, 100.0, &p.mass_kg);
  Vec3 inertia = p.inertia.diagonal();
  r.Vector<3>(doc, "inertia_kgm2", "vehicle", 1e-7, 100.0, &inertia);
  p.inertia = inertia.asDiagonal();
  r.Number(doc, "gravity", "vehicle", 0.0, 20.0, &p.gravity);
  r.Number(doc, "control_rate_hz", "vehicle", 10.0, 2000.0, &p.control_rate_hz);
  if (r.ok() && doc.contains("geometric")) {
    const json& g = doc["geometric"];
    r.Keys(g, "geometric", {"kp", "kv", "kr", "rate_p", "rate_i", "rate_d", "rate_i_limit",
                            "rate_d_cutoff_hz", "max_accel", "underactuated", "comment"});
    auto& k = p.gains;
    if (r.ok() && g.contains("underactuated")) {
      if (!g["underactuated"].is_boolean()) r.Fail("geometric.underactuated must be true or false");
      else k.underactuated = g["underactuated"].get<bool>();
    }
    r.Vector<3>(g, "kp", "geometric", 0.0, 100.0, &k.kp);
    r.Vector<3>(g, "kv", "geometric", 0.0, 100.0, &k.kv);
    r.Vector<3>(g, "kr", "geometric", 0.0, 100.0, &k.kr);
    r.Vector<3>(g, "rate_p", "geometric", 0.0, 100.0, &k.rate_p);
    r.Vector<3>(g, "rate_i", "geometric", 0.0, 100.0, &k.rate_i);
    r.Vector<3>(g, "rate_d", "geometric", 0.0, 10.0, &k.rate_d);
    r.Vector<3>(g, "rate_i_limit", "geometric", 0.0, 100.0, &k.rate_i_limit);
    r.Number(g, "rate_d_cutoff_hz", "geometric", 0.1, 1000.0, &k.rate_d_cutoff_hz);
    r.Number(g, "max_accel", "geometric", 0.1, 100.0, &k.max_accel);
  }
  if (r.ok() && doc.contains("l1")) {
    const json& l = doc["l1"];
    r.Keys(l, "l1", {"as_poles", "cutoff_hz", "sigma_limit", "predictor_input", "comment"});
    if (r.ok() && l.contains("predictor_input")) {
      const json& v = l["predictor_input"];
      if (v == "achieved") p.l1.predictor_input = PredictorInput::kAchieved;
      else if (v == "requested") p.l1.predictor_input = PredictorInput::kRequested;
      else if (v == "achieved-when-saturated") p.l1.predictor_input = PredictorInput::kAchievedWhenSaturated;
      else r.Fail("l1.predictor_input must be \"achieved\", \"requested\" or \"achieved-when-saturated\"");
    }
    r.Vector<6>(l, "as_poles", "l1", 1e-3, 1e4, &p.l1.as_poles);
    r.Vector<6>(l, "cutoff_hz", "l1", 1e-3, 1e3, &p.l1.cutoff_hz);
    r.Vector<6>(l, "sigma_limit", "l1", 0.0, 1e3, &p.l1.sigma_limit);
  }
  if (r.ok() && doc.contains("failsafe")) ParseFailsafe(doc["failsafe"], &r, &p.failsafe);
  if (r.ok() && doc.contains("px4_outputs")) ParsePx4Outputs(doc["px4_outputs"], &r, &p.px4_outputs);
  if (!r.ok()) return false;
  const FailsafeParams& fs = p.failsafe;
  const double period = 1.0 / p.control_rate_hz;
  for (int i = 0; i < 3; ++i)
    if (!(fs.geofence_min_m[i] < fs.geofence_max_m[i])) {
      r.Fail("failsafe.geofence_min_m[" + std::to_string(i) + "] must be below geofence_max_m");
      return false;
    }
  if (fs.odometry_timeout_s < 2 * period || fs.link_timeout_s < 2 * period) {
    r.Fail(std::string(fs.odometry_timeout_s < 2 * period ? "failsafe.odometry_timeout_s" : "failsafe.link_timeout_s") +
           " must be at least two control periods (" + std::to_string(2 * period) + " s)");
    return false;
  }
  if (fs.odometry_rate_min_hz > p.control_rate_hz * 10) {
    r.Fail("failsafe.odometry_rate_min_hz is implausibly high for the control rate");
    return false;
  }
  // Gains of zero make the position or attitude loop open: refuse rather than fly it.
  for (int i = 0; i < 3; ++i)
    if (p.gains.kp[i] <= 0 || p.gains.kv[i] <= 0 || p.gains.kr[i] <= 0) {
      r.Fail(std::string("geometric.") + (p.gains.kp[i] <= 0 ? "kp" : p.gains.kv[i] <= 0 ? "kv" : "kr") +
             " must be positive in every axis (a zero gain opens the loop)");
      return false;
    }
  const double nyquist = p.control_rate_hz / 2;
  for (int i = 0; i < 6; ++i)
    if (p.l1.cutoff_hz[i] >= nyquist) {
      *error = source + ": l1.cutoff_hz[" + std::to_string(i) + "] must be below the Nyquist rate " +
               std::to_string(nyquist) + " Hz of the control loop";
      return false;
    }
  *out = p;
  return true;
}

bool LoadVehicleParams(const std::string& path, VehicleParams* out, std::string* error) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  return ParseVehicleParams(text, path, out, error);
}

}  // namespace flt
