#pragma once
// The flight-log columns, in one place for the simulator (sim/flight: float-sim run --log) and
// the vehicle (runtime/loop: float-runtime --log), so that `float-sim report` and
// `float-ident diagnose-flight` read both. Order is the file's column order.
//
// Base columns (both writers): t (s); x y z (m); vx vy vz (m/s); qw qx qy qz (body -> world);
// wx wy wz (rad/s, body); x_ref ... vz_ref, qw_ref ... qz_ref; wd_*, sigma_*, wc_*, wa_*
// (N, N*m over Fx Fy Fz Tx Ty Tz); wt_* (the TRUE aero wrench: simulator only); u_eta1 ...
// u_delta2 (commands: fraction, deg); act_* (true actuator positions: simulator only);
// alloc_status, ctrl_status (enum codes), alloc_iters, solve_us (us); vbat (V), h_upper,
// h_lower (m), payload_kg (simulator only). The simulator appends its attachments' channels.
// The vehicle writes the truth-only columns empty (an empty cell = "not measured") and
// appends the timing columns below.
#include <string>
#include <vector>

namespace flt {

// Whether a base column is known only to the simulator's truth (wt_*, act_*, payload_kg).
bool FlightLogTruthOnly(const std::string& name);
// The base columns. solve_us is left out when `timing` is false (the simulator's
// deterministic log).
std::vector<std::string> FlightLogBaseColumns(bool timing = true);
// The same for another airframe (docs/airframes.md): its commands u_<actuator> and act_<actuator>
// in place of the FLOAT's six (an empty list: the FLOAT's).
std::vector<std::string> FlightLogBaseColumns(bool timing, const std::vector<std::string>& actuators);
// Columns only the vehicle's loop writes, after the base columns:
//   phase (loop state code, runtime/loop/runtime_loop.h LoopPhase), failsafe (the FailsafeKind
//   code of the active failsafe, empty when none), cycle_us (scheduled wake-up -> commands
//   published), jitter_us (actual - scheduled wake-up), latency_us (odometry received ->
//   commands published), odom_age_ms (since the newest odometry sample), deadline_miss (0/1).
std::vector<std::string> FlightLogRuntimeColumns();

}  // namespace flt
