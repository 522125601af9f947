#include "ident/import/stand_import.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "ident/diagnose/roles.h"
#include "ident/io/bench_log.h"
#include "runtime/model/polynomial.h"

namespace flt {

namespace {

std::string Lower(std::string_view s) {
  std::string o(s);
  for (char& c : o)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return o;
}

// Unit spelled without separators or case: "N·m", "N*m", "N.m", "Nm" -> "nm".
std::string UnitKey(std::string_view u) {
  std::string o;
  for (unsigned char c : u) {
    if ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'))
      o += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  }
  return o;
}

bool IsThrottle(const std::string& d) { return d == "eta1" || d == "eta2"; }
bool IsDeflection(const std::string& d) { return IsInputName(d) && !IsThrottle(d); }

struct Mapping {
  std::string dest, spec;
  std::vector<ColumnTerm> terms;
  std::string conversion;  // for the comment
};

int FindColumn(const StandTable& t, const std::string& key, std::string* error) {
  const std::string k = Lower(key);
  for (size_t i = 0; i < t.columns.size(); ++i) {
    const auto& c = t.columns[i];
    if (Lower(c.header) == k || Lower(c.name) == k || SanitizeName(c.name) == k ||
        SanitizeName(c.name) + "_" + SanitizeName(c.unit) == k)
      return static_cast<int>(i);
  }
  std::vector<int> pre;
  for (size_t i = 0; i < t.columns.size(); ++i)
    if (Lower(t.columns[i].name).rfind(k, 0) == 0) pre.push_back(static_cast<int>(i));
  if (pre.size() == 1) return pre[0];
  std::string names;
  for (const auto& c : t.columns) names += " '" + c.header + "'";
  *error = t.source + ": " + (pre.empty() ? "no column matches '" : "several columns start with '") + key +
           "' (columns:" + names + ")";
  return -1;
}

// "weight[g]/4" -> "weight[g]" and 0.25; "x * 2.5" -> "x" and 2.5. False when the term ends in
// no factor (or in a factor that is not a positive finite number).
bool SplitFactor(std::string* term, double* factor) {
  const auto op = term->find_last_of("*/");
  if (op == std::string::npos || op == 0) return false;
  std::string num = term->substr(op + 1);
  while (!num.empty() && num.front() == ' ') num.erase(num.begin());
  while (!num.empty() && num.back() == ' ') num.pop_back();
  double k = 0;
  const auto [p, ec] = std::from_chars(num.data(), num.data() + num.size(), k);
  if (num.empty() || ec != std::errc() || p != num.data() + num.size() || !(k > 0) || !std::isfinite(k)) return false;
  *factor = (*term)[op] == '/' ? 1 / k : k;
  std::string rest = term->substr(0, op);
  while (!rest.empty() && rest.back() == ' ') rest.pop_back();
  *term = rest;
  return true;
}

bool ParseMapping(const StandTable& t, const std::string& spec, Mapping* m, std::string* error) {
  const auto eq = spec.rfind('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) {
    *error = "--map '" + spec + "': expected SRC=DEST (e.g. \"ESC signal=eta1\", \"T_A+T_B=Fz\")";
    return false;
  }
  m->spec = spec;
  m->dest = spec.substr(eq + 1);
  if (!IsInputName(m->dest) && !IsMeasuredName(m->dest) && m->dest != "t") {
    *error = "--map '" + spec + "': '" + m->dest + "' is not a canonical column (eta1..delta2, Fx..Tz, t)";
    return false;
  }
  return ParseColumnTerms(t, spec.substr(0, eq), &m->terms, error);
}

// The role of an auxiliary column the importer keeps (DESIGN.md "Channel roles"), by what the
// stand measures: the supply voltage and temperatures are conditions; current, power, speeds,
// efficiency and any further force or torque reading are outcomes of the command (responses).
// Unknown columns stay undeclared (diagnose then tests them).
diagnose::Role StandRole(const std::string& column_name) {
  const std::string n = Lower(column_name);
  auto has = [&](const char* w) { return n.find(w) != std::string::npos; };
  if (has("voltage") || has("temp")) return diagnose::Role::kCondition;
  if (has("current") || has("power") || has("speed") || has("rpm") || has("efficiency") || has("thrust") || has("torque"))
    return diagnose::Role::kResponse;
  return diagnose::Role::kUndeclared;
}

// What the importer knows of a stand's export: how to recognise it, its default mapping, the
// names and roles of the channels it keeps, and what the user must know about it.
struct StandFormat {
  struct Channel {
    const char* source;     // the column's name without its unit, lower case
    const char* name;       // the auxiliary channel it becomes
    const char* role_word;  // the word StandRole classifies ("voltage", "current", "rpm", ...)
    bool runtime_vbat;      // the supply voltage the vehicle reads as vbat in flight
    const char* note;       // what it is, for the log's comments ("" when the name says it)
  };
  const char* name;
  std::vector<const char*> needs;  // column names (lower case, without units) that identify it
  std::vector<const char*> default_maps;
  std::vector<Channel> channels;
  std::vector<const char*> notes;  // comments written into every log of this format
};

const std::vector<StandFormat>& Formats() {
  static const std::vector<StandFormat> f = {
      {"rcbenchmark", {"esc signal", "thrust"}, {"Time=t", "ESC signal=eta1", "Thrust=Fz", "Torque=Tz"}, {}, {}},
      // Bitcraze's stand (crazyflie-bitcraze-stand/SOURCE.md): a whole Crazyflie on a load cell,
      // all four motors at one PWM; no time column.
      {"bitcraze",
       {"weight", "pwm", "vbat"},
       {"weight/4=Fz", "pwm/65535=eta1"},
       {{"vbat", "vbat", "voltage", true,
         "the Crazyflie's own battery measurement under load (what its flight logs carry as pwr.vbat), V"},
        {"v", "deck_voltage_v", "voltage", false,
         "the system-id deck's measurement of the same battery voltage at the deck, V (a condition, not the runtime's vbat)"},
        {"i", "deck_current_a", "current", false, "the deck's battery current of the whole vehicle (four motors), A"},
        {"p", "deck_power_w", "power", false, "the deck's electrical power of the whole vehicle, W"}},
       {"Fz is ONE rotor's thrust: the stand measures the thrust of all four motors at one command "
        "(weight, grams-force), Fz = weight * 9.80665e-3 / 4 N",
        "eta1 is the motors' PWM as a fraction of its 16-bit full scale: pwm / 65535",
        "no time column: the rows are the stand's sequential samples in the order measured (its load cell "
        "lags a step of the command by tens of samples)"}},
      {"generic", {}, {}, {}, {}},
  };
  return f;
}

const StandFormat& DetectFormat(const StandTable& t) {
  for (const auto& f : Formats()) {
    bool all = true;
    for (const char* need : f.needs) {
      bool found = false;
      for (const auto& c : t.columns) found |= Lower(c.name) == need;
      all &= found;
    }
    if (all) return f;  // "generic" needs nothing: the last, the fallback
  }
  return Formats().back();
}

// Converts source column `c` to the unit of `dest`; the description goes to *how.
bool ConvertTerm(const StandColumn& c, const std::string& dest, const ImportOptions& opt, double* scale, double* offset,
                 std::string* how, std::string* error) {
  const std::string u = UnitKey(c.unit);
  char b[200];
  *offset = 0;
  if (IsThrottle(dest)) {
    const bool rpm_name = Lower(c.name).find("rpm") != std::string::npos;
    if (c.unit.find('%') != std::string::npos) {
      *scale = 0.01;
      std::snprintf(b, sizeof b, "v / 100 (percent)");
    } else if (u == "us") {
      if (!(opt.pwm_max_us > opt.pwm_min_us)) {
        *error = "PWM range: max must exceed min";
        return false;
      }
      *scale = 1.0 / (opt.pwm_max_us - opt.pwm_min_us);
      *offset = -opt.pwm_min_us * *scale;
      std::snprintf(b, sizeof b, "(v - %g us) / (%g us - %g us)", opt.pwm_min_us, opt.pwm_max_us, opt.pwm_min_us);
    } else if (u == "rpm" || (u.empty() && rpm_name)) {
      if (!(opt.rpm_full > 0)) {
        *error = "column '" + c.header + "' is a speed in RPM: give --rpm-full (the RPM that counts as throttle 1)";
        return false;
      }
      *scale = 1.0 / opt.rpm_full;
      std::snprintf(b, sizeof b, "v / %g RPM (rotor speed as the throttle variable)", opt.rpm_full);
    } else if (u.empty()) {
      *scale = 1;
      std::snprintf(b, sizeof b, "as is (a fraction)");
    } else {
      *error = "column '" + c.header + "': no throttle conversion from unit '" + c.unit + "' (us, %, RPM or a fraction)";
      return false;
    }
    *how = b;
    return true;
  }
  const std::string canon = dest == "t" ? "s" : UnitOf(dest);
  if (!UnitFactor(dest, c.unit, scale)) {
    *error = "column '" + c.header + "': cannot convert unit '" + c.unit + "' to " + canon + " for " + dest +
             (c.unit.empty() ? " (the header states no unit)" : "");
    return false;
  }
  std::snprintf(b, sizeof b, "v * %.10g (%s -> %s)", *scale, c.unit.c_str(), canon.c_str());
  *how = b;
  return true;
}

}  // namespace

bool ParseColumnTerms(const StandTable& t, const std::string& src, std::vector<ColumnTerm>* terms, std::string* error) {
  terms->clear();
  // A header containing '+', '-', '*' or '/' itself still matches as a whole.
  std::string tmp;
  if (const int whole = FindColumn(t, src, &tmp); whole >= 0) {
    terms->push_back({1, whole, 1});
    return true;
  }
  // Split on + and - that separate terms (a '-' inside a name like "T-A" needs the full header;
  // the sign of an exponent, "1e-3", is not a separator).
  std::string cur;
  double sign = 1;
  auto flush = [&]() -> bool {
    std::string s = cur;
    while (!s.empty() && s.front() == ' ') s.erase(s.begin());
    while (!s.empty() && s.back() == ' ') s.pop_back();
    if (s.empty()) {
      *error = "'" + src + "': empty term";
      return false;
    }
    double factor = 1;
    std::string e;
    int c = FindColumn(t, s, &e);
    if (c < 0 && SplitFactor(&s, &factor)) c = FindColumn(t, s, &e);
    if (c < 0) {
      *error = e;
      return false;
    }
    terms->push_back({sign, c, factor});
    cur.clear();
    return true;
  };
  int depth = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    const char ch = src[i];
    if (ch == '(' || ch == '[') ++depth;
    if (ch == ')' || ch == ']') --depth;
    const bool exponent = i >= 2 && (src[i - 1] == 'e' || src[i - 1] == 'E') && src[i - 2] >= '0' && src[i - 2] <= '9' &&
                          cur.find_first_of("*/") != std::string::npos;
    if ((ch == '+' || ch == '-') && depth == 0 && !cur.empty() && !exponent) {
      if (!flush()) return false;
      sign = ch == '+' ? 1 : -1;
      continue;
    }
    cur += ch;
  }
  return flush();
}

bool UnitFactor(const std::string& dest, const std::string& unit, double* f) {
  const std::string u = UnitKey(unit);
  static const std::map<std::string, double> force = {{"n", 1},        {"mn", 1e-3},     {"gf", 9.80665e-3},
                                                      {"g", 9.80665e-3}, {"kgf", 9.80665}, {"kg", 9.80665},
                                                      {"lbf", 4.4482216152605}, {"ozf", 0.27801385095378125}};
  static const std::map<std::string, double> torque = {{"nm", 1},          {"nmm", 1e-3},       {"kgfcm", 0.0980665},
                                                       {"ozfin", 0.0070615518333333}, {"lbfin", 0.1129848290276167},
                                                       {"lbfft", 1.3558179483314004}};
  static const std::map<std::string, double> angle = {{"deg", 1}, {"", 1}, {"rad", 57.29577951308232}};
  static const std::map<std::string, double> time = {{"s", 1}, {"ms", 1e-3}, {"min", 60}};
  const std::map<std::string, double>* m = nullptr;
  if (dest == "Fx" || dest == "Fy" || dest == "Fz") m = &force;
  if (dest == "Tx" || dest == "Ty" || dest == "Tz") m = &torque;
  if (IsDeflection(dest)) m = &angle;
  if (dest == "t") m = &time;
  if (!m) return false;
  const auto it = m->find(u);
  if (it == m->end()) return false;
  *f = it->second;
  return true;
}

bool ImportStandExport(std::string_view text, const std::string& source, const ImportOptions& opt, ImportResult* out,
                       std::string* error) {
  *out = ImportResult{};
  StandTable t;
  if (!ParseStandTable(text, source, &t, error)) return false;
  const StandFormat& format = DetectFormat(t);
  out->format = format.name;

  // Mappings: defaults of the format, replaced by explicit ones with the same destination.
  std::vector<std::string> specs;
  std::set<std::string> explicit_dest;
  for (const auto& s : opt.maps) explicit_dest.insert(s.substr(s.rfind('=') + 1));
  if (opt.defaults) {
    for (const char* d : format.default_maps) {
      const std::string s = d;
      const std::string dest = s.substr(s.rfind('=') + 1);
      std::string e;
      Mapping probe;  // a default whose source column this export lacks (Torque) is left out
      if (explicit_dest.count(dest) || !ParseMapping(t, s, &probe, &e)) continue;
      specs.push_back(s);
    }
  }
  for (const auto& s : opt.maps) specs.push_back(s);
  std::vector<Mapping> maps;
  std::set<std::string> dests;
  std::set<int> used;
  for (const auto& s : specs) {
    Mapping m;
    if (!ParseMapping(t, s, &m, error)) return false;
    if (!dests.insert(m.dest).second) {
      *error = "--map: '" + m.dest + "' is mapped twice";
      return false;
    }
    maps.push_back(std::move(m));
  }
  if (!dests.count("eta1")) {
    std::string names;
    for (const auto& c : t.columns) names += " '" + c.header + "'";
    *error = source + ": no column maps to eta1: pass --map SRC=eta1 (columns:" + names + ")";
    return false;
  }
  bool measured = false;
  for (const auto& d : dests) measured |= IsMeasuredName(d);
  if (!measured) {
    *error = source + ": no column maps to a measured force or torque (Fx..Tz): pass e.g. --map \"Thrust=Fz\"";
    return false;
  }

  const size_t n = t.rows();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out->comments.push_back("imported from " + source + " by float-ident import (format " + out->format + ")");
  for (const char* note : format.notes) out->comments.push_back(note);
  std::vector<std::string> units;
  std::vector<std::pair<std::string, diagnose::Role>> roles;
  std::map<std::string, std::string> runtime_names;
  // Canonical columns in DESIGN.md order.
  std::vector<std::string> order = {"t"};
  for (const auto* nm : kInputNames) order.push_back(nm);
  for (const auto& nm : kMeasuredNames) order.push_back(nm);
  for (const auto& d : order) {
    auto it = std::find_if(maps.begin(), maps.end(), [&](const Mapping& m) { return m.dest == d; });
    if (it == maps.end()) continue;
    std::vector<double> v(n, 0.0);
    std::string how;
    for (const auto& term : it->terms) {
      const StandColumn& c = t.columns[term.col];
      if (c.kind != StandColumn::kNumeric) {
        *error = source + ": column '" + c.header + "' mapped to " + d + " is " +
                 (c.kind == StandColumn::kEmpty ? "empty" : "text (line " + std::to_string(c.first_text_line) + ")");
        return false;
      }
      double scale, offset;
      std::string h;
      if (!ConvertTerm(c, d, opt, &scale, &offset, &h, error)) return false;
      for (size_t r = 0; r < n; ++r)
        v[r] += term.sign * term.factor * (c.values[r] * scale + offset);  // NaN stays NaN
      if (term.factor != 1) {
        char f[64];
        std::snprintf(f, sizeof f, term.factor < 1 ? ", / %.10g" : ", * %.10g",
                      term.factor < 1 ? 1 / term.factor : term.factor);
        h += f;
      }
      how += std::string(how.empty() ? (term.sign < 0 ? "-" : "") : (term.sign < 0 ? " - " : " + ")) + "'" + c.header +
             "': " + h;
      used.insert(term.col);
    }
    // Inputs outside their physical range: name the source row and the option that fixes it.
    if (IsInputName(d)) {
      const double lo = IsThrottle(d) ? 0.0 : -kMaxDeflectionDeg, hi = IsThrottle(d) ? 1.0 : kMaxDeflectionDeg;
      for (size_t r = 0; r < n; ++r) {
        if (std::isnan(v[r])) {
          *error = source + ":" + std::to_string(t.line_of_row[r]) + ": " + d + " is empty in this row (every row needs its inputs)";
          return false;
        }
        if (v[r] < lo || v[r] > hi) {
          char b[160];
          std::snprintf(b, sizeof b, ": %s = %.6g is outside [%g, %g]", d.c_str(), v[r], lo, hi);
          *error = source + ":" + std::to_string(t.line_of_row[r]) + b + " (from " + how +
                   (IsThrottle(d) ? "; check --pwm-min/--pwm-max or --rpm-full)" : ")");
          return false;
        }
      }
    }
    out->comments.push_back(d + " <- " + how);
    if (d == "t") roles.push_back({d, diagnose::Role::kCondition});
    out->log.add_column(d, std::move(v));
    units.push_back(d + " " + (d == "t" ? "s" : UnitOf(d) == "1" ? "fraction" : UnitOf(d)));
  }
  // Every other numeric column travels as an auxiliary channel.
  std::set<std::string> names(order.begin(), order.end());
  std::vector<std::string> dropped;
  for (size_t i = 0; i < t.columns.size(); ++i) {
    const StandColumn& c = t.columns[i];
    if (used.count(static_cast<int>(i))) continue;
    if (c.kind != StandColumn::kNumeric) {
      dropped.push_back("'" + c.header + "' (" + (c.kind == StandColumn::kEmpty ? "empty" : "text") + ")");
      continue;
    }
    const StandFormat::Channel* known = nullptr;
    for (const auto& k : format.channels)
      if (Lower(c.name) == k.source) known = &k;
    std::string name = known ? std::string(known->name)
                             : SanitizeName(c.name) + (c.unit.empty() ? "" : "_" + SanitizeName(c.unit));
    for (int k = 2; names.count(name); ++k) name = SanitizeName(c.name) + "_" + std::to_string(k);
    names.insert(name);
    roles.push_back({name, StandRole(known ? std::string(known->role_word) : c.name)});
    // The stand's supply voltage is what the vehicle reads as vbat in flight.
    if (known ? known->runtime_vbat : Lower(c.name) == "voltage" && UnitKey(c.unit) == "v") runtime_names[name] = "vbat";
    if (known && known->note[0]) out->comments.push_back(name + ": " + known->note);
    out->log.add_column(name, c.values);
    units.push_back(name + " " + (c.unit.empty() ? "(none)" : c.unit) + " ('" + c.header + "')");
  }
  std::string u = "units:";
  for (size_t i = 0; i < units.size(); ++i) u += (i ? ", " : " ") + units[i];
  out->comments.push_back(u);
  for (const auto& c : diagnose::FormatRoleComments(roles, runtime_names)) out->comments.push_back(c);
  if (!dropped.empty()) {
    std::string d = "dropped:";
    for (const auto& s : dropped) d += " " + s;
    out->comments.push_back(d);
    out->notes.push_back(d);
  }
  out->log.source = source;
  out->log.line_of_row = t.line_of_row;
  (void)nan;
  return true;
}

}  // namespace flt
