#pragma once
// The model the simulator tests fly: data/model.json, fitted from data/bench_log.csv. If the
// shipped file predates the "linear_baseline" section (the lca allocator needs it), the same
// bench log is refitted in-process so that lca is the real backend, not the stand-in.
#include <gtest/gtest.h>

#include <string>

#include "ident/identify.h"
#include "ident/io/bench_log.h"
#include "runtime/control/vehicle_params.h"
#include "runtime/model/model_file.h"
#include "sim/flight/flight_sim.h"
#include "sim/plant/plant_file.h"

namespace flt::test {

inline bool LoadSimTestInputs(ModelFile* model, VehicleParams* params, std::string* error) {
  const std::string dir = FLOAT_SOURCE_DIR;
  if (!LoadVehicleParams(dir + "/data/vehicle.json", params, error)) return false;
  if (!LoadModelFile(dir + "/data/model.json", model, error)) return false;
  if (model->extra.contains("linear_baseline")) return true;
  CsvTable log;
  if (!ReadBenchLog(dir + "/data/bench_log.csv", &log, error)) return false;
  IdentifyResult r;
  if (!Identify(log, "", IdentifyOptions{}, &r, error)) return false;
  *model = r.model;
  return true;
}

// The model, the vehicle and the nominal plant (data/plant.json with the model's rotor heights,
// as float-sim flies it) that the flight-diagnosis tests fly and diagnose with; loaded once.
struct SimFlightInputs {
  ModelFile model;
  VehicleParams params;
  sim::PlantParams nominal;
};
inline const SimFlightInputs& LoadSimFlightInputs() {
  static SimFlightInputs in = [] {
    SimFlightInputs x;
    std::string err;
    EXPECT_TRUE(LoadSimTestInputs(&x.model, &x.params, &err)) << err;
    sim::PlantFile f;
    EXPECT_TRUE(sim::LoadPlantFile(std::string(FLOAT_SOURCE_DIR) + "/data/plant.json", &f, &err)) << err;
    x.nominal = f.params;
    x.nominal.aero.z_upper_m = x.model.z_upper_m;
    x.nominal.aero.z_lower_m = x.model.z_lower_m;
    return x;
  }();
  return in;
}

// Flies the short variant of a scenario (as the tests do) with one controller; any set-up
// error is a test failure.
inline sim::FlightResult FlyShort(const std::string& scenario, const std::string& controller,
                                  const ModelFile& model, const VehicleParams& params,
                                  const sim::FlightOptions& fo) {
  std::string err;
  sim::ScenarioOptions so;
  so.short_run = true;
  sim::Scenario sc;
  EXPECT_TRUE(sim::MakeScenario(scenario, so, &sc, &err)) << err;
  ControllerKind kind;
  EXPECT_TRUE(ParseControllerKind(controller, &kind, &err)) << err;
  sim::FlightResult r;
  EXPECT_TRUE(sim::RunFlight(sc, kind, params, model, fo, &r, &err)) << err;
  return r;
}

}  // namespace flt::test
