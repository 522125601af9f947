#pragma once
// Shared by the float-sim subcommands: default data files, the flight set-up options of `run`
// and `table` (model, vehicle, backend, seed, scenario variants), and loading them.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

#include "runtime/control/vehicle_params.h"
#include "runtime/model/model_file.h"
#include "sim/flight/flight_sim.h"

namespace flt::cli {

// data/<name> in the working directory if it exists, else beside the executable's checkout
// (build/bin/../../data/<name>); "" when neither exists.
std::string DefaultDataFile(const std::string& name);

// Loads the model and vehicle parameters (empty path: the default file); false + message.
bool LoadSimInputs(std::string* model_path, std::string* params_path, ModelFile* model,
                   VehicleParams* params, std::string* error);

struct FlightSetupArgs {
  std::string model, params, backend = "fast";
  std::string plant;  // plant file ("" = the nominal plant with the vehicle's mass and inertia)
  uint64_t seed = 1;
  bool short_run = false;
  double pitch_deg = 12.0, tether_z = -0.02;
};
void AddFlightSetupOptions(CLI::App* c, FlightSetupArgs* a);

struct FlightSetup {
  std::string model_path, params_path, plant_path;
  ModelFile model;
  VehicleParams params;
  sim::ScenarioOptions scenario;
  sim::FlightOptions flight;  // seed and allocator set; logging off
};
bool LoadFlightSetup(const FlightSetupArgs& a, FlightSetup* out, std::string* error);

}  // namespace flt::cli
