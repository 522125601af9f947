#pragma once
// The static force bench of the paper (Fig. "force_measure"), simulated on the physical truth
// of sim/aero. Writes logs in the canonical bench CSV (DESIGN.md):
//  - vertical rig: random setpoints over the envelope, Fz and Tz measured;
//  - lateral rig: for each lower-surface setting, the upper deflection reversed in pairs
//    (+d, -d) at several |d|, and one row at d = 0; Fx measured. Lower settings come in mirrored
//    pairs (the same throttles at +theta2 and -theta2), so the lower force is measured with both
//    signs of its deflection.
// Steady logs carry one averaged row per setpoint; raw logs carry the sensor's time series
// (first-order settling after every command change, sensor noise at the sample rate).
// Auxiliary channels: t (s), vbat (V, bench supply sagging slightly with load), temp (degC).
#include <cstdint>
#include <string>

#include "runtime/io/csv_table.h"
#include "sim/aero/float_aero.h"

namespace flt {

struct BenchOptions {
  int vertical_samples = 600;
  int lateral_settings = 40;       // lower-surface settings, each with 3 pairs + one zero row
  double eta_min = 0.40, eta_max = 0.60;
  double deflection_max_deg = 45.0;  // vertical rig: [-max, max]; lateral: |theta1| in (5, max], theta2 in [-max, max]
  double force_noise_n = 0.05;     // standard deviation of a steady force sample
  double torque_noise_nm = 0.003;  // of a steady torque sample
  uint64_t seed = 1;
  // Raw time series only.
  double rate_hz = 500.0;
  double settle_s = 0.6;      // time spent per setpoint before recording starts
  double record_s = 1.0;      // recording time per setpoint
  double tau_s = 0.12;        // first-order settling time constant
  double raw_noise_scale = 8.0;  // raw per-sample noise = steady noise * this
  int unsettled_every = 0;    // every k-th setpoint drifts and never settles (0: none)
};

CsvTable SimulateSteadyBench(const FloatAero& aero, const BenchOptions& opt);
CsvTable SimulateRawBench(const FloatAero& aero, const BenchOptions& opt);

}  // namespace flt
