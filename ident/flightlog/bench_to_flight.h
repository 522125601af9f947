#pragma once
// Bench to flight: does a rotor's thrust map from the stand (model file, component Fz = ONE
// rotor's thrust over its command eta1, optionally vbat) predict the thrust a vehicle's flights
// need?
//
// Per flight log (the flight-log contract with imu_az, the u_* rotor commands and vbat): the rows
// in the air (every rotor command above min_command and, where the log has z, the vehicle more
// than 0.1 m above where it started), the thrust needed T = m * imu_az (the IMU's specific force
// along body z times the take-off mass: what the rotors push, less the small vertical drag) and
// the map's prediction P = sum over rotors of Fz(u_i, vbat). The ratio k is the least-squares
// slope of T on P through the origin, its standard error from the residual's autocorrelation
// (Newey-West, ident/diagnose/stats.h); 1 = the map is right in flight.
//
// The battery: at constant thrust (hover rows: |v| < 0.1 m/s, |w| < 0.3 rad/s, |f| within 3 %
// of g) a brushed motor turns at one speed, so the voltage across it, duty * vbat, is about
// constant: if the logged command is the duty, ln(u) falls with ln(vbat) with slope -1; if the
// firmware scales its output with the battery after the logged command, u stays put (slope 0).
// The slope over the hover rows of all flights, with its standard error, tells which.
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"

namespace flt::flightlog {

struct BenchToFlightOptions {
  double mass_kg = 0;        // take-off mass
  double min_command = 0.05; // a rotor below this is not flying
  std::vector<std::string> rotors;  // command columns, one rotor each (default: every u_* column)
};

struct FlightThrust {
  std::string log;
  size_t rows = 0, air_rows = 0, hover_rows = 0;
  double needed_n = 0, predicted_n = 0;  // means over the rows in the air, all rotors
  double ratio = 0, ratio_se = 0;        // T = ratio * P, Newey-West standard error
  int nw_lag = 0;                        // rows of autocorrelation the standard error spans
  double residual_rms_n = 0;
  double hover_command = 0, hover_vbat = 0;  // medians over the hover rows
  double vbat_min = 0, vbat_max = 0;         // over the rows in the air
};

struct BenchToFlight {
  std::vector<FlightThrust> flights;
  double ratio = 0, ratio_se = 0;  // all flights' rows in the air together
  double spread = 0;               // standard deviation of the per-flight ratios
  // ln(hover command) on ln(vbat) over every hover row: the battery's place in the command.
  double vbat_slope = 0, vbat_slope_se = 0;
  size_t hover_rows = 0;
  std::string battery_reading;     // what the slope says, in words
  std::vector<std::string> notes;
};

bool CheckBenchToFlight(const ModelFile& model, const std::vector<CsvTable>& logs, const BenchToFlightOptions& opt,
                        BenchToFlight* out, std::string* error);

std::string BenchToFlightJson(const BenchToFlight& r, const std::string& model_path, const BenchToFlightOptions& opt);
std::string BenchToFlightTable(const BenchToFlight& r);

}  // namespace flt::flightlog
