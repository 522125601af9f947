#include "sim/link/sim_vehicle_link.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "sim/flight/flight_sim.h"

namespace flt::sim {
namespace {
constexpr double kDeg = M_PI / 180.0;
const char* kFaultKinds[] = {"odometry-loss", "odometry-stale", "odometry-nan", "link-loss"};

double AngleBetween(const Mat3& a, const Mat3& b) {
  const double c = 0.5 * ((a.transpose() * b).trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0));
}
}  // namespace

bool ParseSimFault(const std::string& text, SimFault* out, std::string* error) {
  const size_t at = text.find('@');
  if (at == std::string::npos) {
    *error = "fault '" + text + "': expected KIND@T (e.g. odometry-loss@5)";
    return false;
  }
  SimFault f;
  f.kind = text.substr(0, at);
  bool known = false;
  for (const char* k : kFaultKinds) known |= f.kind == k;
  if (!known) {
    *error = "fault '" + text + "': unknown kind '" + f.kind +
             "' (odometry-loss, odometry-stale, odometry-nan, link-loss)";
    return false;
  }
  const std::string t = text.substr(at + 1);
  char* end = nullptr;
  f.t_s = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(f.t_s) || f.t_s < 0) {
    *error = "fault '" + text + "': T must be a time in seconds >= 0";
    return false;
  }
  *out = f;
  return true;
}

bool SimVehicleLink::Configure(const Scenario& sc, const VehicleParams& params, const ModelFile& model,
                               const SimLinkOptions& opt, std::string* error) {
  sc_ = sc;
  opt_ = opt;
  FlightStart start;
  if (!MakeFlightStart(sc, params, model, opt.plant, {}, &start, error)) return false;
  plant_ = std::move(start.plant);
  const BodyState s0 = start.s0;
  u_cmd_ = start.u0;
  physics_us_ = static_cast<uint64_t>(std::llround(1e6 / opt.physics_hz));
  odom_period_us_ = static_cast<uint64_t>(std::llround(1e6 / params.control_rate_hz));
  if (physics_us_ == 0 || odom_period_us_ % physics_us_ != 0) {
    *error = "physics rate must be a whole multiple of the control rate";
    return false;
  }
  est_ = std::make_unique<Estimator>(opt.estimator, physics_us_ * 1e-6, opt.seed);
  est_->Reset(s0);
  const size_t n = static_cast<size_t>(sc.duration_s * params.control_rate_hz) + 64;
  trace_ = FlightTrace();
  trace_.t.reserve(n);
  trace_.p.reserve(n);
  trace_.p_ref.reserve(n);
  trace_.R.reserve(n);
  trace_.R_ref.reserve(n);
  return true;
}

bool SimVehicleLink::FaultActive(const char* kind) const noexcept {
  if (!flying_) return false;
  const double t = flight_time_s();
  for (const SimFault& f : opt_.faults)
    if (f.kind == kind && t >= f.t_s - 1e-9) return true;
  return false;
}

double SimVehicleLink::flight_time_s() const {
  return flying_ ? static_cast<double>(now_us_ - flight_start_us_) * 1e-6 : 0.0;
}

bool SimVehicleLink::Connected() const noexcept { return !FaultActive("link-loss"); }

bool SimVehicleLink::PollOdometry(LinkOdometry* out) noexcept {
  if (!odom_pending_ || !Connected()) return false;
  odom_pending_ = false;
  *out = odom_;
  return true;
}

bool SimVehicleLink::PollStatus(LinkStatus* out) noexcept {
  if (!status_pending_ || !Connected()) return false;
  status_pending_ = false;
  out->timestamp_us = out->received_us = now_us_;
  out->armed = armed_;
  out->offboard = offboard_;
  out->failsafe = false;
  out->airborne = armed_;  // held in the air at the reference's start: airborne once armed
  out->nav_state = offboard_ ? 14 : 2;  // NAVIGATION_STATE_OFFBOARD / POSCTL
  out->arming_state = armed_ ? 2 : 1;   // ARMING_STATE_ARMED / STANDBY
  return true;
}

bool SimVehicleLink::PublishOffboardHeartbeat(uint64_t now_us) noexcept {
  if (!Connected()) return false;
  if (hb_last_us_ == 0 || now_us - hb_last_us_ > 500000) hb_since_us_ = now_us;  // PX4: > 2 Hz
  hb_last_us_ = now_us;
  return true;
}

bool SimVehicleLink::SendCommand(LinkCommand c, uint64_t now_us) noexcept {
  if (!Connected()) return false;
  status_pending_ = true;
  switch (c) {
    case LinkCommand::kSetOffboard:
      if (hb_last_us_ != 0 && now_us - hb_since_us_ >= static_cast<uint64_t>(opt_.heartbeat_required_s * 1e6))
        offboard_ = true;
      return offboard_;
    case LinkCommand::kArm:
      if (offboard_) armed_ = true;
      return armed_;
    case LinkCommand::kDisarm:
      armed_ = false;
      motors_off_ = true;
      return true;
  }
  return false;
}

bool SimVehicleLink::PublishActuators(const LinkActuators& a) noexcept {
  if (!Connected() || !offboard_) return false;
  motors_off_ = a.motors_off || !armed_;
  for (int i = 0; i < 6; ++i) u_cmd_[i] = a.u[i];
  if (motors_off_) u_cmd_[0] = u_cmd_[1] = 0.0;
  if (!flying_ && armed_ && !a.motors_off) {
    flying_ = true;
    flight_start_us_ = now_us_;
  }
  return true;
}

void SimVehicleLink::PhysicsStep() noexcept {
  const double dt = physics_us_ * 1e-6;
  if (flying_) {
    // The truth at each control instant, before the step (as float-sim run records it).
    if ((now_us_ - flight_start_us_) % odom_period_us_ == 0 && flight_time_s() <= sc_.duration_s + 1e-9) {
      const double t = flight_time_s();
      ControlReference ref;
      sc_.reference(t, &ref);
      const BodyState& s = plant_->state();
      trace_.t.push_back(t);
      trace_.p.push_back(s.p);
      trace_.p_ref.push_back(ref.p);
      trace_.R.push_back(s.q.toRotationMatrix());
      trace_.R_ref.push_back(ref.R);
    }
    plant_->Step(u_cmd_, flight_time_s(), dt);
    const BodyState& s = plant_->state();
    max_tilt_deg_ = std::max(max_tilt_deg_, std::acos(std::clamp(s.q.toRotationMatrix()(2, 2), -1.0, 1.0)) / kDeg);
  }
  est_->Push(plant_->state());
  now_us_ += physics_us_;
  if (now_us_ % odom_period_us_ == 0) {
    status_pending_ = true;
    if (FaultActive("odometry-loss")) return;
    if (FaultActive("odometry-stale") && odom_.timestamp_us != 0) {
      odom_pending_ = true;  // the same sample again: same source timestamp, same values
      odom_.received_us = now_us_;
      return;
    }
    const ControlState x = est_->Measure();
    odom_.timestamp_us = odom_.received_us = now_us_;
    odom_.p = x.p;
    odom_.v = x.v;
    odom_.q = Eigen::Quaterniond(x.R);
    odom_.w = x.w;
    if (FaultActive("odometry-nan")) odom_.p.x() = std::numeric_limits<double>::quiet_NaN();
    odom_pending_ = true;
  }
}

void SimVehicleLink::SleepUntilUs(uint64_t t_us) noexcept {
  while (now_us_ < t_us) PhysicsStep();
}

std::map<std::string, double> SimVehicleLink::Metrics() const {
  std::map<std::string, double> m;
  double se = 0, sz = 0, ez_max = 0, sa = 0;
  int n = 0;
  for (size_t i = 0; i < trace_.t.size(); ++i) {
    if (trace_.t[i] < sc_.eval_start_s - 1e-9 || trace_.t[i] > sc_.eval_end_s + 1e-9) continue;
    const Vec3 e = trace_.p[i] - trace_.p_ref[i];
    se += e.squaredNorm();
    sz += e.z() * e.z();
    ez_max = std::max(ez_max, std::abs(e.z()));
    const double a = AngleBetween(trace_.R_ref[i], trace_.R[i]) / kDeg;
    sa += a * a;
    ++n;
  }
  if (n > 0) {
    m["pos_rmse_mm"] = std::sqrt(se / n) * 1000;
    m["z_rmse_mm"] = std::sqrt(sz / n) * 1000;
    m["max_abs_ez_mm"] = ez_max * 1000;
    m["att_rmse_deg"] = std::sqrt(sa / n);
  }
  m["max_tilt_deg"] = max_tilt_deg_;
  m["samples"] = n;
  return m;
}

bool ScenarioTrajectory(const Scenario& sc, double rate_hz, TrajectoryReference* out, std::string* error) {
  const int n = static_cast<int>(std::floor(sc.duration_s * rate_hz + 1e-9)) + 1;
  std::vector<ReferenceSample> s(n);
  for (int k = 0; k < n; ++k) {
    ControlReference r;
    s[k].t = k / rate_hz;
    sc.reference(s[k].t, &r);
    s[k].p = r.p;
    s[k].v = r.v;
    s[k].a = r.a;
    s[k].q = Eigen::Quaterniond(r.R).normalized();
  }
  if (!out->Set(std::move(s), error)) {
    *error = "scenario '" + sc.name + "': " + *error;
    return false;
  }
  return true;
}

}  // namespace flt::sim
