#include "cli/float-sim/sitl_engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>

#include "runtime/io/px4/px4_dds.h"
#include "runtime/io/px4/px4_frames.h"
#include "runtime/model/wrench_model.h"
#include "sim/flight/flight_sim.h"
#include "sim/flight/stand_in_allocator.h"
#include "sim/flight/truth_plant.h"

namespace flt::sim {

bool ParseSitlFault(const std::string& text, SitlFault* out, std::string* error) {
  const size_t at = text.find('@');
  const std::string kind = text.substr(0, at);
  static const char* kKinds[] = {"odometry-loss", "odometry-stale", "odometry-nan", "link-loss",
                                 "px4-hold", "px4-disarm", "clock-step-forward", "clock-step-back"};
  bool known = false;
  for (const char* k : kKinds) known = known || kind == k;
  if (!known || at == std::string::npos) {
    *error = "fault '" + text + "': expected KIND@T with KIND one of odometry-loss, odometry-stale, odometry-nan, "
             "link-loss, px4-hold, px4-disarm, clock-step-forward, clock-step-back and T in seconds (e.g. odometry-loss@5)";
    return false;
  }
  char* end = nullptr;
  const std::string t = text.substr(at + 1);
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || *end != '\0' || !std::isfinite(v) || v < 0) {
    *error = "fault '" + text + "': the time after '@' must be a number of seconds >= 0";
    return false;
  }
  out->kind = kind;
  out->t_s = v;
  return true;
}

namespace {

constexpr double kDeg = M_PI / 180.0;
using Clock = std::chrono::steady_clock;

double TiltDeg(const Quat& q) {
  return std::acos(std::clamp(q.toRotationMatrix()(2, 2), -1.0, 1.0)) / kDeg;
}

// The offboard signal as Commander judges it: > 2 Hz and fresh.
class OffboardSignal {
 public:
  void Heartbeat(uint64_t n_new, uint64_t now_us) {
    for (uint64_t i = 0; i < n_new; ++i) times_.push_back(now_us);
    while (times_.size() > 64) times_.pop_front();
  }
  bool Valid(uint64_t now_us, double loss_s) const {
    if (times_.empty()) return false;
    if (now_us - times_.back() > static_cast<uint64_t>(loss_s * 1e6)) return false;
    int in_last_s = 0;
    for (uint64_t t : times_) in_last_s += now_us - t <= 1000000 ? 1 : 0;
    return in_last_s >= 3;
  }

 private:
  std::deque<uint64_t> times_;
};

}  // namespace

bool RunSitl(const Scenario& sc, const VehicleParams& params, const ModelFile& model,
             const SitlOptions& opt, SitlResult* out, std::string* error) {
  SitlResult res;
  res.scenario = sc.name;
  res.controller = opt.controller;
  res.faults = opt.faults;
  std::unique_ptr<px4::Px4FlightStackPeer> peer =
      px4::OpenPx4FlightStackPeer(opt.domain, opt.version, error);
  if (!peer) return false;

  // The plant, as float-sim run builds it.
  FlightStart start;
  if (!MakeFlightStart(sc, params, model, opt.plant, {}, &start, error)) return false;
  TruthPlant& plant = *start.plant;
  const BodyState s0 = start.s0;
  const Vec6 u0 = start.u0;
  ControlReference ref;
  const double dt = 1.0 / opt.physics_hz;
  const int sub = static_cast<int>(std::lround(opt.physics_hz / params.control_rate_hz));
  if (sub < 1 || std::abs(sub * params.control_rate_hz - opt.physics_hz) > 1e-6) {
    *error = "physics rate must be a whole multiple of the control rate";
    return false;
  }
  Estimator est(opt.estimator, dt, opt.seed);
  est.Reset(s0);
  const Vec3 local_origin = s0.p + opt.local_origin_m;  // in the truth world
  const double duration = opt.duration_s >= 0 ? std::min(opt.duration_s, sc.duration_s) : sc.duration_s;

  // PX4 state.
  px4::VehicleStatus status;
  status.nav_state = px4::kNavStatePosctl;
  status.nav_state_user_intention = px4::kNavStatePosctl;
  status.arming_state = px4::kArmingStateDisarmed;
  status.valid_nav_states_mask = (1u << px4::kNavStatePosctl) | (1u << px4::kNavStateOffboard);
  status.can_set_nav_states_mask = status.valid_nav_states_mask;
  status.system_type = 13;  // MAV_TYPE_HEXAROTOR stands for "multirotor"; PX4 fills its own
  OffboardSignal signal;
  bool flying = false, link_cut = false, motors_off = false;
  Vec6 u_cmd = u0;
  px4::ActuatorMotors motors;
  px4::ActuatorServos servos;
  bool have_servos = false;

  const auto wall0 = Clock::now();
  const uint64_t t0_us = px4::MonotonicUs();
  uint64_t start_us = 0;  // monotonic us of the scenario's t = 0
  auto now_us = [] { return px4::MonotonicUs(); };
  auto scenario_t = [&](uint64_t t_us) {
    return (static_cast<double>(t_us) - static_cast<double>(start_us)) * 1e-6;
  };
  std::vector<uint64_t> event_us;  // converted to scenario time once t = 0 is known
  auto event = [&](const std::string& kind, uint64_t t_us, const std::string& detail = "") {
    res.events.push_back({kind, 0.0, detail});
    event_us.push_back(t_us);
  };
  uint64_t heartbeats_seen = 0;
  auto fault_active = [&](const char* kind, double t) {
    for (const SitlFault& f : opt.faults)
      if (f.kind == kind && t >= f.t_s) return true;
    return false;
  };

  FlightTrace tr;
  long step = 0;  // physics steps since t = 0
  uint64_t next_odom_us = now_us(), next_status_us = now_us();
  const uint64_t odom_period = static_cast<uint64_t>(1e6 / opt.odometry_hz);
  const uint64_t status_period = static_cast<uint64_t>(1e6 / opt.status_hz);
  px4::VehicleOdometry stale_msg;
  bool have_stale = false;
  struct Sent {
    uint64_t sample_us, sent_us;
  };
  std::deque<Sent> sent;  // recent odometry: for the latency of the commands computed from it
  bool status_dirty = true;
  bool ended = false;
  // Landed after the scenario's end: the vehicle rests, PX4 plays on (odometry, status) until the
  // runtime's disarm arrives, as the real one does, at most kRestS.
  bool resting = false;
  uint64_t resting_since_us = 0;
  constexpr double kRestS = 3.0;
  // Past the scenario's end the metrics are complete, but PX4 and the vehicle do not vanish: the
  // runtime lands and disarms on odometry, so both keep playing until then (at most landing_s).
  bool past_end = false;
  double link_cut_at = -1;
  std::string end_reason;
  uint64_t last_loop_us = now_us();

  auto disarm = [&](uint64_t t_us, uint8_t reason) {
    status.arming_state = px4::kArmingStateDisarmed;
    status.latest_disarming_reason = reason;
    status.armed_time = status.takeoff_time = 0;
    status_dirty = true;
    (void)t_us;
  };
  uint64_t takeover_us = 0;
  bool px4_took_over = false;  // PX4 left offboard or disarmed by itself: commands no longer count
  const uint64_t preflight_us = static_cast<uint64_t>(opt.preflight_disarm_s * 1e6);
  while (!ended) {
    const uint64_t now = now_us();
    if (opt.stop && *opt.stop) {
      res.failure = "interrupted (signal)";
      break;
    }
    if (now - last_loop_us > 20000) ++res.overruns;  // the loop fell 20 ms behind
    last_loop_us = now;
    const double t_now = flying ? scenario_t(now) : 0.0;
    if (flying && !link_cut && fault_active("link-loss", t_now)) {
      link_cut = true;
      link_cut_at = t_now;
    }

    // ---- inputs ----
    if (!link_cut) {
      px4::OffboardControlMode ocm;
      uint64_t count = 0;
      if (peer->PollOffboard(&ocm, &count)) {
        if (ocm.direct_actuator) signal.Heartbeat(count - heartbeats_seen, now);
        heartbeats_seen = count;
      }
      px4::VehicleCommand cmd;
      while (peer->PollCommand(&cmd)) {
        const bool for_us = (cmd.target_system == 1 || cmd.target_system == 0) &&
                            (cmd.target_component == 1 || cmd.target_component == 0);
        if (!for_us) {
          ++res.ignored_commands;
          event("command-ignored", now, "target " + std::to_string(cmd.target_system) + "/" + std::to_string(cmd.target_component));
          continue;
        }
        const bool sig = signal.Valid(now, opt.offboard_loss_s);
        if (cmd.command == px4::kCmdDoSetMode && cmd.param1 == 1.0f && cmd.param2 == 6.0f) {
          if (sig && status.nav_state != px4::kNavStateOffboard) {
            status.nav_state = status.nav_state_user_intention = px4::kNavStateOffboard;
            status.nav_state_timestamp = now;
            status_dirty = true;
            event("offboard", now);
          } else if (!sig) {
            ++res.ignored_commands;
            event("command-rejected", now, "offboard without a valid offboard_control_mode stream (> 2 Hz)");
          }
        } else if (cmd.command == px4::kCmdComponentArmDisarm) {
          if (cmd.param1 == 1.0f && status.arming_state != px4::kArmingStateArmed) {
            if (sig) {
              status.arming_state = px4::kArmingStateArmed;
              status.armed_time = now;
              // Held in the air at the reference's start: airborne as PX4 judges it.
              status.takeoff_time = now;
              status_dirty = true;
              event("armed", now);
            } else {
              ++res.ignored_commands;
              event("command-rejected", now, "arm without a valid offboard signal");
            }
          } else if (cmd.param1 == 0.0f && status.arming_state == px4::kArmingStateArmed) {
            disarm(now, px4::kDisarmReasonCommandExternal);
            event("disarmed", now);
            if (flying) {
              if (!past_end) end_reason = "disarmed";
              ended = true;
            }
          }
        } else {
          ++res.ignored_commands;
        }
      }
      uint64_t rx = 0;
      if (peer->PollServos(&servos)) have_servos = true;
      if (peer->PollMotors(&motors, &rx)) {
        if (px4_took_over) {
          ++res.actuator_msgs_after_takeover;
          res.last_actuator_after_takeover_ms = (static_cast<double>(rx) - static_cast<double>(takeover_us)) * 1e-3;
        }
        const bool active = status.arming_state == px4::kArmingStateArmed &&
                            status.nav_state == px4::kNavStateOffboard;
        if (active) {
          ++res.actuator_msgs;
          for (const Sent& s : sent)
            if (s.sample_us == motors.timestamp_sample) {
              res.latency_ms.push_back((rx - s.sent_us) * 1e-3);
              break;
            }
          std::array<double, 6> u{};
          bool off = false;
          px4::ActuatorServos sv = servos;
          if (!have_servos) sv.control.fill(std::numeric_limits<float>::quiet_NaN());
          px4::ActuatorsFromPx4(motors, sv, opt.outputs, &u, &off);
          for (int i = 0; i < 6; ++i) u_cmd[i] = u[i];
          if (flying && off && !motors_off) event("motors-off", now);
          if (!flying) u = {u0[0], u0[1], u0[2], u0[3], u0[4], u0[5]};
          motors_off = off;
          if (!flying && !off) {  // armed with stopped motors: the vehicle still sits held
            flying = true;
            start_us = now;
            event("start", now, "first running-motor command, armed in offboard: scenario t = 0");
          }
        }
      }
      if (flying && status.nav_state == px4::kNavStateOffboard && !signal.Valid(now, opt.offboard_loss_s)) {
        event("offboard-lost", now, "offboard_control_mode stream stopped (COM_OF_LOSS_T)");
        if (!past_end) end_reason = "offboard signal lost";
        ended = true;
      }
    }
    // PX4's own decisions. Auto preflight disarm (COM_DISARM_PRFLT): armed, but no take-off
    // (here: no running-motor command) within the timeout.
    if (!flying && status.arming_state == px4::kArmingStateArmed && preflight_us > 0 &&
        now - status.armed_time > preflight_us) {
      disarm(now, px4::kDisarmReasonAutoDisarmPreflight);
      event("px4-auto-disarm", now, "Disarmed by auto preflight disarming (COM_DISARM_PRFLT)");
    }
    if (flying && !px4_took_over && fault_active("px4-hold", t_now)) {
      px4_took_over = true;
      status.nav_state = status.nav_state_user_intention = px4::kNavStateAutoLoiter;
      status.nav_state_timestamp = now;
      status_dirty = true;
      event("px4-hold", now, "PX4 switched to Hold (left offboard): it flies the vehicle now");
      if (!past_end) end_reason = "PX4 left offboard (Hold)";
      takeover_us = now;
    }
    if (flying && !px4_took_over && fault_active("px4-disarm", t_now)) {
      px4_took_over = true;
      disarm(now, 8);  // kill switch
      event("px4-disarm", now, "PX4 disarmed by itself (kill switch)");
      if (!past_end) end_reason = "PX4 disarmed";
      takeover_us = now;
    }
    // PX4 flies the vehicle itself after taking over; the simulator has no PX4 controller, so the
    // flight ends once the runtime has had takeover_watch_s to show it stopped commanding.
    if (px4_took_over && now - takeover_us > static_cast<uint64_t>(opt.takeover_watch_s * 1e6)) ended = true;
    if (!flying && now - t0_us > static_cast<uint64_t>(opt.wait_s * 1e6)) {
      *error = "no runtime armed the vehicle and commanded its actuators in offboard on DDS domain " +
               std::to_string(opt.domain) + " within " + std::to_string(static_cast<int>(opt.wait_s)) +
               " s (runtime matched: " + (peer->RuntimeMatched() ? "yes" : "no") + ", offboard signal: " +
               (signal.Valid(now, opt.offboard_loss_s) ? "valid" : "none") + ", mode: " +
               (status.nav_state == px4::kNavStateOffboard ? "offboard" : "position") + ", armed: " +
               (status.arming_state == px4::kArmingStateArmed ? "yes" : "no") + ")";
      return false;
    }

    // ---- the plant, up to the wall clock ----
    if (resting && now - resting_since_us > static_cast<uint64_t>(kRestS * 1e6)) {
      event("landing-timeout", now, "the runtime did not disarm within 3 s of the touchdown");
      ended = true;
    }
    if (flying && !ended && !resting) {
      const double target = scenario_t(now);
      while (!ended && (step + 1) * dt <= target + 1e-9) {
        const double t_step = static_cast<double>(step) * dt;
        if (past_end && t_step >= duration + opt.landing_s) {
          event("landing-timeout", now, "the runtime did not disarm within --landing-s of the scenario's end");
          ended = true;
          break;
        }
        if (past_end && plant.state().p.z() < 0.02) {
          event("touchdown", now, "z < 2 cm, vz " + std::to_string(plant.state().v.z()) + " m/s");
          resting = true;
          resting_since_us = now;
          break;
        }
        if (!past_end && step % sub == 0) {
          const double t = t_step;
          sc.reference(t, &ref);
          const BodyState& s = plant.state();
          const Mat3 R = s.q.toRotationMatrix();
          tr.t.push_back(t);
          tr.p.push_back(s.p);
          tr.p_ref.push_back(ref.p);
          tr.R.push_back(R);
          tr.R_ref.push_back(ref.R);
          tr.h_lower.push_back(plant.height_lower());
          double aux_vals[8] = {0};
          int j = 0, tether = -1, drawer = -1;
          for (const auto& a : plant.attachments()) {
            const char* names[4];
            double vals[4];
            const int n = a->Channels(names, vals);
            for (int m = 0; m < n && j < 8; ++m) {
              if (std::string(names[m]) == "tether_N") tether = j;
              if (std::string(names[m]) == "drawer_m") drawer = j;
              aux_vals[j++] = vals[m];
            }
          }
          tr.aux_tether.push_back(tether >= 0 ? aux_vals[tether] : 0.0);
          tr.aux_drawer.push_back(drawer >= 0 ? aux_vals[drawer] : 0.0);
          const double tilt = TiltDeg(s.q);
          res.max_tilt_deg = std::max(res.max_tilt_deg, tilt);
          const double err = (s.p - ref.p).norm();
          if (res.failed_at_s < 0 && (!s.p.allFinite() || (t >= sc.fail_after_s && (err > sc.fail_pos_m || tilt > sc.fail_tilt_deg)))) {
            res.failed_at_s = t;
            char buf[160];
            std::snprintf(buf, sizeof buf, "at t = %.2f s: position error %.0f mm, tilt %.1f deg (%s)", t,
                          err * 1000, tilt, sc.failure_criterion.c_str());
            res.failure = buf;
            if (opt.faults.empty() || !s.p.allFinite() || tilt > sc.fail_tilt_deg) {
              end_reason = "failure criterion";
              ended = true;
              break;
            }
          }
          if (s.p.z() < 0.02) {
            event("touchdown", now, "z < 2 cm, vz " + std::to_string(s.v.z()) + " m/s");
            end_reason = "touchdown";
            ended = true;
            break;
          }
          if (t >= duration - 1e-9) {
            end_reason = "scenario end";
            event("scenario-end", now, "metrics complete; playing on until the runtime disarms");
            past_end = true;
          }
          if (link_cut && t >= link_cut_at + opt.offboard_loss_s) {
            event("px4-failsafe", now, "offboard lost for COM_OF_LOSS_T after link-loss: PX4 takes over");
            end_reason = "link loss";
            ended = true;
            break;
          }
        }
        plant.Step(u_cmd, static_cast<double>(step) * dt, dt);
        est.Push(plant.state());
        ++step;
      }
    } else if (!flying) {
      est.Push(plant.state());  // held: the estimator sees the vehicle standing still
    }

    // ---- outputs ----
    if (!link_cut && !ended && now >= next_odom_us) {
      next_odom_us += odom_period;
      if (next_odom_us < now) next_odom_us = now + odom_period;
      const double t = flying ? scenario_t(now) : 0.0;
      const bool lost = flying && fault_active("odometry-loss", t);
      if (!lost) {
        px4::VehicleOdometry m;
        if (flying && fault_active("odometry-stale", t) && have_stale) {
          m = stale_msg;
        } else {
          const ControlState x = est.Measure();
          LinkOdometry o;
          o.timestamp_us = now - static_cast<uint64_t>(opt.estimator.latency_s * 1e6);
          // PX4's time sync steps the source clock (forward: a resync; back: an NTP correction).
          if (flying && fault_active("clock-step-forward", t)) o.timestamp_us += static_cast<uint64_t>(opt.clock_step_s * 1e6);
          if (flying && fault_active("clock-step-back", t)) o.timestamp_us -= static_cast<uint64_t>(opt.clock_step_s * 1e6);
          o.p = x.p - local_origin;  // PX4's local frame: its origin is wherever its estimator put it
          o.v = x.v;
          o.q = Quat(x.R);
          o.w = x.w;
          px4::OdometryFromOurs(o, now, &m);
          if (flying && fault_active("odometry-nan", t)) {
            m.position.fill(std::numeric_limits<float>::quiet_NaN());
            m.velocity.fill(std::numeric_limits<float>::quiet_NaN());
            m.q.fill(std::numeric_limits<float>::quiet_NaN());
          }
          stale_msg = m;
          have_stale = true;
        }
        if (peer->PublishOdometry(m)) {
          ++res.odometry_sent;
          sent.push_back({m.timestamp_sample, now});
          while (sent.size() > 64) sent.pop_front();
        }
      }
    }
    if (!link_cut && (status_dirty || now >= next_status_us)) {
      status.timestamp = now;
      peer->PublishStatus(status);
      status_dirty = false;
      next_status_us = now + status_period;
    }
    if (ended) break;
    std::this_thread::sleep_until(Clock::now() + std::chrono::microseconds(500));
  }
  // PX4 does not vanish when a flight ends: the last status (disarmed, say) is published again
  // for a while, so that a runtime whose reader missed the one write sees it (a process that
  // left right after one write was not seen by a late runtime, which then repeated its disarm).
  if (!link_cut) {
    for (int i = 0; i < 10; ++i) {
      status.timestamp = now_us();
      peer->PublishStatus(status);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

  res.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  res.wait_s = start_us == 0 ? res.wall_s : (start_us - t0_us) * 1e-6;
  res.control_steps = static_cast<int>(tr.t.size());
  res.sim_s = tr.t.empty() ? 0 : tr.t.back();
  ComputeFlightMetrics(sc, tr, &res.metrics);
  res.metrics["max_tilt_deg"] = res.max_tilt_deg;
  const bool reached_end = end_reason == "scenario end";
  res.success = reached_end && res.failed_at_s < 0;
  if (res.success && res.metrics.count("task_ok") && res.metrics["task_ok"] < 0.5) {
    res.success = false;
    res.failure = "task not completed (" + sc.failure_criterion + ")";
  }
  if (!res.success && res.failure.empty())
    res.failure = "flight ended before the scenario's end: " + (end_reason.empty() ? std::string("interrupted") : end_reason);
  const uint64_t ref_us = start_us != 0 ? start_us : t0_us;
  for (size_t i = 0; i < event_us.size(); ++i)
    res.events[i].t_s = (static_cast<double>(event_us[i]) - static_cast<double>(ref_us)) * 1e-6;
  res.events.push_back({"end", res.sim_s, end_reason});
  *out = std::move(res);
  return true;
}

std::string SitlResultJson(const SitlResult& r, const Scenario& s, const SitlOptions& opt) {
  nlohmann::ordered_json j;
  j["scenario"] = r.scenario;
  j["controller"] = r.controller;
  j["status"] = r.success ? "success" : "failure";
  for (const auto& [k, v] : r.metrics) j[k] = v;
  j["max_tilt_deg"] = r.max_tilt_deg;
  nlohmann::ordered_json faults = nlohmann::ordered_json::array();
  for (const SitlFault& f : r.faults) faults.push_back({{"kind", f.kind}, {"t_s", f.t_s}});
  j["faults"] = faults;
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  for (const SitlEvent& e : r.events) {
    nlohmann::ordered_json ev = {{"kind", e.kind}, {"t_s", e.t_s}};
    if (!e.detail.empty()) ev["detail"] = e.detail;
    events.push_back(ev);
  }
  j["events"] = events;
  j["failure_criterion"] = s.failure_criterion;
  if (!r.success) {
    j["failure"] = r.failure;
    if (r.failed_at_s >= 0) j["failed_at_s"] = r.failed_at_s;
  }
  j["px4_version"] = px4::ToString(opt.version);
  j["domain"] = opt.domain;
  j["odometry_hz"] = opt.odometry_hz;
  j["estimator_latency_ms"] = opt.estimator.latency_s * 1e3;
  j["sim_s"] = r.sim_s;
  j["wall_s"] = r.wall_s;
  j["wait_s"] = r.wait_s;
  j["control_steps"] = r.control_steps;
  j["odometry_sent"] = r.odometry_sent;
  j["actuator_msgs"] = r.actuator_msgs;
  j["ignored_commands"] = r.ignored_commands;
  j["actuator_msgs_after_takeover"] = r.actuator_msgs_after_takeover;
  if (r.actuator_msgs_after_takeover > 0) j["last_actuator_after_takeover_ms"] = r.last_actuator_after_takeover_ms;
  j["status_hz"] = opt.status_hz;
  j["local_origin_m"] = {opt.local_origin_m.x(), opt.local_origin_m.y(), opt.local_origin_m.z()};
  j["overruns"] = r.overruns;
  std::vector<double> l = r.latency_ms;
  nlohmann::ordered_json lat;
  lat["n"] = l.size();
  if (!l.empty()) {
    std::sort(l.begin(), l.end());
    auto q = [&](double p) { return l[std::min(l.size() - 1, static_cast<size_t>(p * (l.size() - 1) + 0.5))]; };
    lat["p50"] = q(0.5);
    lat["p99"] = q(0.99);
    lat["max"] = l.back();
  }
  j["odometry_to_actuator_ms"] = lat;
  return j.dump(2) + "\n";
}

}  // namespace flt::sim
