#include "sim/flight/flight_sim.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "runtime/airframe/multirotor_allocator.h"
#include "sim/flight/stand_in_allocator.h"

namespace flt::sim {

AllocatorFactory DefaultAllocatorFactory(const std::string& nonlinear_backend) {
  return [nonlinear_backend](bool nonlinear, const ModelFile& model, const AllocatorConfig& config,
                             std::string* error) -> std::unique_ptr<Allocator> {
    if (nonlinear) return MakeAllocator(nonlinear_backend, model, config, error);
    // lca needs the model's "linear_baseline"; an older model file without it still flies,
    // with the stand-in linear mixer (the run's "allocator" field says which one flew).
    if (model.extra.contains("linear_baseline")) return MakeAllocator("lca", model, config, error);
    return MakeStandInAllocator("linear", model, config, error);
  };
}

bool ParseLogState(const std::string& name, LogState* out) {
  if (name == "truth") *out = LogState::kTruth;
  else if (name == "estimate") *out = LogState::kEstimate;
  else return false;
  return true;
}

namespace {

constexpr double kDeg = M_PI / 180.0;
const char* kW[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};

double AngleBetween(const Mat3& a, const Mat3& b) {
  const double c = 0.5 * ((a.transpose() * b).trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

class Log {
 public:
  int Add(const std::string& name) {
    names.push_back(name);
    cols.emplace_back();
    return static_cast<int>(names.size()) - 1;
  }
  void Set(int i, double v) { cols[i].push_back(v); }
  std::vector<std::string> names;
  std::vector<std::vector<double>> cols;
};

}  // namespace

bool MakeFlightStart(const Scenario& sc, const VehicleParams& params, const ModelFile& model,
                     const std::optional<PlantParams>& plant_file,
                     const std::function<void(PlantParams*)>& override_fn, FlightStart* out,
                     std::string* error) {
  const bool af = plant_file && plant_file->airframe;
  WrenchModel wm;
  if (!af && !wm.Configure(model, error)) return false;
  PlantParams pp;
  if (plant_file) {
    pp = *plant_file;
  } else {
    pp.body.mass = params.mass_kg;
    pp.body.inertia = params.inertia;
    pp.gravity = params.gravity;
  }
  if (!af) {
    pp.aero.z_upper_m = model.z_upper_m;
    pp.aero.z_lower_m = model.z_lower_m;
  }
  if (sc.plant) sc.plant(&pp);
  if (override_fn) override_fn(&pp);
  out->plant = std::make_unique<TruthPlant>(pp);
  if (!out->plant->ok(error)) return false;
  if (sc.attach) sc.attach(out->plant.get());
  ControlReference ref;
  sc.reference(0.0, &ref);
  out->s0 = BodyState{};
  out->s0.p = ref.p;
  out->s0.q = Quat(ref.R);
  if (af) {
    // Hover commands through the vehicle's own allocator, at the plant's starting voltage
    // (known after a first reset).
    std::unique_ptr<Allocator> alloc = MakeAirframeAllocator(*pp.airframe, params, error);
    if (!alloc) return false;
    out->u0.setZero();
    for (int pass = 0; pass < 2; ++pass) {
      out->plant->Reset(out->s0, out->u0);
      const double vb = out->plant->vbat();
      if (pp.airframe->uses_vbat()) alloc->SetAuxiliary(&vb, 1);
      AllocationResult r;
      alloc->Allocate((Vec6() << 0, 0, params.mass_kg * params.gravity, 0, 0, 0).finished(), 0.01, &r);
      out->u0 = r.u;
    }
    out->plant->Reset(out->s0, out->u0);
    return true;
  }
  double aux_trim[kMaxVars] = {};
  for (size_t i = 0; i < model.auxiliary.size(); ++i) {
    const VariableInfo& v = model.auxiliary[i];
    aux_trim[i] = std::isfinite(v.seen_min) && std::isfinite(v.seen_max) ? 0.5 * (v.seen_min + v.seen_max) : 0.0;
  }
  out->u0 = HoverCommand(wm, params.mass_kg * params.gravity, aux_trim);
  out->plant->Reset(out->s0, out->u0);
  return true;
}

std::unique_ptr<Allocator> MakeAirframeAllocator(const Airframe& af, const VehicleParams& params, std::string* error) {
  MultirotorAllocatorConfig cfg;
  cfg.hover_thrust_n = params.mass_kg * params.gravity;
  return MakeMultirotorAllocator(af, cfg, error);
}

bool RunFlight(const Scenario& sc, const ControllerKind& kind, const VehicleParams& params,
               const ModelFile& model, const FlightOptions& opt, FlightResult* out,
               std::string* error) {
  FlightResult res;
  res.scenario = sc.name;
  res.controller = kind.name;
  const Airframe* af = opt.plant && opt.plant->airframe ? opt.plant->airframe.get() : nullptr;
  if (af && !params.gains.underactuated) {
    *error = "the plant is a multirotor (\"airframe\"): the vehicle parameters must say \"geometric\": "
             "{\"underactuated\": true} (its rotors cannot push sideways)";
    return false;
  }
  WrenchModel wm;
  if (!af && !wm.Configure(model, error)) return false;
  // An extended model's auxiliary channels, fed to the allocator every step as the vehicle
  // measures them (from the plant, without sensor noise).
  enum class AuxSource { kVbat, kHeightUpper, kHeightLower };
  std::vector<AuxSource> aux_src;
  if (af && af->uses_vbat()) aux_src.push_back(AuxSource::kVbat);
  for (const VariableInfo& v : af ? std::vector<VariableInfo>{} : model.auxiliary) {
    if (v.name == "vbat") aux_src.push_back(AuxSource::kVbat);
    else if (v.name == "h_upper") aux_src.push_back(AuxSource::kHeightUpper);
    else if (v.name == "h_lower") aux_src.push_back(AuxSource::kHeightLower);
    else {
      *error = "the model uses the auxiliary channel '" + v.name +
               "', which the simulator does not measure (it measures vbat [V], h_upper and h_lower [m])";
      return false;
    }
  }
  // Controller and allocator.
  std::unique_ptr<Allocator> alloc;
  if (af) {  // a multirotor's own allocator, whatever the controller's allocation kind
    alloc = MakeAirframeAllocator(*af, params, error);
  } else {
    AllocatorConfig acfg;
    acfg.limits = DefaultLimits(model);
    // No wall-clock deadline in simulation: where a solve stops must not depend on the host's
    // speed, or the same seed would not give the same flight (the iteration budget still holds).
    if (opt.deterministic_allocator) acfg.deadline_us = std::numeric_limits<double>::infinity();
    AllocatorFactory factory = opt.allocator ? opt.allocator : DefaultAllocatorFactory("fast");
    alloc = factory(kind.nonlinear, model, acfg, error);
  }
  if (!alloc) return false;
  res.allocator = alloc->name();
  FlightController ctrl;
  if (!ctrl.Configure(kind, params, std::move(alloc), error)) return false;

  FlightStart start;
  if (!MakeFlightStart(sc, params, model, opt.plant, opt.plant_override, &start, error)) return false;
  TruthPlant& plant = *start.plant;
  const BodyState s0 = start.s0;
  const Vec6 u0 = start.u0;
  const double dt = 1.0 / opt.physics_hz;
  const int sub = static_cast<int>(std::lround(opt.physics_hz / params.control_rate_hz));
  if (sub < 1 || std::abs(sub * params.control_rate_hz - opt.physics_hz) > 1e-6) {
    *error = "physics rate must be a whole multiple of the control rate";
    return false;
  }
  Estimator est(opt.estimator, dt, opt.seed);
  est.Reset(s0);
  ControlState x0;
  x0.p = s0.p;
  x0.R = s0.q.toRotationMatrix();
  ctrl.Reset(x0, u0);

  // Log layout.
  Log log;
  auto add3 = [&](const std::string& a, const std::string& b, const std::string& c) {
    const int i = log.Add(a);
    log.Add(b);
    log.Add(c);
    return i;
  };
  const int c_t = log.Add("t");
  const int c_p = add3("x", "y", "z"), c_v = add3("vx", "vy", "vz");
  const int c_q = log.Add("qw");
  add3("qx", "qy", "qz");
  const int c_w = add3("wx", "wy", "wz");
  const int c_pr = add3("x_ref", "y_ref", "z_ref"), c_vr = add3("vx_ref", "vy_ref", "vz_ref");
  const int c_qr = log.Add("qw_ref");
  add3("qx_ref", "qy_ref", "qz_ref");
  auto add6 = [&](const std::string& prefix) {
    const int i = log.Add(prefix + kW[0]);
    for (int k = 1; k < 6; ++k) log.Add(prefix + kW[k]);
    return i;
  };
  const int c_wd = add6("wd_"), c_sig = add6("sigma_"), c_wc = add6("wc_"), c_wa = add6("wa_"),
            c_wt = add6("wt_");
  // The commands and actuator positions: the FLOAT's six inputs, or the airframe's actuators.
  std::vector<std::string> act_names(kInputNames.begin(), kInputNames.end());
  if (af) act_names = af->actuators;
  const int n_act = static_cast<int>(act_names.size());
  int c_u = -1, c_act = -1;
  for (int k = 0; k < n_act; ++k) {
    const int i = log.Add("u_" + act_names[k]);
    if (k == 0) c_u = i;
  }
  for (int k = 0; k < n_act; ++k) {
    const int i = log.Add("act_" + act_names[k]);
    if (k == 0) c_act = i;
  }
  const int c_as = log.Add("alloc_status"), c_cs = log.Add("ctrl_status"), c_it = log.Add("alloc_iters");
  const int c_us = opt.log_timing ? log.Add("solve_us") : -1;
  // Rotor heights: h_upper, h_lower (the FLOAT) or h_<rotor> per rotor; an airframe's log
  // also carries the IMU's specific force (imu_ax .. imu_az, body frame, m/s^2).
  const int c_vb = log.Add("vbat");
  const int n_h = af ? static_cast<int>(af->rotors.size()) : 2;
  int c_h = -1;
  for (int k = 0; k < n_h; ++k) {
    const int i = log.Add(af ? "h_" + af->rotors[k].name : (k == 0 ? "h_upper" : "h_lower"));
    if (k == 0) c_h = i;
  }
  const int c_pl = log.Add("payload_kg");
  const int c_imu = af ? add3("imu_ax", "imu_ay", "imu_az") : -1;
  std::vector<int> c_aux;
  int tether_ch = -1, drawer_ch = -1;
  for (const auto& a : plant.attachments()) {
    const char* names[4];
    double vals[4];
    const int n = a->Channels(names, vals);
    for (int k = 0; k < n; ++k) {
      c_aux.push_back(log.Add(names[k]));
      if (std::string(names[k]) == "tether_N") tether_ch = static_cast<int>(c_aux.size()) - 1;
      if (std::string(names[k]) == "drawer_m") drawer_ch = static_cast<int>(c_aux.size()) - 1;
    }
  }

  FlightTrace tr;
  ControlReference ref;
  ControlOutput co;
  double aux_now[kMaxVars] = {};  // read by the allocator until the next SetAuxiliary
  Vec6 u_cmd = u0;
  const int steps = static_cast<int>(std::floor(sc.duration_s * params.control_rate_hz + 1e-9)) + 1;
  const auto wall0 = std::chrono::steady_clock::now();
  double solve_sum = 0;
  for (int k = 0; k < steps; ++k) {
    const double t = k / params.control_rate_hz;
    sc.reference(t, &ref);
    const ControlState xe = est.Measure();
    if (!aux_src.empty()) {
      for (size_t i = 0; i < aux_src.size(); ++i)
        aux_now[i] = aux_src[i] == AuxSource::kVbat          ? plant.vbat()
                     : aux_src[i] == AuxSource::kHeightUpper ? plant.height_upper()
                                                             : plant.height_lower();
      ctrl.SetAuxiliary(aux_now, static_cast<int>(aux_src.size()));
    }
    const auto c0 = std::chrono::steady_clock::now();
    const ControlStatus cs = ctrl.Step(xe, ref, &co);
    const double step_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - c0).count();
    if (cs == ControlStatus::kOk || cs == ControlStatus::kAllocatorLimited) u_cmd = co.alloc.u;
    if (cs == ControlStatus::kAllocatorLimited) ++res.alloc_limited_steps;
    const double solve_us = co.alloc.solve_us > 0 ? co.alloc.solve_us : step_us;
    solve_sum += solve_us;
    res.solve_us_max = std::max(res.solve_us_max, solve_us);

    const BodyState& s = plant.state();
    const Mat3 R = s.q.toRotationMatrix();
    tr.t.push_back(t);
    tr.p.push_back(s.p);
    tr.p_ref.push_back(ref.p);
    tr.R.push_back(R);
    tr.R_ref.push_back(ref.R);
    tr.h_lower.push_back(plant.height_lower());
    double aux_vals[8] = {0};
    {
      int j = 0;
      for (const auto& a : plant.attachments()) {
        const char* names[4];
        double vals[4];
        const int n = a->Channels(names, vals);
        for (int m = 0; m < n; ++m) aux_vals[j++] = vals[m];
      }
    }
    tr.aux_tether.push_back(tether_ch >= 0 ? aux_vals[tether_ch] : 0.0);
    tr.aux_drawer.push_back(drawer_ch >= 0 ? aux_vals[drawer_ch] : 0.0);

    if (opt.log) {
      // The logged state: the truth, or the estimate the controller used at this step.
      const bool est_state = opt.log_state == LogState::kEstimate;
      const Vec3 lp = est_state ? xe.p : s.p, lv = est_state ? xe.v : s.v, lw = est_state ? xe.w : s.w;
      const Quat lq = est_state ? Quat(xe.R) : s.q;
      log.Set(c_t, t);
      for (int i = 0; i < 3; ++i) {
        log.Set(c_p + i, lp[i]);
        log.Set(c_v + i, lv[i]);
        log.Set(c_w + i, lw[i]);
        log.Set(c_pr + i, ref.p[i]);
        log.Set(c_vr + i, ref.v[i]);
      }
      log.Set(c_q, lq.w());
      log.Set(c_q + 1, lq.x());
      log.Set(c_q + 2, lq.y());
      log.Set(c_q + 3, lq.z());
      const Quat qr(ref.R);
      log.Set(c_qr, qr.w());
      log.Set(c_qr + 1, qr.x());
      log.Set(c_qr + 2, qr.y());
      log.Set(c_qr + 3, qr.z());
      for (int i = 0; i < 6; ++i) {
        log.Set(c_wd + i, co.w_d[i]);
        log.Set(c_sig + i, co.sigma_hat[i]);
        log.Set(c_wc + i, co.w_c[i]);
        log.Set(c_wa + i, co.alloc.achieved[i]);
        log.Set(c_wt + i, plant.wrench()[i]);
      }
      for (int i = 0; i < n_act; ++i) {
        log.Set(c_u + i, u_cmd[i]);
        log.Set(c_act + i, plant.actuators()[i]);
      }
      log.Set(c_as, static_cast<double>(co.alloc.status));
      log.Set(c_cs, static_cast<double>(cs));
      log.Set(c_it, co.alloc.iterations);
      if (c_us >= 0) log.Set(c_us, solve_us);
      log.Set(c_vb, plant.vbat());
      for (int i = 0; i < n_h; ++i)
        log.Set(c_h + i, est_state ? plant.RotorHeightAt(i, lp, lq)
                         : af      ? plant.rotor_height(i)
                         : i == 0  ? plant.height_upper()
                                   : plant.height_lower());
      log.Set(c_pl, plant.payload_mass());
      if (c_imu >= 0)
        for (int i = 0; i < 3; ++i) log.Set(c_imu + i, plant.specific_force()[i]);
      for (size_t j = 0; j < c_aux.size(); ++j) log.Set(c_aux[j], aux_vals[j]);
    }

    // Failure criterion on the truth.
    const double err = (s.p - ref.p).norm();
    const double tilt = std::acos(std::clamp(R(2, 2), -1.0, 1.0)) / kDeg;
    if (!s.p.allFinite() || (t >= sc.fail_after_s && (err > sc.fail_pos_m || tilt > sc.fail_tilt_deg))) {
      res.failed_at_s = t;
      char buf[160];
      std::snprintf(buf, sizeof buf, "at t = %.2f s: position error %.0f mm, tilt %.1f deg (%s)", t,
                    err * 1000, tilt, sc.failure_criterion.c_str());
      res.failure = buf;
      break;
    }
    if (k + 1 == steps) break;
    for (int j = 0; j < sub; ++j) {
      plant.Step(u_cmd, t + j * dt, dt);
      est.Push(plant.state());
    }
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.steps = static_cast<int>(tr.t.size());
  res.sim_s = tr.t.empty() ? 0 : tr.t.back();
  res.solve_us_mean = solve_sum / std::max(res.steps, 1);
  res.success = res.failed_at_s < 0;

  ComputeFlightMetrics(sc, tr, &res.metrics);
  if (res.success && res.metrics.count("task_ok") && res.metrics["task_ok"] < 0.5) {
    res.success = false;
    res.failure = "task not completed (" + sc.failure_criterion + ")";
  }
  if (opt.log) {
    res.log.source = "float-sim";
    res.log.names = log.names;
    res.log.cols = std::move(log.cols);
    res.log.line_of_row.assign(res.steps, 0);
  }
  *out = std::move(res);
  return true;
}

void ComputeFlightMetrics(const Scenario& sc, const FlightTrace& tr,
                          std::map<std::string, double>* m) {
  // Generic metrics over the evaluation window (up to failure).
  double se = 0, sz = 0, ez_max = 0, ez_sum = 0, sa = 0, a_max = 0, tilt_max = 0;
  int n = 0;
  for (size_t i = 0; i < tr.t.size(); ++i) {
    if (tr.t[i] < sc.eval_start_s - 1e-9 || tr.t[i] > sc.eval_end_s + 1e-9) continue;
    const Vec3 e = tr.p[i] - tr.p_ref[i];
    se += e.squaredNorm();
    sz += e.z() * e.z();
    ez_sum += e.z();
    ez_max = std::max(ez_max, std::abs(e.z()));
    const double a = AngleBetween(tr.R_ref[i], tr.R[i]) / kDeg;
    sa += a * a;
    a_max = std::max(a_max, a);
    tilt_max = std::max(tilt_max, std::acos(std::clamp(tr.R[i](2, 2), -1.0, 1.0)) / kDeg);
    ++n;
  }
  if (n > 0) {
    (*m)["pos_rmse_mm"] = std::sqrt(se / n) * 1000;
    (*m)["z_rmse_mm"] = std::sqrt(sz / n) * 1000;
    (*m)["max_abs_ez_mm"] = ez_max * 1000;
    (*m)["mean_ez_mm"] = ez_sum / n * 1000;
    (*m)["att_rmse_deg"] = std::sqrt(sa / n);
    (*m)["max_att_dev_deg"] = a_max;
    (*m)["max_tilt_deg"] = tilt_max;
  }
  if (sc.metrics) {
    FlightTrace w;  // the evaluation window only
    for (size_t i = 0; i < tr.t.size(); ++i) {
      if (tr.t[i] < sc.eval_start_s - 1e-9 || tr.t[i] > sc.eval_end_s + 1e-9) continue;
      w.t.push_back(tr.t[i]);
      w.p.push_back(tr.p[i]);
      w.p_ref.push_back(tr.p_ref[i]);
      w.R.push_back(tr.R[i]);
      w.R_ref.push_back(tr.R_ref[i]);
      w.h_lower.push_back(tr.h_lower[i]);
      w.aux_tether.push_back(tr.aux_tether[i]);
      w.aux_drawer.push_back(tr.aux_drawer[i]);
    }
    sc.metrics(w, m);
  }
}

std::string FlightResultJson(const FlightResult& r, const Scenario& s) {
  nlohmann::ordered_json j;
  j["scenario"] = r.scenario;
  j["controller"] = r.controller;
  j["status"] = r.success ? "success" : "failure";
  for (const auto& [k, v] : r.metrics) j[k] = v;
  j["allocator"] = r.allocator;
  j["failure_criterion"] = s.failure_criterion;
  if (!r.success) {
    j["failure"] = r.failure;
    if (r.failed_at_s >= 0) j["failed_at_s"] = r.failed_at_s;
  }
  j["sim_s"] = r.sim_s;
  j["wall_s"] = r.wall_s;
  j["real_time_factor"] = r.wall_s > 0 ? r.sim_s / r.wall_s : 0.0;
  j["solve_us_mean"] = r.solve_us_mean;
  j["solve_us_max"] = r.solve_us_max;
  j["allocator_limited_steps"] = r.alloc_limited_steps;
  j["control_steps"] = r.steps;
  if (!s.note.empty()) j["note"] = s.note;
  nlohmann::ordered_json paper = nlohmann::ordered_json::object();
  auto it = s.paper.find(r.controller);
  if (it != s.paper.end()) {
    if (!it->second.status.empty()) paper["status"] = it->second.status;
    for (const auto& [k, v] : it->second.metrics) paper[k] = v;
    j["paper"] = paper;
  }
  return j.dump(2) + "\n";
}

}  // namespace flt::sim
