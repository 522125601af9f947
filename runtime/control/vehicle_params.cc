#include "runtime/control/vehicle_params.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "runtime/io/atomic_file.h"
#include "runtime/io/json_text.h"

namespace flt {
namespace {

using nlohmann::json;

class Reader {
 public:
  Reader(const std::string& source, std::string* error) : source_(source), error_(error) {}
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
  void Fail(const std::string& msg) {
    if (!ok_) return;
    ok_ = false;
    *error_ = source_ + ": " + msg;
  }

 private:
  std::string source_;
  std::string* error_;
  bool ok_ = true;
};

}  // namespace

bool ParseVehicleParams(const std::string& text, const std::string& source, VehicleParams* out,
                        std::string* error) {
  json doc;
  if (!ParseJsonText(text, source, &doc, error)) return false;
  VehicleParams p;
  Reader r(source, error);
  r.Keys(doc, "vehicle", {"format", "version", "comment", "mass_kg", "inertia_kgm2", "gravity",
                          "control_rate_hz", "geometric", "l1"});
  if (r.ok() && doc.contains("format") && doc["format"] != "float-vehicle")
    r.Fail("format must be \"float-vehicle\"");
  r.Number(doc, "mass_kg", "vehicle", 0.05, 100.0, &p.mass_kg);
  Vec3 inertia = p.inertia.diagonal();
  r.Vector<3>(doc, "inertia_kgm2", "vehicle", 1e-5, 100.0, &inertia);
  p.inertia = inertia.asDiagonal();
  r.Number(doc, "gravity", "vehicle", 0.0, 20.0, &p.gravity);
  r.Number(doc, "control_rate_hz", "vehicle", 10.0, 2000.0, &p.control_rate_hz);
  if (r.ok() && doc.contains("geometric")) {
    const json& g = doc["geometric"];
    r.Keys(g, "geometric", {"kp", "kv", "kr", "rate_p", "rate_i", "rate_d", "rate_i_limit",
                            "rate_d_cutoff_hz", "max_accel", "comment"});
    auto& k = p.gains;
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
  if (!r.ok()) return false;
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
