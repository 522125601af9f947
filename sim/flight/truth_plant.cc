#include "sim/flight/truth_plant.h"

#include <algorithm>
#include <cmath>

namespace flt::sim {

double GroundEffectParams::Gain(int rotor, double h) const { return GainOf(gain[rotor], rotor_radius_m, h); }

double GroundEffectParams::GainOf(const std::vector<double>& g, double radius, double h) const {
  switch (law) {
    case GroundEffectLaw::kNone: return 1.0;
    case GroundEffectLaw::kCheesemanBennett: {
      const double hh = std::max(h, radius / 2);
      const double k = radius / (4 * hh);
      return 1.0 / (1.0 - k * k);
    }
    case GroundEffectLaw::kTable: {
      if (h_over_r.empty() || g.size() != h_over_r.size()) return 1.0;
      const double x = h / radius;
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
  if (p_.airframe) {
    if (p_.rotors.size() != p_.airframe->rotors.size()) {
      *error = "the plant has " + std::to_string(p_.rotors.size()) + " rotor entries for an airframe of " +
               std::to_string(p_.airframe->rotors.size()) + " rotors";
      return false;
    }
    if (!p_.airframe->surfaces.empty()) {
      *error = "the airframe has control surfaces, which the simulator does not fly yet (docs/airframes.md)";
      return false;
    }
    for (const auto& r : p_.airframe->rotors)
      if (!r.thrust.loaded()) {
        *error = "airframe rotor '" + r.name + "': thrust map not loaded (LoadPlantFile loads it)";
        return false;
      }
    return true;
  }
  if (aero_.ok()) return true;
  *error = aero_.error();
  return false;
}

static double Current(const BatteryParams& b, const std::array<UnitForces, 2>& units, double v) {
  double power = b.power_base_w;
  for (const auto& u : units) power += b.power_per_n15 * std::pow(std::max(u.thrust, 0.0), 1.5);
  return power / std::max(v, 1.0);
}

static double CurrentOf(const BatteryParams& b, const double* thrust, int n, double v) {
  double power = b.power_base_w;
  for (int i = 0; i < n; ++i) power += b.power_per_n15 * std::pow(std::max(thrust[i], 0.0), 1.5);
  return power / std::max(v, 1.0);
}

Vec3 AirframeRotorOffset(const PlantParams& p, int i) { return p.airframe->rotors[i].position_m - p.cg_offset; }

double AirframeRotorGain(const PlantParams& p, int i, double vbat, double v_start, double h) {
  const AirframeRotor& r = p.airframe->rotors[i];
  double g = p.rotors[i].gain;
  if (p.battery_sag && r.thrust.vbat_var < 0 && v_start > 0) g *= std::pow(vbat / v_start, p.battery.thrust_exponent);
  const double radius = std::isfinite(r.radius_m) ? r.radius_m : p.ground_effect.rotor_radius_m;
  return g * p.ground_effect.GainOf(p.rotors[i].ge_table, radius, h);
}

void AirframeWrench(const PlantParams& p, const Vec6& u, const double* gain, double vbat, Vec6* w, double* thrust) {
  const Airframe& af = *p.airframe;
  Vec3 f = Vec3::Zero(), tau = Vec3::Zero();
  for (size_t i = 0; i < af.rotors.size(); ++i) {
    const AirframeRotor& r = af.rotors[i];
    const double eta = u[r.actuator];
    const double t = gain[i] * r.Thrust(eta, vbat);
    // A thrust gain (a worn propeller, the ground effect) scales the drag torque alike.
    const double q = std::isfinite(r.torque_per_thrust_m) ? r.torque_per_thrust_m * t : gain[i] * r.DragTorque(eta, vbat, 0);
    const Vec3 ft = t * r.axis;
    f += ft;
    tau += AirframeRotorOffset(p, static_cast<int>(i)).cross(ft) + r.reaction_sign() * q * r.axis;
    if (thrust) thrust[i] = t;
  }
  w->head<3>() = f;
  w->tail<3>() = tau;
}

void RotorDragWrench(const PlantParams& p, const double* thrust, const Vec3& air_body, Vec3* force, Vec3* torque) {
  force->setZero();
  torque->setZero();
  if (p.drag.rotor.isZero(0.0) || !p.airframe) return;
  const Vec3 per_n = -p.drag.rotor.cwiseProduct(air_body);
  for (size_t i = 0; i < p.airframe->rotors.size(); ++i) {
    const Vec3 fi = thrust[i] * per_n;
    *force += fi;
    *torque += AirframeRotorOffset(p, static_cast<int>(i)).cross(fi);
  }
}

Vec3 FlappingTorque(const PlantParams& p, const Vec3& air_body) {
  const double c = p.drag.flapping;
  return Vec3(c * air_body.y(), -c * air_body.x(), 0.0);
}

void StepActuators(const PlantParams& p, const Vec6& u_cmd, double dt, Vec6* u_act) {
  Vec6& u = *u_act;
  if (p.airframe) {
    for (size_t i = 0; i < p.airframe->rotors.size(); ++i) {
      const int a = p.airframe->rotors[i].actuator;
      u[a] += (1.0 - std::exp(-dt / p.rotors[i].tau_s)) * (u_cmd[a] - u[a]);
    }
    return;
  }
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
  w_.setZero();
  specific_force_.setZero();
  if (p_.airframe) {
    const int n = static_cast<int>(p_.airframe->rotors.size());
    double g[kMaxAirframeActuators] = {};
    for (int i = 0; i < n; ++i) {
      h_af_[i] = HeightAboveSurface(p_.surfaces, s_.p + s_.q * AirframeRotorOffset(p_, i));
      g[i] = p_.rotors[i].gain;
    }
    double v = p_.battery.v_full;
    Vec6 w;
    for (int k = 0; k < 20; ++k) {
      AirframeWrench(p_, u0, g, v, &w, thrust_af_.data());
      v = p_.battery.v_full - p_.battery.r_internal * CurrentOf(p_.battery, thrust_af_.data(), n, v);
    }
    vbat_ = v_start_ = v;
    // What the IMU reads at the start: the rotors' force at the first command, over the mass.
    AirframeWrench(p_, u0, g, v, &w, thrust_af_.data());
    specific_force_ = w.head<3>() / mp_.mass;
    return;
  }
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
  const bool af = p_.airframe != nullptr;
  const int n_af = af ? static_cast<int>(p_.airframe->rotors.size()) : 0;
  double thrust_total = 0;
  if (af) {
    double g[kMaxAirframeActuators] = {};
    for (int i = 0; i < n_af; ++i) {
      h_af_[i] = HeightAboveSurface(p_.surfaces, s_.p + s_.q * AirframeRotorOffset(p_, i));
      g[i] = AirframeRotorGain(p_, i, vbat_, v_start_, h_af_[i]);
    }
    AirframeWrench(p_, u_act_, g, vbat_, &w_, thrust_af_.data());
    for (int i = 0; i < n_af; ++i) thrust_total += thrust_af_[i];
  } else {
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
    thrust_total = std::max(units[0].thrust, 0.0) + std::max(units[1].thrust, 0.0);
  }
  const double payload_m = attached_ ? p_.payload.mass : 0.0;
  const Vec3 payload_r = payload_offset() - p_.cg_offset;
  // The wake's download on an attached payload: k times the rotors' thrust, body -z, at its point.
  const double k_down = payload_m > 0 ? p_.payload_mount.download_per_thrust : 0.0;
  const Vec3 download(0, 0, -k_down * thrust_total);
  const bool h_force = af && !p_.drag.rotor.isZero(0.0);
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
    if (dr.flapping != 0.0) e.torque_body += FlappingTorque(p_, s.q.conjugate() * air);
    if (h_force) {
      const Mat3 R = s.q.toRotationMatrix();
      Vec3 fh, th;
      RotorDragWrench(p_, thrust_af_.data(), R.transpose() * air, &fh, &th);
      e.force_inertial += R * fh;
      e.torque_body += th;
    }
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
  if (af) {  // what an IMU at the centre of mass reads at the end of the step
    const ExternalWrench e = external(s_);
    specific_force_ = (Vec3(w_.head<3>()) + s_.q.conjugate() * e.force_inertial) / mp_.mass;
  }
  for (auto& a : attachments_) a->Commit(s_, t + dt, dt);
  if (p_.battery_sag) {
    if (af) {
      const double i = CurrentOf(p_.battery, thrust_af_.data(), n_af, vbat_);
      ah_used_ += i * dt / 3600.0;
      vbat_ = p_.battery.v_full - p_.battery.v_per_ah * ah_used_ - p_.battery.r_internal * i;
    } else {
      UpdateBattery(dt);
    }
  }
}

double TruthPlant::RotorHeightAt(int rotor, const Vec3& p, const Quat& q) const {
  const Vec3 r = p_.airframe ? p_.airframe->rotors[rotor].position_m
                             : Vec3(0, 0, rotor == 0 ? p_.aero.z_upper_m : p_.aero.z_lower_m);
  return HeightAboveSurface(p_.surfaces, p + q * r);
}

}  // namespace flt::sim
