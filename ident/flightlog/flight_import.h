#pragma once
// float-ident import-flight: other vehicles' flight logs into the flight-log contract
// (DESIGN.md "Flight log"): t (s from the first row), x y z, vx vy vz (world, z up), qw qx qy qz
// (body -> world, scalar first), wx wy wz (body FLU rates), u_<actuator> (commands as
// fractions 0..1), vbat (V), imu_ax imu_ay imu_az (the IMU's specific force, m/s^2, body FLU),
// and, an extension, imu_wx imu_wy imu_wz (the gyro, rad/s, body FLU). Frames and units are
// converted in ident/flightlog/frames.h only.
//
// Formats (one parser each, each fuzzed):
//   nanobench  the CSV of realdata/nanobench-cf21 (Vicon pose, world rates, IMU in g, PWM)
//   cfusd      the Crazyflie's uSD binary log (cfusd.h)
//   ulog       PX4 ULog (ulog.h)
//   generic    any delimited table with --map SRC=DEST (DEST a contract column)
// Every log gets comments: its origin and conversions, "# absent: ..." (contract columns the
// source cannot fill), "# roles: ..." (vbat a condition; IMU, gyro, current responses) and the
// state's latency: "# state latency S s (how known)" or "# state latency: unknown (why)".
// Errors name file:line:column (text) or file:offset (binary). Nothing is written on failure
// (the CLI writes atomically).
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "ident/flightlog/frames.h"
#include "runtime/io/csv_table.h"

namespace flt {
class Progress;
}

namespace flt::flightlog {

struct FlightImportOptions {
  std::vector<std::string> maps;   // generic: "SRC=DEST" (SRC as in float-ident import)
  WorldFrame world = WorldFrame::kZUp;  // generic: the source's frames
  BodyFrame body = BodyFrame::kFlu;
  bool rates_in_world = false;     // generic: wx wy wz are world-frame rates (motion capture)
  double pwm_full = 65535;         // nanobench, cfusd: the PWM count that is command 1
  double pwm_min_us = 1000, pwm_max_us = 2000;  // ulog actuator_outputs (us) -> 0..1
  double state_latency_s = std::numeric_limits<double>::quiet_NaN();  // given; NaN: known or estimated
  bool align_onboard = true;       // nanobench: move late onboard columns onto the state's clock
  Progress* progress = nullptr;    // long parses report here
};

// What a flight log holds, for the user (and the tests).
struct FlightSummary {
  size_t rows = 0;
  double duration_s = 0, rate_hz = 0;     // rate: from the median row interval
  int gaps = 0;                           // row intervals over 1.5x the median
  double max_gap_s = 0;
  double vbat_min = std::nan(""), vbat_max = std::nan("");
  int commands = 0;                       // u_* columns
  double hover_command = std::nan("");    // median mean command over the hover rows
  int hover_rows = 0;  // in the air (0.1 m above the start, or 1 s from take-off and landing), every
                      // rotor on, |v| < 0.1 m/s (where known), |f| within 3 % of g, |w| < 0.3 rad/s
};

struct FlightImport {
  std::string format;
  CsvTable log;
  std::vector<std::string> comments;  // written as '#' lines
  std::vector<std::string> absent;    // contract columns the source cannot fill
  std::vector<std::string> notes;     // for the user
  FlightSummary summary;
  double state_latency_s = std::nan("");  // NaN: unknown
  std::string latency_how;                // how it is known, or why it is not
  // Set by a parser whose onboard columns (commands, IMU, vbat) are stamped on arrival at the
  // host that logs the state (NanoBench): a state that leads the IMU then moves them earlier.
  bool onboard_late = false;
};

// The formats import-flight reads.
const std::vector<std::string>& FlightFormats();

bool ImportFlight(const std::string& format, std::string_view bytes, const std::string& source,
                  const FlightImportOptions& opt, FlightImport* out, std::string* error);

FlightSummary Summarise(const CsvTable& log);
// The rows in the air: every rotor command above min_command and, where the log has z, 0.1 m
// above where it stood before the rotors first turned; without z, more than 1 s after they first
// turn and before they last stop (take-off and landing left out). A rotor at idle for under 1 s
// while the vehicle stays up is a dip, not a landing: those rows are in the air.
std::vector<bool> InAir(const CsvTable& log, const std::vector<std::string>& rotors, double min_command);
std::string FormatSummary(const FlightSummary& s);

// The state's latency behind the IMU (the commands' clock on a vehicle that logs both
// onboard), where a log has world velocities, the attitude and the IMU: the lag that best
// aligns the specific force differentiated from the state, R^T (dv/dt + g z), with the IMU's,
// searched over -0.2..0.2 s at the row interval. False (and *why) when the log lacks those
// columns or the best correlation is below 0.5.
bool EstimateStateLatency(const CsvTable& log, double* latency_s, double* correlation, std::string* why);

// The parsers; each fills out->log (contract columns, contract units) and out->comments, and
// may set out->state_latency_s / latency_how where the format says it.
bool ImportNanobench(std::string_view text, const std::string& source, const FlightImportOptions& opt,
                     FlightImport* out, std::string* error);
bool ImportCfUsd(std::string_view bytes, const std::string& source, const FlightImportOptions& opt,
                 FlightImport* out, std::string* error);
bool ImportUlog(std::string_view bytes, const std::string& source, const FlightImportOptions& opt,
                FlightImport* out, std::string* error);
bool ImportGenericFlight(std::string_view text, const std::string& source, const FlightImportOptions& opt,
                         FlightImport* out, std::string* error);

// The median (the upper one of an even count); NaN for none.
double Median(std::vector<double> v);

// The contract's column names in their order (u_* and extensions not included).
const std::vector<std::string>& ContractColumns();

}  // namespace flt::flightlog
