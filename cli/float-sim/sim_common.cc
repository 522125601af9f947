#include "cli/float-sim/sim_common.h"

#include <filesystem>

#include "sim/plant/plant_file.h"

namespace flt::cli {

std::string DefaultDataFile(const std::string& name) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path local = fs::path("data") / name;
  if (fs::exists(local, ec)) return local.string();
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path beside = exe.parent_path().parent_path().parent_path() / "data" / name;
    if (fs::exists(beside, ec)) return beside.string();
  }
  return "";
}

bool LoadSimInputs(std::string* model_path, std::string* params_path, ModelFile* model,
                   VehicleParams* params, std::string* error) {
  if (model_path->empty()) *model_path = DefaultDataFile("model.json");
  if (params_path->empty()) *params_path = DefaultDataFile("vehicle.json");
  if (model_path->empty()) {
    *error = "no model given and data/model.json not found (use --model FILE)";
    return false;
  }
  if (params_path->empty()) {
    *error = "no vehicle parameters given and data/vehicle.json not found (use --params FILE)";
    return false;
  }
  if (!LoadModelFile(*model_path, model, error)) return false;
  return LoadVehicleParams(*params_path, params, error);
}

void AddFlightSetupOptions(CLI::App* c, FlightSetupArgs* a) {
  c->add_option("--model,-m", a->model, "wrench model JSON (default: data/model.json)");
  c->add_option("--params,-p", a->params, "vehicle parameters JSON (default: data/vehicle.json)");
  c->add_option("--plant", a->plant,
                 "plant file (float-plant JSON, e.g. data/plant.json or a diagnose-flight -o file): the "
                 "simulated truth; the scenario's world (table, payload, mismatch) applies on top, except that "
                 "the plant's payload_mount, when it has one, places the payload. Variants of the paper's "
                 "flights: data/plant-suckdown.json, data/plant-payload-downwash.json, data/plant-pitch-inflow.json "
                 "(docs/simulator.md)");
  c->add_option("--seed", a->seed, "noise seed (same seed -> same log)")->capture_default_str();
  c->add_option("--backend", a->backend, "nonlinear allocator backend: fast | ipopt")->capture_default_str();
  c->add_flag("--short", a->short_run, "shortened scenario variants (as the tests fly them)");
  c->add_option("--pitch-deg", a->pitch_deg, "pitch-transition amplitude, deg (paper: 20)")->capture_default_str();
  c->add_option("--tether-z", a->tether_z, "tether hook height in the body frame, m")->capture_default_str();
}

bool LoadFlightSetup(const FlightSetupArgs& a, FlightSetup* out, std::string* error) {
  out->model_path = a.model;
  out->params_path = a.params;
  out->plant_path = a.plant;
  if (!a.plant.empty()) {
    sim::PlantFile pf;
    if (!sim::LoadPlantFile(a.plant, &pf, error)) return false;
    out->flight.plant = pf.params;
  }
  if (out->flight.plant && out->flight.plant->airframe) {
    // Another airframe: its rotors carry their maps (no FLOAT model); its vehicle parameters
    // default to vehicle.json beside the plant file.
    namespace fs = std::filesystem;
    if (out->params_path.empty()) {
      const fs::path beside = fs::path(a.plant).parent_path() / "vehicle.json";
      std::error_code ec;
      if (!fs::exists(beside, ec)) {
        *error = a.plant + " is an airframe plant: give its vehicle parameters (--params FILE; " + beside.string() +
                 " does not exist)";
        return false;
      }
      out->params_path = beside.string();
    }
    if (!out->model_path.empty()) {
      *error = "--model: " + a.plant + " is an airframe plant, whose rotors carry their own thrust maps";
      return false;
    }
    if (!LoadVehicleParams(out->params_path, &out->params, error)) return false;
  } else if (!LoadSimInputs(&out->model_path, &out->params_path, &out->model, &out->params, error)) {
    return false;
  }
  out->scenario.short_run = a.short_run;
  out->scenario.pitch_deg = a.pitch_deg;
  out->scenario.tether_attach_z = a.tether_z;
  out->flight.seed = a.seed;
  out->flight.log = false;
  out->flight.allocator = sim::DefaultAllocatorFactory(a.backend);
  return true;
}

}  // namespace flt::cli
