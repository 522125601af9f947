#pragma once
// Steady-state extraction from a raw bench time series.
//
// A segment is a run of consecutive rows with the same commanded inputs. From each segment the
// first settle_s seconds are dropped (the actuators' and the rig's transient); the rest (or
// the last window_s seconds of it) is averaged per measured channel, with its standard
// deviation and sample count. A segment is rejected when it is too short, or when a channel
// has not settled: the means of the window's two halves differ by more than drift_sigma
// standard errors (computed with the effective sample count of autocorrelated noise).
// Output: one row per kept setpoint: inputs, each channel and "<channel>_sd", "samples",
// "t" (window centre, s), and the window mean of every auxiliary channel.
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"

namespace flt {

struct SteadyOptions {
  double settle_s = 0.5;
  double window_s = 0.0;  // 0: everything after the settling time
  int min_samples = 20;
  double drift_sigma = 6.0;
};

struct SteadyDrop {
  int first_line = 0;  // source line where the segment starts
  std::string reason;
};

struct SteadyReport {
  int segments = 0;
  int kept = 0;
  std::vector<SteadyDrop> dropped;
};

bool ExtractSteady(const CsvTable& raw, const SteadyOptions& opt, CsvTable* steady, SteadyReport* report,
                   std::string* error);

}  // namespace flt
