#include <algorithm>
#include <cmath>
#include <memory>

#include "sim/scenarios/scenario.h"

namespace flt::sim {

double SmoothStep(double s, double* ds, double* dds) {
  if (s <= 0 || s >= 1) {
    if (ds) *ds = 0;
    if (dds) *dds = 0;
    return s <= 0 ? 0.0 : 1.0;
  }
  if (ds) *ds = 30 * s * s * (s - 1) * (s - 1);
  if (dds) *dds = 60 * s * (2 * s * s - 3 * s + 1);
  return s * s * s * (10 + s * (-15 + 6 * s));
}

namespace {

constexpr double kDeg = M_PI / 180.0;

Mat3 YawPitch(double yaw, double pitch) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()))
      .toRotationMatrix();
}

PaperRow Row(const std::string& status, std::map<std::string, double> m) { return {status, m}; }

// ---- 8-shape: x = A sin(phi), y = A/2 sin(2 phi), z = z0 + 0.1 A sin(phi), yaw = 30 deg
// sin(phi); A and omega scaled so that max speed is 1 m/s and max acceleration 0.51 m/s^2;
// phi's rate ramps in over 3 s (smooth start from hover).
void EightShape(const ScenarioOptions& opt, Scenario* s) {
  s->name = "8-shape";
  s->summary = "spatial figure-eight, 1 m/s and 0.51 m/s^2 peak, coupled yaw (Table I)";
  const double cz = 0.1, yaw_amp = 30 * kDeg;
  // Shape constants for A = 1, omega = 1 (steady part), found by sampling.
  double s1 = 0, s2 = 0;
  for (int k = 0; k < 3600; ++k) {
    const double ph = 2 * M_PI * k / 3600;
    s1 = std::max(s1, std::hypot(std::cos(ph), std::cos(2 * ph), cz * std::cos(ph)));
    s2 = std::max(s2, std::hypot(std::sin(ph), 2 * std::sin(2 * ph), cz * std::sin(ph)));
  }
  const double omega = 0.51 * s1 / s2, A = 1.0 / (s1 * omega);
  const double ramp = 3.0, laps = opt.short_run ? 0.5 : 1.0;
  s->duration_s = ramp + laps * 2 * M_PI / omega + 1.0;
  s->eval_start_s = ramp;
  s->eval_end_s = s->duration_s - 1.0;
  s->start = Vec3(0, 0, 1.0);
  s->reference = [=](double t, ControlReference* r) {
    // phi_dot = omega * ramp profile; phi integrates it (closed form of the quintic's integral).
    double ds = 0, dds = 0;
    const double u = std::clamp(t / ramp, 0.0, 1.0);
    const double sm = SmoothStep(u, &ds, &dds);
    double phi, phid, phidd;
    if (t < ramp) {
      const double integral = ramp * (u * u * u * u * (2.5 + u * (-3 + u)));  // int_0^t sm
      phi = omega * integral;
      phid = omega * sm;
      phidd = omega * ds / ramp;
    } else {
      phi = omega * (ramp * 0.5 + (t - ramp));
      phid = omega;
      phidd = 0;
    }
    (void)dds;
    const Vec3 d1(A * std::cos(phi), A * std::cos(2 * phi), cz * A * std::cos(phi));
    const Vec3 d2(-A * std::sin(phi), -2 * A * std::sin(2 * phi), -cz * A * std::sin(phi));
    r->p = Vec3(A * std::sin(phi), 0.5 * A * std::sin(2 * phi), 1.0 + cz * A * std::sin(phi));
    r->v = d1 * phid;
    r->a = d2 * phid * phid + d1 * phidd;
    r->R = YawPitch(yaw_amp * std::sin(phi), 0);
  };
  s->fail_pos_m = 0.5;
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s->table_metrics = {"pos_rmse_mm", "att_rmse_deg", "max_abs_ez_mm"};
  s->paper = {
      {"lca", Row("success", {{"pos_rmse_mm", 49.7}, {"att_rmse_deg", 3.39}, {"max_abs_ez_mm", 97.3}})},
      {"l1-lca", Row("success", {{"pos_rmse_mm", 16.2}, {"att_rmse_deg", 2.97}, {"max_abs_ez_mm", 31.4}})},
      {"nlca", Row("success", {{"pos_rmse_mm", 46.7}, {"att_rmse_deg", 3.11}, {"max_abs_ez_mm", 61.2}})},
      {"proposed", Row("success", {{"pos_rmse_mm", 13.8}, {"att_rmse_deg", 2.91}, {"max_abs_ez_mm", 13.5}})},
  };
}

// ---- pitch-transition: hold (0, 0, 1) while the pitch reference steps 0 -> +P -> -P -> 0
// (smooth 1 s transitions).
void PitchTransition(const ScenarioOptions& opt, Scenario* s) {
  s->name = "pitch-transition";
  s->summary = "hold position while pitch switches between +P and -P (Table I)";
  const double P = opt.pitch_deg * kDeg;
  const double hold = opt.short_run ? 3.0 : 5.0;
  // Segments: settle 2 s, up to +P, hold, to -P, hold, back to 0, hold 2 s.
  const double t1 = 2.0, t2 = t1 + 1 + hold, t3 = t2 + 1 + hold, t4 = t3 + 1 + 2.0;
  s->duration_s = t4;
  s->eval_start_s = t1;
  s->eval_end_s = t4;
  s->reference = [=](double t, ControlReference* r) {
    double pitch = 0;
    if (t < t1) pitch = 0;
    else if (t < t2) pitch = P * SmoothStep(t - t1);
    else if (t < t3) pitch = P - 2 * P * SmoothStep(t - t2);
    else pitch = -P + P * SmoothStep(t - t3);
    r->p = Vec3(0, 0, 1);
    r->v.setZero();
    r->a.setZero();
    r->R = YawPitch(0, pitch);
  };
  s->fail_pos_m = 0.5;
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s->table_metrics = {"pos_rmse_mm", "att_rmse_deg", "max_abs_ez_mm"};
  s->paper = {
      {"lca", Row("success", {{"pos_rmse_mm", 180.2}, {"att_rmse_deg", 1.40}, {"max_abs_ez_mm", 297.6}})},
      {"nlca", Row("success", {{"pos_rmse_mm", 65.4}, {"att_rmse_deg", 1.07}, {"max_abs_ez_mm", 103.6}})},
      {"proposed", Row("success", {{"pos_rmse_mm", 11.0}, {"att_rmse_deg", 1.00}, {"max_abs_ez_mm", 26.0}})},
  };
  if (opt.pitch_deg != 20.0)
    s->note = "pitch amplitude " + std::to_string(opt.pitch_deg).substr(0, 4) +
              " deg, not the paper's 20: holding position at pitch P needs a body-x force m g sin P "
              "(6.2 N at 20 deg) with zero pitch torque, and the truth aero model (the one the bench "
              "data comes from) gives at most about 4.5 N with balanced upper/lower surfaces, i.e. "
              "P <= ~14 deg; the paper's vehicle must have more lateral authority than its own "
              "5.42 N tether figure suggests. Run with --pitch-deg 20 to see the saturation.";
}

// ---- table-overflight: 0.5 m/s at 1.0 m over a 2 m table whose top leaves 50 mm below the
// vehicle's bottom (bottom 170 mm below its centre).
void TableOverflight(const ScenarioOptions& opt, Scenario* s) {
  s->name = "table-overflight";
  s->summary = "0.5 m/s at 1.0 m over a table, 50 mm clearance: ground effect (Sec. VII-C)";
  const double x_start = -1.5, table_x0 = 0.0, table_len = opt.short_run ? 1.5 : 2.0;
  const double table_x1 = table_x0 + table_len, speed = 0.5, accel_t = 2.0;
  const double top = 1.0 - 0.170 - 0.050;
  const double cruise_end = x_start + speed * accel_t / 2;  // distance covered while speeding up
  (void)cruise_end;
  const double x_stop = table_x1 + 1.0;
  const double travel = x_stop - x_start;
  const double t_cruise = (travel - speed * accel_t) / speed;  // accel and decel take accel_t each
  const double t0 = 1.0, T = accel_t * 2 + t_cruise;
  s->duration_s = t0 + T + 2.0;
  s->start = Vec3(x_start, 0, 1.0);
  s->reference = [=](double t, ControlReference* r) {
    // Velocity profile: smooth ramp up, cruise, smooth ramp down; position integrates it.
    const double tau = std::clamp(t - t0, 0.0, T);
    double x, v, a;
    double ds;
    if (tau < accel_t) {
      const double u = tau / accel_t;
      const double sm = SmoothStep(u, &ds);
      v = speed * sm;
      a = speed * ds / accel_t;
      x = x_start + speed * accel_t * (u * u * u * u * (2.5 + u * (-3 + u)));
    } else if (tau < accel_t + t_cruise) {
      v = speed;
      a = 0;
      x = x_start + speed * accel_t / 2 + speed * (tau - accel_t);
    } else {
      const double u = (tau - accel_t - t_cruise) / accel_t;
      const double sm = SmoothStep(u, &ds);
      v = speed * (1 - sm);
      a = -speed * ds / accel_t;
      const double integral = u - (u * u * u * u * (2.5 + u * (-3 + u)));
      x = x_start + speed * accel_t / 2 + speed * t_cruise + speed * accel_t * integral;
    }
    if (t > t0 + T) v = a = 0;
    r->p = Vec3(x, 0, 1.0);
    r->v = Vec3(v, 0, 0);
    r->a = Vec3(a, 0, 0);
    r->R.setIdentity();
  };
  s->plant = [=](PlantParams* p) { p->surfaces.push_back({table_x0, table_x1, -0.4, 0.4, top}); };
  s->eval_start_s = t0;
  s->eval_end_s = s->duration_s;
  s->fail_pos_m = 0.5;
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  // Table region: while the lower rotor is over the table (its height above the surface
  // below jumps from ~0.9 m to 0.115 m).
  s->metrics = [=](const FlightTrace& tr, std::map<std::string, double>* m) {
    size_t a = tr.t.size(), b = 0;
    for (size_t i = 0; i < tr.t.size(); ++i)
      if (tr.h_lower[i] < 0.5) {
        a = std::min(a, i);
        b = i + 1;
      }
    if (a >= b) return;
    double peak = 0, steady = 0;
    const double t_end = tr.t[b - 1];
    int n = 0;
    for (size_t i = a; i < b; ++i) {
      const double ez = tr.p[i].z() - tr.p_ref[i].z();
      peak = std::max(peak, std::abs(ez));
      if (tr.t[i] >= t_end - 1.0) {
        steady += ez;
        ++n;
      }
    }
    steady /= std::max(n, 1);
    // Recovery: from table entry until e_z stays within 20% of the peak about its steady value.
    const double band = 0.2 * peak;
    size_t last_out = a;
    for (size_t i = a; i < b; ++i)
      if (std::abs(tr.p[i].z() - tr.p_ref[i].z() - steady) > band) last_out = i;
    (*m)["max_abs_ez_table_mm"] = peak * 1000;
    (*m)["steady_ez_mm"] = steady * 1000;
    (*m)["recovery_s"] = tr.t[last_out] - tr.t[a];
    (*m)["table_time_s"] = tr.t[b - 1] - tr.t[a];
  };
  s->table_metrics = {"max_abs_ez_table_mm", "recovery_s", "steady_ez_mm"};
  s->paper = {
      {"nlca", Row("success", {{"max_abs_ez_table_mm", 25.2}, {"recovery_s", 2.61}, {"steady_ez_mm", -23.0}})},
      {"proposed", Row("success", {{"max_abs_ez_table_mm", 15.0}, {"recovery_s", 1.02}, {"steady_ez_mm", -4.27}})},
  };
  s->note =
      "the truth's ground effect is the classical Cheeseman-Bennett thrust gain, so the vehicle "
      "rises over the table (steady e_z > 0); the paper's vehicle sinks (-23 mm), which suggests "
      "a suck-down/recirculation effect over a small table that the classical model lacks. "
      "Recovery: time from table entry until e_z stays within 20% of its peak about its steady "
      "value; steady: mean e_z over the last 1 s over the table.";
}

void Payload(double grams, const ScenarioOptions& opt, Scenario* s) {
  s->name = grams < 150 ? "payload-100g" : "payload-200g";
  s->summary = "hovering at 1 m, a " + std::to_string(static_cast<int>(grams)) +
               " g payload attaches magnetically at t = 3 s (Table II)";
  const double t_attach = 3.0;
  s->duration_s = t_attach + (opt.short_run ? 7.0 : 12.0);
  s->eval_start_s = t_attach;
  s->eval_end_s = s->duration_s;
  s->reference = [](double, ControlReference* r) {
    r->p = Vec3(0, 0, 1);
    r->v.setZero();
    r->a.setZero();
    r->R.setIdentity();
  };
  s->plant = [=](PlantParams* p) {
    p->payload.enabled = true;
    p->payload.t_attach = t_attach;
    p->payload.mass = grams / 1000.0;
    // Hung under the frame, 15 mm off-centre: a magnet never lands exactly on the axis.
    p->payload.offset_body = Vec3(0.015, -0.01, -0.15);
    const double r = 0.03, m = grams / 1000.0;
    p->payload.inertia = (0.4 * m * r * r) * Mat3::Identity();
  };
  s->fail_pos_m = 0.15;
  s->fail_tilt_deg = 30.0;
  s->fail_after_s = t_attach;
  s->failure_criterion = "after attachment: leaves a 150 mm safety box around the hover point "
                         "(the arena's geofence at 1 m) or tilts more than 30 deg";
  s->table_metrics = {"pos_rmse_mm", "z_rmse_mm", "max_abs_ez_mm", "att_rmse_deg"};
  if (grams < 150) {
    s->paper = {
        {"lca", Row("success", {{"pos_rmse_mm", 35.9}, {"z_rmse_mm", 24.9}, {"max_abs_ez_mm", 76.9}, {"att_rmse_deg", 2.68}})},
        {"l1-lca", Row("success", {{"pos_rmse_mm", 8.85}, {"z_rmse_mm", 7.48}, {"max_abs_ez_mm", 32.4}, {"att_rmse_deg", 0.743}})},
        {"nlca", Row("success", {{"pos_rmse_mm", 50.4}, {"z_rmse_mm", 45.9}, {"max_abs_ez_mm", 53.3}, {"att_rmse_deg", 1.97}})},
        {"proposed", Row("success", {{"pos_rmse_mm", 8.23}, {"z_rmse_mm", 6.40}, {"max_abs_ez_mm", 18.9}, {"att_rmse_deg", 0.557}})},
    };
  } else {
    s->paper = {
        {"lca", Row("failure", {})},
        {"l1-lca", Row("success", {{"pos_rmse_mm", 38.1}, {"z_rmse_mm", 36.5}, {"max_abs_ez_mm", 122.0}, {"att_rmse_deg", 2.96}})},
        {"nlca", Row("failure", {})},
        {"proposed", Row("success", {{"pos_rmse_mm", 13.4}, {"z_rmse_mm", 11.9}, {"max_abs_ez_mm", 34.7}, {"att_rmse_deg", 1.59}})},
    };
  }
}

void LongHover(const ScenarioOptions& opt, Scenario* s) {
  s->name = "long-hover";
  s->summary = "2 min hover with slowly varying actuator mismatch and battery sag (Sec. VII-C)";
  s->duration_s = opt.short_run ? 40.0 : 120.0;
  s->eval_start_s = 5.0;
  s->eval_end_s = s->duration_s;
  s->reference = [](double, ControlReference* r) {
    r->p = Vec3(0, 0, 1);
    r->v.setZero();
    r->a.setZero();
    r->R.setIdentity();
  };
  s->plant = [](PlantParams* p) {
    // Rotor gains drift by a few percent over a minute (motor heating, propeller wear): the
    // kind of mismatch a bench-identified model cannot contain.
    p->mismatch.bias = {-0.015, -0.02};
    p->mismatch.amp = {0.015, 0.01};
    p->mismatch.phase = {0.0, 1.2};
    p->mismatch.period_s = 90.0;
  };
  s->fail_pos_m = 0.5;
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s->table_metrics = {"mean_ez_mm", "z_rmse_mm", "pos_rmse_mm"};
  s->paper = {
      {"nlca", Row("success", {{"mean_ez_mm", -55.1}})},
      {"proposed", Row("success", {{"mean_ez_mm", -3.33}})},
  };
}

void TetherScenario(const ScenarioOptions& opt, Scenario* s) {
  s->name = "tether";
  s->summary = "zero roll/pitch command, the setpoint moves away from a tether anchor: rising "
               "lateral pull (Sec. VII-B)";
  const double ramp_t = opt.short_run ? 10.0 : 20.0;
  s->duration_s = 2.0 + ramp_t + 3.0;
  s->eval_start_s = 2.0;
  s->eval_end_s = s->duration_s;
  const double reach = 0.25;  // m of setpoint travel beyond the slack length
  s->reference = [=](double t, ControlReference* r) {
    const double u = std::clamp((t - 2.0) / ramp_t, 0.0, 1.0);
    r->p = Vec3(reach * u, 0, 1);
    r->v = Vec3((t > 2.0 && t < 2.0 + ramp_t) ? reach / ramp_t : 0.0, 0, 0);
    r->a.setZero();
    r->R.setIdentity();
  };
  const double attach_z = opt.tether_attach_z;
  s->attach = [=](TruthPlant* plant) {
    TetherParams tp;
    tp.attach_body = Vec3(-0.13, 0, attach_z);
    tp.anchor = Vec3(-1.13, 0, 1.0 + attach_z);
    tp.rest_length = 1.0;
    tp.stiffness = 60.0;  // elastic cord in series with the load cell
    tp.damping = 2.0;
    plant->AddAttachment(std::make_unique<Tether>(tp));
  };
  s->fail_pos_m = 0.6;
  s->failure_criterion = "position error > 0.6 m or tilt > 35 deg";
  s->metrics = [](const FlightTrace& tr, std::map<std::string, double>* m) {
    double fmax = 0, fmax_level = 0, tilt_max = 0;
    for (size_t i = 0; i < tr.t.size(); ++i) {
      const Vec3 zb = tr.R[i].col(2);
      const double tilt = std::acos(std::clamp(zb.z(), -1.0, 1.0)) / kDeg;
      const double roll = std::atan2(tr.R[i](2, 1), tr.R[i](2, 2)) / kDeg;
      const double pitch = std::asin(std::clamp(-tr.R[i](2, 0), -1.0, 1.0)) / kDeg;
      tilt_max = std::max(tilt_max, tilt);
      fmax = std::max(fmax, tr.aux_tether[i]);
      if (std::abs(roll) < 2.5 && std::abs(pitch) < 2.5) fmax_level = std::max(fmax_level, tr.aux_tether[i]);
    }
    (*m)["max_tether_N"] = fmax;
    (*m)["max_tether_level_N"] = fmax_level;  // while |roll|, |pitch| < 2.5 deg
    (*m)["max_tilt_deg"] = tilt_max;
  };
  s->table_metrics = {"max_tether_level_N", "max_tilt_deg"};
  s->paper = {{"proposed", Row("success", {{"max_tether_level_N", 5.42}, {"max_tilt_deg", 2.3}})}};
  s->note = "tether hooked at body z = " + std::to_string(attach_z * 1000).substr(0, 5) +
            " mm; with surfaces balanced for zero pitch torque the truth's lateral authority "
            "depends on that height (about 4.5 N at the CoM, 5.4 N at -22 mm).";
}

void DrawerScenario(const ScenarioOptions& opt, Scenario* s) {
  s->name = "drawer";
  s->summary = "hook into a drawer handle through a 2 cm clearance, pull it open, push it closed, "
               "zero roll/pitch (Sec. VII-D)";
  DrawerParams dp;
  const double hook_x = dp.hook_body.x(), hook_z = dp.hook_body.z();
  // Vehicle centre positions that put the hook tip in the middle of the gap.
  const double x_gap = dp.front_x - dp.gap_m / 2;
  const double x_in = x_gap - hook_x;
  const double z_above = dp.handle_z + 0.04 - hook_z, z_in = dp.handle_z - dp.handle_depth / 2 - hook_z;
  const double open = 0.15;
  const double tm = opt.short_run ? 0.7 : 1.0;  // time scale
  struct Key {
    double t;
    Vec3 p;
  };
  const std::vector<Key> keys = {
      {0.0, Vec3(x_in - 0.15, 0, z_above)},     // hover in front
      {2.0 * tm, Vec3(x_in - 0.15, 0, z_above)},
      {5.0 * tm, Vec3(x_in, 0, z_above)},       // over the gap
      {6.0 * tm, Vec3(x_in, 0, z_above)},
      {8.0 * tm, Vec3(x_in, 0, z_in)},          // hook down into the gap
      {9.0 * tm, Vec3(x_in, 0, z_in)},
      {13.0 * tm, Vec3(x_in - open, 0, z_in)},  // pull open
      {14.0 * tm, Vec3(x_in - open, 0, z_in)},
      {18.0 * tm, Vec3(x_in, 0, z_in)},         // push closed
      {20.0 * tm, Vec3(x_in, 0, z_in)},
  };
  s->duration_s = keys.back().t;
  s->eval_start_s = 0;
  s->eval_end_s = s->duration_s;
  s->start = keys[0].p;
  s->reference = [=](double t, ControlReference* r) {
    r->R.setIdentity();
    r->a.setZero();
    size_t k = 0;
    while (k + 2 < keys.size() && t >= keys[k + 1].t) ++k;
    const double T = keys[k + 1].t - keys[k].t;
    double ds = 0, dds = 0;
    const double sm = SmoothStep((t - keys[k].t) / T, &ds, &dds);
    const Vec3 d = keys[k + 1].p - keys[k].p;
    r->p = keys[k].p + sm * d;
    r->v = ds / T * d;
    r->a = dds / (T * T) * d;
  };
  s->attach = [=](TruthPlant* plant) { plant->AddAttachment(std::make_unique<Drawer>(dp)); };
  s->fail_pos_m = 0.2;
  s->failure_criterion = "position error > 0.2 m or tilt > 35 deg; task fails if the drawer does "
                         "not open by 80% of 0.15 m and close again to within 1 cm";
  s->metrics = [=](const FlightTrace& tr, std::map<std::string, double>* m) {
    double max_open = 0, off_axis = 0;
    for (size_t i = 0; i < tr.t.size(); ++i) {
      max_open = std::max(max_open, tr.aux_drawer[i]);
      const Vec3 e = tr.p[i] - tr.p_ref[i];
      off_axis = std::max(off_axis, std::abs(e.y()));
      if (tr.t[i] > 9.0 * tm) off_axis = std::max(off_axis, std::abs(e.z()));
    }
    (*m)["max_opening_mm"] = max_open * 1000;
    (*m)["final_opening_mm"] = tr.aux_drawer.empty() ? 0 : tr.aux_drawer.back() * 1000;
    (*m)["max_off_axis_mm"] = off_axis * 1000;
    (*m)["task_ok"] = (max_open > 0.8 * open && (tr.aux_drawer.empty() ? 1.0 : tr.aux_drawer.back()) < 0.01) ? 1 : 0;
  };
  s->table_metrics = {"max_att_dev_deg", "max_off_axis_mm", "max_opening_mm"};
  s->paper = {{"proposed", Row("success", {{"max_att_dev_deg", 3.41}, {"max_off_axis_mm", 12.2}})}};
  s->note = "off-axis error: |e_y| over the task and |e_z| once the hook is in; the drawer is a "
            "0.6 kg slide with viscous and Coulomb friction (not reported in the paper).";
}

// ---- vertical-steps (not in the paper): hover at 1 m, then altitude steps of +-0.3 m, each a
// quintic over 1 s (peak acceleration 1.7 m/s^2, peak jerk 18 m/s^3: the thrust changes by
// about 6 N in 0.5 s, within the throttle range the bench model saw), held 1 s. Where the
// motors' lag shows (the thrust rate reaches 33 N/s, so 65 ms more lag is a 2 N error); also a
// flight in which the thrust and the acceleration change together, unlike a hover.
// ---- ground-steps (not in the paper): the same steps near the floor: hover 4 s at 0.3 m (the
// lower rotor 1.6 radii above the floor, the frame's bottom 130 mm), then steps to 0.6 m (4.1
// radii). A hover at one height cannot tell a rotor's thrust gain from its ground effect (both
// scale its thrust by a constant there); the steps change the height and separate them.
void VerticalSteps(const std::string& name, double z0, double settle, const ScenarioOptions& opt, Scenario* s) {
  s->name = name;
  s->summary = z0 > 0.5 ? "altitude steps of +-0.3 m in 1 s from a 1 m hover: fast thrust changes (not in the paper)"
                        : "hover 4 s at 0.3 m over the floor, then steps to 0.6 m and back: ground effect against height (not in the paper)";
  const double h = 0.3, T = 1.0, hold = 1.0;
  const int cycles = opt.short_run ? 2 : 4;
  const double period = 2 * (T + hold);
  s->duration_s = settle + cycles * period;
  s->eval_start_s = settle;
  s->eval_end_s = s->duration_s;
  s->start = Vec3(0, 0, z0);
  s->reference = [=](double t, ControlReference* r) {
    double z = z0, vz = 0, az = 0;
    if (t > settle) {
      const double tc = std::fmod(t - settle, period);
      const bool up = tc < T + hold;
      const double ts = up ? tc : tc - (T + hold);
      double ds = 0, dds = 0;
      const double sm = SmoothStep(std::min(ts / T, 1.0), &ds, &dds);
      const double sign = up ? 1.0 : -1.0;
      z = up ? z0 + h * sm : z0 + h - h * sm;
      vz = sign * h * ds / T;
      az = sign * h * dds / (T * T);
    }
    r->p = Vec3(0, 0, z);
    r->v = Vec3(0, 0, vz);
    r->a = Vec3(0, 0, az);
    r->R.setIdentity();
  };
  s->fail_pos_m = 0.5;
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s->table_metrics = {"z_rmse_mm", "max_abs_ez_mm", "pos_rmse_mm"};
  s->note = "not one of the paper's experiments: a manoeuvre for diagnose-flight (motor lag, mass, ground effect)";
}

// Scenarios for any airframe (not the paper's; float-sim table leaves them out).
void Hover(const ScenarioOptions& opt, Scenario* s) {
  s->name = "hover";
  s->summary = "hover at 1 m";
  s->duration_s = opt.short_run ? 5.0 : 15.0;
  s->eval_start_s = 1.0;
  s->reference = [](double, ControlReference* r) {
    r->p = Vec3(0, 0, 1);
    r->v.setZero();
    r->a.setZero();
    r->R.setIdentity();
  };
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s->note = "not one of the paper's experiments: a sanity check for any airframe";
}

// A horizontal circle of radius 0.5 m at 0.5 m/s and 1 m height, heading fixed, starting at
// the origin; the angular rate ramps in over 2 s (C2).
void Circle(const ScenarioOptions& opt, Scenario* s) {
  s->name = "circle";
  s->summary = "circle, radius 0.5 m, 0.5 m/s, 1 m up";
  const double radius = 0.5, speed = 0.5, ramp = 2.0, w = speed / radius;
  s->duration_s = opt.short_run ? 10.0 : ramp + 2 * (2 * M_PI / w);
  s->eval_start_s = 1.0;
  s->reference = [=](double t, ControlReference* r) {
    double phi, dphi, ddphi;
    if (t < ramp) {
      const double x = t / ramp;
      double ds = 0, dds = 0;
      const double sm = SmoothStep(x, &ds, &dds);
      // phi' = w SmoothStep(t / ramp); phi = w ramp * integral of the quintic.
      phi = w * ramp * (std::pow(x, 6) - 3 * std::pow(x, 5) + 2.5 * std::pow(x, 4));
      dphi = w * sm;
      ddphi = w * ds / ramp;
    } else {
      phi = w * (0.5 * ramp + (t - ramp));
      dphi = w;
      ddphi = 0;
    }
    const double c = std::cos(phi), sn = std::sin(phi);
    r->p = Vec3(radius * sn, radius * (1 - c), 1.0);
    r->v = Vec3(radius * c * dphi, radius * sn * dphi, 0);
    r->a = Vec3(radius * (c * ddphi - sn * dphi * dphi), radius * (sn * ddphi + c * dphi * dphi), 0);
    r->R.setIdentity();
  };
  s->failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s->note = "not one of the paper's experiments: a sanity check for any airframe";
}

}  // namespace

std::vector<std::string> AirframeScenarioNames() { return {"hover", "circle"}; }

std::vector<std::string> ScenarioNames() {
  return {"8-shape", "pitch-transition", "table-overflight", "payload-100g",
          "payload-200g", "long-hover", "tether", "drawer", "vertical-steps", "ground-steps"};
}

bool TrajectoryScenario(const TrajectoryReference& traj, const std::string& name, Scenario* out, std::string* error) {
  if (!(traj.duration() >= 2.0)) {
    *error = name + ": the trajectory lasts " + std::to_string(traj.duration()) + " s; a flight needs at least 2 s";
    return false;
  }
  Scenario s;
  s.name = name;
  s.summary = "the trajectory " + name;
  s.duration_s = traj.duration();
  s.eval_start_s = 1.0;
  auto ref = std::make_shared<TrajectoryReference>(traj);
  s.reference = [ref](double t, ControlReference* r) { ref->Sample(t, r); };
  s.failure_criterion = "position error > 0.5 m or tilt > 35 deg";
  s.note = "a trajectory file, not one of the paper's experiments";
  *out = std::move(s);
  return true;
}

bool MakeScenario(const std::string& name, const ScenarioOptions& opt, Scenario* out,
                  std::string* error) {
  Scenario s;
  if (name == "8-shape") EightShape(opt, &s);
  else if (name == "pitch-transition") PitchTransition(opt, &s);
  else if (name == "table-overflight") TableOverflight(opt, &s);
  else if (name == "payload-100g") Payload(100, opt, &s);
  else if (name == "payload-200g") Payload(200, opt, &s);
  else if (name == "long-hover") LongHover(opt, &s);
  else if (name == "tether") TetherScenario(opt, &s);
  else if (name == "drawer") DrawerScenario(opt, &s);
  else if (name == "vertical-steps") VerticalSteps(name, 1.0, 2.0, opt, &s);
  else if (name == "ground-steps") VerticalSteps(name, 0.3, 4.0, opt, &s);
  else if (name == "hover") Hover(opt, &s);
  else if (name == "circle") Circle(opt, &s);
  else {
    std::string list;
    for (const auto& n : ScenarioNames()) list += (list.empty() ? "" : ", ") + n;
    for (const auto& n : AirframeScenarioNames()) list += ", " + n;
    *error = "unknown scenario '" + name + "' (choose " + list + ")";
    return false;
  }
  *out = std::move(s);
  return true;
}

}  // namespace flt::sim
