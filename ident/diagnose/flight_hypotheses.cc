#include "ident/diagnose/flight_hypotheses.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace flt::diagnose {

const char* const kFlightAxis[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};

std::string FmtG(double v, const char* f) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

Eigen::VectorXd ColOf(const std::vector<double>& v) { return Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()); }

double RmsOf(const Eigen::VectorXd& v) { return v.size() ? std::sqrt(v.squaredNorm() / v.size()) : 0.0; }

bool ReplaySecant(const FlightContext& ctx, const std::function<void(sim::PlantParams*, double)>& apply, double step,
                  Eigen::MatrixXd* S, std::string* error) {
  sim::PlantParams q = ctx.plant;
  apply(&q, step);
  FlightReplay r2;
  if (!ReplayFlight(ctx.log, q, &r2, error, ctx.replay.smooth_hz)) return false;
  *S = (ctx.replay.residual - r2.residual) / step;
  return true;
}

namespace {

const char* kXyz[3] = {"x", "y", "z"};
const char* kRotor[2] = {"upper", "lower"};
const char* kAct[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};

Eigen::MatrixXd Zero(const FlightContext& c) { return Eigen::MatrixXd::Zero(c.replay.n, 6); }

// A log column over the replay's intervals (zeros where the log has no such column).
Eigen::VectorXd LogColumn(const FlightContext& c, const std::string& name) {
  const int ci = c.log.find(name);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(c.replay.n);
  if (ci >= 0)
    for (int k = 0; k < c.replay.n; ++k) x[k] = c.log.cols[ci][k];
  return x;
}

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

// Per-rotor constant thrust gain and the ground-effect shapes of that rotor.
bool RotorFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  if (ctx.plant.airframe) return true;  // AirframeRotorFamily
  const FlightReplay& r = ctx.replay;
  const int n = r.n;
  for (int i = 0; i < 2; ++i) {
    const Eigen::MatrixXd dG = r.rotor_dgain.middleCols(6 * i, 6);
    FlightHypothesis g;
    g.id = std::string("rotor_gain:") + kRotor[i];
    g.cause = std::string("the ") + kRotor[i] + " rotor gives a different thrust than the plant says (a constant gain)";
    g.law = std::string("T_") + kRotor[i] + " = (rotor_gain + c) * T";
    g.unit = "1";
    g.keys = {"rotor_gain"};
    g.var = std::string("u_") + kAct[i];
    g.var_unit = "1";
    g.S = dG;
    g.x = LogColumn(ctx, g.var);
    g.apply = [i](sim::PlantParams* q, double c) { q->aero.rotor_gain[i] += c; };
    g.nominal = ctx.plant.aero.rotor_gain[i];
    ps->push_back(g);
    const double rg = ctx.plant.aero.rotor_gain[i];
    struct Shape {
      std::string name, law;
      std::function<double(double)> f;
    };
    std::vector<Shape> shapes;
    for (double s : {0.5, 1.0, 2.0})
      shapes.push_back({"exp" + FmtG(s), "gain(h/R) += c * exp(-(h/R)/" + FmtG(s) + ")", [s](double x) { return std::exp(-x / s); }});
    shapes.push_back({"cheeseman-bennett", "gain(h/R) += c * (1/(1 - (1/(4 h/R))^2) - 1)", [](double x) {
                        const double k = 1.0 / (4 * std::max(x, 0.5));
                        return 1.0 / (1.0 - k * k) - 1.0;
                      }});
    // Ground-effect shapes only when the rotor came within 6 radii of a surface (where the
    // widest shape, exp(-(h/R)/2), is still a twentieth of its size).
    int near = 0;
    for (double x : r.h_over_r[i]) near += x < 6.0;
    if (near < std::max(20, n / 100)) shapes.clear();
    for (const Shape& sh : shapes) {
      FlightHypothesis q;
      q.id = std::string("ground_effect:") + kRotor[i] + ":" + sh.name;
      q.cause = std::string("the ground effect on the ") + kRotor[i] + " rotor is not the plant's law: its thrust gain changes with its height over the surface below";
      q.law = sh.law + " (" + kRotor[i] + " rotor)";
      q.unit = "1";
      q.keys = {"ground_effect"};
      q.var = std::string("h_") + kRotor[i] + "/R";
      q.var_unit = "1";
      q.S = Zero(ctx);
      q.x = ColOf(r.h_over_r[i]);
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
      ps->push_back(q);
    }
  }
  // Both rotors' thrust by one gain (air density, a batch of propellers, the ESCs' calibration).
  FlightHypothesis g;
  g.id = "rotor_gain:both";
  g.cause = "both rotors give a different thrust than the plant says, by one gain (air density, propellers, ESC calibration)";
  g.law = "T_i = (rotor_gain_i + c) * T_i, both rotors";
  g.unit = "1";
  g.keys = {"rotor_gain"};
  g.var = "u_eta_mean";
  g.var_unit = "1";
  g.S = r.rotor_dgain.leftCols(6) + r.rotor_dgain.rightCols(6);
  g.x = 0.5 * (LogColumn(ctx, "u_eta1") + LogColumn(ctx, "u_eta2"));
  g.apply = [](sim::PlantParams* q, double c) { q->aero.rotor_gain[0] += c, q->aero.rotor_gain[1] += c; };
  g.nominal = std::max(ctx.plant.aero.rotor_gain[0], ctx.plant.aero.rotor_gain[1]);
  ps->push_back(g);
  return true;
}

// Drag per body axis: linear and quadratic in airspeed, and the angular damping.
bool DragFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  const FlightReplay& r = ctx.replay;
  for (int j = 0; j < 3; ++j) {
    FlightHypothesis lin, quad, ang;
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
    lin.var = quad.var = std::string("airspeed_") + kXyz[j];
    lin.var_unit = quad.var_unit = "m/s";
    lin.S = quad.S = Zero(ctx);
    lin.x = quad.x = r.airspeed_body.col(j);
    for (int k = 0; k < r.n; ++k) {
      const double v = r.airspeed_body(k, j);
      lin.S(k, j) = -v;
      quad.S(k, j) = -std::abs(v) * v;
    }
    lin.nominal = ctx.plant.drag.linear[j];
    quad.nominal = ctx.plant.drag.quadratic[j];
    lin.apply = [j](sim::PlantParams* q, double c) { q->drag.linear[j] = std::max(0.0, q->drag.linear[j] + c); };
    quad.apply = [j](sim::PlantParams* q, double c) { q->drag.quadratic[j] = std::max(0.0, q->drag.quadratic[j] + c); };
    ang.id = std::string("drag.angular[") + std::to_string(j) + "]";
    ang.cause = std::string("rotational damping about body ") + kXyz[j] + " is not the plant's";
    ang.law = std::string("T_") + kXyz[j] + " = -c * w_" + kXyz[j];
    ang.unit = "N*m/(rad/s)";
    ang.keys = {"drag"};
    ang.nominal = ctx.plant.drag.angular[j];
    ang.var = std::string("w") + kXyz[j];
    ang.var_unit = "rad/s";
    ang.S = Zero(ctx);
    ang.x = r.rates.col(j);
    for (int k = 0; k < r.n; ++k) ang.S(k, 3 + j) = -r.rates(k, j);
    ang.apply = [j](sim::PlantParams* q, double c) { q->drag.angular[j] = std::max(0.0, q->drag.angular[j] + c); };
    ps->push_back(lin);
    ps->push_back(quad);
    ps->push_back(ang);
  }
  // The rotors' flapping moment: roll and pitch torques against the in-plane airspeed, where a
  // centre-of-mass offset would follow the thrust and body drag makes no torque at all.
  FlightHypothesis fl;
  fl.id = "drag.flapping";
  fl.cause = "the rotors' flapping moment is not the plant's: an edgewise airflow tilts the discs and pitches the nose up against it";
  fl.law = "T_x = c * v_y, T_y = -c * v_x (body airspeed)";
  fl.unit = "N*m/(m/s)";
  fl.keys = {"drag"};
  fl.nominal = ctx.plant.drag.flapping;
  fl.var = "airspeed_x";
  fl.var_unit = "m/s";
  fl.x = r.airspeed_body.col(0);
  fl.S = Zero(ctx);
  sim::PlantParams unit = ctx.plant;  // the plant's own law, per unit of c
  unit.drag.flapping = 1.0;
  for (int k = 0; k < r.n; ++k) fl.S.row(k).tail<3>() = sim::FlappingTorque(unit, r.airspeed_body.row(k).transpose()).transpose();
  fl.apply = [](sim::PlantParams* q, double c) { q->drag.flapping += c; };
  ps->push_back(fl);
  return true;
}

// The torque -c e_j x F of a centre-of-mass offset along body axis j, from t_from on.
Eigen::MatrixXd CgTorque(const FlightReplay& r, int j, double t_from) {
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(r.n, 6);
  for (int k = 0; k < r.n; ++k) {
    if (r.t[k] < t_from) continue;
    sim::Vec3 e = sim::Vec3::Zero();
    e[j] = 1;
    const sim::Vec3 F = r.aero_force.row(k).transpose();
    S.row(k).tail<3>() = (-e.cross(F)).transpose();
  }
  return S;
}

// The measured force scales with the mass, m (a + g); a vehicle heavier by c needs c (a + g)
// more, so the nominal mass's measurement falls short by c (a + g) = c F / m. The column is
// the predicted force over the mass (the commands through the plant), not the measured
// acceleration: that carries the measurement's own noise (differentiated estimator
// velocities), which a regressor must not share with the residual.
Eigen::MatrixXd MassForce(const FlightContext& ctx, double t_from) {
  const FlightReplay& r = ctx.replay;
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(r.n, 6);
  for (int k = 0; k < r.n; ++k)
    if (r.t[k] >= t_from) S.row(k).head<3>() = -r.force_needed.row(k) / ctx.plant.body.mass;
  return S;
}

// Centre-of-mass offset and mass.
bool MassFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  const FlightReplay& r = ctx.replay;
  for (int j = 0; j < 3; ++j) {
    FlightHypothesis c;
    c.id = std::string("cg_offset_m[") + std::to_string(j) + "]";
    c.cause = std::string("the centre of mass is offset along body ") + kXyz[j] + " from where the plant has it: the rotor forces make a torque about it";
    c.law = std::string("tau = -c e_") + kXyz[j] + " x F";
    c.unit = "m";
    c.keys = {"cg_offset_m"};
    c.var = "F_aero_z";
    c.var_unit = "N";
    c.S = CgTorque(r, j, -1e300);
    c.x = r.aero_force.col(2);
    c.apply = [j](sim::PlantParams* q, double v) { q->cg_offset[j] += v; };
    ps->push_back(c);
  }
  FlightHypothesis m;
  m.id = "mass_kg";
  m.cause = "the vehicle's mass is not the plant's";
  m.law = "F = (m + c) (a + g)";
  m.unit = "kg";
  m.keys = {"mass_kg"};
  m.nominal = ctx.plant.body.mass;
  m.var = "accel_z";
  m.var_unit = "m/s^2";
  m.S = MassForce(ctx, -1e300);
  m.x = r.accel_g_body.col(2);
  m.apply = [](sim::PlantParams* q, double c) { q->body.mass = std::max(std::min(0.05, 0.5 * q->body.mass), q->body.mass + c); };
  ps->push_back(m);
  return true;
}

// An event: a mass attached (or dropped) at time t_e, on a 0.5 s grid (a payload), and the
// centre of mass moving at the same time (hung off-centre). A world change: no plant key.
bool EventFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  const FlightReplay& r = ctx.replay;
  // A payload belongs to one flight: none in a joined log (several flights diagnosed jointly).
  if (r.segment_start.size() > 1) return true;
  // Not within 2 s of either end: a change there is a constant over most of the flight.
  for (double te = std::ceil(r.t.front() + 2.0); te < r.t.back() - 2.0; te += 0.5) {
    FlightHypothesis m;
    m.id = "event:mass@" + FmtG(te) + "s";
    m.cause = "the mass changes at t = " + FmtG(te) + " s (a payload attached or dropped: a world change, not a plant key)";
    m.law = "F = (m + c H(t - " + FmtG(te) + ")) (a + g)";
    m.unit = "kg";
    m.var = "t";
    m.var_unit = "s";
    m.S = MassForce(ctx, te);
    m.x = ColOf(r.t);
    m.nominal = ctx.plant.body.mass;
    ps->push_back(m);
    for (int j = 0; j < 2; ++j) {
      FlightHypothesis c;
      c.id = "event:cg_offset[" + std::to_string(j) + "]@" + FmtG(te) + "s";
      c.cause = std::string("the centre of mass moves along body ") + kXyz[j] + " at t = " + FmtG(te) + " s (a payload hung off-centre)";
      c.law = std::string("tau = -c e_") + kXyz[j] + " x F for t >= " + FmtG(te) + " s";
      c.unit = "m";
      c.var = "t";
      c.var_unit = "s";
      c.S = CgTorque(r, j, te);
      c.x = ColOf(r.t);
      ps->push_back(c);
    }
  }
  return true;
}

// Actuator lag, per actuator (and both motors together: two motors of one type, one ESC
// setting): each motor's thrust follows its commanded thrust through a first-order lag
// (each servo its commanded deflection). The effect is not linear in the time constant: the
// sensitivity is the secant of the replay from tau to 2 tau (lags err slow far more often
// than fast, and a lag that matters is of the order of the nominal), and the size is then
// refined on the replay itself. Where a rotor's sensitivity shows: its thrust rate on Fz
// (climb and descent steps), its reaction torque rate on Tz.
bool LagFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string* error) {
  if (ctx.plant.airframe) return true;  // AirframeLagFamily
  const FlightReplay& r = ctx.replay;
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
    sim::PlantParams q = ctx.plant;
    const double d = *tau_of(&q, acts[0]);
    const bool motor = acts[0] < 2;
    FlightHypothesis l;
    if (!ReplaySecant(ctx, apply, d, &l.S, error)) return false;
    // ... and from tau to tau + 0.2 s: a lag ten times the plant's has another shape.
    if (!ReplaySecant(ctx, apply, 0.2, &l.S_large, error)) return false;
    l.id = lg.id;
    l.cause = lg.what + (acts.size() > 1 ? " respond" : " responds") + " with another lag than the plant's";
    l.law = motor ? std::string("T_i(s) = T_cmd,i(s) / (1 + (tau + c) s), first-order lag of the commanded thrust (") +
                        (acts.size() > 1 ? "eta1 and eta2" : kAct[acts[0]]) + ")"
                  : std::string("d(s) = d_cmd(s) / (1 + (tau + c) s), first-order lag of the commanded deflection (") +
                        (acts.size() > 1 ? std::string(kAct[acts[0]]) + " and " + kAct[acts[1]] : std::string(kAct[acts[0]])) + ")";
    l.unit = "s";
    l.keys = {motor ? "motor_tau_s" : "servo_tau_s"};
    l.nominal = d;
    l.step = 0.02;  // s: a tenth of the change, at least 20 ms
    l.var = acts.size() > 1 ? std::string(motor ? "rate_u_eta_mean" : acts[0] == 2 ? "rate_u_theta_mean" : "rate_u_delta_mean")
                            : std::string("rate_u_") + kAct[acts[0]];
    l.var_unit = motor ? "1/s" : "deg/s";
    l.x = r.act_rate.col(acts[0]);
    for (size_t i = 1; i < acts.size(); ++i) l.x += r.act_rate.col(acts[i]);
    l.x /= static_cast<double>(acts.size());
    l.apply = apply;
    l.nonlinear = true;
    l.smoothed = true;  // a difference of two (low-passed) replays
    ps->push_back(l);
  }
  return true;
}

// A steady wind (world frame): the plant's drag follows the airspeed, not the ground speed, so a
// wind adds the drag of -wind, rotated into the body as the vehicle turns. From the replay itself
// (the replay's drag reads the plant's wind): exact for linear drag, a secant with quadratic drag.
bool WindFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string* error) {
  const bool quad = ctx.plant.drag.quadratic.cwiseAbs().maxCoeff() > 0;
  for (int j = 0; j < 3; ++j) {
    FlightHypothesis w;
    w.id = std::string("wind_mps[") + std::to_string(j) + "]";
    w.cause = std::string("a steady wind along world ") + kXyz[j] + " that the plant lacks: the drag follows the airspeed, not the ground speed";
    w.law = std::string("airspeed = v - (wind + c e_") + kXyz[j] + "), world frame, through the plant's drag";
    w.unit = "m/s";
    w.keys = {"wind_mps"};
    w.var = std::string("airspeed_") + kXyz[j];
    w.var_unit = "m/s";
    w.nominal = ctx.plant.wind[j];
    w.x = ctx.replay.airspeed_body.col(j);
    w.apply = [j](sim::PlantParams* q, double c) { q->wind[j] += c; };
    if (!ReplaySecant(ctx, w.apply, 1.0, &w.S, error)) return false;
    w.smoothed = true;
    w.nonlinear = quad;
    w.step = 0.3;
    ps->push_back(w);
  }
  return true;
}

// The inertia about body axis j: the measured torque J dw/dt + w x J w changes by c dw_j/dt
// (+ the gyroscopic part). The column is the predicted torque over J_jj (the commands through the
// plant), not the measured angular acceleration, which shares the residual's noise (as mass_kg).
bool InertiaFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  const FlightReplay& r = ctx.replay;
  for (int j = 0; j < 3; ++j) {
    const double J = ctx.plant.body.inertia(j, j);
    FlightHypothesis h;
    h.id = std::string("inertia_kgm2[") + std::to_string(j) + "]";
    h.cause = std::string("the moment of inertia about body ") + kXyz[j] + " is not the plant's";
    h.law = std::string("T_") + kXyz[j] + " = (J_" + kXyz[j] + kXyz[j] + " + c) dw_" + kXyz[j] + "/dt + w x J w";
    h.unit = "kg*m^2";
    h.keys = {"inertia_kgm2"};
    h.var = std::string("w") + kXyz[j];
    h.var_unit = "rad/s";
    h.nominal = J;
    h.x = r.rates.col(j);
    h.S = Zero(ctx);
    for (int k = 0; k < r.n; ++k) {
      const sim::Vec3 w = r.rates.row(k).transpose();
      const sim::Vec3 gyro = w.cross(sim::Vec3(ctx.plant.body.inertia * w));
      h.S(k, 3 + j) = -(r.predicted(k, 3 + j) - gyro[j]) / J;  // predicted: already low-passed
    }
    h.smoothed = true;
    // The replay's residual moves as -c / (J + c) of the torque: the column is exact in
    // u = c J / (J + c), not in c (read as c, a change of +J/2 came out a third low, one of -J/3
    // beyond the -J/2 bound: the battery's "size off" and "unexplained"). Sized in u, reported
    // in c; on the replay, Gauss-Newton iterated to convergence.
    h.to_linear = [J](double c) { return c > -J ? c * J / (J + c) : -HUGE_VAL; };
    h.of_linear = [J](double u) { return u < J ? u * J / (J - u) : HUGE_VAL; };  // u -> J: c -> infinity
    h.apply = [j](sim::PlantParams* q, double c) {
      q->body.inertia(j, j) = std::max(std::min(1e-5, 0.5 * q->body.inertia(j, j)), q->body.inertia(j, j) + c);
    };
    ps->push_back(h);
  }
  return true;
}

// Keys of the actuators and the energy that only the replay can say what they do: the servos'
// slew rate, the surfaces' lift gain (built-in aerodynamics), the battery's thrust exponent.
bool ActuatorKeyFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string* error) {
  const sim::PlantParams& p = ctx.plant;
  if (!p.airframe) {  // the FLOAT's servos and surfaces
    FlightHypothesis h;
    h.id = "servo_rate_dps";
    h.cause = "the servos slew at another rate than the plant's (a rate limit shows in fast deflection commands only)";
    h.law = "|d(deflection)/dt| <= servo_rate_dps + c";
    h.unit = "deg/s";
    h.keys = {"servo_rate_dps"};
    h.var = "rate_u_theta1";
    h.var_unit = "deg/s";
    h.nominal = p.servo_rate_dps;
    h.x = ctx.replay.act_rate.col(2);
    h.apply = [](sim::PlantParams* q, double c) { q->servo_rate_dps = std::max(1.0, q->servo_rate_dps + c); };
    if (!ReplaySecant(ctx, h.apply, -0.5 * p.servo_rate_dps, &h.S, error)) return false;
    h.smoothed = true;
    h.nonlinear = true;
    h.step = 0.05 * p.servo_rate_dps;
    ps->push_back(h);
  }
  if (!p.aero_model && !p.airframe) {  // a model file has its own lateral force
    for (int i = 0; i < 2; ++i) {
      FlightHypothesis h;
      h.id = std::string("surface_gain[") + std::to_string(i) + "]";
      h.cause = std::string("the ") + kRotor[i] + " control surfaces give another lift than the plant says (a constant gain)";
      h.law = std::string("F_surfaces,") + kRotor[i] + " = (surface_gain + c) * F";
      h.unit = "1";
      h.keys = {"surface_gain"};
      h.var = std::string("u_") + kAct[2 + i];
      h.var_unit = "deg";
      h.nominal = p.surface_gain[i];
      h.x = LogColumn(ctx, h.var);
      h.apply = [i](sim::PlantParams* q, double c) { q->surface_gain[i] = std::max(0.0, q->surface_gain[i] + c); };
      if (!ReplaySecant(ctx, h.apply, 0.1, &h.S, error)) return false;
      h.smoothed = true;
      ps->push_back(h);
    }
  }
  if (p.battery_sag && ctx.log.find("vbat") >= 0) {
    FlightHypothesis h;
    h.id = "battery.thrust_exponent";
    h.cause = "the rotors' thrust follows the battery voltage otherwise than the plant says (ESC voltage compensation)";
    h.law = "T ~ (V / V_start)^(thrust_exponent + c)";
    h.unit = "1";
    h.keys = {"battery"};
    h.var = "vbat";
    h.var_unit = "V";
    h.nominal = p.battery.thrust_exponent;
    h.x = ColOf(ctx.replay.vbat);
    h.apply = [](sim::PlantParams* q, double c) { q->battery.thrust_exponent += c; };
    if (p.airframe && !ctx.replay.vbat.empty()) {
      // Another airframe: the exponent with the rotors' gain that keeps the flight's mean thrust,
      // rotor_gain x (V_start / V_mean)^c: a battery that sags through the flight moves the mean
      // thrust by (V_mean / V_start)^c too, which a constant rotor gain would otherwise have to
      // take back, and the two would be sized against each other.
      double vm = 0;
      for (double v : ctx.replay.vbat) vm += v / ctx.replay.vbat.size();
      const double ratio = vm > 0 ? ctx.replay.vbat.front() / vm : 1.0;
      h.law += ", the flight's mean thrust kept: rotor_gain x (V_start / V_mean)^c";
      h.keys = {"battery", "rotor_gain"};
      h.apply = [ratio](sim::PlantParams* q, double c) {
        q->battery.thrust_exponent += c;
        for (size_t i = 0; i < q->rotors.size(); ++i)
          if (q->airframe->rotors[i].thrust.vbat_var < 0) q->rotors[i].gain *= std::pow(ratio, c);
      };
    }
    if (!ReplaySecant(ctx, h.apply, 0.5, &h.S, error)) return false;
    h.smoothed = true;
    h.nonlinear = true;
    h.step = 0.1;
    ps->push_back(h);
  }
  return true;
}

// Conditions without a plant key: the residual drifts with time or follows the battery.
bool ConditionFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  const FlightReplay& r = ctx.replay;
  auto centred = [&](const std::vector<double>& v) {
    Eigen::VectorXd c = ColOf(v);
    return (c.array() - c.mean()).matrix().eval();
  };
  std::vector<std::pair<std::string, Eigen::VectorXd>> conds = {{"t", centred(r.t)}};
  if (ctx.log.find("vbat") >= 0) conds.push_back({"vbat", centred(r.vbat)});
  for (const auto& [name, v] : conds) {
    for (int ax = 0; ax < 6; ++ax) {
      FlightHypothesis g;
      g.id = "condition:" + name + ":" + kFlightAxis[ax];
      g.cause = std::string("the residual ") + kFlightAxis[ax] + " follows " + name + " (no plant key models this)";
      g.law = std::string(kFlightAxis[ax]) + " += c * (" + name + " - mean)";
      g.unit = ax < 3 ? "N per unit" : "N*m per unit";
      g.var = name;
      g.var_unit = name == "t" ? "s" : "V";
      g.S = Zero(ctx);
      g.S.col(ax) = v;
      g.x = v.array() + (name == "t" ? ColOf(r.t).mean() : ColOf(r.vbat).mean());
      ps->push_back(g);
    }
  }
  return true;
}

// Another airframe's rotors (plant "airframe"): each rotor's constant thrust gain and the
// ground-effect shapes of that rotor, the same shape on every rotor at once (a quadrotor's rotors
// meet the floor together), and one gain on every rotor (air density, a batch of propellers,
// the motors' calibration, the stand's mounting against free flight).
void AirframeToTable(sim::PlantParams* p) {
  sim::GroundEffectParams& g = p->ground_effect;
  if (g.law == sim::GroundEffectLaw::kTable) return;
  for (size_t i = 0; i < p->rotors.size(); ++i) {
    const double radius = std::isfinite(p->airframe->rotors[i].radius_m) ? p->airframe->rotors[i].radius_m : g.rotor_radius_m;
    p->rotors[i].ge_table.clear();
    for (double x : kNodes) p->rotors[i].ge_table.push_back(g.GainOf({}, radius, x * radius));
  }
  g.law = sim::GroundEffectLaw::kTable;
  g.h_over_r = kNodes;
}

bool AirframeRotorFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  if (!ctx.plant.airframe) return true;
  const Airframe& af = *ctx.plant.airframe;
  const FlightReplay& r = ctx.replay;
  const int n = r.n, nr = static_cast<int>(af.rotors.size());
  auto command_of = [&](int i) {
    const std::string name = "u_" + af.rotors[i].command;
    const int ci = ctx.log.find(name);
    Eigen::VectorXd x(n);
    for (int k = 0; k < n; ++k) x[k] = ci >= 0 ? ctx.log.cols[ci][k] : 0.0;
    return x;
  };
  struct Shape {
    std::string name, law;
    std::function<double(double)> f;
  };
  std::vector<Shape> shapes;
  for (double sc : {0.5, 1.0, 2.0})
    shapes.push_back({"exp" + FmtG(sc), "gain(h/R) += c * exp(-(h/R)/" + FmtG(sc) + ")", [sc](double x) { return std::exp(-x / sc); }});
  shapes.push_back({"cheeseman-bennett", "gain(h/R) += c * (1/(1 - (1/(4 h/R))^2) - 1)", [](double x) {
                      const double k = 1.0 / (4 * std::max(x, 0.5));
                      return 1.0 / (1.0 - k * k) - 1.0;
                    }});
  auto ge_sens = [&](int i, const Shape& sh) {  // d(wrench)/dc of rotor i's shape
    Eigen::MatrixXd S = Zero(ctx);
    const Eigen::MatrixXd dG = r.rotor_dgain.middleCols(6 * i, 6);
    const double rg = ctx.plant.rotors[i].gain;
    for (int k = 0; k < n; ++k) {
      const double phi = sh.f(r.h_over_r[i][k]);
      S.row(k) = dG.row(k) * (phi < 1e-3 ? 0.0 : rg * phi / std::max(r.ge_nominal[i][k], 1e-6));
    }
    return S;
  };
  int near = 0;  // ground-effect shapes only when the rotors came within 3 radii of a surface
  for (double x : r.h_over_r[0]) near += x < 3.0;
  const bool ground = near >= std::max(20, n / 100);
  Eigen::MatrixXd S_all = Zero(ctx);
  Eigen::VectorXd x_all = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < nr; ++i) {
    const std::string& name = af.rotors[i].name;
    FlightHypothesis g;
    g.id = "rotor_gain:" + name;
    g.cause = "rotor " + name + " gives a different thrust than the plant says (a constant gain)";
    g.law = "T_" + name + " = (rotor_gain + c) * T";
    g.unit = "1";
    g.keys = {"rotor_gain"};
    g.var = "u_" + af.rotors[i].command;
    g.var_unit = "1";
    g.S = r.rotor_dgain.middleCols(6 * i, 6);
    g.x = command_of(i);
    g.apply = [i](sim::PlantParams* q, double c) { q->rotors[i].gain += c; };
    g.nominal = ctx.plant.rotors[i].gain;
    S_all += g.S;
    x_all += g.x / nr;
    ps->push_back(g);
    if (!ground) continue;
    for (const Shape& sh : shapes) {
      FlightHypothesis q;
      q.id = "ground_effect:" + name + ":" + sh.name;
      q.cause = "the ground effect on rotor " + name + " is not the plant's law: its thrust gain changes with its height over the surface below";
      q.law = sh.law + " (rotor " + name + ")";
      q.unit = "1";
      q.keys = {"ground_effect"};
      q.var = "h_" + name + "/R";
      q.var_unit = "1";
      q.S = ge_sens(i, sh);
      q.x = ColOf(r.h_over_r[i]);
      const auto f = sh.f;
      q.apply = [i, f](sim::PlantParams* pp, double c) {
        AirframeToTable(pp);
        for (size_t j = 0; j < pp->ground_effect.h_over_r.size(); ++j)
          pp->rotors[i].ge_table[j] = std::max(0.0, pp->rotors[i].ge_table[j] + c * f(pp->ground_effect.h_over_r[j]));
      };
      ps->push_back(q);
    }
  }
  if (ground)
    for (const Shape& sh : shapes) {
      FlightHypothesis q;
      q.id = "ground_effect:all:" + sh.name;
      q.cause = "the ground effect on every rotor is not the plant's law: the thrust gains change with the height over the surface below";
      q.law = sh.law + " (every rotor)";
      q.unit = "1";
      q.keys = {"ground_effect"};
      q.var = "h_" + af.rotors[0].name + "/R";
      q.var_unit = "1";
      q.S = Zero(ctx);
      for (int i = 0; i < nr; ++i) q.S += ge_sens(i, sh);
      q.x = ColOf(r.h_over_r[0]);
      const auto f = sh.f;
      q.apply = [f](sim::PlantParams* pp, double c) {
        AirframeToTable(pp);
        for (auto& rt : pp->rotors)
          for (size_t j = 0; j < pp->ground_effect.h_over_r.size(); ++j)
            rt.ge_table[j] = std::max(0.0, rt.ge_table[j] + c * f(pp->ground_effect.h_over_r[j]));
      };
      ps->push_back(q);
    }
  FlightHypothesis g;
  g.id = "rotor_gain:all";
  g.cause = "every rotor gives a different thrust than the plant says, by one gain (air density, propellers, the motors' calibration)";
  g.law = "T_i = (rotor_gain_i + c) * T_i, every rotor";
  g.unit = "1";
  g.keys = {"rotor_gain"};
  g.var = "u_mean";
  g.var_unit = "1";
  g.S = S_all;
  g.x = x_all;
  g.apply = [](sim::PlantParams* q, double c) {
    for (auto& rt : q->rotors) rt.gain += c;
  };
  g.nominal = 0;
  for (const auto& rt : ctx.plant.rotors) g.nominal = std::max(g.nominal, rt.gain);
  ps->push_back(g);
  return true;
}

// Another airframe's motor lags: each rotor's, and every rotor's together (one motor type, one
// driver), as LagFamily for the FLOAT: the secant of the replay from tau to 2 tau, refined on it.
bool AirframeLagFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string* error) {
  if (!ctx.plant.airframe) return true;
  const Airframe& af = *ctx.plant.airframe;
  const FlightReplay& r = ctx.replay;
  const int nr = static_cast<int>(af.rotors.size());
  std::vector<std::vector<int>> groups;
  for (int i = 0; i < nr; ++i) groups.push_back({i});
  std::vector<int> all;
  for (int i = 0; i < nr; ++i) all.push_back(i);
  groups.push_back(all);
  for (const std::vector<int>& rotors : groups) {
    const bool every = rotors.size() > 1;
    auto apply = [rotors](sim::PlantParams* pp, double c) {
      for (int i : rotors) pp->rotors[i].tau_s = std::max(1e-3, pp->rotors[i].tau_s + c);
    };
    const double d = ctx.plant.rotors[rotors[0]].tau_s;
    FlightHypothesis l;
    if (!ReplaySecant(ctx, apply, d, &l.S, error)) return false;
    const std::string name = every ? "all" : af.rotors[rotors[0]].name;
    l.id = "motor_tau_s[" + name + "]";
    l.cause = every ? "every motor responds with another lag than the plant's" : "the motor of rotor " + name + " responds with another lag than the plant's";
    l.law = "T_i(s) = T_cmd,i(s) / (1 + (tau + c) s), first-order lag of the commanded thrust (" +
            (every ? std::string("every rotor") : "rotor " + name) + ")";
    l.unit = "s";
    l.keys = {"motor_tau_s"};
    l.nominal = d;
    l.step = 0.01;
    l.var = every ? "rate_u_mean" : "rate_u_" + af.rotors[rotors[0]].command;
    l.var_unit = "1/s";
    l.x = Eigen::VectorXd::Zero(r.n);
    for (int i : rotors) l.x += r.act_rate.col(af.rotors[i].actuator);
    l.x /= static_cast<double>(rotors.size());
    l.apply = apply;
    l.nonlinear = true;
    l.smoothed = true;
    ps->push_back(l);
  }
  return true;
}

// The rotors' in-plane drag (the H-force, drag.rotor[j]): each rotor moving through the air
// edgewise at v_j (body axis j) feels -c v_j T_i along j at its hub, so the force grows with
// the thrust and the airspeed together (where body drag grows with the airspeed alone), and its
// torque about the centre of mass is r_i x that force. Airframes only (the replay has each
// rotor's thrust).
bool RotorDragFamily(const FlightContext& ctx, std::vector<FlightHypothesis>* ps, std::string*) {
  if (!ctx.plant.airframe) return true;
  const FlightReplay& r = ctx.replay;
  const int nr = r.rotors;
  for (int j = 0; j < 2; ++j) {
    FlightHypothesis h;
    h.id = std::string("drag.rotor[") + std::to_string(j) + "]";
    h.cause = std::string("the rotors' in-plane drag along body ") + kXyz[j] +
              " (H-force: grows with each rotor's thrust and the airspeed) is not the plant's";
    h.law = std::string("F_") + kXyz[j] + " = -c * v_" + kXyz[j] + " * sum_i T_i, at each hub";
    h.unit = "N/(m/s)/N";
    h.keys = {"drag"};
    h.var = std::string("airspeed_") + kXyz[j];
    h.var_unit = "m/s";
    h.nominal = ctx.plant.drag.rotor[j];
    h.x = r.airspeed_body.col(j);
    h.S = Zero(ctx);
    for (int k = 0; k < r.n; ++k) {
      const double v = r.airspeed_body(k, j);
      sim::Vec3 f = sim::Vec3::Zero(), tau = sim::Vec3::Zero();
      for (int i = 0; i < nr; ++i) {
        sim::Vec3 fi = sim::Vec3::Zero();
        fi[j] = -v * r.rotor_thrust(k, i);
        f += fi;
        tau += sim::AirframeRotorOffset(ctx.plant, i).cross(fi);
      }
      h.S.row(k).head<3>() = f.transpose();
      h.S.row(k).tail<3>() = tau.transpose();
    }
    h.apply = [j](sim::PlantParams* q, double c) { q->drag.rotor[j] = std::max(0.0, q->drag.rotor[j] + c); };
    ps->push_back(h);
  }
  return true;
}

}  // namespace

const std::vector<FlightBound>& FlightBounds() {
  using B = FlightBound;
  static const std::vector<FlightBound> bounds = {
      {"rotor_gain:", B::kValue, 0.5, 1.5, "a rotor's thrust gain outside 0.5-1.5 is a broken or another rotor, not a gain"},
      {"ground_effect:", B::kChange, -3, 3, "a ground-effect law beyond 3 times its shape"},
      {"surface_gain[", B::kValue, 0.3, 2.0, "surfaces with less than 0.3 or more than twice their lift are other surfaces"},
      {"drag.linear[", B::kValue, 0, 5, "drag is never negative; above 5 N/(m/s) the vehicle could not fly 1 m/s"},
      {"drag.quadratic[", B::kValue, 0, 5, "drag is never negative; above 5 N/(m/s)^2 the vehicle could not fly 1 m/s"},
      {"drag.angular[", B::kValue, 0, 0.1, "damping is never negative; above 0.1 N*m/(rad/s) no rotation could be flown"},
      {"cg_offset_m[", B::kChange, -0.05, 0.05, "a centre of mass 5 cm off: a third of the rotor radius, beyond what the surfaces can trim"},
      {"event:cg_offset", B::kChange, -0.05, 0.05, "a centre of mass 5 cm off: beyond what the surfaces can trim"},
      {"mass_kg", B::kFraction, -0.5, 0.5, "a mass change beyond half the vehicle"},
      {"event:mass@", B::kFraction, -0.5, 1.0, "a payload heavier than the vehicle, or dropping more than half of it"},
      {"inertia_kgm2[", B::kFraction, -0.5, 1.0, "an inertia below half or above twice the plant's is another vehicle"},
      {"motor_tau_s[", B::kValue, 1e-3, 0.5, "a time constant at or below zero is no lag; above 0.5 s the motor could not hold the attitude"},
      {"servo_tau_s[", B::kValue, 1e-3, 0.5, "a time constant at or below zero is no lag; above 0.5 s the servo could not hold the attitude"},
      {"servo_rate_dps", B::kValue, 20, 5000, "a servo slower than 20 deg/s could not fly; above 5000 deg/s no hobby servo"},
      {"wind_mps[2]", B::kValue, -3, 3, "a steady vertical wind above 3 m/s is no steady flight condition"},
      {"wind_mps[", B::kValue, -15, 15, "a steady wind above 15 m/s (Beaufort 7): a vehicle of this size does not fly in it"},
      {"battery.thrust_exponent", B::kValue, 0, 4, "thrust never rises as the battery sags, and at a fixed command falls about as V^2 (rotor speed ~ V): beyond V^4 is no battery"},
      {"drag.flapping", B::kValue, -1, 1, "a flapping moment above 1 N*m per m/s would pitch a vehicle of this class over at walking speed"},
      {"drag.rotor[", B::kValue, 0, 0.3, "in-plane rotor drag is never negative; above 0.3 per m/s a rotor's drag at 3 m/s would match its thrust"},
  };
  return bounds;
}

void ApplyFlightBound(FlightHypothesis* P) {
  for (const FlightBound& b : FlightBounds()) {
    if (P->id.rfind(b.prefix, 0) != 0) continue;
    const double v = std::isfinite(P->nominal) ? P->nominal : 0.0;
    switch (b.kind) {
      case FlightBound::kValue: P->lo = b.lo - v, P->hi = b.hi - v; break;
      case FlightBound::kChange: P->lo = b.lo, P->hi = b.hi; break;
      case FlightBound::kFraction: P->lo = b.lo * v, P->hi = b.hi * v; break;
    }
    P->bound = b.why;
    return;
  }
}

const std::vector<HypothesisFamily>& FlightHypothesisFamilies() {
  static const std::vector<HypothesisFamily> families = {RotorFamily,   DragFamily,        MassFamily, EventFamily, LagFamily,
                                                         WindFamily,    InertiaFamily,     ActuatorKeyFamily, ConditionFamily,
                                                         AirframeRotorFamily, AirframeLagFamily, RotorDragFamily};
  return families;
}

std::vector<FlightHypothesis> BuildFlightHypotheses(const FlightContext& ctx, std::string* error) {
  std::vector<FlightHypothesis> ps;
  for (const HypothesisFamily& family : FlightHypothesisFamilies())
    if (!family(ctx, &ps, error)) return {};
  // Every sensitivity through the low-pass the measured and predicted wrench went through.
  for (FlightHypothesis& P : ps) {
    if (!P.smoothed) SmoothRows(&P.S, ctx.replay.t, ctx.replay.smooth_hz);
    ApplyFlightBound(&P);
  }
  return ps;
}

}  // namespace flt::diagnose
