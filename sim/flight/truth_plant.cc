#include "sim/flight/truth_plant.h"

#include <algorithm>
#include <cmath>

namespace flt::sim {

double GroundEffectParams::Gain(int rotor, double h) const {
  switch (law) {
    case GroundEffectLaw::kNone: return 1.0;
    case GroundEffectLaw::kCheesemanBennett: {
      const double hh = std::max(h, rotor_radius_m / 2);
      const double k = rotor_radius_m / (4 * hh);
      return 1.0 / (1.0 - k * k);
    }
    case GroundEffectLaw::kTable: {
      const std::vector<double>& g = gain[rotor];
      if (h_over_r.empty() || g.size() != h_over_r.size()) return 1.0;
      const double x = h / rotor_radius_m;
      if (x <= h_over_r.front()) return g.front();
      if (x >= h_over_r.back()) return 1.0;  // 1 above the last node (the file's last gain should be 1)
      const size_t j = static_cast<size_t>(std::upper_bound(h_over_r.begin(), h_over_r.end(), x) - h_over_r.begin());
      const double a = (x - h_over_r[j - 1]) / (h_over_r[j] - h_over_r[j - 1]);
      return g[j - 1] + a * (g[j] - g[j - 1]);
    }
  }
  return 1.0;
}

AeroParams BuiltinAeroParams(const PlantParams& p) {
  AeroParams a = p.aero;
  a.lift_gain_upper *= p.surface_gain[0];
  a.lift_gain_lower *= p.surface_gain[1];
  return a;
}

PlantAero::PlantAero(const PlantParams& p) : aero_(BuiltinAeroParams(p)), model_(p.aero_model) {
  if (!model_) return;
  if (p.surface_gain[0] != 1.0 || p.surface_gain[1] != 1.0) {
    ok_ = false;
    error_ = "surface_gain applies to the built-in aerodynamics only (a model file has its own lateral force)";
    return;
  }
  ok_ = wm_.Configure(*model_, &error_);
  for (const VariableInfo& v : model_->auxiliary) {
    if (v.name == "vbat") aux_map_.push_back(0);
    else if (v.name == "h_upper") aux_map_.push_back(1);
    else if (v.name == "h_lower") aux_map_.push_back(2);
    else if (ok_) {
      ok_ = false;
      error_ = "the plant's aerodynamics model uses the auxiliary channel '" + v.name +
               "', which the simulator does not have (it has vbat [V], h_upper and h_lower [m])";
    }
  }
}

void PlantAero::Wrench(const Vec6& u, const std::array<double, 2>& gain, const double aux[3], Vec6* w,
                       std::array<UnitForces, 2>* units) {
  if (!model_) {
    aero_.mutable_params().rotor_gain = gain;
    double ww[6];
    aero_.Wrench(u.data(), ww, units);
    for (int i = 0; i < 6; ++i) (*w)[i] = ww[i];
    return;
  }
  Vec6 ue = u;
  for (int i = 0; i < 2; ++i) ue[i] = u[i] * std::sqrt(std::max(gain[i], 0.0));
  double a[kMaxVars] = {};
  for (size_t i = 0; i < aux_map_.size(); ++i) a[i] = aux[aux_map_[i]];
  double ww[6] = {0, 0, 0, 0, 0, 0};
  if (ok_) wm_.Wrench(ue.data(), aux_map_.empty() ? nullptr : a, ww);
  for (int i = 0; i < 6; ++i) (*w)[i] = ww[i];
  if (units) {  // no per-rotor split in a model file: half the thrust each (battery load only)
    *units = {};
    (*units)[0].thrust = (*units)[1].thrust = 0.5 * std::max(ww[2], 0.0);
  }
}

TruthPlant::TruthPlant(const PlantParams& p) : p_(p), aero_(p), mp_(p.body) {
  gain_ = p_.aero.rotor_gain;
}

bool TruthPlant::ok(std::string* error) const {
  if (aero_.ok()) return true;
  *error = aero_.error();
  return false;
}

static double Current(const BatteryParams& b, const std::array<UnitForces, 2>& units, double v) {
  double power = b.power_base_w;
  for (const auto& u : units) power += b.power_per_n15 * std::pow(std::max(u.thrust, 0.0), 1.5);
  return power / std::max(v, 1.0);
}

void StepActuators(const PlantParams& p, const Vec6& u_cmd, double dt, Vec6* u_act) {
  Vec6& u = *u_act;
  const double max_step = p.servo_rate_dps * dt;
  for (int i = 0; i < 2; ++i) {
    const double am = 1.0 - std::exp(-dt / p.motor_tau_s[i]);
    u[i] += am * (u_cmd[i] - u[i]);
  }
  for (int i = 2; i < 6; ++i) {
    const double as = 1.0 - std::exp(-dt / p.servo_tau_s[i - 2]);
    const double target = u[i] + as * (u_cmd[i] - u[i]);
    u[i] += std::clamp(target - u[i], -max_step, max_step);
  }
}

// Rotor i's hub from the true centre of mass, body frame.
Vec3 TruthPlant::RotorOffset(int i) const {
  return Vec3(0, 0, i == 0 ? p_.aero.z_upper_m : p_.aero.z_lower_m) - p_.cg_offset;
}

void TruthPlant::Reset(const BodyState& s, const Vec6& u0) {
  s_ = s;
  u_act_ = u0;
  mp_ = p_.body;
  attached_ = false;
  ah_used_ = 0;
  gain_ = p_.aero.rotor_gain;
  // The heights at the start (else 0 until the first step: in the log's first row and for an
  // extended model's first allocation).
  for (int i = 0; i < 2; ++i) h_[i] = HeightAboveSurface(p_.surfaces, s_.p + s_.q * RotorOffset(i));
  // Loaded voltage at the start (fixed point of V = V_oc - R I(V)); thrust gain 1 there.
  std::array<UnitForces, 2> units;
  Vec6 w;
  const double aux[3] = {p_.battery.v_full, h_[0], h_[1]};
  aero_.Wrench(u0, gain_, aux, &w, &units);
  double v = p_.battery.v_full;
  for (int i = 0; i < 20; ++i) v = p_.battery.v_full - p_.battery.r_internal * Current(p_.battery, units, v);
  vbat_ = v_start_ = v;
  w_.setZero();
}

void TruthPlant::UpdateBattery(double dt) {
  std::array<UnitForces, 2> units;
  Vec6 w;
  const double aux[3] = {vbat_, h_[0], h_[1]};
  aero_.Wrench(u_act_, gain_, aux, &w, &units);
  const double i = Current(p_.battery, units, vbat_);
  ah_used_ += i * dt / 3600.0;
  const double v_oc = p_.battery.v_full - p_.battery.v_per_ah * ah_used_;
  vbat_ = v_oc - p_.battery.r_internal * i;
}

void TruthPlant::Step(const Vec6& u_cmd, double t, double dt) {
  if (p_.payload.enabled && !attached_ && t >= p_.payload.t_attach) {
    attached_ = true;
    const double m = p_.payload.mass;
    const Vec3 r = payload_offset();
    mp_.mass = p_.body.mass + m;
    mp_.inertia = p_.body.inertia + p_.payload.inertia +
                  m * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
  }
  StepActuators(p_, u_cmd, dt, &u_act_);
  // Rotor gains: constant per rotor, battery, mismatch, ground effect.
  const double batt = p_.battery_sag ? std::pow(vbat_ / v_start_, p_.battery.thrust_exponent) : 1.0;
  for (int i = 0; i < 2; ++i) {
    const auto& m = p_.mismatch;
    const double mis = 1.0 + m.bias[i] + m.amp[i] * std::sin(2 * M_PI * t / m.period_s + m.phase[i]);
    h_[i] = HeightAboveSurface(p_.surfaces, s_.p + s_.q * RotorOffset(i));
    const double ge = p_.ground_effect.Gain(i, h_[i]);
    gain_[i] = p_.aero.rotor_gain[i] * batt * mis * ge;
  }
  const double aux[3] = {vbat_, h_[0], h_[1]};
  std::array<UnitForces, 2> units;
  aero_.Wrench(u_act_, gain_, aux, &w_, &units);
  // The wrench is given about the nominal centre of mass; about the true one (offset c) the
  // torque is tau - c x F.
  w_.tail<3>() -= p_.cg_offset.cross(Vec3(w_.head<3>()));
  const double payload_m = attached_ ? p_.payload.mass : 0.0;
  const Vec3 payload_r = payload_offset() - p_.cg_offset;
  // The wake's download on an attached payload: k times the rotors' thrust, body -z, at its point.
  const double k_down = payload_m > 0 ? p_.payload_mount.download_per_thrust : 0.0;
  const Vec3 download(0, 0, -k_down * (std::max(units[0].thrust, 0.0) + std::max(units[1].thrust, 0.0)));
  const double g = p_.gravity;
  const DragParams& dr = p_.drag;
  const bool iso = dr.linear.x() == dr.linear.y() && dr.linear.y() == dr.linear.z();
  const bool quad = !dr.quadratic.isZero(0.0);
  auto external = [&](const BodyState& s) {
    ExternalWrench e;
    const Vec3 air = s.v - p_.wind;
    if (iso && !quad) {  // isotropic linear drag is the same in every frame
      e.force_inertial = -dr.linear.x() * air;
    } else {
      const Mat3 R = s.q.toRotationMatrix();
      const Vec3 vb = R.transpose() * air;
      const Vec3 fb = -dr.linear.cwiseProduct(vb) - dr.quadratic.cwiseProduct(vb.cwiseAbs()).cwiseProduct(vb);
      e.force_inertial = R * fb;
    }
    e.torque_body = -dr.angular.cwiseProduct(s.w);
    if (payload_m > 0)  // gravity of the payload acts at its offset; its m*g is in the total mass
      e.torque_body += payload_r.cross(s.q.conjugate() * Vec3(0, 0, -payload_m * g));
    if (k_down > 0) {
      e.force_inertial += s.q * download;
      e.torque_body += payload_r.cross(download);
    }
    for (const auto& a : attachments_) {
      const ExternalWrench ea = a->Evaluate(s, t);
      e.force_inertial += ea.force_inertial;
      e.torque_body += ea.torque_body;
    }
    return e;
  };
  s_ = Rk4Step(s_, mp_, w_.head<3>(), w_.tail<3>(), g, dt, external);
  for (auto& a : attachments_) a->Commit(s_, t + dt, dt);
  if (p_.battery_sag) UpdateBattery(dt);
}

double TruthPlant::RotorHeightAt(int rotor, const Vec3& p, const Quat& q) const {
  const Vec3 r(0, 0, rotor == 0 ? p_.aero.z_upper_m : p_.aero.z_lower_m);
  return HeightAboveSurface(p_.surfaces, p + q * r);
}

}  // namespace flt::sim
