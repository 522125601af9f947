#pragma once
// The second half of "show the gain": fly the flight's scenario again in the simulator with the
// nominal and with the extended plant (same controller, seed and scenario variant, read from
// the log's "# float-sim flight log: scenario ..., controller ..., seed N" comment or given,
// and whose state it logs),
// and compare each with the measured log: the position trace (RMS over time of the distance
// between simulated and measured positions) and the scenario's metrics computed the same way
// on all three logs (the evaluation window and metric functions of sim/scenarios).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "runtime/control/vehicle_params.h"
#include "runtime/io/csv_table.h"
#include "runtime/model/model_file.h"
#include "sim/flight/truth_plant.h"

namespace flt::diagnose {

struct FlightIdentity {
  std::string scenario, controller;
  uint64_t seed = 1;
  bool short_run = false;
  // Whose state the measured log holds: the simulated flights log the same (an estimate-state
  // log, "estimated state" in its units comment, is compared with estimate-state flights: the
  // same latency and, for the same seed, the same noise).
  bool estimate_state = false;
};
// From the log's comment; false when it has none (a real flight: give --scenario).
bool FlightIdentityFromLog(const CsvTable& log, FlightIdentity* id);

struct FlownAgain {
  FlightIdentity id;
  std::map<std::string, double> measured, before, after;  // metrics
  double trace_rmse_before_mm = 0, trace_rmse_after_mm = 0;
  std::vector<double> t, z_measured, z_before, z_after, x_measured, x_before, x_after;
};

bool FlyAgain(const CsvTable& log, const FlightIdentity& id, const ModelFile& model, const VehicleParams& params,
              const sim::PlantParams& nominal, const sim::PlantParams& extended, FlownAgain* out, std::string* error);

}  // namespace flt::diagnose
