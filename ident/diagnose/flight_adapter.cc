#include "ident/diagnose/flight_adapter.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>

#include "ident/diagnose/roles.h"
#include "ident/diagnose/stats.h"

namespace flt::diagnose {
namespace {

const char* kAxis[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
const char* kXyz[3] = {"x", "y", "z"};
const char* kRotor[2] = {"upper", "lower"};
const char* kAct[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};

std::string Fmt(double v, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// One plant parameter a flight can reveal: its sensitivity (n x 6) and how to apply a change.
struct Param {
  std::string id, cause, law, unit, var, var_unit;
  std::vector<std::string> keys;
  double plausible = 1e300;  // largest change a vehicle could have; beyond it the fit is not this cause
  Eigen::MatrixXd S;
  Eigen::VectorXd x;  // the named variable (evidence, cause key)
  std::function<void(sim::PlantParams*, double)> apply;
  bool nonlinear = false;  // S is a secant: the size is refined on the replay (RefineNonlinear)
  bool smoothed = false;   // S already went through the replay's low-pass
};

// GE table nodes (h/R) an extension writes.
const std::vector<double> kNodes = {0.5, 0.6, 0.75, 0.9, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 12.0};

void ToTable(sim::GroundEffectParams* g) {
  if (g->law == sim::GroundEffectLaw::kTable) return;
  sim::GroundEffectParams t = *g;
  t.law = sim::GroundEffectLaw::kTable;
  t.h_over_r = kNodes;
  for (int i = 0; i < 2; ++i) {
    t.gain[i].clear();
    for (double x : kNodes) t.gain[i].push_back(g->Gain(i, x * g->rotor_radius_m));
  }
  *g = t;
}

Eigen::VectorXd Col(const std::vector<double>& v) { return Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()); }

std::vector<Param> BuildParams(const CsvTable& log, const sim::PlantParams& p, const FlightReplay& r, std::string* error) {
  const double hz = r.smooth_hz;
  std::vector<Param> ps;
  const int n = r.n;
  auto zero = [&] { return Eigen::MatrixXd::Zero(n, 6).eval(); };
  // Per-rotor constant gain and ground-effect shapes.
  for (int i = 0; i < 2; ++i) {
    const Eigen::MatrixXd dG = r.rotor_dgain.middleCols(6 * i, 6);
    Param g;
    g.id = std::string("rotor_gain:") + kRotor[i];
    g.cause = std::string("the ") + kRotor[i] + " rotor gives a different thrust than the plant says (a constant gain)";
    g.law = std::string("T_") + kRotor[i] + " = (rotor_gain + c) * T";
    g.unit = "1";
    g.keys = {"rotor_gain"};
    g.var = std::string("u_") + kAct[i];
    g.var_unit = "1";
    g.S = dG;
    const int ci = log.find(g.var);
    g.x = Eigen::VectorXd(n);
    for (int k = 0; k < n; ++k) g.x[k] = log.cols[ci][k];
    g.apply = [i](sim::PlantParams* q, double c) { q->aero.rotor_gain[i] += c; };
    g.plausible = 0.5;
    ps.push_back(g);
    const double rg = p.aero.rotor_gain[i];
    struct Shape {
      std::string name, law;
      std::function<double(double)> f;
    };
    std::vector<Shape> shapes;
    for (double s : {0.5, 1.0, 2.0})
      shapes.push_back({"exp" + Fmt(s), "gain(h/R) += c * exp(-(h/R)/" + Fmt(s) + ")", [s](double x) { return std::exp(-x / s); }});
    shapes.push_back({"cheeseman-bennett", "gain(h/R) += c * (1/(1 - (1/(4 h/R))^2) - 1)", [](double x) {
                        const double k = 1.0 / (4 * std::max(x, 0.5));
                        return 1.0 / (1.0 - k * k) - 1.0;
                      }});
    // Ground-effect shapes only when the rotor came within 3 radii of a surface.
    int near = 0;
    for (double x : r.h_over_r[i]) near += x < 3.0;
    if (near < std::max(20, n / 100)) shapes.clear();
    for (const Shape& sh : shapes) {
      Param q;
      q.id = std::string("ground_effect:") + kRotor[i] + ":" + sh.name;
      q.cause = std::string("the ground effect on the ") + kRotor[i] + " rotor is not the plant's law: its thrust gain changes with its height over the surface below";
      q.law = sh.law + " (" + kRotor[i] + " rotor)";
      q.unit = "1";
      q.keys = {"ground_effect"};
      q.plausible = 3.0;
      q.var = std::string("h_") + kRotor[i] + "/R";
      q.var_unit = "1";
      q.S = zero();
      q.x = Col(r.h_over_r[i]);
      for (int k = 0; k < n; ++k) {
        const double phi = sh.f(r.h_over_r[i][k]);  // beyond a thousandth the shape says nothing
        q.S.row(k) = dG.row(k) * (phi < 1e-3 ? 0.0 : rg * phi / std::max(r.ge_nominal[i][k], 1e-6));
      }
      const auto f = sh.f;
      q.apply = [i, f](sim::PlantParams* pp, double c) {
        ToTable(&pp->ground_effect);
        for (size_t j = 0; j < pp->ground_effect.h_over_r.size(); ++j)
          pp->ground_effect.gain[i][j] = std::max(0.0, pp->ground_effect.gain[i][j] + c * f(pp->ground_effect.h_over_r[j]));
      };
      ps.push_back(q);
    }
  }
  // Both rotors' thrust by one gain (air density, a batch of propellers, the ESCs' calibration).
  {
    Param g;
    g.id = "rotor_gain:both";
    g.cause = "both rotors give a different thrust than the plant says, by one gain (air density, propellers, ESC calibration)";
    g.law = "T_i = (rotor_gain_i + c) * T_i, both rotors";
    g.unit = "1";
    g.keys = {"rotor_gain"};
    g.var = "u_eta_mean";
    g.var_unit = "1";
    g.S = r.rotor_dgain.leftCols(6) + r.rotor_dgain.rightCols(6);
    const int c1 = log.find("u_eta1"), c2 = log.find("u_eta2");
    g.x = Eigen::VectorXd(n);
    for (int k = 0; k < n; ++k) g.x[k] = 0.5 * (log.cols[c1][k] + log.cols[c2][k]);
    g.apply = [](sim::PlantParams* q, double c) { q->aero.rotor_gain[0] += c, q->aero.rotor_gain[1] += c; };
    g.plausible = 0.5;
    ps.push_back(g);
  }
  // Drag per body axis.
  for (int j = 0; j < 3; ++j) {
    Param lin, quad, ang;
    lin.id = std::string("drag.linear[") + std::to_string(j) + "]";
    lin.cause = std::string("drag along body ") + kXyz[j] + " is not the plant's (linear in airspeed)";
    lin.law = std::string("F_") + kXyz[j] + " = -c * v_" + kXyz[j];
    lin.unit = "N/(m/s)";
    quad = lin;
    quad.id = std::string("drag.quadratic[") + std::to_string(j) + "]";
    quad.cause = std::string("drag along body ") + kXyz[j] + " is not the plant's (quadratic in airspeed)";
    quad.law = std::string("F_") + kXyz[j] + " = -c * |v_" + kXyz[j] + "| v_" + kXyz[j];
    quad.unit = "N/(m/s)^2";
    lin.keys = quad.keys = {"drag"};
    lin.plausible = quad.plausible = 5.0;
    lin.var = quad.var = std::string("airspeed_") + kXyz[j];
    lin.var_unit = quad.var_unit = "m/s";
    lin.S = quad.S = zero();
    lin.x = quad.x = r.airspeed_body.col(j);
    for (int k = 0; k < n; ++k) {
      const double v = r.airspeed_body(k, j);
      lin.S(k, j) = -v;
      quad.S(k, j) = -std::abs(v) * v;
    }
    lin.apply = [j](sim::PlantParams* q, double c) { q->drag.linear[j] = std::max(0.0, q->drag.linear[j] + c); };
    quad.apply = [j](sim::PlantParams* q, double c) { q->drag.quadratic[j] = std::max(0.0, q->drag.quadratic[j] + c); };
    ang.id = std::string("drag.angular[") + std::to_string(j) + "]";
    ang.cause = std::string("rotational damping about body ") + kXyz[j] + " is not the plant's";
    ang.law = std::string("T_") + kXyz[j] + " = -c * w_" + kXyz[j];
    ang.unit = "N*m/(rad/s)";
    ang.keys = {"drag"};
    ang.plausible = 0.1;
    ang.var = std::string("w") + kXyz[j];
    ang.var_unit = "rad/s";
    ang.S = zero();
    ang.x = r.rates.col(j);
    for (int k = 0; k < n; ++k) ang.S(k, 3 + j) = -r.rates(k, j);
    ang.apply = [j](sim::PlantParams* q, double c) { q->drag.angular[j] = std::max(0.0, q->drag.angular[j] + c); };
    ps.push_back(lin);
    ps.push_back(quad);
    ps.push_back(ang);
  }
  // Centre-of-mass offset.
  for (int j = 0; j < 3; ++j) {
    Param c;
    c.id = std::string("cg_offset_m[") + std::to_string(j) + "]";
    c.cause = std::string("the centre of mass is offset along body ") + kXyz[j] + " from where the plant has it: the rotor forces make a torque about it";
    c.law = std::string("tau = -c e_") + kXyz[j] + " x F";
    c.unit = "m";
    c.keys = {"cg_offset_m"};
    c.plausible = 0.05;
    c.var = "F_aero_z";
    c.var_unit = "N";
    c.S = zero();
    c.x = r.aero_force.col(2);
    for (int k = 0; k < n; ++k) {
      sim::Vec3 e = sim::Vec3::Zero();
      e[j] = 1;
      const sim::Vec3 F = r.aero_force.row(k).transpose();
      c.S.row(k).tail<3>() = (-e.cross(F)).transpose();
    }
    c.apply = [j](sim::PlantParams* q, double v) { q->cg_offset[j] += v; };
    ps.push_back(c);
  }
  {
    Param m;
    m.id = "mass_kg";
    m.cause = "the vehicle's mass is not the plant's";
    m.law = "F = (m + c) (a + g)";
    m.unit = "kg";
    m.keys = {"mass_kg"};
    m.plausible = 0.5 * p.body.mass;
    m.var = "accel_z";
    m.var_unit = "m/s^2";
    // The measured force scales with the mass, m (a + g); a vehicle heavier by c needs c (a + g)
    // more, so the nominal mass's measurement falls short by c (a + g) = c F / m. The column is
    // the predicted force over the mass (the commands through the plant), not the measured
    // acceleration: that carries the measurement's own noise (differentiated estimator
    // velocities), which a regressor must not share with the residual.
    m.S = zero();
    m.S.leftCols(3) = -r.force_needed / p.body.mass;
    m.x = r.accel_g_body.col(2);
    m.apply = [](sim::PlantParams* q, double c) { q->body.mass = std::max(0.05, q->body.mass + c); };
    ps.push_back(m);
  }
  // An event: a mass attached (or dropped) at time t_e, on a 0.5 s grid (a payload).
  for (double te = std::ceil(r.t.front() + 1.0); te < r.t.back() - 1.0; te += 0.5) {
    Param m;
    m.id = "event:mass@" + Fmt(te) + "s";
    m.cause = "the mass changes at t = " + Fmt(te) + " s (a payload attached or dropped: a world change, not a plant key)";
    m.law = "F = (m + c H(t - " + Fmt(te) + ")) (a + g)";
    m.unit = "kg";
    m.var = "t";
    m.var_unit = "s";
    m.S = zero();
    for (int k = 0; k < n; ++k)  // the predicted force over the mass, as for mass_kg
      if (r.t[k] >= te) m.S.row(k).head<3>() = -r.force_needed.row(k) / p.body.mass;
    m.x = Col(r.t);
    m.plausible = p.body.mass;
    ps.push_back(m);
    for (int j = 0; j < 2; ++j) {  // ... hung off-centre: the centre of mass moves at the same time
      Param c;
      c.id = "event:cg_offset[" + std::to_string(j) + "]@" + Fmt(te) + "s";
      c.cause = std::string("the centre of mass moves along body ") + kXyz[j] + " at t = " + Fmt(te) + " s (a payload hung off-centre)";
      c.law = std::string("tau = -c e_") + kXyz[j] + " x F for t >= " + Fmt(te) + " s";
      c.unit = "m";
      c.var = "t";
      c.var_unit = "s";
      c.S = zero();
      for (int k = 0; k < n; ++k) {
        if (r.t[k] < te) continue;
        sim::Vec3 e = sim::Vec3::Zero();
        e[j] = 1;
        const sim::Vec3 F = r.aero_force.row(k).transpose();
        c.S.row(k).tail<3>() = (-e.cross(F)).transpose();
      }
      c.x = Col(r.t);
      c.plausible = 0.05;
      ps.push_back(c);
    }
  }
  // Actuator lag, per actuator (and both motors together: two motors of one type, one ESC
  // setting): each motor's thrust follows its commanded thrust through a first-order lag
  // (each servo its commanded deflection). The effect is not linear in the time constant: the
  // sensitivity is the secant of the replay from tau to 2 tau (lags err slow far more often
  // than fast, and a lag that matters is of the order of the nominal), and the size is then
  // refined on the replay itself (RefineNonlinear). Where a rotor's sensitivity shows: its
  // thrust rate on Fz (climb and descent steps), its reaction torque rate on Tz.
  struct Lag {
    std::string id, what;
    std::vector<int> acts;
  };
  std::vector<Lag> lags;
  for (int a = 0; a < 6; ++a)
    lags.push_back({std::string(a < 2 ? "motor_tau_s[" : "servo_tau_s[") + std::to_string(a < 2 ? a : a - 2) + "]",
                    std::string(a < 2 ? "the motor of " : "the servo of ") + kAct[a], {a}});
  lags.push_back({"motor_tau_s[both]", "both motors (eta1 and eta2)", {0, 1}});
  // ... and each pair of servos of one kind (the upper and lower surface along one axis: the
  // same servo type, commanded together in a pitch or roll manoeuvre, where one axis's force
  // cannot tell them apart and a single servo's lag fitted there takes both).
  lags.push_back({"servo_tau_s[theta]", "both theta servos (theta1 and theta2)", {2, 3}});
  lags.push_back({"servo_tau_s[delta]", "both delta servos (delta1 and delta2)", {4, 5}});
  for (const Lag& lg : lags) {
    auto tau_of = [](sim::PlantParams* q, int a) { return a < 2 ? &q->motor_tau_s[a] : &q->servo_tau_s[a - 2]; };
    const std::vector<int> acts = lg.acts;
    auto apply = [acts, tau_of](sim::PlantParams* pp, double c) {
      for (int a : acts) *tau_of(pp, a) = std::max(1e-3, *tau_of(pp, a) + c);
    };
    sim::PlantParams q = p;
    const double d = *tau_of(&q, acts[0]);
    apply(&q, d);
    FlightReplay r2;
    if (!ReplayFlight(log, q, &r2, error, hz)) return {};
    const bool motor = acts[0] < 2;
    Param l;
    l.id = lg.id;
    l.cause = lg.what + (acts.size() > 1 ? " respond" : " responds") + " with another lag than the plant's";
    l.law = motor ? std::string("T_i(s) = T_cmd,i(s) / (1 + (tau + c) s), first-order lag of the commanded thrust (") +
                        (acts.size() > 1 ? "eta1 and eta2" : kAct[acts[0]]) + ")"
                  : std::string("d(s) = d_cmd(s) / (1 + (tau + c) s), first-order lag of the commanded deflection (") +
                        (acts.size() > 1 ? std::string(kAct[acts[0]]) + " and " + kAct[acts[1]] : std::string(kAct[acts[0]])) + ")";
    l.unit = "s";
    l.keys = {motor ? "motor_tau_s" : "servo_tau_s"};
    l.plausible = 0.3;
    l.var = acts.size() > 1 ? std::string(motor ? "rate_u_eta_mean" : acts[0] == 2 ? "rate_u_theta_mean" : "rate_u_delta_mean")
                            : std::string("rate_u_") + kAct[acts[0]];
    l.var_unit = motor ? "1/s" : "deg/s";
    l.S = (r2.predicted - r.predicted) / d;
    l.x = r.act_rate.col(acts[0]);
    for (size_t i = 1; i < acts.size(); ++i) l.x += r.act_rate.col(acts[i]);
    l.x /= static_cast<double>(acts.size());
    l.apply = apply;
    l.nonlinear = true;
    l.smoothed = true;  // a difference of two (low-passed) replays
    ps.push_back(l);
  }
  // Conditions without a plant key: the residual drifts with time or follows the battery.
  auto centred = [&](const std::vector<double>& v) {
    Eigen::VectorXd c = Col(v);
    return (c.array() - c.mean()).matrix().eval();
  };
  std::vector<std::pair<std::string, Eigen::VectorXd>> conds = {{"t", centred(r.t)}};
  if (log.find("vbat") >= 0) conds.push_back({"vbat", centred(r.vbat)});
  for (const auto& [name, v] : conds) {
    for (int ax = 0; ax < 6; ++ax) {
      Param g;
      g.id = "condition:" + name + ":" + kAxis[ax];
      g.cause = std::string("the residual ") + kAxis[ax] + " follows " + name + " (no plant key models this)";
      g.law = std::string(kAxis[ax]) + " += c * (" + name + " - mean)";
      g.unit = ax < 3 ? "N per unit" : "N*m per unit";
      g.var = name;
      g.var_unit = name == "t" ? "s" : "V";
      g.S = zero();
      g.S.col(ax) = v;
      g.x = v.array() + (name == "t" ? Col(r.t).mean() : Col(r.vbat).mean());
      ps.push_back(g);
    }
  }
  // Every sensitivity through the low-pass the measured and predicted wrench went through.
  for (Param& P : ps)
    if (!P.smoothed) SmoothRows(&P.S, r.t, hz);
  return ps;
}

// Roles (roles.h, as on the bench): a "# roles: a=response, b=condition" comment marks
// channels; responses never enter a hypothesis.
bool Responses(const CsvTable& log, std::set<std::string>* out, std::string* error) {
  ChannelRoles roles;
  if (!ParseRoleCommentList(log.comments, log.source, &roles, error)) return false;
  for (const auto& [name, role] : roles.role)
    if (role == Role::kResponse) out->insert(name);
  return true;
}

std::string Manoeuvre(const std::string& a, const std::string& b) {
  auto has = [&](const char* k) { return a.find(k) != std::string::npos || b.find(k) != std::string::npos; };
  if (has("ground_effect") && a.find("ground_effect") != std::string::npos && b.find("ground_effect") != std::string::npos)
    return "both rotors reach the surface together in this flight; fly over the obstacle at two or more heights (and "
           "with only the lower rotor over its edge) so that the rotors' heights over the surface change separately";
  if (has("ground_effect") && has("rotor_gain"))
    return "at one height over a surface a rotor's thrust gain and its ground effect scale its thrust alike: change the "
           "height, e.g. steps between 1.5 and 4 rotor radii over the floor (float-sim scenario ground-steps) or the same "
           "manoeuvre away from any surface and over it (the gain stays, the ground effect changes with h/R)";
  if (has("mass_kg") && has("rotor_gain:both"))
    return "no flight manoeuvre separates them: the force the vehicle needs scales with its mass as its thrust with a "
           "gain of both rotors, in every manoeuvre and on every axis; weigh the vehicle (the gain is then what remains)";
  if (has("mass_kg") && has("rotor_gain"))
    return "the force the vehicle needs scales with its mass as its thrust with a rotor's gain, in every manoeuvre; one "
           "rotor's gain also changes the yaw torque (Tz): fly long enough for Tz to show it (yaw steps)";
  if (has("drag") && has("condition:t"))
    return "fly the same path at two speeds, in both directions, early and late in the flight";
  if (has("cg_offset") && has("drag"))
    return "hover still (no airspeed) and then fly at constant speed along the axis";
  if (has("motor_tau_s") && a.find("motor_tau_s") != std::string::npos && b.find("motor_tau_s") != std::string::npos)
    return "climb and descent steps change both rotors' thrust together: a yaw step changes them apart (Tz), which tells "
           "one motor's lag from the other's";
  if (has("tau"))
    return "command steps of the actuator in question at hover (a lag shows in the response to fast commands only)";
  return "fly a manoeuvre in which " + a + " and " + b + " change independently";
}

double Rms(const Eigen::VectorXd& v) { return v.size() ? std::sqrt(v.squaredNorm() / v.size()) : 0.0; }

void HeldoutRmse(const FlightReplay& r, const std::vector<bool>& mask, double out[6]) {
  for (int a = 0; a < 6; ++a) {
    double s = 0;
    int m = 0;
    for (int k = 0; k < r.n; ++k)
      if (mask[k]) s += r.residual(k, a) * r.residual(k, a), ++m;
    out[a] = m ? std::sqrt(s / m) : 0.0;
  }
}

// Moving average over w rows (centred).
Eigen::VectorXd Smooth(const Eigen::VectorXd& v, int w) {
  const int n = static_cast<int>(v.size());
  Eigen::VectorXd o(n);
  for (int k = 0; k < n; ++k) {
    const int a = std::max(0, k - w / 2), b = std::min(n, k + w / 2 + 1);
    o[k] = v.segment(a, b - a).mean();
  }
  return o;
}

// Gauss-Newton on the replay for the findings of one axis whose parameters act nonlinearly
// (actuator lags): the engine's secant column named the cause; its size is where the replay
// with the changed plant explains the residual best, jointly with the axis's other findings
// (linear: re-fitted each step). On return beta holds the lags' sizes, X the columns at the
// solution (the last linearisation) and z the residual with the lags applied.
bool RefineNonlinear(const CsvTable& log, const sim::PlantParams& plant, const FlightReplay& r, const std::vector<Param>& ps,
                     const std::vector<int>& fparam, const std::vector<int>& train, int ax, const Eigen::VectorXd& y,
                     Eigen::MatrixXd* X, Eigen::VectorXd* beta, Eigen::VectorXd* z_out, std::string* error) {
  std::vector<int> nl;
  for (size_t f = 0; f < fparam.size(); ++f)
    if (ps[fparam[f]].nonlinear) nl.push_back(static_cast<int>(f));
  const int nt = static_cast<int>(train.size());
  *z_out = y;
  if (nl.empty()) return true;
  Eigen::VectorXd c = *beta;
  auto predicted_axis = [&](const Eigen::VectorXd& cv, Eigen::VectorXd* out) {
    sim::PlantParams q = plant;
    for (int f : nl) ps[fparam[f]].apply(&q, cv[f]);
    FlightReplay rr;
    if (!ReplayFlight(log, q, &rr, error, r.smooth_hz)) return false;
    out->resize(nt);
    for (int i = 0; i < nt; ++i) (*out)[i] = rr.predicted(train[i], ax) - r.predicted(train[i], ax);
    return true;
  };
  for (int it = 0; it < 6; ++it) {
    Eigen::VectorXd g0;
    if (!predicted_axis(c, &g0)) return false;
    for (int f : nl) {
      Eigen::VectorXd c2 = c, g1;
      const double h = 0.02 + 0.1 * std::abs(c[f]);  // s: a tenth of the change, at least 20 ms
      c2[f] += h;
      if (!predicted_axis(c2, &g1)) return false;
      X->col(f) = (g1 - g0) / h;
    }
    const Eigen::VectorXd z = y - g0;
    const Eigen::VectorXd b = SolveLeastSquares(*X, z);
    double step = 0;
    for (size_t f = 0; f < fparam.size(); ++f) {
      const bool is_nl = std::find(nl.begin(), nl.end(), static_cast<int>(f)) != nl.end();
      if (is_nl) {
        const double lim = ps[fparam[f]].plausible;
        const double nc = std::clamp(c[static_cast<int>(f)] + b[static_cast<int>(f)], -lim, lim);
        step = std::max(step, std::abs(nc - c[static_cast<int>(f)]));
        c[static_cast<int>(f)] = nc;
      } else {
        c[static_cast<int>(f)] = b[static_cast<int>(f)];
      }
    }
    if (step < 1e-4) break;
  }
  // At the solution: the residual with the lags applied (the caller re-fits the linear sizes and
  // the standard errors against X; the lags' coefficients there are the last Gauss-Newton step).
  Eigen::VectorXd g;
  if (!predicted_axis(c, &g)) return false;
  *z_out = y - g;
  for (int f : nl) (*beta)[f] = c[f];
  return true;
}

// Covariance of least-squares coefficients (X, residual e) from the residual's own
// autocorrelation (Newey-West: the score's autocovariances up to lag L, Bartlett weights),
// not white noise: the low-pass correlates neighbouring rows, differentiated estimator noise
// anti-correlates them, and a model error is correlated over seconds. L: the first lag at
// which the residual's autocorrelation is within its noise (2/sqrt(n)), at least the low-pass
// kernel's width (8 sigma), at most n/4.
Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& e, double kernel_sigma_rows) {
  const int n = static_cast<int>(X.rows()), p = static_cast<int>(X.cols());
  const double ee = e.squaredNorm();
  int L = static_cast<int>(std::ceil(8 * kernel_sigma_rows));
  if (ee > 0) {
    const double lim = 2.0 / std::sqrt(std::max(n, 1));
    int l = 1;
    for (; l < n / 4; ++l)
      if (std::abs(e.head(n - l).dot(e.tail(n - l)) / ee) < lim) break;
    L = std::max(L, l);
  }
  L = std::clamp(L, 0, std::max(n / 4, 0));
  const Eigen::MatrixXd Xe = X.array().colwise() * e.array();
  Eigen::MatrixXd S = Xe.transpose() * Xe;
  for (int l = 1; l <= L; ++l) {
    const Eigen::MatrixXd G = Xe.topRows(n - l).transpose() * Xe.bottomRows(n - l);
    S += (1.0 - l / (L + 1.0)) * (G + G.transpose());
  }
  const Eigen::MatrixXd B = (X.transpose() * X).completeOrthogonalDecomposition().pseudoInverse();
  return B * S * B * (static_cast<double>(n) / std::max(n - p, 1));
}

// The ground-effect shapes of one rotor are one effect (seen on several axes, or in other shapes).
std::string EffectGroup(const std::string& id) {
  return id.rfind("ground_effect:", 0) == 0 ? id.substr(0, id.rfind(':')) : id;
}

// A cause is one plant parameter and acts on all six axes at once; the engine weighs the
// alternatives of a finding on its own axis. Across the axes: each candidate (the finding's
// parameter and its alternatives) gets one size, fitted to every axis (weights: the smallest
// effect worth a finding per axis), and a candidate is ruled out when on some axis it leaves an
// error worth a finding that another candidate does not leave (and never the reverse). A mass
// error has no torque, one rotor's gain has a yaw torque: Tz tells them apart even where Fz
// cannot. What survives stays ambiguous, with the manoeuvre that would separate it.
void ResolveAcrossAxes(const std::vector<Param>& ps, const std::vector<int>& train, const std::map<std::string, Eigen::VectorXd> contrib[6],
                       const Eigen::VectorXd resid_after[6], const FlightDiagnoseOptions& opt, double kernel_sigma_rows,
                       FlightDiagnosis* d) {
  const int nt = static_cast<int>(train.size());
  auto find = [&](const std::string& id) -> const Param* {
    for (const Param& P : ps)
      if (P.id == id) return &P;
    return nullptr;
  };
  const char* axes[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
  for (FlightFinding& ff : d->findings) {
    if (!ff.engine.ambiguous) continue;
    std::vector<const Param*> cand = {find(ff.param)};
    for (const auto& al : ff.engine.alternatives) cand.push_back(find(al.id));
    if (std::find(cand.begin(), cand.end(), nullptr) != cand.end()) continue;
    std::set<std::string> ids;  // by effect: a ground-effect shape found on another axis is the same effect
    for (const Param* P : cand) ids.insert(EffectGroup(P->id));
    double w[6];
    Eigen::VectorXd y[6];
    for (int a = 0; a < 6; ++a) {
      w[a] = a < 3 ? opt.min_force_n : opt.min_torque_nm;
      y[a] = resid_after[a];
      for (const auto& [id, v] : contrib[a])
        if (ids.count(EffectGroup(id))) y[a] += v;
    }
    const int m = static_cast<int>(cand.size());
    std::vector<std::array<double, 6>> misfit(m);
    std::vector<double> size(m);
    for (int c = 0; c < m; ++c) {
      double num = 0, den = 0;
      Eigen::VectorXd S[6];
      for (int a = 0; a < 6; ++a) {
        S[a].resize(nt);
        for (int i = 0; i < nt; ++i) S[a][i] = cand[c]->S(train[i], a);
        num += S[a].dot(y[a]) / (w[a] * w[a]);
        den += S[a].squaredNorm() / (w[a] * w[a]);
      }
      size[c] = den > 0 ? num / den : 0.0;
      for (int a = 0; a < 6; ++a) misfit[c][a] = std::sqrt((y[a] - size[c] * S[a]).squaredNorm() / std::max(nt, 1));
    }
    std::vector<bool> out(m, false);
    std::vector<std::string> why(m);
    for (int c = 0; c < m; ++c)
      for (int o = 0; o < m && !out[c]; ++o) {
        if (o == c) continue;
        bool worse = false, better = false;
        int at = -1;
        for (int a = 0; a < 6; ++a) {
          if (misfit[c][a] - misfit[o][a] >= w[a]) worse = true, at = a;
          if (misfit[o][a] - misfit[c][a] >= w[a]) better = true;
        }
        if (worse && !better) {
          out[c] = true;
          why[c] = cand[c]->id + " leaves " + Fmt(misfit[c][at]) + (at < 3 ? " N" : " N*m") + " RMS on " + axes[at] +
                   " where " + cand[o]->id + " leaves " + Fmt(misfit[o][at]);
        }
      }
    int survivors = 0, first = -1;
    for (int c = 0; c < m; ++c)
      if (!out[c]) survivors += 1, first = first < 0 ? c : first;
    if (survivors == 0 || survivors == m) continue;
    std::string note = ff.axis + ": " + ff.param + " is ambiguous on " + ff.axis + " alone; across the axes:";
    for (int c = 0; c < m; ++c)
      if (out[c]) note += " " + why[c] + ";";
    if (out[0]) {  // the engine's choice is ruled out: the finding is the survivor
      const Param& P = *cand[first];
      ff.param = P.id;
      ff.plant_keys = P.keys;
      ff.cause = P.cause;
      ff.law = P.law;
      ff.unit = P.unit;
      // Its size on this axis, with the other findings' parts removed; the standard error scaled
      // from the engine's by the ratio of the columns' norms (same residual, same rows).
      const int a = static_cast<int>(std::find_if(std::begin(axes), std::end(axes), [&](const char* s) { return ff.axis == s; }) - std::begin(axes));
      Eigen::VectorXd S(nt);
      for (int i = 0; i < nt; ++i) S[i] = P.S(train[i], a);
      const double sn = S.squaredNorm();
      const double v = sn > 0 ? S.dot(y[a]) / sn : 0.0;
      const Eigen::VectorXd e = y[a] - v * S;
      ff.se = sn > 0 ? std::sqrt(std::max(HacCovariance(S, e, kernel_sigma_rows)(0, 0), 0.0)) : 0.0;
      ff.value = v;
      note += " the finding is " + P.id;
    }
    d->notes.push_back(note);
    std::vector<Alternative> keep;
    for (int c = 1; c < m; ++c)
      if (!out[c]) keep.push_back(ff.engine.alternatives[c - 1]);
    if (out[0]) {  // the former choice is no alternative; the survivors other than the new choice are
      keep.clear();
      for (int c = 1; c < m; ++c)
        if (!out[c] && c != first) keep.push_back(ff.engine.alternatives[c - 1]);
    }
    ff.engine.alternatives = keep;
    ff.engine.ambiguous = !keep.empty();
    ff.experiment = keep.empty() ? std::string() : Manoeuvre(ff.param, keep.front().id);
  }
}

}  // namespace

bool DiagnoseFlight(const CsvTable& log_in, const sim::PlantParams& plant, const FlightDiagnoseOptions& opt,
                    FlightDiagnosis* out, std::string* error) {
  FlightDiagnosis& d = *out;
  d = FlightDiagnosis{};
  if (!CheckFlightLog(log_in, error)) return false;
  const CsvTable log = AlignStateTime(log_in, opt.state_latency_s);
  if (!ReplayFlight(log, plant, &d.before, error, opt.smooth_hz)) return false;
  const FlightReplay& r = d.before;
  const int n = r.n;
  d.heldout.resize(n);
  const double t0 = r.t.front();
  for (int k = 0; k < n; ++k) d.heldout[k] = static_cast<long>(std::floor((r.t[k] - t0) / opt.block_s)) % 2 == 1;
  std::vector<bool> used(n);
  std::vector<int> train;
  // Rows within the low-pass kernel (4 sigma) of a block edge see both blocks: neither fitted
  // nor held out.
  const double kernel_sigma = KernelSigmaRows(r.t, opt.smooth_hz);
  const int edge = static_cast<int>(std::ceil(4 * kernel_sigma));
  std::vector<bool> near_edge(n, false);
  for (int k = 1; k < n; ++k)
    if (d.heldout[k] != d.heldout[k - 1])
      for (int j = std::max(0, k - edge); j < std::min(n, k + edge); ++j) near_edge[j] = true;
  for (int k = 0; k < n; ++k) {
    used[k] = r.t[k] - t0 >= opt.warmup_s && !near_edge[k];
    if (!used[k]) d.heldout[k] = false;
    if (used[k] && !d.heldout[k]) train.push_back(k);
  }
  std::vector<Param> ps = BuildParams(log, plant, r, error);
  if (ps.empty()) return false;
  std::set<std::string> responses;
  if (!Responses(log, &responses, error)) return false;
  for (const auto& name : responses) d.notes.push_back("channel " + name + " is a response (roles comment): never a cause");
  const int nt = static_cast<int>(train.size());
  // Per axis: the engine with the flight dictionary.
  struct Estimate {
    std::string id;
    double value = 0, rel = 0;
  };
  std::map<std::string, std::vector<Estimate>> estimate;  // effect -> its estimates (axes, shapes)
  std::map<std::string, Eigen::VectorXd> contrib[6];  // per axis: each finding's fitted part (train rows)
  Eigen::VectorXd resid_after[6];                      // per axis: the residual after its findings
  for (int a = 0; a < 6; ++a) {
    resid_after[a].resize(nt);
    for (int i = 0; i < nt; ++i) resid_after[a][i] = r.residual(train[i], a);
  }
  constexpr int kAttempts = 4;
  for (int ax = 0; ax < 6; ++ax) {
    std::set<std::string> excluded;  // hypotheses whose fitted size no such cause can have
    for (int attempt = 0; attempt < kAttempts; ++attempt) {
      Problem pb;
      pb.component = kAxis[ax];
      pb.unit = ax < 3 ? "N" : "N*m";
      pb.intercept = false;
      pb.y.resize(nt);
      for (int i = 0; i < nt; ++i) pb.y[i] = r.residual(train[i], ax);
      std::map<std::string, int> var_col;
      std::vector<Eigen::VectorXd> cols;
      std::vector<int> hyp_param, hyp_col, hyp_var;
      for (size_t q = 0; q < ps.size(); ++q) {
        const Param& P = ps[q];
        if (responses.count(P.var) || excluded.count(P.id)) continue;
        Eigen::VectorXd s(nt);
        for (int i = 0; i < nt; ++i) s[i] = P.S(train[i], ax);
        if (s.cwiseAbs().maxCoeff() < 1e-12) continue;
        if (!var_col.count(P.var)) {
          var_col[P.var] = static_cast<int>(pb.names.size());
          pb.names.push_back(P.var);
          pb.units.push_back(P.var_unit);
          pb.words.push_back(P.var);
          Eigen::VectorXd x(nt);
          for (int i = 0; i < nt; ++i) x[i] = P.x[train[i]];
          cols.push_back(x);
        }
        hyp_var.push_back(var_col[P.var]);
        hyp_col.push_back(static_cast<int>(pb.names.size()));
        pb.names.push_back("d" + std::string(kAxis[ax]) + "/d" + P.id);
        pb.units.push_back(pb.unit + " per " + P.unit);
        pb.words.push_back("sensitivity of " + std::string(kAxis[ax]) + " to " + P.id);
        cols.push_back(s);
        hyp_param.push_back(static_cast<int>(q));
      }
      if (hyp_param.empty()) break;
      pb.x.resize(nt, static_cast<int>(cols.size()));
      for (size_t c = 0; c < cols.size(); ++c) pb.x.col(static_cast<int>(c)) = cols[c];
      Options eo = opt.engine;
      eo.alpha = opt.engine.alpha / 6;
      eo.min_effect_abs = ax < 3 ? opt.min_force_n : opt.min_torque_nm;
      eo.dictionary.order = false;
      eo.dictionary.warmup_fractions.clear();
      eo.dictionary.extensions = {[&](Problem* p, std::vector<Hypothesis>* hs, std::vector<DerivedColumn>*) {
        for (size_t h = 0; h < hyp_param.size(); ++h) {
          const Param& P = ps[hyp_param[h]];
          Hypothesis y;
          y.id = P.id;
          y.family = Family::kCustom;
          y.cause = P.cause;
          y.form = P.law;
          y.vars = {hyp_var[h]};
          y.terms = {{{{hyp_col[h], 1}}, 1.0}};
          hs->push_back(y);
        }
        (void)p;
      }};
      Diagnosis dg;
      if (!Diagnose(pb, eo, &dg, error)) return false;
      for (const auto& n2 : dg.notes) d.notes.push_back(std::string(kAxis[ax]) + ": " + n2);
      if (dg.findings.empty()) break;
      // Standard errors from the joint fit of the accepted columns and the residual's own
      // autocorrelation (HacCovariance).
      Eigen::MatrixXd X(nt, dg.findings.size());
      std::vector<int> fparam;
      for (size_t f = 0; f < dg.findings.size(); ++f) {
        int q = -1;
        for (size_t h = 0; h < hyp_param.size(); ++h)
          if (ps[hyp_param[h]].id == dg.findings[f].hypothesis.id) q = static_cast<int>(h);
        X.col(static_cast<int>(f)) = pb.x.col(hyp_col[q]);
        fparam.push_back(hyp_param[q]);
      }
      Eigen::VectorXd beta = SolveLeastSquares(X, pb.y), z;
      if (!RefineNonlinear(log, plant, r, ps, fparam, train, ax, pb.y, &X, &beta, &z, error)) return false;
      const Eigen::VectorXd b = SolveLeastSquares(X, z);
      for (size_t f = 0; f < fparam.size(); ++f) beta[static_cast<int>(f)] = ps[fparam[f]].nonlinear ? beta[static_cast<int>(f)] + b[static_cast<int>(f)] : b[static_cast<int>(f)];
      const Eigen::VectorXd e = z - X * b;
      const Eigen::MatrixXd cov = HacCovariance(X, e, kernel_sigma);
      // A size beyond what the cause can be says the residual is not that cause: the axis is
      // diagnosed again without it (an obstacle moves both rotors' heights together, and a shape
      // of the far rotor scaled by 13 can fit the near rotor's effect best).
      bool retry = false;
      for (size_t f = 0; f < dg.findings.size() && attempt + 1 < kAttempts; ++f) {
        const Param& P = ps[fparam[f]];
        if (std::abs(beta[static_cast<int>(f)]) <= P.plausible) continue;
        d.notes.push_back(std::string(kAxis[ax]) + ": the residual is best fitted by " + P.id + " but with c = " +
                          Fmt(beta[static_cast<int>(f)]) + " " + P.unit + ", beyond what that cause can be (|c| <= " +
                          Fmt(P.plausible) + "): not this cause; the axis is diagnosed again without it");
        excluded.insert(P.id);
        retry = true;
      }
      if (retry) continue;
      for (size_t f = 0; f < dg.findings.size(); ++f) {
        const Param& P = ps[fparam[f]];
        if (std::abs(beta[static_cast<int>(f)]) > P.plausible) {
          d.notes.push_back(std::string(kAxis[ax]) + ": the residual is best fitted by " + P.id + " but with c = " +
                            Fmt(beta[static_cast<int>(f)]) + " " + P.unit + ", beyond what that cause can be (|c| <= " +
                            Fmt(P.plausible) + "): not a finding; the cause is something the dictionary lacks");
          continue;
        }
        FlightFinding ff;
        ff.axis = kAxis[ax];
        ff.param = P.id;
        ff.plant_keys = P.keys;
        ff.cause = P.cause;
        ff.law = P.law;
        ff.unit = P.unit;
        ff.value = beta[static_cast<int>(f)];
        ff.se = std::sqrt(std::max(cov(f, f), 0.0));
        ff.engine = dg.findings[f];
        if (ff.engine.ambiguous && !ff.engine.alternatives.empty())
          ff.experiment = Manoeuvre(P.id, ff.engine.alternatives.front().id);
        d.findings.push_back(ff);
        contrib[ax][P.id] = X.col(static_cast<int>(f)) * beta[static_cast<int>(f)];
      }
      resid_after[ax] = e;
      break;
    }
  }
  ResolveAcrossAxes(ps, train, contrib, resid_after, opt, kernel_sigma, &d);
  for (const FlightFinding& ff : d.findings) {
    const Param* pp = nullptr;
    for (const Param& P : ps)
      if (P.id == ff.param) pp = &P;
    if (!pp || !pp->apply) continue;
    // One effect, several estimates: the ground-effect shapes of one rotor are one effect
    // (seen on several axes, or in other shapes).
    const double rel = ff.se / std::max(std::abs(ff.value), 1e-300);
    estimate[EffectGroup(ff.param)].push_back({ff.param, ff.value, rel});
  }
  // The extended plant: each effect once. Each must make the replay better over all six axes
  // on the fitted blocks (an estimate from one axis that makes another worse is not the cause
  // there: two motors' lags seen as one on Fz show on Tz): effects in order of precision (the
  // smallest relative standard error of their estimates), of an effect's estimates the one
  // with the best replay over the six axes, kept when the sum over the axes of RSS / nominal
  // RSS falls (relative standard errors of different shapes fitted on different axes do not
  // say which shape fits the flight).
  d.extended = plant;
  {
    std::vector<std::vector<Estimate>> order;
    for (const auto& [group, es] : estimate) order.push_back(es);
    auto best_rel = [](const std::vector<Estimate>& es) {
      double b = 1e300;
      for (const Estimate& e : es) b = std::min(b, e.rel);
      return b;
    };
    std::sort(order.begin(), order.end(), [&](const auto& a, const auto& b) { return best_rel(a) < best_rel(b); });
    double rss0[6];
    auto cost = [&](const FlightReplay& rr) {
      double c = 0;
      for (int a = 0; a < 6; ++a) {
        double s2 = 0;
        for (int k : train) s2 += rr.residual(k, a) * rr.residual(k, a);
        c += s2 / rss0[a];
      }
      return c;
    };
    for (int a = 0; a < 6; ++a) {
      rss0[a] = 1e-300;
      for (int k : train) rss0[a] += r.residual(k, a) * r.residual(k, a);
    }
    double c_now = 6.0;
    // A linear effect found on several axes: each of its shapes also with one size fitted to
    // all six axes at once (weights: the smallest effect worth a finding per axis), as a cause
    // acts on all axes with one value.
    auto joint_size = [&](const Param& P, const std::string& group) {
      double num = 0, den = 0;
      for (int a = 0; a < 6; ++a) {
        const double w = a < 3 ? opt.min_force_n : opt.min_torque_nm;
        Eigen::VectorXd y = resid_after[a], S(nt);
        for (const auto& [id, v] : contrib[a])
          if (EffectGroup(id) == group) y += v;
        for (int i = 0; i < nt; ++i) S[i] = P.S(train[i], a);
        num += S.dot(y) / (w * w);
        den += S.squaredNorm() / (w * w);
      }
      return den > 0 ? num / den : 0.0;
    };
    for (std::vector<Estimate> es : order) {
      if (es.size() > 1) {
        const std::string group = EffectGroup(es.front().id);
        const size_t n_est = es.size();
        for (size_t i = 0; i < n_est; ++i)
          for (const Param& P : ps)
            if (P.id == es[i].id && !P.nonlinear) {
              const double c = joint_size(P, group);
              if (std::abs(c) <= P.plausible) es.push_back({P.id, c, es[i].rel});
            }
      }
      double c_best = 1e300;
      sim::PlantParams q_best;
      std::string what;
      for (const Estimate& e : es)
        for (const Param& P : ps) {
          if (P.id != e.id) continue;
          sim::PlantParams q = d.extended;
          P.apply(&q, e.value);
          FlightReplay rr;
          if (!ReplayFlight(log, q, &rr, error, opt.smooth_hz)) return false;
          const double c = cost(rr);
          if (c < c_best) c_best = c, q_best = q, what = P.id + " = " + Fmt(e.value) + " " + P.unit;
        }
      if (c_best < c_now) {
        d.extended = q_best;
        c_now = c_best;
        if (es.size() > 1) d.notes.push_back(what + " is written to the extended plant: of the effect's " + std::to_string(es.size()) + " estimates the best replay over the six axes");
      } else if (!what.empty()) {
        d.notes.push_back(what + " is not written to the extended plant: with it the replay is worse over the six axes (sum of RSS / nominal RSS " + Fmt(c_now) + " -> " + Fmt(c_best) + ")");
      }
    }
  }
  if (!ReplayFlight(log, d.extended, &d.after, error, opt.smooth_hz)) return false;
  HeldoutRmse(d.before, d.heldout, d.heldout_rmse_before);
  HeldoutRmse(d.after, d.heldout, d.heldout_rmse_after);
  std::vector<bool> row_mask(log.rows(), false);
  for (int k = 0; k < n; ++k) row_mask[k] = d.heldout[k];
  d.horizon_before_m = HorizonError(log, plant, opt.horizon_rows, 10, row_mask);
  d.horizon_after_m = d.findings.empty() ? d.horizon_before_m : HorizonError(log, d.extended, opt.horizon_rows, 10, row_mask);
  // L1: sigma estimates measured - (allocator-achieved wrench); compare with that, smoothed.
  const int wa0 = log.find("wa_Fx");
  for (int a = 0; a < 6; ++a) {
    SigmaCheck& s = d.sigma[a];
    if (wa0 < 0 || !std::isfinite(r.sigma(0, a))) {
      s.agrees = true;
      continue;
    }
    const int ci = log.find(std::string("wa_") + kAxis[a]);
    if (ci < 0) continue;
    Eigen::VectorXd dist(n);
    for (int k = 0; k < n; ++k) dist[k] = r.measured(k, a) - log.cols[ci][k];
    const Eigen::VectorXd ds = Smooth(dist, 50), ss = Smooth(r.sigma.col(a), 50);
    s.sigma_mean = ss.mean();
    s.residual_mean = ds.mean();
    s.rms_diff = Rms(ds - ss);
    const Eigen::VectorXd dc = ds.array() - ds.mean(), sc = ss.array() - ss.mean();
    s.correlation = dc.norm() > 0 && sc.norm() > 0 ? dc.dot(sc) / (dc.norm() * sc.norm()) : 0.0;
    const double floor = a < 3 ? opt.min_force_n : opt.min_torque_nm;
    s.agrees = s.rms_diff <= std::max(0.3 * Rms(ds), 2 * floor);
    if (!s.agrees)
      d.notes.push_back(std::string("L1 sigma_") + kAxis[a] + " disagrees with the measured disturbance (measured - achieved wrench): RMS difference " +
                        Fmt(s.rms_diff) + (a < 3 ? " N" : " N*m") + ", means " + Fmt(s.sigma_mean) + " vs " + Fmt(s.residual_mean));
  }
  return true;
}

nlohmann::json FlightFindingsJson(const FlightDiagnosis& d) {
  using nlohmann::json;
  json j;
  j["format"] = "float-flight-findings";
  j["version"] = 1;
  j["findings"] = json::array();
  for (const FlightFinding& f : d.findings) {
    const int a = static_cast<int>(std::find_if(std::begin(kAxis), std::end(kAxis), [&](const char* s) { return f.axis == s; }) - std::begin(kAxis));
    json x;
    x["component"] = f.axis;
    x["cause"] = f.cause;
    x["variables"] = f.engine.variables;
    x["terms"] = json::array({f.param});
    x["law"] = f.law;
    x["parameter"] = f.param;
    x["size"] = {{"value", f.value}, {"se", f.se}, {"unit", f.unit}};
    x["plant_keys"] = f.plant_keys;
    const double tss_b = d.heldout_rmse_before[a], tss_a = d.heldout_rmse_after[a];
    x["heldout"] = {{"rmse_before", tss_b}, {"rmse_after", tss_a}, {"r2_before", 0.0},
                    {"r2_after", tss_b > 0 ? 1.0 - (tss_a * tss_a) / (tss_b * tss_b) : 0.0},
                    {"what", "replay residual RMS on the held-out 1 s blocks, nominal plant vs extended plant; r2 relative to the nominal residual"}};
    x["engine"] = {{"f_stat", f.engine.f_stat}, {"p_value", f.engine.p_value}, {"threshold", f.engine.threshold},
                   {"effect_rms", f.engine.effect_rms}, {"cv_rmse_before", f.engine.rmse_before}, {"cv_rmse_after", f.engine.rmse_after}};
    x["ambiguous"] = f.engine.ambiguous;
    json alts = json::array();
    for (const auto& al : f.engine.alternatives) alts.push_back({{"parameter", al.id}, {"cause", al.cause}, {"delta_loglik", al.delta_loglik}});
    x["alternatives"] = alts;
    if (!f.experiment.empty()) x["experiment"] = f.experiment;
    x["evidence"] = {{"variable", f.engine.evidence_variable}, {"x", f.engine.evidence_x},
                     {"before", f.engine.evidence_before}, {"after", f.engine.evidence_after}};
    j["findings"].push_back(x);
  }
  json ax = json::object();
  for (int a = 0; a < 6; ++a)
    ax[kAxis[a]] = {{"heldout_rmse_before", d.heldout_rmse_before[a]}, {"heldout_rmse_after", d.heldout_rmse_after[a]},
                    {"sigma", {{"sigma_mean", d.sigma[a].sigma_mean}, {"disturbance_mean", d.sigma[a].residual_mean},
                               {"rms_diff", d.sigma[a].rms_diff}, {"correlation", d.sigma[a].correlation}, {"agrees", d.sigma[a].agrees}}}};
  j["axes"] = ax;
  j["horizon"] = {{"rows", 20}, {"position_rmse_before_m", d.horizon_before_m}, {"position_rmse_after_m", d.horizon_after_m}};
  j["notes"] = d.notes;
  return j;
}

std::string FormatFlightDiagnosis(const FlightDiagnosis& d) {
  std::string s;
  if (d.findings.empty()) s += "no finding: the flight shows nothing the plant lacks\n";
  for (const FlightFinding& f : d.findings) {
    s += f.axis + ": " + f.cause + "\n    law " + f.law + ", c = " + Fmt(f.value) + " +- " + Fmt(f.se) + " " + f.unit +
         "  (plant keys:";
    for (const auto& k : f.plant_keys) s += " " + k;
    s += ")\n";
    if (f.engine.ambiguous) {
      s += "    ambiguous with";
      for (const auto& al : f.engine.alternatives) s += " " + al.id;
      s += "; " + f.experiment + "\n";
    }
  }
  s += "held-out replay residual RMS per axis (nominal -> extended):\n";
  for (int a = 0; a < 6; ++a)
    s += std::string("  ") + kAxis[a] + " " + Fmt(d.heldout_rmse_before[a]) + " -> " + Fmt(d.heldout_rmse_after[a]) + (a < 3 ? " N\n" : " N*m\n");
  s += "0.2 s prediction of the position, RMS on held-out blocks: " + Fmt(d.horizon_before_m * 1000) + " -> " +
       Fmt(d.horizon_after_m * 1000) + " mm\n";
  for (const auto& n : d.notes)
    if (n.find("sigma") != std::string::npos) s += "  note: " + n + "\n";
  return s;
}

}  // namespace flt::diagnose
