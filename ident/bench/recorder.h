#pragma once
// Recording a sweep plan on the bench: for every setpoint, command it, let it settle, record,
// summarise; everything appended to disk as it comes so that an interrupted run loses at most
// the setpoint in progress and can be resumed with the rest of the plan.
//
// Files (both canonical bench logs, DESIGN.md):
//  raw      every sample received, in arrival order: t (s, host clock since the first run
//           started; continues across resumes), step, settling (1 while settling), the six
//           commanded inputs, Fx Fy Fz (N) Tx Ty Tz (N*m) in the sensor frame, seq (device
//           sequence), status (device status word), out_of_range (1 when |F| > max_force or
//           |T| > max_torque or the device flagged it). Link events are "# event ..." lines.
//           Written with write(2) at least every 50 ms and fdatasync'ed after every setpoint.
//  summary  one row per completed setpoint, appended + fdatasync'ed when it completes: step,
//           inputs, the rig's measured columns (vertical: Fz, Tz; lateral: Fx) as the mean of
//           the record window's valid samples, <col>_sd, samples, lost, reordered, duplicates,
//           flagged (samples excluded from the mean), disconnects, t (window centre), centre,
//           pair. It is what `float-ident fit` reads.
// Both files start with "# plan sha256 <hash>"; --resume refuses a different plan.
// Resume: steps present in the summary are done; raw rows after the last done step (the
// interrupted one) are cut off (reported as an event), and the remaining steps run in order.
// Link problems (packet loss, reordering, duplicates, disconnects, out-of-range readings)
// are counted per setpoint and in total and reported; no received sample is discarded.
// The lateral rig's raw file also names the sensor channel along body x ("# lateral channel: Fy").
// Progress (opt.progress): redrawn on a terminal, a line every few seconds on a pipe or file.
// Stop (Ctrl-C, *stop != 0): the rotors are commanded to zero (and the sink's ack awaited),
// the files are flushed and closed with an "# end: interrupted" line: a consistent, resumable
// state. A disconnect longer than give_up_s ends the run the same way ("aborted").
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "ident/bench/plan.h"
#include "runtime/io/actuator_link.h"
#include "ident/sensors/ft_sensor.h"

namespace flt {

struct RecordOptions {
  std::string raw_path;
  std::string summary_path;
  double settle_s = 0.6;         // from the sink's acknowledgement of the setpoint's first command
  // Recording time per setpoint, counted on the samples' arrival times: a pause in the stream
  // counts up to a quarter of disconnect_s (a host or network stall, after which the queued
  // samples arrive together, does not shorten the window).
  double record_s = 1.0;
  double command_rate_hz = 50;   // commands are re-sent at this rate (the sink's watchdog)
  double disconnect_s = 0.25;    // no sample for this long counts as a disconnect
  double give_up_s = 5.0;        // disconnected this long: stop (resumable)
  double max_force_n = 1e9;      // |F| beyond: out of range (flagged, kept, not averaged)
  double max_torque_nm = 1e9;
  int lateral_channel = 0;       // lateral rig: sensor channel (0..5) that measures body Fx
  bool bias = false;             // hardware bias with the rotors at zero before the plan
  bool resume = false;
  int max_steps = -1;            // stop (resumable) after this many setpoints; -1: all
  FILE* progress = nullptr;      // live progress and events (stderr in the CLI), or nullptr
};

struct RecordReport {
  int steps_total = 0;
  int steps_done_before = 0;   // already in the summary when resuming
  int steps_done = 0;          // completed in this run
  int disconnects = 0;
  uint64_t out_of_range = 0;
  uint64_t raw_rows = 0;       // raw rows written in this run
  uint64_t discarded_rows = 0; // resume: raw rows of the interrupted step that were cut off
  LinkStats link;              // this run
  bool complete = false, interrupted = false, aborted = false;
  bool zero_confirmed = false; // the sink acknowledged the final zero command
  std::vector<std::string> events;
};

bool RecordPlan(const Plan& plan, const std::string& plan_sha256, ForceTorqueSensor* sensor, ActuatorDriver* actuators,
                const RecordOptions& opt, const volatile std::sig_atomic_t* stop, RecordReport* report, std::string* error);

}  // namespace flt
