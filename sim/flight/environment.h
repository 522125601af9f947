#pragma once
// What the vehicle can touch or be pulled by: attachments evaluated at every RK4 stage.
// Each returns the external wrench on the body (inertial force at the CoM, body torque) for a
// state; Commit() advances its own state (e.g. the drawer's opening) once per physics step.
// Surfaces below the vehicle (floor, table tops) live here too, for the ground effect.
#include <memory>
#include <vector>

#include "sim/flight/rigid_body.h"

namespace flt::sim {

class Attachment {
 public:
  virtual ~Attachment() = default;
  virtual ExternalWrench Evaluate(const BodyState& s, double t) const = 0;
  virtual void Commit(const BodyState& s, double t, double dt) = 0;
  // Channels for the flight log (name, value); at most 4.
  virtual int Channels(const char** names, double* values) const = 0;
};

// Force f (inertial) applied at body point r (body frame) -> wrench at the CoM.
inline ExternalWrench AtPoint(const BodyState& s, const Vec3& r_body, const Vec3& f_inertial) {
  ExternalWrench e;
  e.force_inertial = f_inertial;
  e.torque_body = r_body.cross(s.q.conjugate() * f_inertial);
  return e;
}

// A horizontal rectangle at height top (m), x in [x0, x1], y in [y0, y1]; the floor is an
// infinite one at 0.
struct Surface {
  double x0, x1, y0, y1, top;
};

// Height of point (x, y, z) above the highest surface below it (floor at z = 0).
inline double HeightAboveSurface(const std::vector<Surface>& surfaces, const Vec3& p) {
  double below = 0.0;
  for (const Surface& s : surfaces)
    if (p.x() >= s.x0 && p.x() <= s.x1 && p.y() >= s.y0 && p.y() <= s.y1 && s.top <= p.z())
      below = std::max(below, s.top);
  return p.z() - below;
}

// An elastic tether from an inertial anchor to a body point; pulls only when taut.
struct TetherParams {
  Vec3 anchor = Vec3::Zero();
  Vec3 attach_body = Vec3::Zero();
  double rest_length = 1.0;   // m
  double stiffness = 300.0;   // N/m (line plus force sensor)
  double damping = 3.0;       // N*s/m, only while taut
};

class Tether : public Attachment {
 public:
  explicit Tether(const TetherParams& p) : p_(p) {}
  ExternalWrench Evaluate(const BodyState& s, double t) const override;
  void Commit(const BodyState& s, double t, double dt) override;
  int Channels(const char** names, double* values) const override;
  double tension() const { return tension_; }

 private:
  double Tension(const BodyState& s, Vec3* dir) const;
  TetherParams p_;
  double tension_ = 0;
};

// A drawer that slides along inertial x with a handle bar standing off its front panel.
// Opening d >= 0 moves the front toward -x. The hook tip (body point, radius r) must enter
// the gap (gap_m, 2 cm in the paper) between bar and panel from above; pulling (-x) it bears
// on the bar, pushing (+x) on the panel. Contacts are penalty springs with damping; the
// drawer has mass, viscous and (smoothed) Coulomb friction, and end stops.
struct DrawerParams {
  double front_x = 0.5;       // panel face at d = 0, m
  double handle_z = 1.0;      // top of the handle bar, m
  double handle_depth = 0.03; // bar height below its top, m
  double bar_thickness = 0.01;
  double gap_m = 0.02;        // clearance between bar and panel
  double half_width = 0.06;   // bar extent in y about y = 0
  double hook_radius = 0.004;
  Vec3 hook_body = Vec3(0.17, 0.0, -0.03);  // hook tip in the body frame
  double mass = 0.6;
  double viscous = 3.0;       // N*s/m
  double coulomb = 1.0;       // N
  double travel = 0.25;       // m
  double contact_k = 3000.0;  // N/m
  double contact_c = 15.0;    // N*s/m
};

class Drawer : public Attachment {
 public:
  explicit Drawer(const DrawerParams& p) : p_(p) {}
  ExternalWrench Evaluate(const BodyState& s, double t) const override;
  void Commit(const BodyState& s, double t, double dt) override;
  int Channels(const char** names, double* values) const override;
  double opening() const { return d_; }
  double hook_force() const { return f_hook_; }
  int top_hits() const { return top_hits_; }

 private:
  // Force on the hook (inertial x, z) and on the drawer (x) for a hook tip position.
  void Contact(const Vec3& tip, const Vec3& tip_v, double d, double d_dot, Vec3* f_hook,
               double* f_drawer) const;
  DrawerParams p_;
  double d_ = 0, d_dot_ = 0, f_hook_ = 0;
  int top_hits_ = 0;
  bool on_top_ = false;
};

}  // namespace flt::sim
