#include "runtime/loop/runtime_loop.h"

#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>

#include "runtime/airframe/multirotor_allocator.h"
#include "runtime/io/flight_log_schema.h"

namespace flt {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDeg = M_PI / 180.0;
constexpr uint64_t kCommandRepeatUs = 500000;  // offboard / arm / disarm requests re-sent every 0.5 s
constexpr uint64_t kDisarmWaitUs = 10000000;   // after the flight: wait this long for the disarm (PX4 SIH: 2-6 s)

// PX4's names for the raw codes the flight-stack failsafes carry (LinkStatus is in PX4 codes).
const char* Px4DisarmReason(int r) {
  static const char* kNames[] = {"transition to standby", "RC stick", "RC switch", "internal command",
                                 "external command", "mission start", "auto disarm on landing",
                                 "auto preflight disarming (armed on the ground without taking off)",
                                 "kill switch", "lockdown", "failure detector", "shutdown", "unit test",
                                 "RC button"};
  return r >= 0 && r < static_cast<int>(std::size(kNames)) ? kNames[r] : "unknown reason";
}
const char* Px4NavState(int n) {
  switch (n) {
    case 0: return "Manual";
    case 1: return "Altitude";
    case 2: return "Position";
    case 3: return "Mission";
    case 4: return "Hold";
    case 5: return "Return";
    case 10: return "Acro";
    case 12: return "Descend";
    case 13: return "Termination";
    case 15: return "Stabilized";
    case 17: return "Takeoff";
    case 18: return "Land";
    default: return "another mode";
  }
}

bool Flying(LoopPhase p) {
  return p == LoopPhase::kFly || p == LoopPhase::kDescend || p == LoopPhase::kBlindDescent;
}

// The allocator's answer for a pure vertical force, iterated from the box centre without
// rate limits (dt large): the trim the loop starts from and the blind descent holds.
bool Trim(Allocator* a, const ActuatorLimits& lim, double fz, Vec6* u, std::string* error) {
  a->Reset(0.5 * (lim.min + lim.max));
  AllocationResult r;
  Vec6 w = Vec6::Zero();
  w[2] = fz;
  for (int i = 0; i < 30; ++i) a->Allocate(w, 1e3, &r);
  if (!r.u.allFinite() || std::abs(r.achieved[2] - fz) > 0.05 * fz) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "the %s allocator cannot trim the vehicle: Fz %.2f N achieved for %.2f N requested "
                  "(status %s): model, mass or limits do not match",
                  a->name(), r.achieved[2], fz, ToString(r.status));
    *error = buf;
    return false;
  }
  *u = r.u;
  return true;
}

}  // namespace

const char* ToString(CycleTrigger t) { return t == CycleTrigger::kOdometry ? "odometry" : "clock"; }

bool ParseCycleTrigger(const std::string& s, CycleTrigger* out) {
  if (s == "odometry") *out = CycleTrigger::kOdometry;
  else if (s == "clock") *out = CycleTrigger::kClock;
  else return false;
  return true;
}

const char* ToString(LoopPhase p) {
  switch (p) {
    case LoopPhase::kWaitLink: return "wait-link";
    case LoopPhase::kWaitOdometry: return "wait-odometry";
    case LoopPhase::kHeartbeat: return "heartbeat";
    case LoopPhase::kRequestOffboard: return "request-offboard";
    case LoopPhase::kArming: return "arming";
    case LoopPhase::kFly: return "fly";
    case LoopPhase::kDescend: return "descend";
    case LoopPhase::kBlindDescent: return "blind-descent";
    case LoopPhase::kDone: return "done";
    case LoopPhase::kRefused: return "refused";
    case LoopPhase::kDisarming: return "disarming";
  }
  return "?";
}

RuntimeLoop::RuntimeLoop() = default;
RuntimeLoop::~RuntimeLoop() { Finish(); }

bool RuntimeLoop::Configure(const LoopConfig& config, VehicleLink* link, LoopClock* clock,
                            std::string* error) {
  if (!link || !clock) {
    *error = "the loop needs a vehicle link and a clock";
    return false;
  }
  cfg_ = config;
  link_ = link;
  clock_ = clock;
  const VehicleParams& p = cfg_.params;
  const Airframe* af = cfg_.airframe.get();
  if (af) {
    // Another multirotor: every command is a rotor's, its maps must not need what the link
    // does not carry, and it cannot push sideways.
    if (!p.gains.underactuated) {
      *error = "vehicle parameters refused: a multirotor airframe needs \"geometric\": {\"underactuated\": true}";
      return false;
    }
    if (af->uses_vbat()) {
      *error = "airframe refused: its thrust maps need the battery voltage (vbat), which the vehicle link does not carry";
      return false;
    }
    if (!af->surfaces.empty() || af->num_actuators() > 6 || af->num_actuators() < 1) {
      *error = "airframe refused: the runtime flies multirotors of 1 to 6 rotor commands without surfaces";
      return false;
    }
  } else {
    // Model: valid, and every channel it needs is one the runtime reads.
    WrenchModel wm;
    if (!wm.Configure(cfg_.model, error)) {
      *error = "model refused: " + *error;
      return false;
    }
    if (!cfg_.model.auxiliary.empty()) {
      *error = "model refused: it needs the auxiliary channel '" + cfg_.model.auxiliary[0].name +
               "', which the runtime cannot read (the vehicle link carries odometry and status only)";
      return false;
    }
  }
  if (cfg_.reference.empty()) {
    *error = "no reference to fly";
    return false;
  }
  if (!(p.control_rate_hz > 0)) {
    *error = "vehicle parameters refused: control_rate_hz must be positive";
    return false;
  }
  period_us_ = static_cast<uint64_t>(std::llround(1e6 / p.control_rate_hz));
  ref_duration_s_ = cfg_.reference.duration();
  if (cfg_.duration_s > 0) ref_duration_s_ = std::min(ref_duration_s_, cfg_.duration_s);

  // Allocators: the configured one and the linear fallback (an airframe: its own, no fallback).
  AllocatorMaker make = cfg_.make_allocator ? cfg_.make_allocator : AllocatorMaker(MakeAllocator);
  AllocatorConfig acfg;
  std::unique_ptr<Allocator> primary;
  if (af) {
    n_act_ = n_motors_ = af->num_actuators();
    limits_.min.setZero();
    limits_.max.setZero();
    limits_.rate.setConstant(std::numeric_limits<double>::infinity());
    for (const AirframeRotor& r : af->rotors) {
      limits_.min[r.actuator] = r.thrust.eta_floor;
      limits_.max[r.actuator] = 1.0;
    }
    MultirotorAllocatorConfig mcfg;
    mcfg.hover_thrust_n = p.mass_kg * p.gravity;
    primary = MakeMultirotorAllocator(*af, mcfg, error);
  } else {
    n_act_ = 6;
    n_motors_ = 2;
    acfg.limits = limits_ = DefaultLimits(cfg_.model);
    if (!cfg_.allocator_deadline) acfg.deadline_us = std::numeric_limits<double>::infinity();
    primary = make(cfg_.kind.nonlinear ? cfg_.backend : "lca", cfg_.model, acfg, error);
  }
  if (!primary) {
    *error = "allocator refused: " + *error;
    return false;
  }
  std::unique_ptr<Allocator> fallback;
  if (cfg_.kind.nonlinear && !af) {
    std::string ignored;
    fallback = make("lca", cfg_.model, acfg, &ignored);  // absent linear_baseline: no fallback
  }
  const double mg = p.mass_kg * p.gravity;
  if (!Trim(primary.get(), limits_, mg, &u_hover_, error)) return false;
  Allocator* blind = fallback ? fallback.get() : primary.get();
  if (!Trim(blind, limits_, p.failsafe.blind_thrust_scale * mg, &u_blind_, error)) {
    // Blind descent at a thrust the model cannot produce exactly: hold the hover trim's
    // surfaces with the closest thrust the allocator found.
    u_blind_ = u_hover_;
  }
  have_fallback_ = fallback != nullptr;
  if (!ctrl_.Configure(cfg_.kind, p, std::move(primary), error)) return false;
  if (have_fallback_) {
    ControllerKind fk{cfg_.kind.name + "/lca-fallback", cfg_.kind.l1, false};
    if (!fallback_.Configure(fk, p, std::move(fallback), error)) return false;
  }
  // Log.
  std::vector<std::string> cols = FlightLogBaseColumns(true, af ? af->actuators : std::vector<std::string>{});
  n_base_cols_ = static_cast<int>(cols.size());
  for (const std::string& c : FlightLogRuntimeColumns()) cols.push_back(c);
  if (!cfg_.log_path.empty()) {
    std::vector<std::string> comments = cfg_.log_comments;
    comments.push_back("float-runtime flight log: the vehicle's estimate (odometry), not truth; "
                       "truth-only columns (wt_*, act_*, payload_kg) are empty");
    if (!log_.Open(cfg_.log_path, cols, comments, cfg_.log, error)) return false;
  }
  sum_ = LoopSummary();
  sum_.failsafes.reserve(32);
  cmd_ = LinkActuators();
  Vec6 zero = Vec6::Zero();
  u_prev_ = u_hover_;
  ClampCommand(&zero);
  for (int i = 0; i < 6; ++i) cmd_.u[i] = zero[i];
  cmd_.motors_off = true;
  phase_ = LoopPhase::kWaitLink;
  started_ = finished_ = flew_ = false;
  return true;
}

double RuntimeLoop::RefTime(uint64_t now) const noexcept {
  return (static_cast<double>(now) - static_cast<double>(t0_us_)) * 1e-6;
}

void RuntimeLoop::ClampCommand(Vec6* u) const noexcept {
  for (int i = 0; i < 6; ++i) {
    double v = (*u)[i];
    if (!std::isfinite(v)) v = std::isfinite(u_prev_[i]) ? u_prev_[i] : 0.0;
    (*u)[i] = std::min(std::max(v, limits_.min[i]), limits_.max[i]);
  }
}

void RuntimeLoop::Refuse(const char* reason) noexcept {
  phase_ = LoopPhase::kRefused;
  // The summary string is filled in Finish() (outside the loop); the reason is a literal or
  // the fixed buffer below.
  sum_.status = "refused";
  refuse_reason_ = reason;
}

bool RuntimeLoop::OdometryValid(const LinkOdometry& o) const noexcept {
  return o.p.allFinite() && o.v.allFinite() && o.w.allFinite() && o.q.coeffs().allFinite() &&
         std::abs(o.q.norm() - 1.0) < 0.1;
}

void RuntimeLoop::Escalate(FailsafeAction a, uint64_t now) noexcept {
  if (a <= mode_) return;
  if (a == FailsafeAction::kFallbackLinear) {
    if (!have_fallback_ || use_fallback_) a = FailsafeAction::kDescend;
    else {
      ControlState x;
      x.p = odom_.p;
      x.v = odom_.v;
      x.R = odom_.q.normalized().toRotationMatrix();
      x.w = odom_.w;
      fallback_.Reset(x, u_prev_);
      use_fallback_ = true;
    }
  }
  mode_ = a;
  mode_start_us_ = now;
  if (a == FailsafeAction::kDescend) {
    descent_origin_ = odom_.p;
    descent_z0_ = odom_.p.z();
    descent_v0_ = odom_.v;
    descent_v0_.z() = 0;
    // Level, keeping the heading of the reference.
    const Vec3 x = ref_.R.col(0);
    descent_R_ = Eigen::AngleAxisd(std::atan2(x.y(), x.x()), Vec3::UnitZ()).toRotationMatrix();
    touchdown_since_us_ = 0;
    phase_ = LoopPhase::kDescend;
  } else if (a == FailsafeAction::kBlindDescent) {
    phase_ = LoopPhase::kBlindDescent;
  }
}

void RuntimeLoop::TakeOff(uint64_t scheduled_us) noexcept {
  // t = 0 of the reference at this cycle; the world's origin from where the vehicle is now.
  phase_ = LoopPhase::kFly;
  t0_us_ = scheduled_us;
  flew_ = true;
  ControlReference r0;
  cfg_.reference.Sample(0.0, &r0);
  const Vec3 p_link = odom_.p + origin_;
  origin_ = status_.airborne ? Vec3(p_link - r0.p) : Vec3(p_link - Vec3(r0.p.x(), r0.p.y(), 0.0));
  odom_.p = p_link - origin_;
  sum_.have_origin = true;
  sum_.origin_airborne = status_.airborne;
  sum_.origin = origin_;
  ControlState x;
  x.p = odom_.p;
  x.v = odom_.v;
  x.R = odom_.q.normalized().toRotationMatrix();
  x.w = odom_.w;
  ctrl_.Reset(x, u_hover_);
  u_prev_ = u_hover_;
}

void RuntimeLoop::Fire(FailsafeKind k, uint64_t now, int detail) noexcept {
  const int ki = static_cast<int>(k);
  FailsafeAction act = cfg_.params.failsafe.action[ki];
  if (k == FailsafeKind::kAllocator) {
    // Fall back to the linear allocator, then descend on it, then give up on allocation.
    if (act == FailsafeAction::kFallbackLinear && (use_fallback_ || !have_fallback_))
      act = FailsafeAction::kDescend;
    if (act <= mode_ && mode_ < FailsafeAction::kBlindDescent) act = FailsafeAction::kBlindDescent;
    alloc_fail_count_ = 0;
  }
  if (act <= mode_ && fired_[ki]) return;
  fired_[ki] = true;
  active_kind_ = ki;
  if (sum_.failsafes.size() < sum_.failsafes.capacity())
    sum_.failsafes.push_back(FailsafeEvent{k, RefTime(now), act, detail});
  Escalate(act, now);
}

void RuntimeLoop::FlyStep(uint64_t now) noexcept {
  const FailsafeParams& fs = cfg_.params.failsafe;
  const double t = RefTime(now);
  if (phase_ == LoopPhase::kFly) {
    if (t >= ref_duration_s_ - 1e-9) {
      // The reference has ended: land (or stop) as configured; not a failsafe.
      cfg_.reference.Sample(ref_duration_s_, &ref_);
      if (fs.end_action == FailsafeAction::kMotorsOff) {
        mode_ = FailsafeAction::kMotorsOff;
        return;
      }
      Escalate(FailsafeAction::kDescend, now);
    } else {
      cfg_.reference.Sample(t, &ref_);
    }
  }
  if (phase_ == LoopPhase::kDescend) {
    const double td = (static_cast<double>(now) - static_cast<double>(mode_start_us_)) * 1e-6;
    // Touchdown: commanded well below the vehicle and not sinking for touchdown_s. A vehicle on
    // the ground whose height estimate drifted above land_z_m (PX4's, by 0.1-0.3 m at rest)
    // would otherwise "descend" until descent_max_s, and PX4 disarms it first.
    const bool held = ref_.p.z() < odom_.p.z() - kTouchdownGapM && std::abs(odom_.v.z()) < kTouchdownSinkMps;
    if (!held) touchdown_since_us_ = 0;
    else if (touchdown_since_us_ == 0) touchdown_since_us_ = now;
    const bool touched = held && static_cast<double>(now - touchdown_since_us_) * 1e-6 >= fs.touchdown_s;
    if (odom_.p.z() <= fs.land_z_m || touched || td > fs.descent_max_s) {
      mode_ = FailsafeAction::kMotorsOff;
      return;
    }
    // From the state at entry, without a step: the horizontal velocity decays to zero and
    // the sink rate builds up to descent_rate_mps with time constant tau (C1 at entry).
    constexpr double tau = 0.5;
    const double e = std::exp(-td / tau);
    const double sink = fs.descent_rate_mps * (td - tau * (1 - e));  // integral of rate (1 - e)
    ref_.p = descent_origin_ + descent_v0_ * tau * (1 - e);
    ref_.p.z() = std::max(descent_z0_ - sink, fs.land_z_m - 0.5);
    ref_.v = descent_v0_ * e;
    ref_.v.z() = ref_.p.z() > fs.land_z_m - 0.5 ? -fs.descent_rate_mps * (1 - e) : 0.0;
    ref_.a = -descent_v0_ * e / tau;
    ref_.a.z() = -fs.descent_rate_mps * e / tau;
    ref_.R = descent_R_;
  }
  ControlState x;
  x.p = odom_.p;
  x.v = odom_.v;
  x.R = odom_.q.normalized().toRotationMatrix();
  x.w = odom_.w;
  FlightController& c = use_fallback_ ? fallback_ : ctrl_;
  cs_ = c.Step(x, ref_, &co_);
  computed_ = true;
  const AllocStatus as = co_.alloc.status;
  const bool overrun = co_.alloc.solve_us > fs.alloc_overrun_share * static_cast<double>(period_us_);
  const bool failed = cs_ == ControlStatus::kAllocatorError || cs_ == ControlStatus::kNotConfigured ||
                      as == AllocStatus::kInvalidCommand || as == AllocStatus::kMissingAuxiliary ||
                      as == AllocStatus::kNotConfigured || !co_.alloc.u.allFinite();
  Vec6 u = u_prev_;
  if (!failed && (cs_ == ControlStatus::kOk || cs_ == ControlStatus::kAllocatorLimited)) u = co_.alloc.u;
  alloc_share_sum_ += co_.alloc.solve_us / static_cast<double>(period_us_);
  sum_.alloc_share_max = std::max(sum_.alloc_share_max, co_.alloc.solve_us / static_cast<double>(period_us_));
  ++sum_.flight_cycles;
  ClampCommand(&u);
  u_prev_ = u;
  for (int i = 0; i < 6; ++i) cmd_.u[i] = u[i];
  cmd_.motors_off = false;
  alloc_fail_count_ = (failed || overrun) ? alloc_fail_count_ + 1 : 0;
  if (alloc_fail_count_ >= fs.alloc_max_failures) Fire(FailsafeKind::kAllocator, now);
}

bool RuntimeLoop::Cycle(uint64_t scheduled_us) noexcept {
  if (phase_ == LoopPhase::kDone || phase_ == LoopPhase::kRefused) return false;
  const uint64_t now = clock_->NowUs();
  const FailsafeParams& fs = cfg_.params.failsafe;
  const uint64_t odom_timeout_us = static_cast<uint64_t>(fs.odometry_timeout_s * 1e6);
  const uint64_t link_timeout_us = static_cast<uint64_t>(fs.link_timeout_s * 1e6);
  if (!started_) {
    started_ = true;
    loop_start_us_ = phase_start_us_ = last_link_ok_us_ = now;
    last_odom_new_us_ = now;
  }
  ++sum_.cycles;
  computed_ = false;

  // Inputs: status, odometry (a sample counts as new only with a newer source timestamp).
  LinkStatus st;
  if (link_->PollStatus(&st)) {
    status_ = st;
    have_status_ = true;
  }
  LinkOdometry o;
  bool invalid_sample = false;
  odom_fresh_ = false;
  // New = another source timestamp than the last sample's (a repeat is stale). The source clock
  // may step either way; a step is counted, the sample is kept.
  if (link_->PollOdometry(&o) && (last_odom_rx_ == 0 || o.timestamp_us != last_odom_ts_)) {
    if (last_odom_rx_ != 0) {
      const double dts = static_cast<double>(o.timestamp_us) - static_cast<double>(last_odom_ts_);
      const double drx = static_cast<double>(o.received_us) - static_cast<double>(last_odom_rx_);
      if (std::abs(dts - drx) > 1e5) ++sum_.odometry_time_steps;
    }
    last_odom_ts_ = o.timestamp_us;
    last_odom_rx_ = o.received_us;
    ++sum_.odometry_samples;
    if (OdometryValid(o)) {
      o.p -= origin_;
      odom_ = o;
      have_odom_ = odom_fresh_ = true;
      last_odom_new_us_ = now;
      if (Flying(phase_)) ++flight_odom_samples_;
    } else {
      invalid_sample = true;
    }
  }
  const bool connected = link_->Connected();
  if (connected) last_link_ok_us_ = now;
  const int stops = cfg_.stop_requests ? cfg_.stop_requests->load(std::memory_order_relaxed) : 0;
  const uint64_t since_start = now - loop_start_us_;
  const bool startup_over = static_cast<double>(since_start) > fs.startup_timeout_s * 1e6;

  // Start-up state machine.
  auto enter = [&](LoopPhase p) {
    phase_ = p;
    phase_start_us_ = now;
    last_command_sent_us_ = 0;
  };
  if (!Flying(phase_) && phase_ != LoopPhase::kDisarming && stops > 0) {
    refuse_reason_ = "operator stop before take-off";
    sum_.status = "stopped";
    phase_ = LoopPhase::kDone;
  }
  switch (phase_) {
    case LoopPhase::kWaitLink:
      if (connected) {
        enter(LoopPhase::kWaitOdometry);
        rate_window_us_ = now;
        rate_count_ = 0;
      } else if (startup_over) {
        char seen[200];
        link_->Describe(seen, sizeof seen);
        std::snprintf(reason_buf_, sizeof reason_buf_,
                      "link not up: no flight-stack peer matched within failsafe.startup_timeout_s%s%s",
                      seen[0] ? ": " : "", seen);
        Refuse(reason_buf_);
      }
      break;
    case LoopPhase::kWaitOdometry:
      if (!connected) {
        enter(LoopPhase::kWaitLink);
        break;
      }
      if (odom_fresh_) ++rate_count_;
      if (now - rate_window_us_ >= 1000000) {
        measured_rate_hz_ = rate_count_ * 1e6 / static_cast<double>(now - rate_window_us_);
        if (measured_rate_hz_ >= fs.odometry_rate_min_hz) enter(LoopPhase::kHeartbeat);
        rate_window_us_ = now;
        rate_count_ = 0;
      }
      if (phase_ == LoopPhase::kWaitOdometry && startup_over) {
        std::snprintf(reason_buf_, sizeof reason_buf_,
                      "odometry not at the expected rate: %.1f Hz measured over 1 s, "
                      "failsafe.odometry_rate_min_hz = %.1f Hz",
                      measured_rate_hz_, fs.odometry_rate_min_hz);
        Refuse(reason_buf_);
      }
      break;
    case LoopPhase::kHeartbeat:
    case LoopPhase::kRequestOffboard:
    case LoopPhase::kArming:
      if (!connected || now - last_odom_new_us_ > odom_timeout_us) {
        enter(connected ? LoopPhase::kWaitOdometry : LoopPhase::kWaitLink);
        rate_window_us_ = now;
        rate_count_ = 0;
      } else if (phase_ == LoopPhase::kHeartbeat) {
        if (static_cast<double>(now - phase_start_us_) >= fs.heartbeat_s * 1e6) enter(LoopPhase::kRequestOffboard);
      } else if (phase_ == LoopPhase::kRequestOffboard) {
        if (have_status_ && status_.offboard) enter(LoopPhase::kArming);
        else if (last_command_sent_us_ == 0 || now - last_command_sent_us_ >= kCommandRepeatUs) {
          link_->SendCommand(LinkCommand::kSetOffboard, now);
          last_command_sent_us_ = now;
        }
      } else {
        if (!status_.offboard) {
          enter(LoopPhase::kRequestOffboard);
        } else if (status_.armed) {
          TakeOff(scheduled_us);
        } else if (last_command_sent_us_ == 0 || now - last_command_sent_us_ >= kCommandRepeatUs) {
          link_->SendCommand(LinkCommand::kArm, now);
          last_command_sent_us_ = now;
        }
      }
      if (phase_ != LoopPhase::kFly && phase_ != LoopPhase::kRefused && startup_over) {
        Refuse(phase_ == LoopPhase::kArming ? "the flight stack did not arm within failsafe.startup_timeout_s"
               : phase_ == LoopPhase::kRequestOffboard
                   ? "the flight stack did not switch to offboard within failsafe.startup_timeout_s"
                   : "odometry or link lost during start-up");
      }
      break;
    default:
      break;
  }

  // In flight: detections, then the command of the current mode.
  if (Flying(phase_)) {
    if (stops >= 2 && mode_ < FailsafeAction::kMotorsOff) {
      if (sum_.failsafes.size() < sum_.failsafes.capacity())
        sum_.failsafes.push_back(FailsafeEvent{FailsafeKind::kOperatorStop, RefTime(now), FailsafeAction::kMotorsOff});
      fired_[static_cast<int>(FailsafeKind::kOperatorStop)] = true;
      mode_ = FailsafeAction::kMotorsOff;
    } else if (stops >= 1) {
      Fire(FailsafeKind::kOperatorStop, now);
    }
    // The flight stack's own decisions first: they end the commanding whatever else happens.
    if (have_status_ && mode_ < FailsafeAction::kMotorsOff) {
      if (!status_.armed) Fire(FailsafeKind::kFlightStackDisarmed, now, status_.disarm_reason);
      else if (!status_.offboard) Fire(FailsafeKind::kFlightStackMode, now, status_.nav_state);
    }
    if (now - last_link_ok_us_ > link_timeout_us) Fire(FailsafeKind::kLinkLoss, now);
    if (now - last_odom_new_us_ > odom_timeout_us) Fire(FailsafeKind::kOdometryStale, now);
    if (invalid_sample) Fire(FailsafeKind::kStateInvalid, now);
    if (odom_fresh_) {
      const double tilt = std::acos(std::clamp(odom_.q.normalized().toRotationMatrix()(2, 2), -1.0, 1.0)) / kDeg;
      const bool out = odom_.v.norm() > fs.state_max_speed_mps || odom_.w.norm() / kDeg > fs.state_max_rate_dps ||
                       tilt > fs.state_max_tilt_deg;
      range_count_ = out ? range_count_ + 1 : 0;
      if (range_count_ >= fs.state_detect_cycles) Fire(FailsafeKind::kStateOutOfRange, now);
      const bool outside = (odom_.p.array() < fs.geofence_min_m.array()).any() ||
                           (odom_.p.array() > fs.geofence_max_m.array()).any();
      fence_count_ = outside ? fence_count_ + 1 : 0;
      if (fence_count_ >= fs.state_detect_cycles) Fire(FailsafeKind::kGeofence, now);
    }
    if (mode_ < FailsafeAction::kBlindDescent) FlyStep(now);
    if (mode_ == FailsafeAction::kBlindDescent) {
      if (static_cast<double>(now - mode_start_us_) >= fs.blind_descent_s * 1e6) {
        mode_ = FailsafeAction::kMotorsOff;
      } else {
        Vec6 u = u_blind_;
        ClampCommand(&u);
        u_prev_ = u;
        for (int i = 0; i < 6; ++i) cmd_.u[i] = u[i];
        cmd_.motors_off = false;
      }
    }
    if (mode_ >= FailsafeAction::kMotorsOff) {
      // Disarm, unless the flight stack has taken over (it disarmed, or it flies the vehicle)
      // or the link is lost: no disarm after a link loss either, since it would not reach the
      // flight stack, or reach it once its own offboard-loss failsafe flies the vehicle (seen
      // on PX4: a runtime frozen for 2 s came back to PX4 in Position mode and disarmed it).
      const bool disarm = mode_ != FailsafeAction::kHandOver &&
                          !fired_[static_cast<int>(FailsafeKind::kFlightStackDisarmed)] &&
                          !fired_[static_cast<int>(FailsafeKind::kLinkLoss)];
      phase_ = disarm ? LoopPhase::kDisarming : LoopPhase::kDone;
      disarm_start_us_ = now;
      last_command_sent_us_ = 0;
    }
  } else if (phase_ == LoopPhase::kDisarming) {
    if (have_status_ && !status_.armed && disarm_sent_) {
      sum_.disarm_confirmed = true;
      phase_ = LoopPhase::kDone;
    } else if (now - disarm_start_us_ >= kDisarmWaitUs) {
      phase_ = LoopPhase::kDone;
    }
  }
  const bool log_this = Flying(phase_) || ((phase_ == LoopPhase::kDone || phase_ == LoopPhase::kDisarming) && flew_);
  if (phase_ == LoopPhase::kDone || phase_ == LoopPhase::kRefused || phase_ == LoopPhase::kDisarming) {
    // Safe state: motors off, surfaces centred (within limits), then disarm.
    Vec6 u = Vec6::Zero();
    ClampCommand(&u);
    for (int i = 0; i < 6; ++i) cmd_.u[i] = u[i];
    cmd_.motors_off = true;
  }

  // Outputs: heartbeat from the heartbeat phase on; actuators only while in offboard.
  // Once the flight stack has disarmed or left offboard, nothing more goes out.
  const bool taken_over = mode_ == FailsafeAction::kHandOver ||
                          fired_[static_cast<int>(FailsafeKind::kFlightStackDisarmed)];
  const bool streaming = phase_ >= LoopPhase::kHeartbeat && phase_ != LoopPhase::kRefused && !taken_over;
  if (streaming && phase_ != LoopPhase::kDone) link_->PublishOffboardHeartbeat(now);
  const uint64_t t_pub = clock_->NowUs();
  cmd_.timestamp_us = t_pub;
  cmd_.sample_us = odom_.timestamp_us;  // the odometry this command was computed from (latency)
  if (streaming && have_status_ && status_.offboard) link_->PublishActuators(cmd_);
  if (phase_ == LoopPhase::kDisarming && (last_command_sent_us_ == 0 || t_pub - last_command_sent_us_ >= kCommandRepeatUs)) {
    link_->SendCommand(LinkCommand::kDisarm, t_pub);
    last_command_sent_us_ = t_pub;
    disarm_sent_ = true;
  }

  // Timing.
  const uint64_t end = clock_->NowUs();
  const double cycle_us = static_cast<double>(end) - static_cast<double>(scheduled_us);
  const double jitter_us = static_cast<double>(now) - static_cast<double>(scheduled_us);
  const bool miss = cycle_us > static_cast<double>(period_us_);
  if (miss) ++sum_.deadline_misses;
  cycle_h_.Add(cycle_us);
  jitter_h_.Add(std::abs(jitter_us));
  double latency_us = kNaN;
  // Odometry-to-command latency: of each sample's first command (a reused sample is no new
  // measurement; clock and odometry triggers are compared on the same footing).
  if (computed_ && odom_fresh_) {
    latency_us = static_cast<double>(t_pub) - static_cast<double>(odom_.received_us);
    latency_h_.Add(latency_us);
  }
  if (log_this) LogRow(now, cycle_us, jitter_us, latency_us, miss);
  return phase_ != LoopPhase::kDone && phase_ != LoopPhase::kRefused;
}

void RuntimeLoop::LogRow(uint64_t now, double cycle_us, double jitter_us, double latency_us,
                         bool miss) noexcept {
  if (!log_.is_open()) return;
  double* r = row_.data();
  int i = 0;
  auto put = [&](double v) { r[i++] = v; };
  auto put3 = [&](const Vec3& v) {
    for (int k = 0; k < 3; ++k) put(v[k]);
  };
  auto put6 = [&](const Vec6& v, bool valid) {
    for (int k = 0; k < 6; ++k) put(valid ? v[k] : kNaN);
  };
  put(RefTime(now));
  put3(odom_.p);
  put3(odom_.v);
  put(odom_.q.w()), put(odom_.q.x()), put(odom_.q.y()), put(odom_.q.z());
  put3(odom_.w);
  put3(ref_.p);
  put3(ref_.v);
  const Eigen::Quaterniond qr(ref_.R);
  put(qr.w()), put(qr.x()), put(qr.y()), put(qr.z());
  put6(co_.w_d, computed_);
  put6(co_.sigma_hat, computed_);
  put6(co_.w_c, computed_);
  put6(co_.alloc.achieved, computed_);
  put6(Vec6::Zero(), false);  // wt_*: truth only
  for (int k = 0; k < n_act_; ++k) put(cmd_.motors_off && k < n_motors_ ? 0.0 : cmd_.u[k]);
  for (int k = 0; k < n_act_; ++k) put(kNaN);  // act_*: truth only
  put(computed_ ? static_cast<double>(co_.alloc.status) : kNaN);
  put(computed_ ? static_cast<double>(cs_) : kNaN);
  put(computed_ ? co_.alloc.iterations : kNaN);
  put(computed_ ? co_.alloc.solve_us : kNaN);
  put(kNaN), put(kNaN), put(kNaN), put(kNaN);  // vbat, h_upper, h_lower: not on the link; payload
  put(static_cast<double>(phase_));
  put(active_kind_ >= 0 ? active_kind_ : kNaN);
  put(cycle_us);
  put(jitter_us);
  put(latency_us);
  put((static_cast<double>(now) - static_cast<double>(last_odom_new_us_)) * 1e-3);
  put(miss ? 1.0 : 0.0);
  log_.Push(r);
}

const LoopSummary& RuntimeLoop::Run() {
  std::string report = "SCHED_OTHER (real-time scheduling not requested)";
  if (cfg_.realtime) TryRealtimeScheduling(cfg_.realtime_priority, &report);
  sum_.scheduling = report;
  const bool by_odometry = cfg_.trigger == CycleTrigger::kOdometry && link_->SignalsOdometry();
  sum_.trigger = ToString(by_odometry ? CycleTrigger::kOdometry : CycleTrigger::kClock);
  if (by_odometry) {
    // A cycle when a new sample arrives, no sooner than a quarter period after the last cycle
    // (a burst is picked up at that time; PX4's 100 Hz stream comes unevenly, two samples a few
    // ms apart, and holding the second for half a period cost 5 ms at the p99) and at the latest
    // 1.5 periods after it (the watchdog: the failsafes run without odometry too).
    uint64_t prev = clock_->NowUs();
    bool go = Cycle(prev);
    while (go) {
      const uint64_t watchdog = prev + period_us_ + period_us_ / 2;
      uint64_t t = watchdog;
      if (link_->WaitOdometry(clock_, watchdog)) {
        t = clock_->NowUs();
        const uint64_t earliest = prev + period_us_ / 4;
        if (t < earliest) {
          clock_->SleepUntilUs(earliest);
          t = earliest;
        }
      } else {
        ++sum_.watchdog_cycles;
      }
      // A cycle that overran the watchdog: start from now, not from the missed instant.
      const uint64_t now = clock_->NowUs();
      if (now > t + period_us_) t = now;
      prev = t;
      go = Cycle(t);
    }
    return Finish();
  }
  // Cycles on the period grid of the loop clock (the simulator's control instants, too).
  uint64_t next = (clock_->NowUs() + period_us_ - 1) / period_us_ * period_us_;
  clock_->SleepUntilUs(next);
  while (Cycle(next)) {
    next += period_us_;
    const uint64_t now = clock_->NowUs();
    // A cycle that overran a whole period: resume on the period grid instead of catching up.
    if (now > next + period_us_) next += (now - next) / period_us_ * period_us_;
    clock_->SleepUntilUs(next);
  }
  return Finish();
}

const LoopSummary& RuntimeLoop::Finish() {
  if (finished_ || !link_) return sum_;
  finished_ = true;
  std::string err;
  if (log_.is_open() && !log_.Close(&err) && sum_.reason.empty()) sum_.reason = err;
  sum_.log_rows = log_.rows_written();
  sum_.log_rows_dropped = log_.rows_dropped();
  sum_.cycle_p50_us = cycle_h_.Percentile(0.5);
  sum_.cycle_p99_us = cycle_h_.Percentile(0.99);
  sum_.cycle_max_us = cycle_h_.max();
  sum_.jitter_p50_us = jitter_h_.Percentile(0.5);
  sum_.jitter_p99_us = jitter_h_.Percentile(0.99);
  sum_.jitter_max_us = jitter_h_.max();
  sum_.latency_p50_us = latency_h_.Percentile(0.5);
  sum_.latency_p99_us = latency_h_.Percentile(0.99);
  sum_.latency_max_us = latency_h_.max();
  sum_.alloc_share = sum_.flight_cycles ? alloc_share_sum_ / static_cast<double>(sum_.flight_cycles) : 0.0;
  sum_.flight_s = flew_ && started_ ? std::max(0.0, RefTime(clock_->NowUs())) : 0.0;
  if (refuse_reason_) sum_.reason = refuse_reason_;
  if (sum_.trigger.empty()) sum_.trigger = ToString(CycleTrigger::kClock);  // Cycle() driven by the caller
  char seen[200];
  link_->Describe(seen, sizeof seen);
  sum_.link = seen;
  sum_.have_delivery = link_->OdometryDelivery(&sum_.odometry_delivered, &sum_.odometry_lost);
  sum_.odometry_rate_hz = sum_.flight_s > 0 ? static_cast<double>(flight_odom_samples_) / sum_.flight_s : 0.0;
  if (sum_.status == "not-run" || sum_.status.empty()) {
    bool stop_only = !sum_.failsafes.empty();
    for (const FailsafeEvent& e : sum_.failsafes) stop_only &= e.kind == FailsafeKind::kOperatorStop;
    if (stop_only) sum_.status = "stopped", sum_.reason = "operator stop (SIGINT/SIGTERM)";
    else if (!sum_.failsafes.empty()) {
      sum_.status = "failsafe";
      const FailsafeEvent& e = sum_.failsafes.front();
      sum_.reason = std::string(ToString(e.kind)) + " -> " + ToString(e.action);
      if (e.kind == FailsafeKind::kFlightStackDisarmed)
        sum_.reason += std::string(" (the flight stack disarmed: ") + Px4DisarmReason(e.detail) + ")";
      else if (e.kind == FailsafeKind::kFlightStackMode)
        sum_.reason += std::string(" (the flight stack left offboard for ") + Px4NavState(e.detail) +
                       ", nav_state " + std::to_string(e.detail) + ")";
    } else if (phase_ == LoopPhase::kDone) {
      sum_.status = "success";
    } else {
      sum_.status = "error";
      sum_.reason = std::string("the loop ended in phase ") + ToString(phase_);
    }
  }
  return sum_;
}

std::string LoopSummaryJson(const LoopSummary& s) {
  nlohmann::ordered_json j;
  j["status"] = s.status;
  if (!s.reason.empty()) j["reason"] = s.reason;
  j["cycles"] = s.cycles;
  j["deadline_misses"] = s.deadline_misses;
  j["cycle_us"] = {{"p50", s.cycle_p50_us}, {"p99", s.cycle_p99_us}, {"max", s.cycle_max_us}};
  j["alloc_share"] = s.alloc_share;
  nlohmann::ordered_json f = nlohmann::ordered_json::array();
  for (const FailsafeEvent& e : s.failsafes) {
    nlohmann::ordered_json fe = {{"kind", ToString(e.kind)}, {"t_detect_s", e.t_detect_s}, {"action", ToString(e.action)}};
    if (e.kind == FailsafeKind::kFlightStackDisarmed) fe["disarm_reason"] = e.detail, fe["detail"] = Px4DisarmReason(e.detail);
    if (e.kind == FailsafeKind::kFlightStackMode) fe["nav_state"] = e.detail, fe["detail"] = Px4NavState(e.detail);
    f.push_back(fe);
  }
  j["failsafes"] = f;
  j["alloc_share_max"] = s.alloc_share_max;
  j["jitter_us"] = {{"p50", s.jitter_p50_us}, {"p99", s.jitter_p99_us}, {"max", s.jitter_max_us}};
  j["latency_us"] = {{"p50", s.latency_p50_us}, {"p99", s.latency_p99_us}, {"max", s.latency_max_us}};
  j["flight_cycles"] = s.flight_cycles;
  j["flight_s"] = s.flight_s;
  j["scheduling"] = s.scheduling;
  j["log_rows"] = s.log_rows;
  j["log_rows_dropped"] = s.log_rows_dropped;
  j["disarm_confirmed"] = s.disarm_confirmed;
  j["cycle_trigger"] = s.trigger;
  j["watchdog_cycles"] = s.watchdog_cycles;
  j["odometry_samples"] = s.odometry_samples;
  j["odometry_rate_hz"] = s.odometry_rate_hz;
  j["odometry_time_steps"] = s.odometry_time_steps;
  if (s.have_delivery) {
    j["odometry_delivered"] = s.odometry_delivered;
    j["odometry_lost"] = s.odometry_lost;
  }
  if (s.have_origin)
    j["origin"] = {{"m", {s.origin.x(), s.origin.y(), s.origin.z()}},
                   {"armed", s.origin_airborne ? "in the air (reference start)" : "on the ground"}};
  if (!s.link.empty()) j["link"] = s.link;
  return j.dump(2) + "\n";
}

}  // namespace flt
