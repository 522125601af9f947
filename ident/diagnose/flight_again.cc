#include "ident/diagnose/flight_again.h"

#include <cmath>

#include "sim/flight/flight_sim.h"
#include "sim/scenarios/scenario.h"

namespace flt::diagnose {
namespace {

std::string After(const std::string& s, const std::string& key) {
  const size_t a = s.find(key);
  if (a == std::string::npos) return "";
  const size_t b = s.find(',', a + key.size());
  return s.substr(a + key.size(), b == std::string::npos ? std::string::npos : b - a - key.size());
}

// The scenario's metrics recomputed on a log (truth or measured alike).
std::map<std::string, double> LogMetrics(const CsvTable& log, const sim::Scenario& sc) {
  std::map<std::string, double> m;
  const char* need[] = {"t", "x", "y", "z", "x_ref", "y_ref", "z_ref", "qw", "qx", "qy", "qz", "qw_ref", "qx_ref", "qy_ref", "qz_ref"};
  for (const char* c : need)
    if (!log.has(c)) return m;
  sim::FlightTrace tr;
  const auto& t = log.col("t");
  auto q = [&](const char* w, const char* x, const char* y, const char* z, size_t k) {
    return sim::Quat(log.col(w)[k], log.col(x)[k], log.col(y)[k], log.col(z)[k]).normalized().toRotationMatrix();
  };
  double se = 0, sz = 0, ezmax = 0, ezsum = 0;
  int n = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    if (t[k] < sc.eval_start_s - 1e-9 || t[k] > sc.eval_end_s + 1e-9) continue;
    const sim::Vec3 p(log.col("x")[k], log.col("y")[k], log.col("z")[k]);
    const sim::Vec3 pr(log.col("x_ref")[k], log.col("y_ref")[k], log.col("z_ref")[k]);
    tr.t.push_back(t[k]);
    tr.p.push_back(p);
    tr.p_ref.push_back(pr);
    tr.R.push_back(q("qw", "qx", "qy", "qz", k));
    tr.R_ref.push_back(q("qw_ref", "qx_ref", "qy_ref", "qz_ref", k));
    tr.h_lower.push_back(log.has("h_lower") ? log.col("h_lower")[k] : p.z());
    tr.aux_tether.push_back(log.has("tether_N") ? log.col("tether_N")[k] : 0.0);
    tr.aux_drawer.push_back(log.has("drawer_m") ? log.col("drawer_m")[k] : 0.0);
    const sim::Vec3 e = p - pr;
    se += e.squaredNorm();
    sz += e.z() * e.z();
    ezsum += e.z();
    ezmax = std::max(ezmax, std::abs(e.z()));
    ++n;
  }
  if (n == 0) return m;
  m["pos_rmse_mm"] = std::sqrt(se / n) * 1000;
  m["z_rmse_mm"] = std::sqrt(sz / n) * 1000;
  m["max_abs_ez_mm"] = ezmax * 1000;
  m["mean_ez_mm"] = ezsum / n * 1000;
  if (sc.metrics) sc.metrics(tr, &m);
  return m;
}

}  // namespace

bool FlightIdentityFromLog(const CsvTable& log, FlightIdentity* id) {
  for (const auto& c : log.comments)
    if (c.find("units:") != std::string::npos && c.find("estimated state") != std::string::npos) id->estimate_state = true;
  for (const auto& c : log.comments) {
    if (c.find("float-sim flight log:") == std::string::npos) continue;
    id->scenario = After(c, "scenario ");
    id->controller = After(c, "controller ");
    const std::string seed = After(c, "seed ");
    if (!seed.empty()) id->seed = std::strtoull(seed.c_str(), nullptr, 10);
    if (id->scenario.empty() || id->controller.empty()) return false;
    sim::Scenario full;
    std::string err;
    if (!sim::MakeScenario(id->scenario, sim::ScenarioOptions{}, &full, &err)) return false;
    const auto& t = log.col("t");
    id->short_run = !t.empty() && t.back() < full.duration_s - 0.5;
    return true;
  }
  return false;
}

bool FlyAgain(const CsvTable& log, const FlightIdentity& id, const ModelFile& model, const VehicleParams& params,
              const sim::PlantParams& nominal, const sim::PlantParams& extended, FlownAgain* out, std::string* error) {
  FlownAgain& f = *out;
  f = FlownAgain{};
  f.id = id;
  sim::ScenarioOptions so;
  so.short_run = id.short_run;
  sim::Scenario sc;
  if (!sim::MakeScenario(id.scenario, so, &sc, error)) return false;
  ControllerKind kind;
  if (!ParseControllerKind(id.controller, &kind, error)) return false;
  sim::FlightResult rb, ra;
  sim::FlightOptions fo;
  fo.seed = id.seed;
  fo.log_timing = false;
  fo.log_state = id.estimate_state ? sim::LogState::kEstimate : sim::LogState::kTruth;
  fo.plant = nominal;
  if (!sim::RunFlight(sc, kind, params, model, fo, &rb, error)) return false;
  fo.plant = extended;
  if (!sim::RunFlight(sc, kind, params, model, fo, &ra, error)) return false;
  f.measured = LogMetrics(log, sc);
  f.before = LogMetrics(rb.log, sc);
  f.after = LogMetrics(ra.log, sc);
  const auto& t = log.col("t");
  double sb = 0, sa = 0;
  int n = 0;
  for (size_t k = 0; k < t.size() && k < rb.log.rows() && k < ra.log.rows(); ++k) {
    const sim::Vec3 pm(log.col("x")[k], log.col("y")[k], log.col("z")[k]);
    const sim::Vec3 pb(rb.log.col("x")[k], rb.log.col("y")[k], rb.log.col("z")[k]);
    const sim::Vec3 pa(ra.log.col("x")[k], ra.log.col("y")[k], ra.log.col("z")[k]);
    sb += (pb - pm).squaredNorm();
    sa += (pa - pm).squaredNorm();
    ++n;
    f.t.push_back(t[k]);
    f.z_measured.push_back(pm.z());
    f.z_before.push_back(pb.z());
    f.z_after.push_back(pa.z());
    f.x_measured.push_back(pm.x());
    f.x_before.push_back(pb.x());
    f.x_after.push_back(pa.x());
  }
  f.trace_rmse_before_mm = n ? std::sqrt(sb / n) * 1000 : 0;
  f.trace_rmse_after_mm = n ? std::sqrt(sa / n) * 1000 : 0;
  return true;
}

}  // namespace flt::diagnose
