#include "sim/flight/environment.h"

#include <algorithm>
#include <cmath>

namespace flt::sim {

double Tether::Tension(const BodyState& s, Vec3* dir) const {
  const Vec3 point = s.p + s.q * p_.attach_body;
  const Vec3 d = p_.anchor - point;
  const double len = d.norm();
  if (len <= p_.rest_length || len < 1e-9) return 0.0;
  *dir = d / len;
  const Vec3 point_v = s.v + s.q * s.w.cross(p_.attach_body);
  const double stretch_rate = -point_v.dot(*dir);  // lengthening rate
  return std::max(0.0, p_.stiffness * (len - p_.rest_length) + p_.damping * stretch_rate);
}

ExternalWrench Tether::Evaluate(const BodyState& s, double) const {
  Vec3 dir = Vec3::Zero();
  const double f = Tension(s, &dir);
  return AtPoint(s, p_.attach_body, f * dir);
}

void Tether::Commit(const BodyState& s, double, double) {
  Vec3 dir;
  tension_ = Tension(s, &dir);
}

int Tether::Channels(const char** names, double* values) const {
  names[0] = "tether_N";
  values[0] = tension_;
  return 1;
}

void Drawer::Contact(const Vec3& tip, const Vec3& tip_v, double d, double d_dot, Vec3* f_hook,
                     double* f_open) const {
  *f_hook = Vec3::Zero();
  *f_open = 0;
  const double r = p_.hook_radius;
  const double x_panel = p_.front_x - d;        // panel face (moves -x as the drawer opens)
  const double v_panel = -d_dot;
  const double x_inner = x_panel - p_.gap_m;    // bar face toward the panel
  const double x_outer = x_inner - p_.bar_thickness;
  const double z_top = p_.handle_z, z_bot = p_.handle_z - p_.handle_depth;
  auto push = [&](double pen, double rel_v) {  // normal force from penetration, >= 0
    return std::max(0.0, p_.contact_k * pen + p_.contact_c * rel_v);
  };
  // Front panel: spans well above and below the handle.
  if (tip.z() > z_bot - 0.15 && tip.z() < z_top + 0.10) {
    const double pen = tip.x() + r - x_panel;
    if (pen > 0) {
      const double f = push(pen, tip_v.x() - v_panel);
      f_hook->x() -= f;
      *f_open -= f;  // pushes the drawer closed
    }
  }
  const bool over_bar_x = tip.x() + r > x_outer && tip.x() - r < x_inner;
  if (tip.z() >= z_bot && tip.z() <= z_top) {
    const double mid = 0.5 * (x_inner + x_outer);
    if (tip.x() > mid) {  // in the gap: bears on the bar's inner face when pulling
      const double pen = x_inner - (tip.x() - r);
      if (pen > 0) {
        const double f = push(pen, v_panel - tip_v.x());
        f_hook->x() += f;
        *f_open += f;  // pulls the drawer open
      }
    } else {  // in front of the bar
      const double pen = tip.x() + r - x_outer;
      if (pen > 0) {
        const double f = push(pen, tip_v.x() - v_panel);
        f_hook->x() -= f;
        *f_open -= f;
      }
    }
  } else if (tip.z() > z_top && over_bar_x) {  // resting on the bar's top
    const double pen = z_top + r - tip.z();
    if (pen > 0) f_hook->z() += push(pen, -tip_v.z());
  }
}

ExternalWrench Drawer::Evaluate(const BodyState& s, double) const {
  const Vec3 tip = s.p + s.q * p_.hook_body;
  const Vec3 tip_v = s.v + s.q * s.w.cross(p_.hook_body);
  Vec3 f;
  double f_open;
  Contact(tip, tip_v, d_, d_dot_, &f, &f_open);
  return AtPoint(s, p_.hook_body, f);
}

void Drawer::Commit(const BodyState& s, double, double dt) {
  const Vec3 tip = s.p + s.q * p_.hook_body;
  const Vec3 tip_v = s.v + s.q * s.w.cross(p_.hook_body);
  Vec3 f;
  double f_open;
  Contact(tip, tip_v, d_, d_dot_, &f, &f_open);
  f_hook_ = f.norm();
  const bool on_top = f.z() > 0;
  if (on_top && !on_top_) ++top_hits_;
  on_top_ = on_top;
  double force = f_open - p_.viscous * d_dot_ - p_.coulomb * std::tanh(d_dot_ / 0.01);
  if (d_ < 0) force += -p_.contact_k * d_ - p_.contact_c * d_dot_;            // closed stop
  if (d_ > p_.travel) force -= p_.contact_k * (d_ - p_.travel) + p_.contact_c * d_dot_;
  // Static friction: a resting drawer stays put until the push exceeds the Coulomb level.
  if (std::abs(d_dot_) < 1e-4 && std::abs(f_open) < p_.coulomb && d_ >= 0 && d_ <= p_.travel) {
    d_dot_ = 0;
    return;
  }
  d_dot_ += dt * force / p_.mass;  // semi-implicit Euler (stable for the stiff stops at 1 kHz)
  d_ += dt * d_dot_;
}

int Drawer::Channels(const char** names, double* values) const {
  names[0] = "drawer_m";
  values[0] = d_;
  names[1] = "hook_N";
  values[1] = f_hook_;
  return 2;
}

}  // namespace flt::sim
