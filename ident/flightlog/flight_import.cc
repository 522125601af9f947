#include "ident/flightlog/flight_import.h"

#include <algorithm>
#include <cstdio>
#include <map>

#include "ident/diagnose/roles.h"

namespace flt::flightlog {

namespace {

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

const std::vector<std::string>& FlightFormats() {
  static const std::vector<std::string> f = {"nanobench", "cfusd", "ulog", "generic"};
  return f;
}

const std::vector<std::string>& ContractColumns() {
  static const std::vector<std::string> c = {"t",  "x",  "y",  "z",  "vx", "vy", "vz",   "qw",     "qx",     "qy",
                                             "qz", "wx", "wy", "wz", "vbat", "imu_ax", "imu_ay", "imu_az"};
  return c;
}

std::vector<bool> InAir(const CsvTable& log, const std::vector<std::string>& rotors, double min_command) {
  const size_t n = log.rows();
  std::vector<bool> air(n, false);
  if (!log.has("t") || rotors.empty()) return air;
  const auto& t = log.col("t");
  auto on = [&](size_t r) {
    for (const auto& c : rotors)
      if (!(log.col(c)[r] > min_command)) return false;
    return true;
  };
  double t_on = INFINITY, t_off = -INFINITY;
  std::vector<double> ground;
  for (size_t r = 0; r < n; ++r) {
    if (on(r)) {
      t_on = std::min(t_on, t[r]);
      t_off = std::max(t_off, t[r]);
    } else if (!std::isfinite(t_on) && log.has("z")) {
      ground.push_back(log.col("z")[r]);
    }
  }
  const double z0 = !log.has("z") ? std::nan("") : ground.empty() ? log.col("z")[0] : Median(ground);
  const bool have_z = std::isfinite(z0);
  auto high = [&](size_t r) { return have_z ? log.col("z")[r] > z0 + 0.1 : t[r] >= t_on + 1 && t[r] <= t_off - 1; };
  for (size_t r = 0; r < n; ++r) air[r] = on(r) && high(r);
  // A rotor that dips to idle for a moment while the vehicle stays up (a hard correction, an
  // oscillation) has not landed: such gaps shorter than kDipS are in the air.
  constexpr double kDipS = 1.0;
  for (size_t r = 1; r < n;) {
    if (air[r] || !air[r - 1]) {
      ++r;
      continue;
    }
    size_t e = r;
    bool up = true;
    while (e < n && !air[e]) up = up && high(e), ++e;
    if (e < n && up && t[e] - t[r - 1] < kDipS)
      for (size_t k = r; k < e; ++k) air[k] = true;
    r = e;
  }
  return air;
}

FlightSummary Summarise(const CsvTable& log) {
  FlightSummary s;
  s.rows = log.rows();
  if (s.rows == 0 || !log.has("t")) return s;
  const auto& t = log.col("t");
  s.duration_s = t.back() - t.front();
  std::vector<double> dt;
  for (size_t i = 1; i < t.size(); ++i) dt.push_back(t[i] - t[i - 1]);
  const double med = Median(dt);
  if (med > 0) {
    s.rate_hz = 1 / med;
    for (double d : dt)
      if (d > 1.5 * med) {
        ++s.gaps;
        s.max_gap_s = std::max(s.max_gap_s, d);
      }
  }
  if (log.has("vbat")) {
    for (double v : log.col("vbat"))
      if (std::isfinite(v)) {
        s.vbat_min = std::isnan(s.vbat_min) ? v : std::min(s.vbat_min, v);
        s.vbat_max = std::isnan(s.vbat_max) ? v : std::max(s.vbat_max, v);
      }
  }
  std::vector<const std::vector<double>*> u;
  for (size_t c = 0; c < log.names.size(); ++c)
    if (log.names[c].rfind("u_", 0) == 0) u.push_back(&log.cols[c]);
  s.commands = static_cast<int>(u.size());
  if (u.empty()) return s;
  const bool has_v = log.has("vx") && log.has("vy") && log.has("vz");
  const bool has_f = log.has("imu_ax") && log.has("imu_ay") && log.has("imu_az");
  const std::string w = log.has("imu_wx") && log.has("imu_wy") && log.has("imu_wz") ? "imu_w" : "w";
  const bool has_w = log.has(w + "x") && log.has(w + "y") && log.has(w + "z");
  std::vector<std::string> rotors;
  for (const auto& nm : log.names)
    if (nm.rfind("u_", 0) == 0) rotors.push_back(nm);
  const std::vector<bool> air = InAir(log, rotors, 0.05);
  std::vector<double> hover;
  for (size_t r = 0; r < s.rows; ++r) {
    double m = 0;
    for (const auto* c : u) m += (*c)[r];
    m /= static_cast<double>(u.size());
    if (!air[r]) continue;
    if (has_v && std::hypot(log.col("vx")[r], log.col("vy")[r], log.col("vz")[r]) > 0.1) continue;
    if (has_f && std::abs(std::hypot(log.col("imu_ax")[r], log.col("imu_ay")[r], log.col("imu_az")[r]) -
                          kStandardGravity) > 0.03 * kStandardGravity)
      continue;
    if (has_w &&
        std::hypot(log.col(w + "x")[r], log.col(w + "y")[r], log.col(w + "z")[r]) > 0.3)
      continue;
    if (!has_v && !has_f) continue;  // nothing says it is a hover
    hover.push_back(m);
  }
  s.hover_rows = static_cast<int>(hover.size());
  s.hover_command = Median(hover);
  return s;
}

std::string FormatSummary(const FlightSummary& s) {
  char b[512];
  std::snprintf(b, sizeof b,
                "%zu rows, %.2f s at %.1f Hz (median interval), %d gaps over 1.5x it (longest %.3f s), vbat %s, "
                "%d commands, hover command %s over %d rows",
                s.rows, s.duration_s, s.rate_hz, s.gaps, s.max_gap_s,
                std::isnan(s.vbat_min) ? "absent" : (Fmt("%.2f", s.vbat_min) + "-" + Fmt("%.2f V", s.vbat_max)).c_str(),
                s.commands, std::isnan(s.hover_command) ? "n/a" : Fmt("%.4f", s.hover_command).c_str(), s.hover_rows);
  return b;
}

bool EstimateStateLatency(const CsvTable& log, double* latency_s, double* correlation, std::string* why) {
  for (const char* c : {"t", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "imu_ax", "imu_ay", "imu_az"})
    if (!log.has(c)) {
      *why = std::string("no '") + c + "' column to align the state with the IMU";
      return false;
    }
  const size_t n = log.rows();
  const auto& t = log.col("t");
  if (n < 200) {
    *why = "too few rows to align the state with the IMU";
    return false;
  }
  std::vector<double> dt;
  for (size_t i = 1; i < n; ++i) dt.push_back(t[i] - t[i - 1]);
  const double h = Median(dt);
  if (!(h > 0)) {
    *why = "no positive row interval";
    return false;
  }
  // Specific force from the state (central differences), in the body frame, against the IMU's.
  std::vector<Eigen::Vector3d> fs(n, Eigen::Vector3d::Constant(std::nan(""))), fi(n);
  for (size_t i = 0; i < n; ++i)
    fi[i] = {log.col("imu_ax")[i], log.col("imu_ay")[i], log.col("imu_az")[i]};
  for (size_t i = 1; i + 1 < n; ++i) {
    const double d = t[i + 1] - t[i - 1];
    if (!(d > 0)) continue;
    const Eigen::Vector3d a((log.col("vx")[i + 1] - log.col("vx")[i - 1]) / d,
                            (log.col("vy")[i + 1] - log.col("vy")[i - 1]) / d,
                            (log.col("vz")[i + 1] - log.col("vz")[i - 1]) / d);
    const Eigen::Quaterniond q(log.col("qw")[i], log.col("qx")[i], log.col("qy")[i], log.col("qz")[i]);
    fs[i] = WorldVectorToBody(q.normalized(), a + Eigen::Vector3d(0, 0, kStandardGravity));
  }
  // Both through the same centred moving average of ~0.1 s (the IMU's vibration and the
  // differentiation's noise are above what a lag of tens of ms shows in), and only the rows in
  // flight (every command above 0.05, where the log has commands).
  const int hw = std::max(1, static_cast<int>(std::lround(0.05 / h)));
  auto smooth = [&](std::vector<Eigen::Vector3d>* v) {
    std::vector<Eigen::Vector3d> o(n, Eigen::Vector3d::Constant(std::nan("")));
    for (size_t i = hw; i + hw < n; ++i) {
      Eigen::Vector3d s = Eigen::Vector3d::Zero();
      for (size_t j = i - hw; j <= i + hw; ++j) s += (*v)[j];
      o[i] = s / (2 * hw + 1);
    }
    *v = std::move(o);
  };
  smooth(&fs);
  smooth(&fi);
  std::vector<const std::vector<double>*> u;
  for (size_t c = 0; c < log.names.size(); ++c)
    if (log.names[c].rfind("u_", 0) == 0) u.push_back(&log.cols[c]);
  for (size_t i = 0; i < n; ++i)
    for (const auto* c : u)
      if (!((*c)[i] > 0.05)) fs[i] = Eigen::Vector3d::Constant(std::nan(""));
  // Correlation of the two (each axis centred) at lag k rows: the state at row i+k against the
  // IMU at row i; a positive best lag means the state comes late.
  const int kmax = static_cast<int>(std::lround(0.2 / h));
  Eigen::Vector3d ms = Eigen::Vector3d::Zero(), mi = Eigen::Vector3d::Zero();
  int cnt = 0;
  for (size_t i = 0; i < n; ++i)
    if (fs[i].allFinite() && fi[i].allFinite()) ms += fs[i], mi += fi[i], ++cnt;
  if (cnt < 100) {
    *why = "too few rows with both the state and the IMU";
    return false;
  }
  ms /= cnt;
  mi /= cnt;
  auto corr = [&](int k) {
    double sxy = 0, sxx = 0, syy = 0;
    for (size_t i = 0; i < n; ++i) {
      const long j = static_cast<long>(i) + k;
      if (j < 0 || j >= static_cast<long>(n) || !fs[j].allFinite() || !fi[i].allFinite()) continue;
      const Eigen::Vector3d a = fs[j] - ms, b = fi[i] - mi;
      sxy += a.dot(b);
      sxx += a.squaredNorm();
      syy += b.squaredNorm();
    }
    return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0.0;
  };
  double best = -2;
  int best_k = 0;
  for (int k = -kmax; k <= kmax; ++k) {
    const double r = corr(k);
    if (r > best) best = r, best_k = k;
  }
  *correlation = best;
  if (best < 0.5) {
    *why = "the state's and the IMU's specific force correlate at most " + Fmt("%.2f", best) + " over +-0.2 s";
    return false;
  }
  if (std::abs(best_k) == kmax) {
    *why = "the best alignment of state and IMU is at the edge of the +-0.2 s search";
    return false;
  }
  // The peak between rows: the vertex of the parabola through the three best lags.
  const double rm = corr(best_k - 1), rp = corr(best_k + 1), den = rm - 2 * best + rp;
  const double frac = den < 0 ? std::clamp(0.5 * (rm - rp) / den, -0.5, 0.5) : 0.0;
  *latency_s = (best_k + frac) * h;
  return true;
}

bool ImportFlight(const std::string& format, std::string_view bytes, const std::string& source,
                  const FlightImportOptions& opt, FlightImport* out, std::string* error) {
  *out = FlightImport{};
  out->format = format;
  bool ok = false;
  if (format == "nanobench") ok = ImportNanobench(bytes, source, opt, out, error);
  else if (format == "cfusd") ok = ImportCfUsd(bytes, source, opt, out, error);
  else if (format == "ulog") ok = ImportUlog(bytes, source, opt, out, error);
  else if (format == "generic") ok = ImportGenericFlight(bytes, source, opt, out, error);
  else {
    *error = "unknown flight-log format '" + format + "' (nanobench, cfusd, ulog, generic)";
    return false;
  }
  if (!ok) return false;
  CsvTable& log = out->log;
  log.source = source;
  if (log.rows() < 2) {
    *error = source + ": " + std::to_string(log.rows()) + " rows: a flight log needs at least two";
    return false;
  }
  if (!log.has("t")) {
    *error = source + ": no time column";
    return false;
  }
  {  // t from the first row; rows in time order
    auto& t = log.cols[log.find("t")];
    const double t0 = t.front();
    for (size_t i = 0; i < t.size(); ++i)
      if (!std::isfinite(t[i]) || (i > 0 && t[i] < t[i - 1])) {
        const bool line = log.line_of_row.size() > i && log.line_of_row[i] > 0;
        *error = source + (line ? ":" + std::to_string(log.line_of_row[i]) : "") + ": row " + std::to_string(i + 1) + ": time " +
                 (std::isfinite(t[i]) ? "goes backwards" : "is not a number");
        return false;
      }
    for (double& x : t) x -= t0;
    out->comments.push_back("t: s from the first row (the source's time " + Fmt("%.6f", t0) + " s)");
  }
  // Columns the contract has and the source does not.
  bool any_u = false;
  for (const auto& n : log.names) any_u |= n.rfind("u_", 0) == 0;
  for (const auto& c : ContractColumns())
    if (!log.has(c)) out->absent.push_back(c);
  if (!any_u) out->absent.push_back("u_*");
  if (!out->absent.empty()) {
    std::string a = "absent:";
    for (const auto& c : out->absent) a += " " + c;
    a += " (the source does not log them)";
    out->comments.push_back(a);
  }
  // Roles: the supply voltage is a condition; what the vehicle measures of itself (IMU, gyro,
  // current, rotor speed) are responses. The state columns and commands are the contract's own.
  std::vector<std::pair<std::string, diagnose::Role>> roles;
  std::map<std::string, std::string> runtime;
  for (const auto& n : log.names) {
    if (n == "vbat") roles.push_back({n, diagnose::Role::kCondition});
    if (n.rfind("imu_", 0) == 0 || n == "current_a" || n.rfind("rpm", 0) == 0 || n.rfind("cmd_", 0) == 0) roles.push_back({n, diagnose::Role::kResponse});
  }
  for (const auto& c : diagnose::FormatRoleComments(roles, runtime)) out->comments.push_back(c);
  // Latency of the state: given, known from the format, estimated from the data, or unknown.
  if (std::isfinite(opt.state_latency_s)) {
    out->state_latency_s = opt.state_latency_s;
    out->latency_how = "given with --state-latency-s";
  } else if (std::isnan(out->state_latency_s) && log.has("x")) {
    double lat = 0, r = 0;
    std::string why;
    const bool found = EstimateStateLatency(log, &lat, &r, &why);
    if (found && lat < 0 && out->onboard_late && opt.align_onboard) {
      // The onboard columns arrived late on the clock of the state (a host logging motion
      // capture and radio telemetry): move them onto the state's clock.
      const double shift = -lat;
      const auto& t = log.col("t");
      std::vector<std::string> moved;
      for (size_t c = 0; c < log.names.size(); ++c) {
        const std::string& nm = log.names[c];
        if (!(nm.rfind("u_", 0) == 0 || nm.rfind("imu_", 0) == 0 || nm == "vbat" || nm.rfind("cmd_", 0) == 0)) continue;
        const std::vector<double> src = log.cols[c];
        size_t j = 0;
        for (size_t i = 0; i < t.size(); ++i) {
          const double x = t[i] + shift;
          while (j + 1 < t.size() && t[j + 1] <= x) ++j;
          log.cols[c][i] = j + 1 < t.size() ? src[j] + (x - t[j]) / (t[j + 1] - t[j]) * (src[j + 1] - src[j])
                                            : std::nan("");
        }
        moved.push_back(nm);
      }
      // The last rows have no onboard values any more.
      size_t keep = t.size();
      while (keep > 0 && t[keep - 1] + shift > t.back()) --keep;
      for (auto& col : log.cols) col.resize(keep);
      if (log.line_of_row.size() > keep) log.line_of_row.resize(keep);
      std::string m;
      for (const auto& s : moved) m += " " + s;
      out->comments.push_back("onboard columns moved " + Fmt("%.4f", shift) + " s earlier onto the state's clock (" + m.substr(1) +
                              "): the lag that best aligns the IMU's specific force with the state's, correlation " +
                              Fmt("%.2f", r) + "; the commands are taken to arrive with the IMU");
      out->notes.push_back("onboard columns moved " + Fmt("%.4f s", shift) + " earlier onto the state's clock");
      out->state_latency_s = 0;
      out->latency_how = "after moving the onboard columns onto the state's clock; the motion capture's own latency is not in the data";
    } else if (found && lat >= 0) {
      out->state_latency_s = lat;
      out->latency_how = "estimated: the lag that aligns the state's differentiated specific force with the IMU's, "
                         "correlation " + Fmt("%.2f", r);
    } else if (!found || lat < 0) {
      const std::string e =
          why.empty() ? "the state leads the IMU by " + Fmt("%.3f s", -lat) + " (correlation " + Fmt("%.2f", r) + "): not a latency" : why;
      out->latency_how += (out->latency_how.empty() ? "" : "; ") + e;
    }
  }
  if (!log.has("x")) {
    out->comments.push_back("state latency: none (the log has no state)");
  } else if (std::isfinite(out->state_latency_s)) {
    out->comments.push_back("state latency " + Fmt("%.4g", out->state_latency_s) + " s (" + out->latency_how + ")");
  } else {
    out->comments.push_back("state latency: unknown (" + out->latency_how + ")");
  }
  out->summary = Summarise(log);
  out->comments.push_back("summary: " + FormatSummary(out->summary));
  return true;
}

}  // namespace flt::flightlog
