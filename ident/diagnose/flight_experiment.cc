#include "ident/diagnose/flight_experiment.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "ident/diagnose/flight_ambiguity.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "sim/flight/flight_sim.h"
#include "sim/scenarios/scenario.h"

namespace flt::diagnose {
namespace {

constexpr double kRateHz = 100.0;
std::string Fmt(double v) { return FmtG(v, "%.3g"); }
constexpr double kSettleS = 2.0;  // at rest at the start and the end of every manoeuvre

// A level sequence: from t0 on, every `period` s the next level of `pattern` (cycled), reached
// over `trans` s (C2), back to 0 from t1 on.
double Steps(double t, double t0, double t1, double period, double trans, const std::vector<double>& pattern) {
  auto level = [&](long i) { return i < 0 ? 0.0 : pattern[static_cast<size_t>(i) % pattern.size()]; };
  if (t < t0) return 0.0;
  const long last = static_cast<long>(std::floor((t1 - t0) / period)) - 1;
  if (t >= t0 + (last + 1) * period) {
    const double prev = level(last);
    return prev * (1 - sim::SmoothStep(std::min((t - t0 - (last + 1) * period) / trans, 1.0)));
  }
  const long i = static_cast<long>(std::floor((t - t0) / period));
  const double s = sim::SmoothStep(std::min((t - t0 - i * period) / trans, 1.0));
  return level(i - 1) + (level(i) - level(i - 1)) * s;
}

struct Candidate {
  std::string name, summary;
  std::function<void(double t, Vec3* p, double* yaw)> at;
};

// Samples at 100 Hz; velocity and acceleration by central differences of the smooth path.
std::vector<ReferenceSample> Sample(const Candidate& m, double length_s) {
  const int n = static_cast<int>(std::lround(length_s * kRateHz)) + 1;
  const double h = 1.0 / kRateHz;
  std::vector<ReferenceSample> s(n);
  auto pos = [&](double t, double* yaw) {
    Vec3 p;
    m.at(std::clamp(t, 0.0, length_s), &p, yaw);
    return p;
  };
  for (int k = 0; k < n; ++k) {
    const double t = k * h;
    double yaw = 0, y0, y1;
    const Vec3 p = pos(t, &yaw), pm = pos(t - h, &y0), pp = pos(t + h, &y1);
    s[k].t = t;
    s[k].p = p;
    s[k].v = (pp - pm) / (2 * h);
    s[k].a = (pp - 2 * p + pm) / (h * h);
    if (k == 0 || k == n - 1) s[k].v.setZero(), s[k].a.setZero();
    s[k].q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  }
  return s;
}

// The library, around the log's first state (where it flew from), within its logged box.
std::vector<Candidate> Library(const CsvTable& log, const sim::PlantParams& plant, double length_s) {
  const Vec3 p0(log.col("x")[0], log.col("y")[0], log.col("z")[0]);
  double yaw0 = 0;
  if (log.has("qw")) {
    const Eigen::Quaterniond q(log.col("qw")[0], log.col("qx")[0], log.col("qy")[0], log.col("qz")[0]);
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    yaw0 = std::atan2(R(1, 0), R(0, 0));
  }
  const double t0 = kSettleS, t1 = length_s - kSettleS;
  std::vector<Candidate> lib;
  lib.push_back({"hover", "hover still where the flight started", [=](double, Vec3* p, double* y) { *p = p0, *y = yaw0; }});
  // Each kind at two or three intensities: the simulator's flight envelope (a flight that fails
  // is no candidate) bounds how hard.
  for (const auto& [deg, trans] : {std::pair{45.0, 1.0}, std::pair{90.0, 1.0}, std::pair{90.0, 0.6}})
    lib.push_back({"yaw-steps-" + Fmt(deg) + "deg-" + Fmt(trans) + "s", "yaw steps of +-" + Fmt(deg) + " deg every 2.5 s (" + Fmt(trans) + " s each), in place: the rotors' thrusts change apart (Tz)",
                   [=](double t, Vec3* p, double* y) {
                     *p = p0;
                     *y = yaw0 + deg * M_PI / 180 * Steps(t, t0, t1, 2.5, trans, {1, -1});
                   }});
  // Climb steps of 0.3 m (up from a low start).
  const bool low = p0.z() < 0.6;
  for (double trans : {1.0, 0.6})
    lib.push_back({"climb-steps-" + Fmt(trans) + "s", std::string(low ? "climb steps 0, +0.3, +0.6 m" : "climb steps 0, +0.3, 0, -0.3 m") + " every 2 s (" +
                                      Fmt(trans) + " s each)",
                   [=](double t, Vec3* p, double* y) {
                     *p = p0 + Vec3(0, 0, 0.3 * (low ? Steps(t, t0, t1, 2.0, trans, {1, 2, 1, 0})
                                                     : Steps(t, t0, t1, 2.0, trans, {1, 0, -1, 0})));
                     *y = yaw0;
                   }});
  // Height steps over the surface: the lowest rotor from 1.5 to 6 rotor radii over it.
  bool surface = false;  // the log has a rotor height over a surface
  double h0 = 1e300;
  for (const std::string& n : {std::string("h_lower"), std::string("h_upper")})
    if (log.has(n) && log.col(n)[0] < h0) h0 = log.col(n)[0], surface = true;
  if (plant.airframe)
    for (size_t i = 0; i < plant.airframe->rotors.size(); ++i) {
      const std::string n = "h_" + plant.airframe->rotors[i].name;
      if (log.has(n) && log.col(n)[0] < h0) h0 = log.col(n)[0], surface = true;
    }
  const double radius = plant.ground_effect.rotor_radius_m;
  if (surface && std::isfinite(h0) && radius > 0) {
    const double base = p0.z() - h0;  // z of the lowest rotor's surface, in the vehicle's z
    // From the start down to 6 radii, then 4, 2.5 and 1.5, and back: 1.5 s moves, 2.5 s holds.
    lib.push_back({"height-steps",
                   "height steps over the surface: the lowest rotor at 6, 4, 2.5 and 1.5 rotor radii over it (2.5 s each, "
                   "1.5 s moves), and back",
                   [=](double t, Vec3* p, double* y) {
                     const double level[6] = {p0.z(), base + 6 * radius, base + 4 * radius, base + 2.5 * radius,
                                              base + 1.5 * radius, p0.z()};
                     double z = level[0];
                     for (int i = 1; i < 6; ++i) {
                       const double start = t0 + (i - 1) * 4.0 - (i == 5 ? 1.0 : 0.0);
                       const double len = i == 5 ? 2.5 : 1.5;  // the way back up is longer
                       z += (level[i] - level[i - 1]) * sim::SmoothStep(std::clamp((t - start) / len, 0.0, 1.0));
                     }
                     *p = Vec3(p0.x(), p0.y(), z);
                     *y = yaw0;
                   }});
  }
  // Sweeps at the paper's 8-shape envelope (up to 0.5 m/s^2) and gentler, ramped over 2 s.
  for (int axis = 0; axis < 2; ++axis)
    for (double acc : {0.3, 0.5}) {
      const double amp = 0.8, w = std::sqrt(acc / amp);
      lib.push_back({std::string(axis == 0 ? "sweep-x-" : "sweep-y-") + Fmt(acc),
                     std::string("back and forth along world ") + (axis == 0 ? "x" : "y") + ", +-0.8 m, " + Fmt(2 * M_PI / w) +
                         " s period (" + Fmt(amp * w) + " m/s, " + Fmt(acc) + " m/s^2 peak)",
                     [=](double t, Vec3* p, double* y) {
                       Vec3 d = Vec3::Zero();
                       const double e = t <= t0 || t >= t1 ? 0.0
                                                           : sim::SmoothStep(std::min((t - t0) / 2.0, 1.0)) *
                                                                 sim::SmoothStep(std::min((t1 - t) / 2.0, 1.0));
                       d[axis] = amp * std::sin(w * (t - t0)) * e;
                       *p = p0 + d;
                       *y = yaw0;
                     }});
    }
  return lib;
}

}  // namespace

bool SeparationOnLog(const CsvTable& log_in, const sim::PlantParams& base, const sim::PlantParams& a, const sim::PlantParams& b,
                     const FlightDiagnosis& d, const FlightDiagnoseOptions& opt, double* separation_se, double difference_rms[6],
                     int* rows_used, std::string* error, SeparationSeries* series) {
  const CsvTable log = AlignStateTime(log_in, opt.state_latency_s);
  FlightReplay r0, ra, rb;
  if (!ReplayFlight(log, base, &r0, error, opt.smooth_hz) || !ReplayFlight(log, a, &ra, error, opt.smooth_hz) ||
      !ReplayFlight(log, b, &rb, error, opt.smooth_hz))
    return false;
  const Eigen::MatrixXd ea = r0.residual - ra.residual, eb = r0.residual - rb.residual;
  double scale[6];
  for (int k = 0; k < 6; ++k) scale[k] = std::max(d.noise_rms[k], k < 3 ? opt.min_force_n : opt.min_torque_nm);
  std::vector<int> rows;
  int seg = 0;
  for (int k = 0; k < r0.n; ++k) {
    while (seg + 1 < static_cast<int>(r0.segment_start.size()) && k >= r0.segment_start[seg + 1]) ++seg;
    if (!r0.gap[k] && r0.t[k] - r0.t[r0.segment_start[seg]] >= opt.warmup_s) rows.push_back(k);
  }
  if (rows.empty()) {
    *error = log.source + ": no rows to compare the alternatives on";
    return false;
  }
  // What remains of x once y at its best size has explained it (weights 1 / scale^2).
  auto remains = [&](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double rms[6], double* gain = nullptr) {
    double xy = 0, yy = 0;
    for (int k : rows)
      for (int c = 0; c < 6; ++c) {
        const double w = 1 / (scale[c] * scale[c]);
        xy += w * x(k, c) * y(k, c);
        yy += w * y(k, c) * y(k, c);
      }
    const double g = yy > 0 ? xy / yy : 0.0;
    if (gain) *gain = g;
    double ss = 0;
    for (int c = 0; c < 6; ++c) {
      double s = 0;
      for (int k : rows) s += std::pow(x(k, c) - g * y(k, c), 2);
      rms[c] = std::sqrt(s / rows.size());
      ss += s / (scale[c] * scale[c]);
    }
    return std::sqrt(ss / std::max(1.0, d.noise_dof_rows));
  };
  double rab[6], rba[6], gab = 0, gba = 0;
  const double sab = remains(ea, eb, rab, &gab), sba = remains(eb, ea, rba, &gba);
  *separation_se = std::min(sab, sba);
  *rows_used = static_cast<int>(rows.size());
  for (int c = 0; c < 6; ++c) difference_rms[c] = sab <= sba ? rab[c] : rba[c];
  if (series) {
    series->axis = 0;
    for (int c = 1; c < 6; ++c)
      if (difference_rms[c] / scale[c] > difference_rms[series->axis] / scale[series->axis]) series->axis = c;
    series->t.clear(), series->a.clear(), series->b.clear();
    for (int k : rows) {
      series->t.push_back(r0.t[k]);
      series->a.push_back(ea(k, series->axis));
      series->b.push_back(gab * eb(k, series->axis));
    }
  }
  return true;
}

bool DesignFlightExperiment(const CsvTable& log, const FlightDiagnosis& d, const FlightFinding& f, const ExperimentSetup& setup,
                            FlightExperiment* out, std::string* error) {
  FlightExperiment& e = *out;
  e = FlightExperiment{};
  e.chosen = f.param;
  if (f.engine.alternatives.empty()) {
    *error = "the finding on " + f.axis + " is not ambiguous: no experiment to design";
    return false;
  }
  e.alternative = f.engine.alternatives.front().id;
  const std::string words = Manoeuvre(e.chosen, e.alternative);
  if (!f.base_plant || !f.chosen_plant || f.alternative_plants.empty() || !f.alternative_plants.front()) {
    e.measurement = words;
    e.note = "a world change (an event) is among them: it has no plant to fly; " + words;
    return true;
  }
  const sim::PlantParams& base = *f.base_plant;
  const sim::PlantParams& pa = *f.chosen_plant;
  const sim::PlantParams& pb = *f.alternative_plants.front();
  double diff[6];
  int n1 = 0;
  if (!SeparationOnLog(log, base, pa, pb, d, setup.opt, &e.this_flight_se, diff, &n1, error)) return false;
  ControllerKind kind;
  if (!ParseControllerKind(setup.controller, &kind, error)) return false;
  // The simulated candidates log the state as the diagnosed flight did: the estimator's latency.
  FlightDiagnoseOptions sim_opt = setup.opt;
  sim_opt.state_latency_s = setup.estimate_state ? sim::EstimatorParams{}.latency_s : 0.0;
  int best = -1;
  std::vector<SeparationSeries> series;
  std::vector<std::vector<ReferenceSample>> flown;
  for (const Candidate& m : Library(log, pa, setup.length_s)) {
    series.emplace_back();
    flown.push_back(Sample(m, setup.length_s));
    ExperimentCandidate c;
    c.name = m.name;
    c.summary = m.summary;
    TrajectoryReference traj;
    sim::Scenario sc;
    std::string err;
    sim::FlightResult fr;
    sim::FlightOptions fo;
    fo.log_timing = false;
    fo.log_state = setup.estimate_state ? sim::LogState::kEstimate : sim::LogState::kTruth;
    fo.plant = pa;
    if (!traj.Set(flown.back(), &err) || !sim::TrajectoryScenario(traj, m.name, &sc, &err) ||
        !sim::RunFlight(sc, kind, setup.params, setup.model, fo, &fr, &err)) {
      c.why_not = err;
    } else if (!fr.success) {
      c.why_not = "the simulated flight failed: " + fr.failure;
    } else {
      fr.log.source = "experiment " + m.name;
      int n2 = 0;
      if (!SeparationOnLog(fr.log, base, pa, pb, d, sim_opt, &c.separation_se, c.difference_rms, &n2, error, &series.back()))
        return false;
      // Diagnosed jointly with this flight, the alternatives' residuals must differ by an effect
      // worth a finding over both (AsGood): the RMS over the rows of both.
      for (int a = 0; a < 6; ++a)
        c.joint_difference_rms[a] = std::sqrt((n1 * diff[a] * diff[a] + n2 * c.difference_rms[a] * c.difference_rms[a]) / (n1 + n2));
    }
    e.candidates.push_back(c);
  }
  auto worth = [&](const ExperimentCandidate& c) {
    for (int a = 0; a < 6; ++a)
      if (c.joint_difference_rms[a] >= (a < 3 ? setup.opt.min_force_n : setup.opt.min_torque_nm)) return true;
    return false;
  };
  // The best: one whose difference is worth a finding, then the largest separation.
  for (int i = 0; i < static_cast<int>(e.candidates.size()); ++i) {
    const ExperimentCandidate& c = e.candidates[i];
    if (!c.why_not.empty()) continue;
    if (best < 0 || std::pair(worth(c), c.separation_se) > std::pair(worth(e.candidates[best]), e.candidates[best].separation_se))
      best = i;
  }
  if (best < 0 || e.candidates[best].separation_se < kMinSeparationSe || !worth(e.candidates[best])) {
    e.measurement = words;
    const std::string b = best < 0 ? std::string("none of the manoeuvres could be flown")
                                   : "the best manoeuvre (" + e.candidates[best].name + ") separates them by " +
                                         Fmt(e.candidates[best].separation_se) + " standard errors" +
                                         (worth(e.candidates[best]) ? "" : ", by less than an effect worth a finding on every axis");
    e.note = "no trajectory: " + b + " (at least " + Fmt(kMinSeparationSe) + " and an effect worth a finding are needed); " + words;
    return true;
  }
  const ExperimentCandidate& c = e.candidates[best];
  e.axis = series[best].axis;
  e.t = std::move(series[best].t);
  e.chosen_effect = std::move(series[best].a);
  e.alternative_effect = std::move(series[best].b);
  e.designed = true;
  e.name = c.name;
  e.summary = c.summary;
  e.length_s = setup.length_s;
  e.separation_se = c.separation_se;
  e.trajectory = std::move(flown[best]);
  e.note = c.name + " (" + c.summary + ", " + Fmt(setup.length_s) + " s): the alternatives' predictions " + Fmt(c.separation_se) +
           " standard errors apart (this flight: " + Fmt(e.this_flight_se) + "); fly it and diagnose both logs jointly";
  return true;
}

std::vector<std::string> ExperimentComments(const FlightExperiment& e) {
  std::vector<std::string> c = {
      "designed by float-ident diagnose-flight to tell " + e.chosen + " from " + e.alternative + ": " + e.name + ", " + e.summary,
      "predicted separation " + Fmt(e.separation_se) + " standard errors of the noise (the diagnosed flight: " + Fmt(e.this_flight_se) +
          "); fly it (float-sim run --reference, float-runtime --reference) and diagnose both logs jointly",
      "columns: t s, x y z m (world, z up), vx vy vz m/s, ax ay az m/s^2, yaw_deg deg"};
  return c;
}

nlohmann::json ExperimentJson(const FlightExperiment& e, const std::string& file) {
  nlohmann::json c = nlohmann::json::array();
  for (const auto& k : e.candidates) {
    nlohmann::json j = {{"name", k.name}, {"separation_se", k.separation_se}};
    if (!k.why_not.empty()) j["why_not"] = k.why_not;
    c.push_back(j);
  }
  nlohmann::json j = {{"chosen", e.chosen},           {"alternative", e.alternative}, {"designed", e.designed},
                      {"this_flight_separation_se", e.this_flight_se}, {"candidates", c}, {"note", e.note}};
  if (e.designed) {
    j["manoeuvre"] = e.name;
    j["summary"] = e.summary;
    j["length_s"] = e.length_s;
    j["predicted_separation_se"] = e.separation_se;
    if (!file.empty()) j["file"] = file;
  } else {
    j["measurement"] = e.measurement;
  }
  return j;
}

}  // namespace flt::diagnose
