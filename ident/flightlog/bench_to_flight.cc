#include "ident/flightlog/bench_to_flight.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "ident/diagnose/stats.h"
#include "ident/flightlog/flight_import.h"

namespace flt::flightlog {

namespace {

// Slope of y on x through the origin (intercept when with_intercept) and its Newey-West se.
void Slope(const std::vector<double>& x, const std::vector<double>& y, bool with_intercept, double* slope, double* se,
           int* lag, double* rms) {
  const int n = static_cast<int>(x.size());
  Eigen::MatrixXd X(n, with_intercept ? 2 : 1);
  Eigen::VectorXd Y(n);
  for (int i = 0; i < n; ++i) {
    X(i, 0) = x[i];
    if (with_intercept) X(i, 1) = 1;
    Y[i] = y[i];
  }
  const Eigen::VectorXd b = diagnose::SolveLeastSquares(X, Y);
  const Eigen::VectorXd e = Y - X * b;
  int L = 0;
  const Eigen::MatrixXd C = diagnose::NeweyWestCovariance(X, e, 0, &L);
  *slope = b[0];
  *se = std::sqrt(std::max(C(0, 0), 0.0));
  if (lag) *lag = L;
  if (rms) *rms = std::sqrt(e.squaredNorm() / std::max(n, 1));
}

}  // namespace

bool CheckBenchToFlight(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchToFlightOptions& opt,
                        BenchToFlight* out, std::string* error) {
  *out = BenchToFlight{};
  if (!(opt.mass_kg > 0)) {
    *error = "the take-off mass must be positive (--mass-kg)";
    return false;
  }
  const auto it = model.components.find("Fz");
  if (it == model.components.end()) {
    *error = "the model has no Fz component (one rotor's thrust)";
    return false;
  }
  Polynomial fz;
  if (!BuildPolynomial(it->second, model, &fz, error)) return false;
  // The variables the map reads: eta1 (the rotor's command) and any auxiliary the log must carry.
  std::vector<std::pair<int, std::string>> aux;
  for (size_t a = 0; a < model.auxiliary.size(); ++a)
    if (fz.Uses(kNumInputs + static_cast<int>(a))) aux.push_back({kNumInputs + static_cast<int>(a), model.auxiliary[a].name});
  for (int v = 1; v < kNumInputs; ++v)
    if (fz.Uses(v)) {
      *error = std::string("the map uses ") + kInputNames[v] + ": a rotor's map reads only its own command eta1 (and auxiliaries)";
      return false;
    }
  std::vector<double> all_p, all_t, hover_lnu, hover_lnv;
  std::vector<double> ratios;
  for (const CsvTable& log : logs) {
    FlightThrust ft;
    ft.log = log.source;
    ft.rows = log.rows();
    std::vector<std::string> rotors = opt.rotors;
    if (rotors.empty())
      for (const auto& n : log.names)
        if (n.rfind("u_", 0) == 0) rotors.push_back(n);
    if (rotors.empty()) {
      *error = log.source + ": no u_* command columns";
      return false;
    }
    for (const auto& c : rotors)
      if (!log.has(c)) {
        *error = log.source + ": no column '" + c + "'";
        return false;
      }
    if (!log.has("imu_az")) {
      *error = log.source + ": no imu_az column: the thrust needed comes from the IMU's specific force";
      return false;
    }
    for (const auto& [idx, name] : aux)
      if (!log.has(name)) {
        *error = log.source + ": the map reads '" + name + "', which the log lacks";
        return false;
      }
    const size_t n = log.rows();
    const bool has_v = log.has("vx") && log.has("vy") && log.has("vz");
    const bool has_w = log.has("wx") && log.has("wy") && log.has("wz");
    const bool has_f = log.has("imu_ax") && log.has("imu_ay");
    const std::vector<bool> air = InAir(log, rotors, opt.min_command);
    std::vector<double> p, t, hu, hv;
    std::vector<double> vb;
    double vmin = INFINITY, vmax = -INFINITY;
    for (size_t r = 0; r < n; ++r) {
      double mean = 0;
      for (const auto& c : rotors) mean += log.col(c)[r];
      mean /= static_cast<double>(rotors.size());
      if (!air[r]) continue;
      double x[kMaxVars] = {};
      for (const auto& [idx, name] : aux) x[idx] = log.col(name)[r];
      double pred = 0;
      for (const auto& c : rotors) {
        x[kEta1] = log.col(c)[r];
        pred += fz.Eval(x);
      }
      const double need = opt.mass_kg * log.col("imu_az")[r];
      if (!std::isfinite(pred) || !std::isfinite(need)) continue;
      p.push_back(pred);
      t.push_back(need);
      if (log.has("vbat")) {
        const double v = log.col("vbat")[r];
        vmin = std::min(vmin, v), vmax = std::max(vmax, v);
        bool hover = true;
        if (has_v) hover &= std::hypot(log.col("vx")[r], log.col("vy")[r], log.col("vz")[r]) < 0.1;
        if (has_w) hover &= std::hypot(log.col("wx")[r], log.col("wy")[r], log.col("wz")[r]) < 0.3;
        const double f = std::hypot(has_f ? log.col("imu_ax")[r] : 0.0, has_f ? log.col("imu_ay")[r] : 0.0,
                                    log.col("imu_az")[r]);
        hover &= std::abs(f - kStandardGravity) < 0.03 * kStandardGravity;
        hover &= has_v || has_w;  // a hover needs a state to say so
        if (hover && v > 0 && mean > 0) {
          hu.push_back(mean);
          hv.push_back(v);
        }
      }
    }
    ft.air_rows = p.size();
    if (ft.air_rows < 50) {
      out->notes.push_back(log.source + ": " + std::to_string(ft.air_rows) + " rows in the air: left out");
      continue;
    }
    double sp = 0, st = 0;
    for (size_t i = 0; i < p.size(); ++i) sp += p[i], st += t[i];
    ft.predicted_n = sp / p.size();
    ft.needed_n = st / t.size();
    Slope(p, t, false, &ft.ratio, &ft.ratio_se, &ft.nw_lag, &ft.residual_rms_n);
    ft.vbat_min = std::isfinite(vmin) ? vmin : std::nan("");
    ft.vbat_max = std::isfinite(vmax) ? vmax : std::nan("");
    ft.hover_rows = hu.size();
    ft.hover_command = Median(hu);
    ft.hover_vbat = Median(hv);
    for (size_t i = 0; i < hu.size(); ++i) hover_lnu.push_back(std::log(hu[i])), hover_lnv.push_back(std::log(hv[i]));
    all_p.insert(all_p.end(), p.begin(), p.end());
    all_t.insert(all_t.end(), t.begin(), t.end());
    ratios.push_back(ft.ratio);
    out->flights.push_back(ft);
  }
  if (out->flights.empty()) {
    *error = "no flight has 50 rows in the air";
    return false;
  }
  Slope(all_p, all_t, false, &out->ratio, &out->ratio_se, nullptr, nullptr);
  if (ratios.size() > 1) {
    double m = 0, s2 = 0;
    for (double r : ratios) m += r;
    m /= ratios.size();
    for (double r : ratios) s2 += (r - m) * (r - m);
    out->spread = std::sqrt(s2 / (ratios.size() - 1));
  }
  out->hover_rows = hover_lnu.size();
  if (out->hover_rows >= 30) {
    Slope(hover_lnv, hover_lnu, true, &out->vbat_slope, &out->vbat_slope_se, nullptr, nullptr);
    const double b = out->vbat_slope, se = out->vbat_slope_se;
    char buf[512];
    const bool duty = std::abs(b + 1) < 3 * se + 0.25, flat = std::abs(b) < 3 * se + 0.25;
    if (duty && !flat)
      std::snprintf(buf, sizeof buf,
                    "the hover command rises as the battery falls (d ln u / d ln vbat = %.2f +- %.2f, a duty cycle "
                    "gives -1): the logged command is the motors' duty, not scaled with the battery after it",
                    b, se);
    else if (flat && !duty)
      std::snprintf(buf, sizeof buf,
                    "the hover command does not follow the battery (d ln u / d ln vbat = %.2f +- %.2f, a duty cycle "
                    "gives -1): the firmware scales its output with the battery voltage after the logged command",
                    b, se);
    else
      std::snprintf(buf, sizeof buf,
                    "ambiguous: d ln u / d ln vbat = %.2f +- %.2f over %zu hover rows (a duty cycle gives -1, a "
                    "battery-scaled command 0)",
                    b, se, out->hover_rows);
    out->battery_reading = buf;
  } else {
    out->battery_reading = "too few hover rows (" + std::to_string(out->hover_rows) + ") to see the battery's place in the command";
  }
  return true;
}

std::string BenchToFlightJson(const BenchToFlight& r, const std::string& model_path, const BenchToFlightOptions& opt) {
  nlohmann::json j;
  j["model"] = model_path;
  j["mass_kg"] = opt.mass_kg;
  j["ratio"] = {{"value", r.ratio}, {"se", r.ratio_se}, {"spread_between_flights", r.spread},
                {"meaning", "thrust needed (mass x IMU specific force along body z) over the map's prediction at the "
                            "logged commands; 1 = the stand's map is right in flight"}};
  j["battery"] = {{"dlnu_dlnvbat", r.vbat_slope}, {"se", r.vbat_slope_se}, {"hover_rows", r.hover_rows},
                  {"reading", r.battery_reading}};
  j["flights"] = nlohmann::json::array();
  for (const auto& f : r.flights)
    j["flights"].push_back({{"log", f.log},
                            {"rows", f.rows},
                            {"air_rows", f.air_rows},
                            {"needed_n", f.needed_n},
                            {"predicted_n", f.predicted_n},
                            {"ratio", f.ratio},
                            {"ratio_se", f.ratio_se},
                            {"newey_west_lag_rows", f.nw_lag},
                            {"residual_rms_n", f.residual_rms_n},
                            {"hover_rows", f.hover_rows},
                            {"hover_command", std::isfinite(f.hover_command) ? nlohmann::json(f.hover_command) : nlohmann::json()},
                            {"hover_vbat", std::isfinite(f.hover_vbat) ? nlohmann::json(f.hover_vbat) : nlohmann::json()},
                            {"vbat_range", {f.vbat_min, f.vbat_max}}});
  j["notes"] = r.notes;
  return j.dump(2) + "\n";
}

std::string BenchToFlightTable(const BenchToFlight& r) {
  std::string s;
  char b[320];
  std::snprintf(b, sizeof b, "%-32s %7s %9s %9s %15s %7s %8s %8s %11s\n", "flight", "air", "needed N", "map N",
                "ratio +- se", "hover", "u hover", "vbat", "vbat range");
  s += b;
  for (const auto& f : r.flights) {
    std::string name = f.log.substr(f.log.find_last_of('/') == std::string::npos ? 0 : f.log.find_last_of('/') + 1);
    if (name.size() > 32) name = name.substr(0, 32);
    char vr[32] = "n/a";
    if (std::isfinite(f.vbat_min)) std::snprintf(vr, sizeof vr, "%.2f-%.2f", f.vbat_min, f.vbat_max);
    std::snprintf(b, sizeof b, "%-32s %7zu %9.4f %9.4f %7.4f +- %.4f %7zu %8.4f %8.3f %11s\n", name.c_str(), f.air_rows,
                  f.needed_n, f.predicted_n, f.ratio, f.ratio_se, f.hover_rows, f.hover_command, f.hover_vbat, vr);
    s += b;
  }
  std::snprintf(b, sizeof b, "all flights: ratio %.4f +- %.4f (spread between flights %.4f)\n", r.ratio, r.ratio_se, r.spread);
  s += b;
  s += "battery: " + r.battery_reading + "\n";
  for (const auto& n : r.notes) s += "note: " + n + "\n";
  return s;
}

}  // namespace flt::flightlog
