// Any delimited table -> the flight-log contract, by --map SRC=DEST (SRC as in float-ident
// import: a column, a sum/difference, a factor). DEST: a contract column (t, x y z, vx vy vz,
// qw qx qy qz, wx wy wz, vbat, imu_ax..az), the gyro imu_wx..wz, a reference x_ref..z_ref, or a
// command u_<actuator>. Units from the header ("acc_x (g)", "t [ms]") are converted to the
// contract's; frames by --world/--body/--rates-world (frames.h); quaternion parts are mapped by
// name, so a scalar-last source needs no option. Unmapped columns
// are dropped and listed.
#include <cstdio>
#include <map>
#include <set>

#include "ident/flightlog/flight_import.h"
#include "ident/import/stand_import.h"
#include "ident/import/stand_table.h"

namespace flt::flightlog {

namespace {

// The quantity (FlightUnitFactor) of a destination, "" when it is not one.
std::string QuantityOf(const std::string& d) {
  if (d == "t") return "s";
  if (d == "x" || d == "y" || d == "z" || d == "x_ref" || d == "y_ref" || d == "z_ref") return "m";
  if (d == "vx" || d == "vy" || d == "vz") return "m/s";
  if (d == "qw" || d == "qx" || d == "qy" || d == "qz") return "1";
  if (d == "wx" || d == "wy" || d == "wz" || d == "imu_wx" || d == "imu_wy" || d == "imu_wz") return "rad/s";
  if (d == "imu_ax" || d == "imu_ay" || d == "imu_az") return "m/s^2";
  if (d == "vbat") return "V";
  if (d.size() > 2 && d.rfind("u_", 0) == 0) return "command";
  return "";
}

}  // namespace

bool ImportGenericFlight(std::string_view text, const std::string& source, const FlightImportOptions& opt,
                         FlightImport* out, std::string* error) {
  StandTable t;
  if (!ParseStandTable(text, source, &t, error)) return false;
  if (opt.maps.empty()) {
    std::string names;
    for (const auto& c : t.columns) names += " '" + c.header + "'";
    *error = source + ": generic needs --map SRC=DEST for each contract column it has (columns:" + names + ")";
    return false;
  }
  const size_t n = t.rows();
  std::map<std::string, std::vector<double>> v;
  std::set<int> used;
  std::vector<std::string> conv;
  for (const auto& spec : opt.maps) {
    const auto eq = spec.rfind('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) {
      *error = "--map '" + spec + "': expected SRC=DEST (e.g. \"acc_x=imu_ax\", \"time (ms)=t\")";
      return false;
    }
    const std::string dest = spec.substr(eq + 1), src = spec.substr(0, eq);
    const std::string qty = QuantityOf(dest);
    if (qty.empty()) {
      *error = "--map '" + spec + "': '" + dest + "' is not a flight-log column (t x y z vx vy vz qw qx qy qz wx wy wz "
               "vbat imu_ax imu_ay imu_az imu_wx imu_wy imu_wz x_ref y_ref z_ref u_<actuator>)";
      return false;
    }
    if (v.count(dest)) {
      *error = "--map: '" + dest + "' is mapped twice";
      return false;
    }
    std::vector<ColumnTerm> terms;
    if (!ParseColumnTerms(t, src, &terms, error)) {
      *error = "--map '" + spec + "': " + *error;
      return false;
    }
    std::vector<double> col(n, 0.0);
    std::string how;
    for (const auto& term : terms) {
      const StandColumn& c = t.columns[term.col];
      if (c.kind != StandColumn::kNumeric) {
        *error = source + ": column '" + c.header + "' mapped to " + dest + " is " +
                 (c.kind == StandColumn::kEmpty ? "empty" : "text (line " + std::to_string(c.first_text_line) + ")");
        return false;
      }
      double scale = 1, offset = 0;
      if (qty == "command") {
        std::string u = c.unit;
        if (u == "%") scale = 0.01;
        else if (u == "us") {
          if (!(opt.pwm_max_us > opt.pwm_min_us)) {
            *error = "--pwm-max must exceed --pwm-min";
            return false;
          }
          scale = 1 / (opt.pwm_max_us - opt.pwm_min_us);
          offset = -opt.pwm_min_us * scale;
        } else if (!u.empty()) {
          *error = "--map '" + spec + "': a command in '" + u + "' (a fraction, %, or us; a PWM count: \"pwm/65535=" + dest + "\")";
          return false;
        }
      } else if (!FlightUnitFactor(qty, c.unit, &scale)) {
        *error = "--map '" + spec + "': column '" + c.header + "' in '" + c.unit + "' cannot be converted to " + qty;
        return false;
      }
      for (size_t r = 0; r < n; ++r) col[r] += term.sign * term.factor * (c.values[r] * scale + offset);
      char b[96];
      std::snprintf(b, sizeof b, " x %.10g%s", scale * term.factor, offset != 0 ? " + offset" : "");
      how += (how.empty() ? "" : term.sign < 0 ? " - " : " + ") + ("'" + c.header + "'") + b;
      used.insert(term.col);
    }
    for (size_t r = 0; r < n; ++r)
      if (!std::isfinite(col[r])) {
        *error = source + ":" + std::to_string(t.line_of_row[r]) + ": " + dest + " (from '" + src + "') is empty";
        return false;
      }
    conv.push_back(dest + " <-" + how);
    v[dest] = std::move(col);
  }
  if (!v.count("t")) {
    *error = source + ": no column maps to t (pass e.g. --map \"time (s)=t\")";
    return false;
  }
  auto has3 = [&](const char* a, const char* b, const char* c) { return v.count(a) && v.count(b) && v.count(c); };
  for (const char* g : {"x", "v", "w", "imu_a", "imu_w"}) {
    const std::string p = g;
    const std::string a = p == "x" ? "x" : p + "x", b = p == "x" ? "y" : p + "y", c = p == "x" ? "z" : p + "z";
    if ((v.count(a) || v.count(b) || v.count(c)) && !has3(a.c_str(), b.c_str(), c.c_str())) {
      *error = "--map: " + a + " " + b + " " + c + " are a vector: map all three or none";
      return false;
    }
  }
  const bool quat = v.count("qw") || v.count("qx") || v.count("qy") || v.count("qz");
  if (quat && !(v.count("qw") && v.count("qx") && v.count("qy") && v.count("qz"))) {
    *error = "--map: qw qx qy qz are one quaternion: map all four or none";
    return false;
  }
  if (opt.rates_in_world && v.count("wx") && !quat) {
    *error = "--rates-world needs the attitude (qw qx qy qz) to rotate the rates into the body frame";
    return false;
  }
  // Frames, in one pass per row.
  for (size_t r = 0; r < n; ++r) {
    Eigen::Quaterniond q(1, 0, 0, 0);
    if (quat) {
      // Mapped by name, so a scalar-last source needs no reordering ("quat_w=qw").
      q = QuatToOurs(opt.world, opt.body, Eigen::Quaterniond(v["qw"][r], v["qx"][r], v["qy"][r], v["qz"][r]));
      v["qw"][r] = q.w(), v["qx"][r] = q.x(), v["qy"][r] = q.y(), v["qz"][r] = q.z();
    }
    auto apply = [&](const char* a, const char* b, const char* c, auto&& f) {
      if (!has3(a, b, c)) return;
      const Eigen::Vector3d o = f(Eigen::Vector3d(v[a][r], v[b][r], v[c][r]));
      v[a][r] = o.x(), v[b][r] = o.y(), v[c][r] = o.z();
    };
    apply("x", "y", "z", [&](const Eigen::Vector3d& p) { return WorldToOurs(opt.world, p); });
    apply("x_ref", "y_ref", "z_ref", [&](const Eigen::Vector3d& p) { return WorldToOurs(opt.world, p); });
    apply("vx", "vy", "vz", [&](const Eigen::Vector3d& p) { return WorldToOurs(opt.world, p); });
    apply("wx", "wy", "wz", [&](const Eigen::Vector3d& p) {
      return opt.rates_in_world ? WorldVectorToBody(q, WorldToOurs(opt.world, p)) : BodyToOurs(opt.body, p);
    });
    apply("imu_ax", "imu_ay", "imu_az", [&](const Eigen::Vector3d& p) { return BodyToOurs(opt.body, p); });
    apply("imu_wx", "imu_wy", "imu_wz", [&](const Eigen::Vector3d& p) { return BodyToOurs(opt.body, p); });
  }
  CsvTable& o = out->log;
  for (const char* c : {"t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz", "x_ref", "y_ref", "z_ref"})
    if (v.count(c)) o.add_column(c, v[c]);
  for (auto& [name, col] : v)
    if (name.rfind("u_", 0) == 0) o.add_column(name, col);
  for (const char* c : {"vbat", "imu_ax", "imu_ay", "imu_az", "imu_wx", "imu_wy", "imu_wz"})
    if (v.count(c)) o.add_column(c, v[c]);
  o.line_of_row = t.line_of_row;
  auto& cm = out->comments;
  cm.push_back("imported from " + source + " by float-ident import-flight generic");
  std::string cv = "conversions:";
  for (const auto& c : conv) cv += " " + c + ";";
  cm.push_back(cv);
  cm.push_back(std::string("source frames: world ") + (opt.world == WorldFrame::kNed ? "NED" : "z up") + ", body " +
               (opt.body == BodyFrame::kFrd ? "FRD" : "FLU") + (opt.rates_in_world ? ", rates in the world frame" : ""));
  std::string dropped;
  for (size_t i = 0; i < t.columns.size(); ++i)
    if (!used.count(static_cast<int>(i))) dropped += " '" + t.columns[i].header + "'";
  if (!dropped.empty()) cm.push_back("dropped (not mapped):" + dropped);
  out->latency_how = "the source does not say";
  return true;
}

}  // namespace flt::flightlog
