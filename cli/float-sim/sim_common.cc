#include "cli/float-sim/sim_common.h"

#include <filesystem>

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

}  // namespace flt::cli
