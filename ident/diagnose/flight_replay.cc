#include "ident/diagnose/flight_replay.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ident/flightlog/flight_import.h"
#include "sim/flight/rigid_body.h"

namespace flt::diagnose {
namespace {

using sim::Mat3;
using sim::Quat;
using sim::Vec3;

const char* kCmd[6] = {"u_eta1", "u_eta2", "u_theta1", "u_theta2", "u_delta1", "u_delta2"};

struct Cols {
  const std::vector<double>*t, *p[3], *v[3], *q[4], *w[3], *u[6] = {}, *vbat = nullptr;
  const std::vector<double>* h[kMaxAirframeActuators] = {};
  const std::vector<double>* sig[6] = {};
  const std::vector<double>* imu[3] = {};
  int n_u = 6, n_h = 2;
};

bool Bind(const CsvTable& log, const sim::PlantParams& plant, Cols* c, std::string* error) {
  std::string missing;
  auto need = [&](const char* name) -> const std::vector<double>* {
    const int i = log.find(name);
    if (i < 0) {
      missing += (missing.empty() ? "" : ", ") + std::string(name);
      return nullptr;
    }
    return &log.cols[i];
  };
  auto opt = [&](const char* name) -> const std::vector<double>* {
    const int i = log.find(name);
    return i < 0 ? nullptr : &log.cols[i];
  };
  c->t = need("t");
  const char* pn[3] = {"x", "y", "z"};
  const char* vn[3] = {"vx", "vy", "vz"};
  const char* wn[3] = {"wx", "wy", "wz"};
  const char* qn[4] = {"qw", "qx", "qy", "qz"};
  for (int i = 0; i < 3; ++i) c->p[i] = need(pn[i]), c->v[i] = need(vn[i]), c->w[i] = need(wn[i]);
  for (int i = 0; i < 4; ++i) c->q[i] = need(qn[i]);
  const Airframe* af = plant.airframe.get();
  if (af) {
    c->n_u = af->num_actuators();
    c->n_h = static_cast<int>(af->rotors.size());
    for (int i = 0; i < c->n_u; ++i) c->u[i] = need(("u_" + af->actuators[i]).c_str());
    for (int i = 0; i < c->n_h; ++i) c->h[i] = opt(("h_" + af->rotors[i].name).c_str());
  } else {
    for (int i = 0; i < 6; ++i) c->u[i] = need(kCmd[i]);
    c->h[0] = opt("h_upper");
    c->h[1] = opt("h_lower");
  }
  c->vbat = opt("vbat");
  const char* in[3] = {"imu_ax", "imu_ay", "imu_az"};
  for (int i = 0; i < 3; ++i) c->imu[i] = opt(in[i]);
  if (!c->imu[0] || !c->imu[1] || !c->imu[2]) c->imu[0] = c->imu[1] = c->imu[2] = nullptr;
  const char* sn[6] = {"sigma_Fx", "sigma_Fy", "sigma_Fz", "sigma_Tx", "sigma_Ty", "sigma_Tz"};
  for (int i = 0; i < 6; ++i) c->sig[i] = opt(sn[i]);
  if (!missing.empty()) {
    *error = log.source + ": the flight log lacks " + missing +
             " (a replay needs time, position, velocity, attitude quaternion, body rates and the " +
             (af ? "airframe's actuator commands u_<actuator>)" : "six actuator commands)");
    return false;
  }
  if (log.rows() < 20) {
    *error = log.source + ": only " + std::to_string(log.rows()) + " rows; a replay needs at least 20";
    return false;
  }
  return true;
}

sim::BodyState StateAt(const Cols& c, size_t k) {
  sim::BodyState s;
  for (int i = 0; i < 3; ++i) s.p[i] = (*c.p[i])[k], s.v[i] = (*c.v[i])[k], s.w[i] = (*c.w[i])[k];
  s.q = Quat((*c.q[0])[k], (*c.q[1])[k], (*c.q[2])[k], (*c.q[3])[k]).normalized();
  return s;
}

// The plant's actuators and aerodynamics, fed the logged commands.
class ActuatorAero {
 public:
  ActuatorAero(const sim::PlantParams& p, const Vec6& u0) : p_(p), aero_(p), u_(u0) {}
  // Advances the actuators only (the truth plant's dynamics).
  void Advance(const Vec6& u_cmd, double dt) { sim::StepActuators(p_, u_cmd, dt, &u_); }
  Vec6 Step(const Vec6& u_cmd, double dt, const std::array<double, 2>& gain, const double aux[3]) {
    Advance(u_cmd, dt);
    Vec6 w;
    aero_.Wrench(u_, gain, aux, &w);
    w.tail<3>() -= p_.cg_offset.cross(Vec3(w.head<3>()));
    return w;
  }
  // An airframe plant: per-rotor gains, the rotors' thrusts out.
  Vec6 StepAirframe(const Vec6& u_cmd, double dt, const double* gain, double vbat, double* thrust) {
    Advance(u_cmd, dt);
    Vec6 w;
    sim::AirframeWrench(p_, u_, gain, vbat, &w, thrust);
    return w;
  }
  sim::PlantAero& aero() { return aero_; }
  const Vec6& u() const { return u_; }
  void Reset(const Vec6& u) { u_ = u; }  // a new segment: the actuators at its first command

 private:
  const sim::PlantParams& p_;
  sim::PlantAero aero_;
  Vec6 u_;
};

double Height(const Cols& c, int rotor, size_t k, const sim::PlantParams& p, const sim::BodyState& s) {
  if (c.h[rotor]) return (*c.h[rotor])[k];
  if (p.airframe) return (s.p + s.q * sim::AirframeRotorOffset(p, rotor)).z();
  const Vec3 r(0, 0, rotor == 0 ? p.aero.z_upper_m : p.aero.z_lower_m);
  return (s.p + s.q * (r - p.cg_offset)).z();
}

// Each rotor's thrust gain at row k of the log (airframe plants); factor: the same without
// rotor_gain (what a change of rotor_gain multiplies).
void AirframeGains(const Cols& c, size_t k, const sim::PlantParams& p, const sim::BodyState& s, double vb, double v0,
                   double* gain, double* factor, double* h) {
  for (int i = 0; i < c.n_h; ++i) {
    h[i] = Height(c, i, k, p, s);
    gain[i] = sim::AirframeRotorGain(p, i, vb, v0, h[i]);
    factor[i] = p.rotors[i].gain != 0 ? gain[i] / p.rotors[i].gain : 0.0;
  }
}

Vec3 DragForceBody(const sim::PlantParams& p, const Vec3& vb) {
  return -p.drag.linear.cwiseProduct(vb) - p.drag.quadratic.cwiseProduct(vb.cwiseAbs()).cwiseProduct(vb);
}

}  // namespace

void DropTruthOnlyColumns(CsvTable* log) {
  for (int i = static_cast<int>(log->names.size()) - 1; i >= 0; --i) {
    const std::string& n = log->names[i];
    if (n.rfind("wt_", 0) == 0 || n.rfind("act_", 0) == 0 || n == "payload_kg") {
      log->names.erase(log->names.begin() + i);
      log->cols.erase(log->cols.begin() + i);
    }
  }
}

bool CheckFlightLog(const CsvTable& log, const sim::PlantParams& plant, std::string* error) {
  Cols c;
  return Bind(log, plant, &c, error);
}

bool CheckFlightLog(const CsvTable& log, std::string* error) { return CheckFlightLog(log, sim::PlantParams{}, error); }

std::vector<int> SegmentStarts(const std::vector<double>& t) {
  std::vector<int> s = {0};
  for (size_t k = 1; k < t.size(); ++k)
    if (t[k] - t[k - 1] > kSegmentGapS) s.push_back(static_cast<int>(k));
  return s;
}

bool JoinFlightLogs(const std::vector<CsvTable>& logs, CsvTable* out, std::vector<double>* offsets, std::string* error) {
  if (logs.empty()) {
    *error = "no flight log to join";
    return false;
  }
  CsvTable j;
  j.source = logs.front().source;
  j.names = logs.front().names;
  j.cols.assign(j.names.size(), {});
  offsets->clear();
  double end = 0;
  for (size_t i = 0; i < logs.size(); ++i) {
    const CsvTable& l = logs[i];
    const int ti = l.find("t");
    if (ti < 0 || l.rows() < 2) {
      *error = l.source + ": a flight log to join needs a t column and two rows";
      return false;
    }
    const double off = i == 0 ? 0.0 : end + kJoinGapS - l.cols[ti].front();
    for (size_t c = 0; c < j.names.size(); ++c) {
      const int lc = l.find(j.names[c]);
      if (lc < 0) {
        *error = l.source + ": has no column '" + j.names[c] + "', which " + logs.front().source +
                 " has (logs diagnosed jointly are of one vehicle, with the same columns)";
        return false;
      }
      for (double v : l.cols[lc]) j.cols[c].push_back(static_cast<int>(c) == j.find("t") ? v + off : v);
    }
    j.line_of_row.insert(j.line_of_row.end(), l.line_of_row.begin(), l.line_of_row.end());
    for (const auto& cm : l.comments) j.comments.push_back(cm);
    end = l.cols[ti].back() + off;
    offsets->push_back(off);
  }
  *out = std::move(j);
  return true;
}

double KernelSigmaRows(const std::vector<double>& t, double hz) {
  if (!(hz > 0) || t.size() < 2) return 0;
  std::vector<double> d(t.size() - 1);
  for (size_t k = 1; k < t.size(); ++k) d[k - 1] = t[k] - t[k - 1];
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  const double dt = d[d.size() / 2];  // the median: a joined log's gaps do not count
  return std::sqrt(std::log(2.0)) / (2 * M_PI * hz * dt);
}

void SmoothRows(Eigen::MatrixXd* m, const std::vector<double>& t, double hz) {
  const double sg = KernelSigmaRows(t, hz);
  if (!(sg > 0)) return;
  const int rows = static_cast<int>(m->rows()), h = static_cast<int>(std::ceil(4 * sg));
  std::vector<double> w(2 * h + 1);
  for (int j = -h; j <= h; ++j) w[j + h] = std::exp(-0.5 * j * j / (sg * sg));
  std::vector<int> starts = SegmentStarts(t);
  starts.push_back(rows);
  std::vector<double> norm(rows), in(rows);
  for (size_t g = 0; g + 1 < starts.size(); ++g) {
    // Before a gap the last row is the interval that spans it (a replay's t are interval
    // starts): it is no data, left out (and left as it is).
    const int s0 = starts[g], s1 = std::min(rows, starts[g + 1]) - (g + 2 < starts.size() ? 1 : 0);
    for (int k = s0; k < s1; ++k) {
      const int a = std::max(s0, k - h), b = std::min(s1 - 1, k + h);
      norm[k] = 0;
      for (int i = a; i <= b; ++i) norm[k] += w[i - k + h];
    }
    for (int c = 0; c < m->cols(); ++c) {
      for (int k = s0; k < s1; ++k) in[k] = (*m)(k, c);
      for (int k = s0; k < s1; ++k) {
        const int a = std::max(s0, k - h), b = std::min(s1 - 1, k + h);
        double acc = 0;
        for (int i = a; i <= b; ++i) acc += w[i - k + h] * in[i];
        (*m)(k, c) = acc / norm[k];
      }
    }
  }
}

namespace {
// Rows [a, b) of a table (comments kept).
CsvTable RowsOf(const CsvTable& l, size_t a, size_t b) {
  CsvTable o = l;
  for (auto& c : o.cols) c = std::vector<double>(c.begin() + a, c.begin() + b);
  o.line_of_row = std::vector<int>(l.line_of_row.begin() + a, l.line_of_row.begin() + b);
  return o;
}
CsvTable AlignOneSegment(const CsvTable& log, double latency_s);
}  // namespace

CsvTable AlignStateTime(const CsvTable& log, double latency_s) {
  const int ti = log.find("t");
  if (!(latency_s > 0) || ti < 0 || log.rows() < 2) return log;
  std::vector<int> starts = SegmentStarts(log.cols[ti]);
  if (starts.size() == 1) return AlignOneSegment(log, latency_s);
  starts.push_back(static_cast<int>(log.rows()));
  CsvTable out = log;
  for (auto& c : out.cols) c.clear();
  out.line_of_row.clear();
  for (size_t g = 0; g + 1 < starts.size(); ++g) {
    const CsvTable part = AlignOneSegment(RowsOf(log, starts[g], starts[g + 1]), latency_s);
    for (size_t c = 0; c < out.cols.size(); ++c) out.cols[c].insert(out.cols[c].end(), part.cols[c].begin(), part.cols[c].end());
    out.line_of_row.insert(out.line_of_row.end(), part.line_of_row.begin(), part.line_of_row.end());
  }
  return out;
}

namespace {
CsvTable AlignOneSegment(const CsvTable& log, double latency_s) {
  const int ti = log.find("t");
  if (log.rows() < 2) return log;
  CsvTable out = log;
  const std::vector<double>& t = log.cols[ti];
  const size_t rows = log.rows();
  size_t keep = 0;
  while (keep < rows && t[keep] + latency_s <= t.back() + 1e-12) ++keep;
  const char* state[] = {"x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz", "h_upper", "h_lower"};
  for (const char* name : state) {
    const int c = log.find(name);
    if (c < 0) continue;
    const std::vector<double>& v = log.cols[c];
    std::vector<double>& o = out.cols[c];
    size_t j = 0;
    for (size_t k = 0; k < keep; ++k) {
      const double tk = t[k] + latency_s;
      while (j + 2 < rows && t[j + 1] <= tk) ++j;
      const double f = std::clamp((tk - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0);
      o[k] = v[j] + f * (v[j + 1] - v[j]);
    }
  }
  const int qc[4] = {log.find("qw"), log.find("qx"), log.find("qy"), log.find("qz")};
  if (qc[0] >= 0 && qc[1] >= 0 && qc[2] >= 0 && qc[3] >= 0)
    for (size_t k = 0; k < keep; ++k) {
      double nn = 0;
      for (int c : qc) nn += out.cols[c][k] * out.cols[c][k];
      nn = std::sqrt(nn);
      if (nn > 0)
        for (int c : qc) out.cols[c][k] /= nn;
    }
  for (auto& c : out.cols) c.resize(keep);
  if (out.line_of_row.size() > keep) out.line_of_row.resize(keep);
  return out;
}

}  // namespace

bool ReplayFlight(const CsvTable& log, const sim::PlantParams& p, FlightReplay* out, std::string* error,
                  double smooth_hz) {
  Cols c;
  if (!Bind(log, p, &c, error)) return false;
  const bool af = p.airframe != nullptr;
  if (af && p.rotors.size() != p.airframe->rotors.size()) {
    *error = "the plant has " + std::to_string(p.rotors.size()) + " rotor entries for an airframe of " +
             std::to_string(p.airframe->rotors.size()) + " rotors";
    return false;
  }
  {
    sim::PlantAero probe(p);
    if (!probe.ok()) {
      *error = probe.error();
      return false;
    }
  }
  const size_t rows = log.rows();
  const int n = static_cast<int>(rows) - 1;
  FlightReplay& r = *out;
  r = FlightReplay{};
  r.n = n;
  r.rotors = af ? c.n_h : 2;
  r.h_over_r.assign(r.rotors, {});
  r.ge_nominal.assign(r.rotors, {});
  if (af) r.rotor_thrust.resize(n, r.rotors);
  if (c.imu[0]) r.force_source = "imu";
  r.measured.resize(n, 6);
  r.predicted.resize(n, 6);
  r.rotor_dgain.resize(n, 6 * r.rotors);
  r.airspeed_body.resize(n, 3);
  r.rates.resize(n, 3);
  r.accel_g_body.resize(n, 3);
  r.aero_force.resize(n, 3);
  r.force_needed.resize(n, 3);
  r.act_rate.resize(n, 6);
  r.sigma.resize(n, 6);
  r.gap.assign(n, 0);
  r.segment_start = {0};
  Vec6 u0 = Vec6::Zero();
  for (int i = 0; i < c.n_u; ++i) u0[i] = (*c.u[i])[0];
  ActuatorAero act(p, u0);
  const double v0 = c.vbat ? (*c.vbat)[0] : 1.0;
  const double eps = 1e-4;
  for (int k = 0; k < n; ++k) {
    const double t0 = (*c.t)[k], t1 = (*c.t)[k + 1], dt = t1 - t0;
    if (!(dt > 0)) {
      *error = log.source + ": time does not increase at row " + std::to_string(k + 2);
      return false;
    }
    if (dt > kSegmentGapS) {  // between two segments: the one before's values, never fitted
      r.gap[k] = 1;
      r.segment_start.push_back(k + 1);
      const int q = k > 0 ? k - 1 : -1;
      auto hold = [&](Eigen::MatrixXd& m) {
        if (q >= 0) m.row(k) = m.row(q);
        else m.row(k).setZero();
      };
      for (Eigen::MatrixXd* m : {&r.measured, &r.predicted, &r.rotor_dgain, &r.airspeed_body, &r.rates, &r.accel_g_body,
                                 &r.aero_force, &r.force_needed, &r.act_rate, &r.sigma})
        hold(*m);
      if (af) hold(r.rotor_thrust);
      for (int i = 0; i < r.rotors; ++i) {
        r.h_over_r[i].push_back(q >= 0 ? r.h_over_r[i][q] : 0.0);
        r.ge_nominal[i].push_back(q >= 0 ? r.ge_nominal[i][q] : 1.0);
      }
      r.t.push_back(t0);
      r.vbat.push_back(q >= 0 ? r.vbat[q] : v0);
      r.speed.push_back(q >= 0 ? r.speed[q] : 0.0);
      Vec6 un = Vec6::Zero();
      for (int i = 0; i < c.n_u; ++i) un[i] = (*c.u[i])[k + 1];
      act.Reset(un);
      continue;
    }
    const sim::BodyState s0 = StateAt(c, k), s1 = StateAt(c, k + 1);
    const Quat qm = s0.q.slerp(0.5, s1.q);
    const Mat3 R = qm.toRotationMatrix();
    const Vec3 vm = 0.5 * (s0.v + s1.v), wm = 0.5 * (s0.w + s1.w);
    Vec6 u = Vec6::Zero();
    for (int i = 0; i < c.n_u; ++i) u[i] = (*c.u[i])[k];
    // Thrust gains at the start of the interval (as the truth plant holds them over a step).
    const double vb = c.vbat ? (*c.vbat)[k] : v0;
    const Vec3 air_b = R.transpose() * (vm - p.wind);
    Vec6 w = Vec6::Zero(), pred;
    if (af) {
      double gain[kMaxAirframeActuators], factor[kMaxAirframeActuators], hh[kMaxAirframeActuators];
      AirframeGains(c, k, p, s0, vb, v0, gain, factor, hh);
      for (int i = 0; i < c.n_h; ++i) {
        const double radius = std::isfinite(p.airframe->rotors[i].radius_m) ? p.airframe->rotors[i].radius_m
                                                                             : p.ground_effect.rotor_radius_m;
        r.h_over_r[i].push_back(hh[i] / radius);
        r.ge_nominal[i].push_back(p.ground_effect.GainOf(p.rotors[i].ge_table, radius, hh[i]));
      }
      const int sub = std::max(1, static_cast<int>(std::lround(dt / 1e-3)));
      double thrust[kMaxAirframeActuators], tsum[kMaxAirframeActuators] = {};
      Eigen::MatrixXd dg = Eigen::MatrixXd::Zero(6, c.n_h);
      for (int j = 0; j < sub; ++j) {
        w += act.StepAirframe(u, dt / sub, gain, vb, thrust);
        for (int i = 0; i < c.n_h; ++i) {  // each rotor's wrench per unit of its rotor_gain (linear in it)
          double g1[kMaxAirframeActuators] = {};
          g1[i] = factor[i];
          Vec6 wi;
          sim::AirframeWrench(p, act.u(), g1, vb, &wi);
          dg.col(i) += wi;
          tsum[i] += thrust[i];
        }
      }
      w /= sub;
      for (int i = 0; i < c.n_h; ++i) {
        r.rotor_dgain.row(k).segment<6>(6 * i) = (dg.col(i) / sub).transpose();
        r.rotor_thrust(k, i) = tsum[i] / sub;
      }
      double tmean[kMaxAirframeActuators];
      for (int i = 0; i < c.n_h; ++i) tmean[i] = tsum[i] / sub;
      Vec3 fh, th;
      sim::RotorDragWrench(p, tmean, air_b, &fh, &th);
      pred.head<3>() = w.head<3>() + DragForceBody(p, air_b) + fh;
      pred.tail<3>() = w.tail<3>() - p.drag.angular.cwiseProduct(wm) + th + sim::FlappingTorque(p, air_b);
    } else {
      const double batt = p.battery_sag && c.vbat ? std::pow(vb / v0, p.battery.thrust_exponent) : 1.0;
      std::array<double, 2> gain;
      double hh[2];
      for (int i = 0; i < 2; ++i) {
        hh[i] = Height(c, i, k, p, s0);
        const double ge = p.ground_effect.Gain(i, hh[i]);
        gain[i] = p.aero.rotor_gain[i] * batt * ge;
        r.h_over_r[i].push_back(hh[i] / p.ground_effect.rotor_radius_m);
        r.ge_nominal[i].push_back(ge);
      }
      const double aux[3] = {vb, hh[0], hh[1]};
      const int sub = std::max(1, static_cast<int>(std::lround(dt / 1e-3)));
      Vec6 dg[2] = {Vec6::Zero(), Vec6::Zero()};
      for (int j = 0; j < sub; ++j) {
        w += act.Step(u, dt / sub, gain, aux);
        for (int i = 0; i < 2; ++i) {  // sensitivity to each rotor's constant gain at these actuators
          std::array<double, 2> g2 = gain;
          g2[i] += eps * batt * p.ground_effect.Gain(i, hh[i]);
          Vec6 w2;
          act.aero().Wrench(act.u(), g2, aux, &w2);
          w2.tail<3>() -= p.cg_offset.cross(Vec3(w2.head<3>()));
          Vec6 w1;
          act.aero().Wrench(act.u(), gain, aux, &w1);
          w1.tail<3>() -= p.cg_offset.cross(Vec3(w1.head<3>()));
          dg[i] += (w2 - w1) / eps;
        }
      }
      w /= sub;
      pred.head<3>() = w.head<3>() + DragForceBody(p, air_b);
      pred.tail<3>() = w.tail<3>() - p.drag.angular.cwiseProduct(wm) + sim::FlappingTorque(p, air_b);
      r.rotor_dgain.row(k).head<6>() = (dg[0] / sub).transpose();
      r.rotor_dgain.row(k).tail<6>() = (dg[1] / sub).transpose();
    }
    const Vec3 a = (s1.v - s0.v) / dt;
    // The IMU's specific force where the log has it (measured), else the velocity's difference.
    const Vec3 ag = c.imu[0] ? Vec3(0.5 * ((*c.imu[0])[k] + (*c.imu[0])[k + 1]), 0.5 * ((*c.imu[1])[k] + (*c.imu[1])[k + 1]),
                                    0.5 * ((*c.imu[2])[k] + (*c.imu[2])[k + 1]))
                             : Vec3(R.transpose() * (a + Vec3(0, 0, p.gravity)));
    const Mat3& J = p.body.inertia;
    Vec6 meas;
    meas.head<3>() = p.body.mass * ag;
    meas.tail<3>() = J * ((s1.w - s0.w) / dt) + wm.cross(J * wm);
    r.t.push_back(t0);
    r.measured.row(k) = meas.transpose();
    r.predicted.row(k) = pred.transpose();
    r.airspeed_body.row(k) = air_b.transpose();
    r.rates.row(k) = wm.transpose();
    r.accel_g_body.row(k) = ag.transpose();
    r.aero_force.row(k) = w.head<3>().transpose();
    r.force_needed.row(k) = pred.head<3>().transpose();
    for (int i = 0; i < 6; ++i) {
      r.act_rate(k, i) = c.u[i] ? ((*c.u[i])[k + 1] - (*c.u[i])[k]) / dt : 0.0;
      r.sigma(k, i) = c.sig[i] ? (*c.sig[i])[k] : std::numeric_limits<double>::quiet_NaN();
    }
    r.vbat.push_back(vb);
    r.speed.push_back(vm.norm());
  }
  r.smooth_hz = smooth_hz;
  SmoothRows(&r.measured, r.t, smooth_hz);
  SmoothRows(&r.predicted, r.t, smooth_hz);
  r.residual = r.measured - r.predicted;
  return true;
}

bool InAirSegment(const CsvTable& log, const sim::PlantParams& p, CsvTable* out, std::string* note) {
  note->clear();
  *out = log;
  if (!p.airframe) return true;
  std::vector<std::string> rotors;
  for (const auto& r : p.airframe->rotors) rotors.push_back("u_" + r.command);
  for (const auto& c : rotors)
    if (log.find(c) < 0) return true;  // the replay names what is missing
  // A log whose rotors never stop starts in the air (a simulator's, one cut already): whole.
  bool stops = false;
  for (size_t k = 0; k < log.rows() && !stops; ++k)
    for (const auto& c : rotors) stops = stops || log.cols[log.find(c)][k] < 0.05;
  if (!stops) return true;
  const std::vector<bool> air = flightlog::InAir(log, rotors, 0.05);
  size_t best_a = 0, best_n = 0;
  for (size_t k = 0; k < air.size();) {
    if (!air[k]) {
      ++k;
      continue;
    }
    size_t j = k;
    while (j < air.size() && air[j]) ++j;
    if (j - k > best_n) best_a = k, best_n = j - k;
    k = j;
  }
  const int ti = log.find("t");
  size_t a = best_a, b = best_a + best_n;
  if (ti >= 0 && best_n > 0) {
    const std::vector<double>& t = log.cols[ti];
    while (a < b && t[a] < t[best_a] + 0.5) ++a;
    while (b > a && t[b - 1] > t[best_a + best_n - 1] - 0.5) --b;
  }
  if (b < a + 20) {
    *note = "only " + std::to_string(best_n) + " rows in the air (every rotor above 5 % and 0.1 m above the start), " +
            std::to_string(b - a) + " without take-off and landing: nothing to replay";
    return false;
  }
  for (auto& c : out->cols) c = std::vector<double>(c.begin() + a, c.begin() + b);
  out->line_of_row = std::vector<int>(log.line_of_row.begin() + a, log.line_of_row.begin() + b);
  if (a > 0 || b < log.rows()) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "rows %zu-%zu of %zu (t %.2f-%.2f s): the longest run in the air, 0.5 s off each end", a + 1, b,
                  log.rows(), ti >= 0 ? log.cols[ti][a] : 0.0, ti >= 0 ? log.cols[ti][b - 1] : 0.0);
    *note = buf;
  }
  return true;
}

void ScaleFlightFloorsToVehicle(const sim::PlantParams& p, double* min_force_n, double* min_torque_nm) {
  if (!p.airframe) return;
  constexpr double kFloatMass = 1.85, kFloatLever = 0.105;
  double arm = 0;
  for (const auto& r : p.airframe->rotors) arm = std::max(arm, r.position_m.norm());
  *min_force_n *= p.body.mass / kFloatMass;
  *min_torque_nm *= p.body.mass * std::max(arm, 1e-3) / (kFloatMass * kFloatLever);
}

double HorizonError(const CsvTable& log, const sim::PlantParams& p, int horizon, int stride,
                    const std::vector<bool>& mask) {
  Cols c;
  std::string err;
  if (!Bind(log, p, &c, &err)) return std::numeric_limits<double>::quiet_NaN();
  const bool af = p.airframe != nullptr;
  const int rows = static_cast<int>(log.rows());
  const double v0 = c.vbat ? (*c.vbat)[0] : 1.0;
  double se = 0;
  int m = 0;
  for (int k0 = 1; k0 + horizon < rows; k0 += stride) {
    if (!mask.empty() && !mask[k0]) continue;
    if ((*c.t)[k0 + horizon] - (*c.t)[k0] > kSegmentGapS) continue;  // across two segments
    sim::PlantParams q = p;
    q.surfaces.clear();
    sim::BodyState s = StateAt(c, k0);
    // The actuators' state at k0: the plant's actuator dynamics run over the commands of the
    // preceding 0.5 s (ten motor time constants), not the last command (a slow motor is far
    // behind its command in a climb).
    int k_warm = k0;
    while (k_warm > 0 && (*c.t)[k0] - (*c.t)[k_warm - 1] <= 0.5 + 1e-9) --k_warm;
    Vec6 u_prev = Vec6::Zero();
    for (int i = 0; i < c.n_u; ++i) u_prev[i] = (*c.u[i])[k_warm];
    ActuatorAero act(q, u_prev);
    for (int k = k_warm; k < k0; ++k) {
      Vec6 u = Vec6::Zero();
      for (int i = 0; i < c.n_u; ++i) u[i] = (*c.u[i])[k];
      const double dt = (*c.t)[k + 1] - (*c.t)[k];
      const int sub = std::max(1, static_cast<int>(std::lround(dt / 1e-3)));
      for (int j = 0; j < sub; ++j) act.Advance(u, dt / sub);
    }
    for (int k = k0; k < k0 + horizon; ++k) {
      const double dt = (*c.t)[k + 1] - (*c.t)[k];
      Vec6 u = Vec6::Zero();
      for (int i = 0; i < c.n_u; ++i) u[i] = (*c.u[i])[k];
      const double vb = c.vbat ? (*c.vbat)[k] : v0;
      const double batt = p.battery_sag && c.vbat ? std::pow(vb / v0, p.battery.thrust_exponent) : 1.0;
      std::array<double, 2> gain;
      double hh[kMaxAirframeActuators], gain_af[kMaxAirframeActuators], factor[kMaxAirframeActuators];
      if (af) {
        AirframeGains(c, k, p, s, vb, v0, gain_af, factor, hh);
      } else {
        for (int i = 0; i < 2; ++i) {
          hh[i] = Height(c, i, k, p, s);
          gain[i] = p.aero.rotor_gain[i] * batt * p.ground_effect.Gain(i, hh[i]);
        }
      }
      const double aux[3] = {vb, hh[0], hh[1]};
      const int sub = std::max(1, static_cast<int>(std::lround(dt / 1e-3)));
      for (int j = 0; j < sub; ++j) {
        double thrust[kMaxAirframeActuators] = {};
        const Vec6 w = af ? act.StepAirframe(u, dt / sub, gain_af, vb, thrust) : act.Step(u, dt / sub, gain, aux);
        auto ext = [&](const sim::BodyState& st) {
          sim::ExternalWrench e;
          const Mat3 R = st.q.toRotationMatrix();
          const Vec3 air = R.transpose() * (st.v - p.wind);
          e.force_inertial = R * DragForceBody(p, air);
          e.torque_body = -p.drag.angular.cwiseProduct(st.w) + sim::FlappingTorque(p, air);
          if (af) {
            Vec3 fh, th;
            sim::RotorDragWrench(p, thrust, air, &fh, &th);
            e.force_inertial += R * fh;
            e.torque_body += th;
          }
          return e;
        };
        s = sim::Rk4Step(s, p.body, w.head<3>(), w.tail<3>(), p.gravity, dt / sub, ext);
      }
    }
    const sim::BodyState ref = StateAt(c, k0 + horizon);
    se += (s.p - ref.p).squaredNorm();
    ++m;
  }
  return m > 0 ? std::sqrt(se / m) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace flt::diagnose
