#pragma once
// A test-only runtime for the SITL tests: the 100 Hz loop reduced to what the PX4 handshake
// and the controller need (no failsafes, no log), over the real Px4DdsLink. It proves the link
// and `float-sim sitl` independently of float-runtime; the end-to-end tests fly the real binary.
#include <chrono>
#include <string>
#include <thread>

#include "runtime/control/flight_controller.h"
#include "runtime/io/px4/px4_dds.h"
#include "sim/flight/flight_sim.h"
#include "sim/flight/stand_in_allocator.h"

namespace flt::test {

struct ClientResult {
  bool ok = false;
  std::string error;
  int cycles = 0, odometry = 0;
  double duration_s = 0;
};

inline ClientResult FlySitlClient(const sim::Scenario& sc, const ControllerKind& kind,
                                  const VehicleParams& params, const ModelFile& model, int domain,
                                  double duration_s) {
  ClientResult res;
  px4::Px4LinkOptions lo;
  lo.domain_id = domain;
  lo.participant_name = "sitl-test-client";
  std::unique_ptr<VehicleLink> link = px4::OpenPx4DdsLink(lo, &res.error);
  if (!link) return res;
  WrenchModel wm;
  if (!wm.Configure(model, &res.error)) return res;
  AllocatorConfig acfg;
  acfg.limits = DefaultLimits(model);
  std::unique_ptr<Allocator> alloc = sim::DefaultAllocatorFactory("fast")(kind.nonlinear, model, acfg, &res.error);
  FlightController ctrl;
  if (!alloc || !ctrl.Configure(kind, params, std::move(alloc), &res.error)) return res;
  const Vec6 u0 = sim::HoverCommand(wm, params.mass_kg * params.gravity);
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::microseconds(static_cast<int>(1e6 / params.control_rate_hz));
  const auto begin = Clock::now();
  auto next = begin;
  LinkOdometry odo;
  LinkStatus st;
  bool have_odo = false, started = false;
  int heartbeats = 0;
  uint64_t t0_us = 0;
  while (true) {
    next += period;
    std::this_thread::sleep_until(next);
    const uint64_t now = px4::MonotonicUs();
    if (Clock::now() - begin > std::chrono::seconds(20) && !started) {
      res.error = "the simulator did not accept offboard + arm within 20 s";
      return res;
    }
    if (link->PollOdometry(&odo)) {
      have_odo = true;
      ++res.odometry;
    }
    link->PollStatus(&st);
    if (!link->Connected()) {
      if (started) break;  // the simulator ended the flight
      continue;
    }
    link->PublishOffboardHeartbeat(now);
    ++heartbeats;
    if (heartbeats < static_cast<int>(params.control_rate_hz)) continue;  // 1 s of heartbeats
    if (!st.offboard) {
      if (heartbeats % 10 == 0) link->SendCommand(LinkCommand::kSetOffboard, now);
      continue;
    }
    if (!st.armed) {
      if (heartbeats % 10 == 0) link->SendCommand(LinkCommand::kArm, now);
      continue;
    }
    if (!have_odo) continue;
    ControlState x;
    x.p = odo.p;
    x.v = odo.v;
    x.R = odo.q.toRotationMatrix();
    x.w = odo.w;
    if (!started) {
      ctrl.Reset(x, u0);
      t0_us = now;
      started = true;
    }
    const double t = (now - t0_us) * 1e-6;
    if (t > duration_s) break;
    ControlReference ref;
    sc.reference(t, &ref);
    ControlOutput co;
    const ControlStatus cs = ctrl.Step(x, ref, &co);
    LinkActuators a;
    a.timestamp_us = now;
    a.sample_us = odo.timestamp_us;
    a.motors_off = false;
    const Vec6 u = (cs == ControlStatus::kOk || cs == ControlStatus::kAllocatorLimited) ? co.alloc.u : u0;
    for (int i = 0; i < 6; ++i) a.u[i] = u[i];
    link->PublishActuators(a);
    ++res.cycles;
    res.duration_s = t;
  }
  res.ok = true;
  return res;
}

}  // namespace flt::test
